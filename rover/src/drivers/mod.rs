//! Drivers for the rover's real devices, one file each, behind the narrow
//! traits of `devices` (docs/devices.md describes what goes over each wire).

#[cfg(feature = "opencv")]
pub mod opencv_camera;
