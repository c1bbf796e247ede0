//! Fuzz target `import_file`: arbitrary bytes through `backend::untrusted::import_file`,
//! exactly what the server runs on that input (see that function).
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = backend::untrusted::import_file(data);
});
