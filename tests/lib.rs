//! Cross-crate tests live under integration/; the device emulators and the
//! hardware-in-the-loop rig they use live here, in the library, so the
//! integration tests (and anyone driving a rover config by hand) can run
//! them.

pub mod emulators;
