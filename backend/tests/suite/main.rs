//! The backend's tests, one binary with a module per topic (`cargo test -p
//! backend --test suite`, or `... --test suite camera::` for one topic).

mod api;
mod camera;
mod campaign;
mod cli;
mod common;
mod deploy;
mod foxglove_live;
mod fuzz_corpus;
mod hardening;
mod map_tool;
mod run_frames;
mod tls;
