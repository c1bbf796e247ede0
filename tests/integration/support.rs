//! Paths and helpers shared by the integration tests.

use rover::controller::config::RoverConfig;
use rover::mission::{run_sim, RunOptions, Summary};
use rover::sim::Scenario;
use std::path::PathBuf;

pub fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(path)
}

pub fn scenario(name: &str) -> Scenario {
    Scenario::load(&repo(&format!("scenarios/{name}.toml"))).expect("shipped scenario loads")
}

pub fn config(name: &str) -> RoverConfig {
    RoverConfig::load(&repo(&format!("configs/{name}.toml"))).expect("shipped config loads")
}

/// A scratch runs directory per test, removed at the end.
pub struct TempRuns(pub PathBuf);

impl TempRuns {
    pub fn new(label: &str) -> Self {
        let dir =
            std::env::temp_dir().join(format!("comeback-test-{label}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("temp runs dir");
        Self(dir)
    }
}

impl Drop for TempRuns {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

pub fn run(scenario: &Scenario, config: &RoverConfig, seed: u64, runs: &TempRuns) -> Summary {
    let opts = RunOptions {
        seed: Some(seed),
        runs_dir: runs.0.clone(),
        ..RunOptions::default()
    };
    run_sim(scenario, config, &opts)
        .unwrap_or_else(|e| panic!("seed {seed}: run failed to start: {e}"))
}
