//! Cross-crate tests: whole simulated missions through `rover::mission`,
//! and the shipped configuration, scenario and map files.

mod configs;
mod degradation;
mod long_game;
mod short_game;
mod support;
mod vision_rendered;
