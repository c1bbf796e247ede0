//! Fuzz target `gps_bytes`: arbitrary bytes through `backend::untrusted::gps_bytes`,
//! exactly what the server runs on that input (see that function).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = backend::untrusted::gps_bytes(data);
});
