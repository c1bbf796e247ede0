//! The `/api` routes, one file per resource, sharing one error type and
//! one access check.

pub mod auth;
pub mod calibration;
pub mod camera;
pub mod cross_site;
pub mod error;
pub mod heavy;
pub mod imagery;
pub mod map_edit;
pub mod maps;
pub mod mission;
pub mod names;
pub mod run_frames;
pub mod runs;
pub mod state;
pub mod telemetry;
pub mod ws;
