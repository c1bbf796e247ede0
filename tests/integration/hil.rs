//! Hardware in the loop: `comeback run` on a rover config whose every
//! device is an emulator (`comeback_tests::emulators`) on a
//! pseudo-terminal or, for the camera, a Unix socket. The simulated world
//! lives here in the test, beside the emulators; the `comeback` process
//! sees only serial ports and a frame stream, so the mission goes through
//! the real drivers and the real serial code. The loop: the motor
//! commands the AX2550 emulator receives move the simulated rover; the
//! GPS, compass and beacon emulators report the world that results.
//!
//! The binary is spawned (not run in-process) so the test sees what a
//! field team sees: a separate process, its command line, its exit code,
//! its API and its run log, with nothing shared but the device files.
//!
//! Hardware runs in real time: `scenarios/short_hil.toml` completes in
//! about 90 s. The runs take one at a time (each needs the CPU to keep its
//! ticks).

use super::served::Served;
use super::support::repo;
use comeback_tests::emulators::nmea::{self, UtcTime};
use comeback_tests::emulators::world_loop::HilRig;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rover::devices::GpsFix;
use rover::geo::LatLon;
use rover::record::reader::RunRecord;
use rover::record::replay::replay;
use rover::record::topics;
use rover::sim::Scenario;
use serde_json::Value;
use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// One hardware-in-the-loop run at a time.
pub(super) static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// The serial devices (telemetry's `kind`, the rig's port names).
const SERIAL_KINDS: [&str; 5] = ["drive", "gps", "compass", "arm", "beacon"];

/// One run: the rig, the `comeback run` process, and its scratch folder.
struct HilRun {
    dir: PathBuf,
    rig: HilRig,
    /// Taken by `stop`.
    process: Option<Served>,
    _one: MutexGuard<'static, ()>,
}

impl Drop for HilRun {
    fn drop(&mut self) {
        // The process first: its drivers go before their devices.
        drop(self.process.take());
        self.rig.stop();
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.dir);
        } else {
            eprintln!("hil: kept {} for a look", self.dir.display());
        }
    }
}

fn short_hil() -> Scenario {
    Scenario::load(&repo("scenarios/short_hil.toml")).expect("short_hil.toml loads")
}

/// Starts the rig and `comeback run --start-now` on its config.
fn start(label: &str, seed: u64) -> HilRun {
    let one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = std::env::temp_dir().join(format!("comeback-hil-{label}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let scenario = short_hil();
    let rig = HilRig::start(scenario.clone(), seed, &dir).expect("rig starts");
    let config = rig
        .write_config(&repo("configs/all.toml"))
        .expect("hil config written");
    let map = scenario.map.clone().expect("short_hil has a map");
    let args: Vec<String> = [
        "run",
        "--config",
        &config.display().to_string(),
        "--map",
        &map.display().to_string(),
        "--flag",
        &format!("{},{}", scenario.flag.lat, scenario.flag.lon),
        "--ground-alt-m",
        &scenario.ground_alt_m.to_string(),
        "--time-limit-s",
        &scenario.time_limit_s.to_string(),
        "--start-now",
        "--json",
        "--runs-dir",
        &dir.join("runs").display().to_string(),
        "--maps-dir",
        &repo("maps").display().to_string(),
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let served = Served::start(&args, &dir);
    let run = HilRun {
        dir,
        rig,
        process: Some(served),
        _one: one,
    };
    let config = run.served().config();
    let devices: Vec<&str> = config["devices"]
        .as_array()
        .map(|a| a.iter().filter_map(Value::as_str).collect())
        .unwrap_or_default();
    assert_eq!(
        devices,
        ["drive", "gps", "compass", "beacon", "blobfinder", "arm"],
        "every emulated device opened through its driver; problems: {}",
        config["problems"]
    );
    assert_eq!(config["tasks"]["verification"], "camera", "{config}");
    run
}

impl HilRun {
    fn served(&self) -> &Served {
        self.process.as_ref().expect("comeback still running")
    }

    /// Ctrl-C to `comeback` (the mission has ended); its exit status.
    fn stop(&mut self) -> std::process::ExitStatus {
        self.process.take().expect("comeback running").stop()
    }

    fn telemetry(&self) -> Value {
        let a = self.served().get("/api/telemetry");
        assert_eq!(a.status, 200, "{}", a.body);
        a.body
    }

    /// Samples telemetry every half second (handing each to `each`) until
    /// the summary line comes; returns it and the samples.
    fn watch(
        &mut self,
        limit: Duration,
        mut each: impl FnMut(&HilRig, &Value),
    ) -> (Value, Vec<Value>) {
        let deadline = Instant::now() + limit;
        let mut samples = Vec::new();
        loop {
            if let Some(line) = self.served().next_line(Duration::from_millis(500)) {
                let v: Value =
                    serde_json::from_str(&line).unwrap_or_else(|e| panic!("stdout: {e}: {line:?}"));
                if v.get("run_id").is_some() {
                    return (v, samples);
                }
            }
            let process = self.process.as_mut().expect("comeback running");
            assert!(
                process.alive(),
                "comeback exited; stderr:\n{}",
                process.stderr()
            );
            assert!(
                Instant::now() < deadline,
                "timed out waiting for a summary ({limit:?}); last telemetry: {}",
                samples.last().unwrap_or(&Value::Null)
            );
            let t = self.telemetry();
            each(&self.rig, &t);
            samples.push(t);
        }
    }

    /// Waits (sampling) until the mission clock reaches `t`.
    fn wait_for_mission_time(&self, t: f64) -> Value {
        let deadline = Instant::now() + Duration::from_secs_f64(t + 60.0);
        loop {
            let tel = self.telemetry();
            if tel["t"].as_f64().is_some_and(|now| now >= t) {
                return tel;
            }
            assert!(
                Instant::now() < deadline,
                "timed out waiting for mission time {t}: {tel}"
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }

    /// The run log, one record per line.
    fn log(&self, run_id: &str) -> Vec<Value> {
        let path = self.dir.join("runs").join(run_id).join("log.jsonl");
        let text =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        text.lines()
            .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
            .collect()
    }
}

/// A device's entry in a telemetry snapshot.
fn device<'a>(t: &'a Value, kind: &str) -> &'a Value {
    t["devices"]
        .as_array()
        .and_then(|a| a.iter().find(|d| d["kind"] == kind))
        .unwrap_or_else(|| panic!("no {kind} in telemetry: {t}"))
}

fn status(t: &Value, kind: &str) -> String {
    device(t, kind)["status"]
        .as_str()
        .unwrap_or("?")
        .to_string()
}

/// What the drivers count for one device, as telemetry shows it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct LinkErrors {
    /// Messages refused (all reasons together).
    refused: f64,
    /// The device's error rate.
    error_rate: f64,
}

/// The one place that knows where telemetry keeps the drivers' receive
/// counters: each device's `link` object, `refused` (a count, or counts
/// by reason) and `error_rate`.
fn link_errors(t: &Value, kind: &str) -> LinkErrors {
    let link = &device(t, kind)["link"];
    let refused = match &link["refused"] {
        Value::Number(n) => n.as_f64(),
        Value::Object(by_reason) => Some(by_reason.values().filter_map(Value::as_f64).sum()),
        _ => None,
    };
    match (refused, link["error_rate"].as_f64()) {
        (Some(refused), Some(error_rate)) => LinkErrors {
            refused,
            error_rate,
        },
        _ => panic!(
            "{kind}: no link counters (refused, error_rate) in telemetry: {}",
            device(t, kind)
        ),
    }
}

/// What every complete run must show, in the summary and in the world.
fn assert_completed(run: &HilRun, summary: &Value) {
    assert_eq!(summary["outcome"], "success", "{summary}");
    assert_eq!(summary["reason"], "completed", "{summary}");
    assert_eq!(summary["cansat_acquired"], true, "{summary}");
    assert_eq!(summary["cansat_in_basket"], true, "{summary}");
    // The world agrees: the CanSat rides in the rover, which stands at the flag.
    let truth = run.rig.truth();
    assert!(truth.cansat_carried, "{truth:?}");
    let to_flag = truth.rover.distance(truth.flag);
    assert!(
        to_flag < 8.0,
        "the rover stopped {to_flag:.1} m from the flag"
    );
    // It got there on the AX2550's commands: out ~150 m and home ~100 m.
    assert!(truth.distance_m > 200.0, "{truth:?}");
    assert_eq!(truth.collisions, 0);
}

/// The run's record (run.mcap), replayed through a fresh controller with
/// the config it recorded (`comeback replay`'s core), gives the recorded
/// commands tick for tick: what the drivers read off the emulated devices
/// is all the controller needs to decide again.
fn assert_replays_exactly(run: &HilRun, run_id: &str) {
    let path = run.dir.join("runs").join(run_id).join("run.mcap");
    let record = RunRecord::open(&path, None).expect("the hardware run's record reads");
    assert!(record.stopped.is_none(), "{:?}", record.stopped);
    assert_eq!(
        record.mission.as_ref().map(|m| m.kind.as_str()),
        Some("hardware")
    );
    assert!(
        record.counts.get(topics::CAMERA).copied().unwrap_or(0) > 0,
        "camera frames recorded: {:?}",
        record.counts
    );
    let config = record.config().expect("the recorded config");
    let report = replay(&record, &config, "recorded", 0.0).expect("replays");
    assert!(
        report.recorded_ticks > 500,
        "{} ticks",
        report.recorded_ticks
    );
    assert!(
        report.identical(),
        "{} of {} ticks differ, first: {:?}",
        report.differing_ticks,
        report.recorded_ticks,
        report.first_difference
    );
}

/// The log records with `component` and `msg`, in order.
fn records<'a>(log: &'a [Value], component: &str, msg: &str) -> Vec<&'a Value> {
    log.iter()
        .filter(|r| r["component"] == component && r["msg"] == msg)
        .collect()
}

#[test]
fn a_complete_mission_through_the_real_drivers_on_emulated_devices() {
    let mut run = start("complete", 1);
    let limit = Duration::from_secs_f64(run.rig.scenario.time_limit_s + 60.0);
    let (summary, samples) = run.watch(limit, |_, _| {});
    eprintln!("hil summary: {summary}");
    assert_completed(&run, &summary);
    // Every device answered through the whole run.
    let running: Vec<&Value> = samples
        .iter()
        .filter(|t| t["mission_state"] == "running" && t["t"].as_f64() > Some(5.0))
        .collect();
    assert!(
        running.len() > 100,
        "{} samples while running",
        running.len()
    );
    for kind in ["drive", "gps", "compass", "arm"] {
        let bad: Vec<String> = running
            .iter()
            .filter(|t| status(t, kind) != "ok")
            .map(|t| format!("t={} {}", t["t"], device(t, kind)))
            .collect();
        assert!(bad.len() <= 2, "{kind} not ok: {bad:?}");
    }
    // The drivers asked for the lines docs/devices.md gives (a pty keeps
    // the baud rate and stop bits; it forces 8N1 whatever was asked).
    for (port, baud) in run.rig.ports().iter().zip([9600, 4800, 9600, 9600, 9600]) {
        let line = port
            .stats()
            .line
            .unwrap_or_else(|| panic!("{}: never opened", port.name()));
        assert_eq!((line.baud, line.stop_bits), (baud, 1), "{}", port.name());
    }
    // The AX2550 took every command the driver sent, fast enough that its
    // watchdog never had to step in while the mission ran.
    let (accepted, refused) = {
        let d = run.rig.drive.device();
        (d.accepted(), d.refused())
    };
    assert!(accepted > 400, "{accepted} drive commands");
    assert_eq!(refused, 0);
    assert!(
        run.rig.camera.stats().frames_sent > 100,
        "{:?}",
        run.rig.camera.stats()
    );
    // The run log shows the devices opened and the mission's turning points.
    let log = run.log(summary["run_id"].as_str().expect("run id"));
    let opened = records(&log, "self_config", "decision")
        .into_iter()
        .find(|r| r["rule"] == "devices")
        .expect("a devices decision");
    assert_eq!(
        opened["conclusion"], "devices opened: [drive, gps, compass, beacon, blobfinder, arm]",
        "{opened}"
    );
    let phases: Vec<i64> = summary["phases"]
        .as_array()
        .expect("phases")
        .iter()
        .filter_map(|p| p["behavior"].as_i64())
        .collect();
    assert_eq!(phases, [1, 2, 3], "out, pick up, home");
    assert_eq!(run.stop().code(), Some(0), "a successful mission exits 0");
    assert_replays_exactly(&run, summary["run_id"].as_str().expect("run id"));
}

#[test]
fn the_compass_unplugged_mid_run_and_plugged_back_degrades_recovers_and_completes() {
    let mut run = start("unplug", 2);
    let limit = Duration::from_secs_f64(run.rig.scenario.time_limit_s + 60.0);
    const OUT_FOR: Duration = Duration::from_secs(10);
    // Mission times (s) at which the plug was pulled and put back.
    let mut unplugged: Option<(f64, Instant)> = None;
    let mut plugged_at: Option<f64> = None;
    let (summary, samples) = run.watch(limit, |rig, t| {
        let now = t["t"].as_f64().unwrap_or(0.0);
        match (unplugged, plugged_at) {
            (None, _) if now >= 15.0 && t["mission_state"] == "running" => {
                rig.compass.unplug();
                eprintln!("hil: compass unplugged at t={now}");
                unplugged = Some((now, Instant::now()));
            }
            (Some((_, wall)), None) if wall.elapsed() >= OUT_FOR => {
                rig.compass.plug().expect("plug the compass back");
                eprintln!("hil: compass plugged back at t={now}");
                plugged_at = Some(now);
            }
            _ => {}
        }
    });
    eprintln!("hil summary: {summary}");
    let (out_at, _) = unplugged.expect("the compass was unplugged mid-run");
    let back_at = plugged_at.expect("and plugged back before the end");
    // Telemetry: the compass failed (or went stale) while out, and was
    // answering again after.
    let at = |t: &Value| t["t"].as_f64().unwrap_or(-1.0);
    let during: Vec<String> = samples
        .iter()
        .filter(|t| at(t) > out_at + 3.0 && at(t) < back_at)
        .map(|t| status(t, "compass"))
        .collect();
    assert!(
        !during.is_empty() && during.iter().all(|s| s == "failed" || s == "stale"),
        "compass while unplugged: {during:?}"
    );
    let recovered = samples
        .iter()
        .find(|t| at(t) > back_at && status(t, "compass") == "ok")
        .map(at)
        .expect("the compass answered again after it was plugged back");
    eprintln!("hil: compass ok again at t={recovered} (plugged back at {back_at})");
    assert!(
        run.rig.compass.stats().connections >= 2,
        "the driver reopened the link"
    );
    // The mission still completes.
    assert_completed(&run, &summary);
    // The log tells the story: holding still without the compass, going on
    // once it is back.
    let log = run.log(summary["run_id"].as_str().expect("run id"));
    let t_of = |r: &Value| r["t"].as_f64().unwrap_or(-1.0);
    let held = records(
        &log,
        "controller",
        "needed devices failed or silent: holding still",
    )
    .into_iter()
    .find(|r| t_of(r) >= out_at && r["devices"].to_string().contains("compass"))
    .expect("the controller held still for the compass");
    let back = records(&log, "controller", "needed devices are back")
        .into_iter()
        .find(|r| t_of(r) > t_of(held))
        .expect("and went on when it was back");
    assert!(
        t_of(back) >= back_at - 1.0,
        "back at {} before the plug went in at {back_at}",
        t_of(back)
    );
    let compass_records: Vec<String> = log
        .iter()
        .filter(|r| t_of(r) >= out_at - 1.0 && t_of(r) <= t_of(back) + 1.0)
        .filter(|r| r.to_string().contains("compass"))
        .map(|r| {
            format!(
                "t={} {} {}: {}",
                r["t"], r["level"], r["component"], r["msg"]
            )
        })
        .collect();
    eprintln!(
        "hil: the compass in the log:\n  {}",
        compass_records.join("\n  ")
    );
    assert!(
        log.iter().any(|r| t_of(r) >= out_at
            && t_of(r) < back_at
            && r["level"] == "warn"
            && r["component"] == "robot"
            && r["device"] == "compass"),
        "the compass's failure is logged: {compass_records:#?}"
    );
    assert_eq!(run.stop().code(), Some(0), "a successful mission exits 0");
    // The compass's failure and recovery replay too (its health is recorded).
    assert_replays_exactly(&run, summary["run_id"].as_str().expect("run id"));
}

/// A line the device could send, to be cut short or bit-flipped (never
/// injected whole: a whole valid line would be a believable lie).
fn sample_line(port: &str) -> Vec<u8> {
    match port {
        "drive" => b"!A40\r+\r".to_vec(),
        "gps" => nmea::gga(
            "GP",
            &UtcTime::now(),
            Some(&GpsFix {
                position: LatLon::new(39.80, -119.95),
                alt_m: 1230.0,
                quality: 1,
                sats: 8,
                hdop: 1.0,
            }),
        )
        .into_bytes(),
        "compass" => format!("$CMP,1234*{:02X}\r\n", nmea::checksum(b"CMP,1234")).into_bytes(),
        "arm" => b"MOVING\r\n".to_vec(),
        "beacon" => b"NEVADASAT,18:04:31,412,39.800000,-119.950000,1261.4\r\n".to_vec(),
        other => panic!("no sample line for {other}"),
    }
}

#[test]
fn bad_input_on_every_port_raises_error_counters_without_a_crash_or_a_stalled_loop() {
    let seed: u64 = std::env::var("COMEBACK_HIL_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2007);
    eprintln!("hil: bad input seed {seed} (COMEBACK_HIL_SEED to repeat or change it)");
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut run = start("bad-input", 3);
    let before = run.wait_for_mission_time(5.0);
    let counts_before: Vec<LinkErrors> = SERIAL_KINDS
        .iter()
        .map(|k| link_errors(&before, k))
        .collect();
    let mut samples = vec![before];
    // Twenty seconds of abuse: every second, on every port, random bytes,
    // a cut line and a high-bit (wrong parity) line; half-way, a flood.
    for round in 0..20 {
        for port in run.rig.ports() {
            let mut noise = vec![0u8; rng.random_range(16..=256)];
            rng.fill(&mut noise[..]);
            port.inject(&noise);
            let line = sample_line(port.name());
            let cut = rng.random_range(1..line.len() - 2);
            port.inject(&line[..cut]);
            let high: Vec<u8> = line.iter().map(|b| b | 0x80).collect();
            port.inject(&high);
            if round == 10 {
                let mut flood = vec![0u8; 64 * 1024];
                rng.fill(&mut flood[..]);
                port.inject(&flood);
            }
        }
        std::thread::sleep(Duration::from_secs(1));
        let process = run.process.as_mut().expect("running");
        assert!(
            process.alive(),
            "comeback died; stderr:\n{}",
            process.stderr()
        );
        samples.push(run.telemetry());
    }
    std::thread::sleep(Duration::from_secs(3));
    let after = run.telemetry();
    samples.push(after.clone());
    // Counters rose on every port and telemetry shows the error rates.
    for (kind, was) in SERIAL_KINDS.iter().zip(&counts_before) {
        let now = link_errors(&after, kind);
        assert!(
            now.refused > was.refused,
            "{kind}: refused {} -> {}",
            was.refused,
            now.refused
        );
        let peak = samples
            .iter()
            .map(|t| link_errors(t, kind).error_rate)
            .fold(0.0, f64::max);
        assert!(peak > 0.0, "{kind}: no error rate shown");
        eprintln!(
            "hil: {kind}: refused {} -> {}, peak error rate {peak}",
            was.refused, now.refused
        );
    }
    // The controller kept ticking all along: every sample, a second apart,
    // shows a later mission time than the one before. (Whether each tick
    // kept its 100 ms is a wall-clock figure for a benchmark, not a test on
    // a shared machine: the overruns are printed, not asserted.)
    let times: Vec<f64> = samples.iter().filter_map(|t| t["t"].as_f64()).collect();
    assert_eq!(
        times.len(),
        samples.len(),
        "every sample has a mission time"
    );
    assert!(
        times.windows(2).all(|w| w[1] > w[0]),
        "the mission clock went on through every second of abuse: {times:?}"
    );
    let overruns: Vec<u64> = samples
        .iter()
        .filter_map(|t| t["tick_overruns"].as_u64())
        .collect();
    eprintln!(
        "hil: tick overruns during the abuse: {} -> {} (mission time {:.1} -> {:.1} s)",
        overruns.first().copied().unwrap_or(0),
        overruns.last().copied().unwrap_or(0),
        times[0],
        times[times.len() - 1]
    );
    // It ends cleanly when told to.
    let a = run.served().post("/api/mission/abort");
    assert_eq!(a.status, 202, "{}", a.body);
    let (summary, _) = run.watch(Duration::from_secs(30), |_, _| {});
    assert_eq!(
        (&summary["outcome"], &summary["reason"]),
        (
            &serde_json::json!("aborted"),
            &serde_json::json!("operator")
        ),
        "{summary}"
    );
    eprintln!(
        "hil: tick overruns over the whole run: {} of {} ticks",
        summary["tick_overruns"], summary["ticks"]
    );
    let stderr = run.served().stderr();
    assert!(!stderr.contains("panicked"), "{stderr}");
    // A failed (aborted) mission exits 1; a crash would not.
    assert_eq!(run.stop().code(), Some(1));
}
