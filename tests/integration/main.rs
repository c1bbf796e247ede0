//! Cross-crate tests: whole simulated missions through `rover::mission`,
//! the shipped configuration, scenario and map files, and `comeback run`
//! on emulated hardware (`hil`).

mod configs;
mod degradation;
mod doctor;
mod events;
mod failures;
mod golden;
mod hil;
mod long_game;
mod record;
mod served;
mod short_game;
mod support;
mod vision_rendered;
