//! Fuzz target `map_body`: arbitrary bytes through `backend::untrusted::map_body`,
//! exactly what the server runs on that input (see that function).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = backend::untrusted::map_body(data);
});
