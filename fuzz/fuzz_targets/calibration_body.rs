//! Fuzz target `calibration_body`: arbitrary bytes through `backend::untrusted::calibration_body`,
//! exactly what the server runs on that input (see that function).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = backend::untrusted::calibration_body(data);
});
