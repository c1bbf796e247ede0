//! `comeback campaign`: the Monte Carlo campaign from the command line.
//! Prints one JSON line per run (in seed order) and a final report line,
//! and writes `report.json` and `report.html` into `--out`.

use crate::Exit;
use backend::campaign::{self, report, stats, Campaign, FaultSet};
use clap::Args;
use rover::geo::Point;
use rover::mission;
use serde_json::{json, Value};
use std::path::PathBuf;
use std::time::Instant;

/// The scenario each profile runs.
fn profile_scenario(profile: &str) -> Option<&'static str> {
    match profile {
        "nominal" => Some("scenarios/white_lake.toml"),
        "field" => Some("scenarios/white_lake_field.toml"),
        _ => None,
    }
}

#[derive(Debug, Args)]
pub struct CampaignArgs {
    /// Missions to run (seeds seed-base, seed-base + 1, ...).
    #[arg(long, default_value_t = 20)]
    pub runs: usize,
    /// Missions run at once (default: one per core).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// `nominal` (scenarios/white_lake.toml) or `field`
    /// (scenarios/white_lake_field.toml, the harder world).
    #[arg(long, default_value = "field")]
    pub profile: String,
    /// `thesis`: one of the 2007 failures per run, drawn from its seed.
    #[arg(long, value_enum, default_value = "none")]
    pub faults: FaultSet,
    #[arg(long, default_value_t = 1)]
    pub seed_base: u64,
    /// Overrides the profile's scenario.
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// The rover configuration (default: configs/all.toml, every device).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Where report.json, report.html, the runs' logs and failing runs'
    /// scenarios go.
    #[arg(long, default_value = "campaign")]
    pub out: PathBuf,
    /// Most detailed level in each run's log.
    #[arg(long, default_value = "warn")]
    pub log_level: tracing::Level,
}

pub const DEFAULT_CONFIG: &str = "configs/all.toml";

/// The most runs one campaign takes (each run costs seconds of CPU).
const MAX_RUNS: usize = 100_000;

pub fn run(args: CampaignArgs) -> Exit {
    match run_inner(args) {
        Ok(()) => Exit::Success,
        Err(e) => Exit::BadInput(e),
    }
}

fn run_inner(args: CampaignArgs) -> Result<(), String> {
    if args.runs == 0 || args.runs > MAX_RUNS {
        return Err(format!("--runs {}: must be 1..={MAX_RUNS}", args.runs));
    }
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if jobs == 0 || jobs > 256 {
        return Err(format!("--jobs {jobs}: must be 1..=256"));
    }
    let scenario_path =
        match &args.scenario {
            Some(p) => p.clone(),
            None => PathBuf::from(profile_scenario(&args.profile).ok_or_else(|| {
                format!("--profile {:?}: unknown (nominal or field)", args.profile)
            })?),
        };
    let config_path = args
        .config
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_CONFIG));
    let (scenario, config) =
        mission::load_inputs(&scenario_path, &config_path).map_err(|e| e.to_string())?;
    let map = mission::load_scenario_map(&scenario).map_err(|e| e.to_string())?;
    let zone = Campaign::new_zone(&scenario, map.as_deref())?;
    campaign::ensure_dir(&args.out)?;
    let c = Campaign {
        profile: args.profile.clone(),
        scenario,
        scenario_arg: args.scenario.as_ref().map(|p| p.display().to_string()),
        config_arg: args.config.as_ref().map(|p| p.display().to_string()),
        config,
        map,
        zone,
        faults: args.faults,
        runs: args.runs,
        jobs,
        seed_base: args.seed_base,
        runs_dir: args.out.join("runs"),
        log_level: args.log_level,
    };
    eprintln!(
        "comeback campaign: {} runs of {} ({}), faults {}, {} jobs, seeds {}..={}",
        c.runs,
        c.scenario.name,
        config_path.display(),
        c.faults.name(),
        jobs,
        c.seed_base,
        c.seed_base.wrapping_add(c.runs as u64 - 1)
    );
    let start = Instant::now();
    let failures_dir = args.out.join("failures");
    let results = c.run(|r| {
        let mut line = serde_json::to_value(&r.record).unwrap_or(Value::Null);
        if let Value::Object(o) = &mut line {
            o.insert("kind".into(), json!("run"));
        }
        println!("{line}");
        if !r.record.as_expected {
            // The failing run's world, to re-run with `comeback sim`.
            if campaign::ensure_dir(&failures_dir).is_ok() {
                if let Ok(text) = campaign::scenario_toml(&r.scenario) {
                    let path = failures_dir.join(format!("seed-{}.toml", r.record.seed));
                    let _ = std::fs::write(path, text);
                }
            }
        }
    })?;
    let wall_s = start.elapsed().as_secs_f64();
    let records: Vec<stats::RunRecord> = results.iter().map(|r| r.record.clone()).collect();
    let st = stats::stats(&records);
    let mut final_line = serde_json::to_value(&st).map_err(|e| e.to_string())?;
    if let Value::Object(o) = &mut final_line {
        o.insert("kind".into(), json!("report"));
        o.insert("profile".into(), json!(c.profile));
        o.insert("scenario".into(), json!(c.scenario.name));
        o.insert("config".into(), json!(c.config.name));
        o.insert("faults_injected".into(), json!(c.faults.name()));
        o.insert("seed_base".into(), json!(c.seed_base));
        o.insert("jobs".into(), json!(jobs));
        o.insert("wall_s".into(), json!(wall_s));
        o.insert(
            "missions_per_s".into(),
            json!(results.len() as f64 / wall_s.max(1e-9)),
        );
        o.insert(
            "report_html".into(),
            json!(args.out.join("report.html").display().to_string()),
        );
    }
    println!("{final_line}");
    let report_json = report::json(&final_line, &results);
    let json_path = args.out.join("report.json");
    std::fs::write(&json_path, report_json.to_string() + "\n")
        .map_err(|e| format!("{}: {e}", json_path.display()))?;
    let flag: Option<Point> = c.zone.to_point(c.scenario.flag_lat_lon()).ok();
    let title = format!(
        "Campaign: {} x {} ({}), faults {}, seeds {}..",
        c.runs,
        c.scenario.name,
        c.config.name,
        c.faults.name(),
        c.seed_base
    );
    let page = report::html(&title, &final_line, &st, &results, c.map.as_deref(), flag);
    let html_path = args.out.join("report.html");
    std::fs::write(&html_path, page).map_err(|e| format!("{}: {e}", html_path.display()))?;
    eprintln!(
        "comeback campaign: success where possible {}/{}, as expected {}/{}, no-go entries {}; {:.2} missions/s; report: {}",
        st.success_possible.k,
        st.success_possible.n,
        st.as_expected.k,
        st.as_expected.n,
        st.no_go_entries,
        results.len() as f64 / wall_s.max(1e-9),
        html_path.display()
    );
    Ok(())
}
