//! Fuzz target `ws_message`: arbitrary bytes through `backend::untrusted::ws_message`,
//! exactly what the server runs on that input (see that function).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = backend::untrusted::ws_message(data);
});
