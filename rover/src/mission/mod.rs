//! Running a mission, in the simulated world or on a real rover: the
//! set-up (`setup`), the commands and hooks a host uses (`commands`,
//! `hooks`), the whole run with its log and record (`run`), the control
//! loop (`run_loop`) and the summary (`summary`).
//!
//! Headless runs go as fast as the CPU allows; `pace` makes the loop keep
//! to a multiple of real time for watching; a `Stepper` (tests) runs one
//! tick per grant.

mod commands;
mod hooks;
mod run;
mod run_loop;
mod setup;
mod summary;

pub use commands::MissionCommand;
pub use hooks::{ConfigReport, Headless, MissionHooks, VIEW_FPS};
pub use run::{run_hardware_with, run_sim, run_sim_with};
pub use setup::{
    open_hardware_robot, setup_hardware, setup_sim, HardwareMission, MissionSetup, OpenedRobot,
};
pub use summary::{path_enters_no_go, Summary};

use crate::controller::config::RoverConfig;
use crate::planner::Map;
use crate::record::RecordOptions;
use crate::sim::Scenario;
use crate::stepper::Stepper;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Bad input to a mission: names the file and what is wrong.
#[derive(Debug, thiserror::Error)]
pub enum MissionError {
    #[error("{0}")]
    Input(String),
    #[error("run directory {path}: {source}")]
    RunDir {
        path: String,
        source: std::io::Error,
    },
}

#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Overrides the scenario's seed.
    pub seed: Option<u64>,
    pub runs_dir: PathBuf,
    /// Most detailed level written to the run log.
    pub log_level: tracing::Level,
    /// Keep to `pace` times real time (None: as fast as possible).
    pub pace: Option<f64>,
    /// Hold the rover until the ground station sends `start`.
    pub wait_for_start: bool,
    /// A stepped clock (tests): each tick waits for the stepper's grant,
    /// `pace` is ignored and no tick counts as an overrun.
    pub stepper: Option<Stepper>,
    /// How the run record (`run.mcap`) is written.
    pub record: RecordOptions,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            seed: None,
            runs_dir: PathBuf::from("runs"),
            log_level: tracing::Level::DEBUG,
            pace: None,
            wait_for_start: false,
            stepper: None,
            record: RecordOptions::default(),
        }
    }
}

/// Loads a scenario's map, when it names one.
pub fn load_scenario_map(scenario: &Scenario) -> Result<Option<Arc<Map>>, MissionError> {
    match &scenario.map {
        None => Ok(None),
        Some(path) => Map::load(path)
            .map(|m| Some(Arc::new(m)))
            .map_err(|e| MissionError::Input(e.to_string())),
    }
}

/// Loads scenario and config, naming the file in any error.
pub fn load_inputs(
    scenario: &Path,
    config: &Path,
) -> Result<(Scenario, RoverConfig), MissionError> {
    let sc = Scenario::load(scenario).map_err(|e| MissionError::Input(e.to_string()))?;
    let cfg = RoverConfig::load(config).map_err(|e| MissionError::Input(e.to_string()))?;
    Ok((sc, cfg))
}
