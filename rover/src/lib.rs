//! Comeback's rover library: everything that runs on the robot except HTTP.
//! Devices, their hardware drivers and the simulated world behind them, the thesis's primitive
//! behaviours, the controller that fuses them, and the path planner.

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
