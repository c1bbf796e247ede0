//! Comeback's rover library: everything that runs on the robot except HTTP.
//! Bottom to top (docs/architecture.md; `scripts/check-layers` keeps the
//! modules free of cycles): `geo`; `devices` (the traits and readings);
//! their implementations `drivers` (hardware, with the driver registry),
//! `sim` (the simulated world) and `vision` (the camera blobfinder);
//! `planner` (maps and A*); `behaviors` (the thesis's primitive
//! behaviours); `controller` (abstract behaviours, fusion, the fence guard,
//! outcomes); `mission` (set-up and the run loop); and the leaves any layer
//! may use: `event`, `runlog`, `record` (the run record, replay, exports),
//! `tick_budget`, `stepper`, `watchdog`, `atomic_write`.

pub mod atomic_write;
pub mod behaviors;
pub mod controller;
pub mod devices;
pub mod drivers;
pub mod event;
pub mod geo;
pub mod mission;
pub mod planner;
pub mod record;
pub mod runlog;
pub mod sim;
pub mod stepper;
pub mod tick_budget;
pub mod vision;
pub mod watchdog;
