//! The `comeback` command line as a script uses it: stdout carries one JSON
//! line, exit codes say success (0), mission failure (1), bad input (2).

use crate::common::{repo, scratch};

use std::process::{Command, Output};

fn comeback(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_comeback"))
        .args(args)
        .current_dir(repo(""))
        // Nothing a test runs writes into the checkout.
        .env("COMEBACK_DATA_DIR", data_dir())
        .output()
        .expect("comeback runs")
}

/// A data folder of its own for each command a test runs.
fn data_dir() -> std::path::PathBuf {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = N.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    std::env::temp_dir().join(format!("comeback-cli-data-{}-{n}", std::process::id()))
}

fn stdout_json(out: &Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(text.lines().count(), 1, "one line on stdout: {text:?}");
    serde_json::from_str(text.trim()).unwrap_or_else(|e| panic!("{e}: {text}"))
}

#[test]
fn headless_sim_prints_one_summary_line() {
    let runs = scratch("cli", "sim");
    let out = comeback(&[
        "sim",
        "--headless",
        "--json",
        "--seed",
        "4",
        "--runs-dir",
        runs.to_str().expect("utf8"),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = stdout_json(&out);
    for key in [
        "run_id",
        "seed",
        "outcome",
        "reason",
        "mission_time_s",
        "wall_time_s",
        "stop_distance_to_flag_m",
        "distance_travelled_m",
        "entered_no_go",
        "cansat_acquired",
        "phases",
        "ticks",
    ] {
        assert!(v.get(key).is_some(), "summary lacks {key}: {v}");
    }
    assert_eq!(v["seed"], 4);
    assert_eq!(v["outcome"], "success");
    assert_eq!(v["reason"], "completed");
    assert_eq!(v["phases"][0]["behavior"], 1);
    let ratio =
        v["mission_time_s"].as_f64().expect("number") / v["wall_time_s"].as_f64().expect("number");
    eprintln!("simulation speed: {ratio:.0}x real time");
    let log = runs
        .join(v["run_id"].as_str().expect("id"))
        .join("log.jsonl");
    assert!(std::fs::metadata(&log).expect("log exists").len() > 0);
    let _ = std::fs::remove_dir_all(&runs);
}

fn assert_bad_input(out: &Output, names: &[&str]) {
    assert_eq!(
        out.status.code(),
        Some(2),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.stdout.is_empty(),
        "nothing on stdout: {}",
        String::from_utf8_lossy(&out.stdout)
    );
    let err = String::from_utf8_lossy(&out.stderr);
    for n in names {
        assert!(err.contains(n), "stderr should name {n:?}: {err}");
    }
}

#[test]
fn bad_scenario_config_and_map_files_exit_2_naming_file_and_field() {
    let dir = scratch("cli", "bad");
    let runs = dir.join("runs");
    let runs = runs.to_str().expect("utf8");

    let scenario = std::fs::read_to_string(repo("scenarios/white_lake.toml")).expect("scenario");
    let bad = dir.join("bad_scenario.toml");
    std::fs::write(&bad, scenario.replacen("[start]", "[start]\nwobble = 3", 1)).expect("write");
    let out = comeback(&[
        "sim",
        "--headless",
        "--json",
        "--scenario",
        bad.to_str().expect("utf8"),
        "--runs-dir",
        runs,
    ]);
    assert_bad_input(&out, &["bad_scenario.toml", "wobble"]);

    let config = std::fs::read_to_string(repo("configs/gps_cmps_beacon.toml")).expect("config");
    let bad = dir.join("bad_config.toml");
    std::fs::write(&bad, config.replace("tick_hz = 10", "tick_hz = -1")).expect("write");
    let out = comeback(&[
        "sim",
        "--headless",
        "--json",
        "--config",
        bad.to_str().expect("utf8"),
        "--runs-dir",
        runs,
    ]);
    assert_bad_input(&out, &["bad_config.toml", "controller.tick_hz"]);

    let bad = dir.join("bad_map.json");
    std::fs::write(&bad, "{\"format_version\": 1, ").expect("write");
    let out = comeback(&[
        "plan",
        "--map",
        bad.to_str().expect("utf8"),
        "--from",
        "39.79,-119.97",
        "--to",
        "39.80,-119.96",
        "--json",
    ]);
    assert_bad_input(&out, &["bad_map.json"]);

    let out = comeback(&[
        "sim",
        "--headless",
        "--scenario",
        "no/such/file.toml",
        "--runs-dir",
        runs,
    ]);
    assert_bad_input(&out, &["no/such/file.toml"]);

    let out = comeback(&[
        "plan",
        "--map",
        "maps/white_lake.json",
        "--from",
        "95,0",
        "--to",
        "39.8,-119.96",
    ]);
    assert_bad_input(&out, &["--from"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn plan_on_the_moving_ai_grid_matches_the_benchmark() {
    // First case of yard.map.scen with an optimal length of more than 30.
    let scen = std::fs::read_to_string(repo("tests/data/movingai/yard.map.scen")).expect("scen");
    let line = scen
        .lines()
        .skip(1)
        .map(|l| l.split('\t').collect::<Vec<_>>())
        .find(|f| f.len() == 9 && f[8].parse::<f64>().is_ok_and(|c| c > 30.0))
        .expect("a long case");
    let (from, to) = (
        format!("{},{}", line[4], line[5]),
        format!("{},{}", line[6], line[7]),
    );
    let out = comeback(&[
        "plan",
        "--grid",
        "tests/data/movingai/yard.map",
        "--from",
        &from,
        "--to",
        &to,
        "--json",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = stdout_json(&out);
    let expected: f64 = line[8].parse().expect("number");
    assert!(
        (v["cost"].as_f64().expect("cost") - expected).abs() < 1e-4,
        "{v}"
    );
    let path = v["path"].as_array().expect("path");
    assert_eq!(
        path.first().expect("start"),
        &serde_json::json!([
            line[4].parse::<u32>().expect("x"),
            line[5].parse::<u32>().expect("y")
        ])
    );
}

#[test]
fn plan_on_the_white_lake_map_goes_around_the_line() {
    let out = comeback(&[
        "plan",
        "--map",
        "maps/white_lake.json",
        "--from",
        "39.7905,-119.9730",
        "--to",
        "39.7975,-119.9660",
        "--json",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = stdout_json(&out);
    let cost = v["cost_m"].as_f64().expect("cost_m");
    let grid = v["grid_cost_m"].as_f64().expect("grid_cost_m");
    assert!(
        cost <= grid + 1e-6,
        "smoothing never lengthens: {cost} vs {grid}"
    );
    assert!(
        cost > 1000.0,
        "the direct line is about 980 m; going around the line is longer: {cost}"
    );
    assert!(
        v["waypoints"].as_array().expect("waypoints").len() >= 2,
        "{v}"
    );
}

#[test]
fn plan_with_no_path_exits_1_with_an_error_object() {
    let dir = scratch("cli", "nopath");
    let grid = dir.join("walled.map");
    std::fs::write(
        &grid,
        "type octile\nheight 3\nwidth 5\nmap\n..@..\n..@..\n..@..\n",
    )
    .expect("write");
    let out = comeback(&[
        "plan",
        "--grid",
        grid.to_str().expect("utf8"),
        "--from",
        "0,0",
        "--to",
        "4,2",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let v = stdout_json(&out);
    assert_eq!(v["error"], "no_path");
    assert!(v["cost"].is_null());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Reads `GET path` from a served console with the token, over a plain socket.
fn http_get(base: &str, token: &str, path: &str) -> String {
    use std::io::{Read, Write};
    let addr = base.trim_start_matches("http://");
    let mut s = std::net::TcpStream::connect(addr).expect("connects");
    write!(s, "GET {path} HTTP/1.1\r\nHost: {addr}\r\nAuthorization: Bearer {token}\r\nConnection: close\r\n\r\n").expect("writes");
    let mut out = String::new();
    s.read_to_string(&mut out).expect("reads");
    out
}

/// A `comeback run` on the white_lake map with no devices to open, its
/// console on a free port; `wrapper` (e.g. `prlimit ...`) runs it when
/// given. Its stderr goes to `runs/stderr.log`. Returns the child, the
/// base URL and the token.
fn start_run(wrapper: &[&str], runs: &std::path::Path) -> (std::process::Child, String, String) {
    use std::io::BufRead;
    let bin = env!("CARGO_BIN_EXE_comeback");
    let (program, pre): (&str, Vec<&str>) = match wrapper.split_first() {
        Some((first, rest)) => (first, rest.iter().copied().chain([bin]).collect()),
        None => (bin, Vec::new()),
    };
    let mut child = Command::new(program)
        .args(pre)
        .env("COMEBACK_DATA_DIR", data_dir())
        .env_remove("MALLOC_MMAP_THRESHOLD_")
        .args([
            "run",
            "--config",
            "configs/gps_cmps_beacon.toml",
            "--map",
            "maps/white_lake.json",
        ])
        .args([
            "--flag",
            "39.79055,-119.97285",
            "--bind",
            "127.0.0.1:0",
            "--runs-dir",
            runs.to_str().expect("utf8"),
        ])
        .current_dir(repo(""))
        .stdout(std::process::Stdio::piped())
        .stderr(std::fs::File::create(runs.join("stderr.log")).expect("stderr file"))
        .spawn()
        .expect("starts");
    let mut stdout = std::io::BufReader::new(child.stdout.take().expect("stdout"));
    let mut line = String::new();
    stdout.read_line(&mut line).expect("console line");
    let url = line
        .trim()
        .strip_prefix("console: ")
        .unwrap_or_else(|| panic!("console line: {line:?}"))
        .to_string();
    let (base, token) = url.split_once("/?token=").expect("token in the link");
    (child, base.to_string(), token.to_string())
}

/// Polls `path` for up to 5 s until it answers 200; the last answer.
fn get_until_ok(base: &str, token: &str, path: &str) -> String {
    let mut answer = String::new();
    for _ in 0..50 {
        answer = http_get(base, token, path);
        if answer.starts_with("HTTP/1.1 200") {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    answer
}

#[test]
fn run_serves_the_console_and_reports_devices_it_could_not_open() {
    let runs = scratch("cli", "run");
    let (mut child, base, token) = start_run(&[], &runs);
    let config = get_until_ok(&base, &token, "/api/config");
    // It restarted itself with glibc's mmap threshold fixed (steady_malloc.rs).
    let environ = std::fs::read(format!("/proc/{}/environ", child.id())).unwrap_or_default();
    let _ = child.kill();
    let _ = child.wait();
    assert!(
        environ
            .split(|b| *b == 0)
            .any(|kv| kv == b"MALLOC_MMAP_THRESHOLD_=1048576"),
        "the server runs without MALLOC_MMAP_THRESHOLD_=1048576"
    );
    assert!(config.starts_with("HTTP/1.1 200"), "{config}");
    assert!(
        config.contains("the sim driver needs a simulated world"),
        "{config}"
    );
    assert!(config.contains("nothing_to_do"), "{config}");
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn the_listener_outlives_running_out_of_file_descriptors() {
    // A hard limit of 128 descriptors, so the server cannot raise it, and
    // more connections than that held open: accept() fails with EMFILE
    // until they close. The listener must wait and go on, not die.
    let runs = scratch("cli", "emfile");
    let (mut child, base, token) = start_run(&["prlimit", "--nofile=128:128", "--"], &runs);
    let first = get_until_ok(&base, &token, "/api/health");
    let addr = base.trim_start_matches("http://").to_string();
    let held: Vec<std::net::TcpStream> = (0..200)
        .filter_map(|_| std::net::TcpStream::connect(&addr).ok())
        .collect();
    // Give the server time to accept what it can and hit the limit.
    std::thread::sleep(std::time::Duration::from_millis(500));
    let held_count = held.len();
    drop(held);
    let after = get_until_ok(&base, &token, "/api/health");
    let alive = child.try_wait().expect("status").is_none();
    let _ = child.kill();
    let _ = child.wait();
    assert!(first.starts_with("HTTP/1.1 200"), "before: {first}");
    assert!(
        held_count > 128,
        "only {held_count} connections were opened"
    );
    assert!(alive, "the server exited when it ran out of descriptors");
    assert!(after.starts_with("HTTP/1.1 200"), "after: {after}");
    // The accept loop says so on stderr.
    let log = std::fs::read_to_string(runs.join("stderr.log")).expect("stderr");
    assert!(
        log.contains("out of file descriptors"),
        "the limit was never reached: {log}"
    );
    let _ = std::fs::remove_dir_all(&runs);
}

#[test]
fn run_refuses_bad_arguments() {
    let out = comeback(&[
        "run",
        "--config",
        "configs/gps_cmps_beacon.toml",
        "--flag",
        "100,0",
    ]);
    assert_bad_input(&out, &["--flag"]);
    let out = comeback(&[
        "run",
        "--config",
        "configs/nope.toml",
        "--flag",
        "39.7,-119.9",
    ]);
    assert_bad_input(&out, &["configs/nope.toml"]);
}

#[test]
fn map_build_and_check_share_the_rasteriser_and_refuse_bad_zones() {
    let dir = scratch("cli", "mapcli");
    let zones = dir.join("zones.geojson");
    std::fs::write(&zones, r#"{"type":"FeatureCollection","features":[{"type":"Feature","properties":{"name":"pond","kind":"polygon","margin_m":0},"geometry":{"type":"Polygon","coordinates":[[[-119.97,39.79],[-119.96,39.79],[-119.96,39.80],[-119.97,39.79]]]}}]}"#).expect("write");
    let out = dir.join("pond.json");
    let o = comeback(&[
        "map",
        "build",
        "--zones",
        zones.to_str().expect("utf8"),
        "--bounds",
        "39.78,-119.99,39.81,-119.95",
        "--cell",
        "70",
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let built = stdout_json(&o);
    let o = comeback(&["map", "check", out.to_str().expect("utf8")]);
    assert_eq!(o.status.code(), Some(0));
    let checked = stdout_json(&o);
    assert_eq!(built["blocked_cells"], checked["blocked_cells"]);
    assert!(built["blocked_cells"].as_u64().expect("n") > 50);
    // Again without --overwrite: refused, file untouched.
    let o = comeback(&[
        "map",
        "build",
        "--zones",
        zones.to_str().expect("utf8"),
        "--bounds",
        "39.78,-119.99,39.81,-119.95",
        "--out",
        out.to_str().expect("utf8"),
    ]);
    assert_bad_input(&o, &["--overwrite"]);
    // A self-crossing polygon is refused by name.
    std::fs::write(&zones, r#"{"type":"FeatureCollection","features":[{"type":"Feature","properties":{"name":"bowtie","kind":"polygon","margin_m":0},"geometry":{"type":"Polygon","coordinates":[[[-119.97,39.79],[-119.96,39.80],[-119.96,39.79],[-119.97,39.80],[-119.97,39.79]]]}}]}"#).expect("write");
    let o = comeback(&[
        "map",
        "build",
        "--zones",
        zones.to_str().expect("utf8"),
        "--bounds",
        "39.78,-119.99,39.81,-119.95",
        "--out",
        dir.join("b.json").to_str().expect("utf8"),
    ]);
    assert_bad_input(&o, &["bowtie", "crosses itself"]);
    assert!(!dir.join("b.json").exists());
    let o = comeback(&["map", "check", "maps/nope.json"]);
    assert_bad_input(&o, &["maps/nope.json"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `gps-decode` on every GPSD capture: its JSON lines agree with GPSD's own
/// decoding to 1e-6 degree, and the damaged sentences are counted on stderr.
#[test]
fn gps_decode_agrees_with_gpsd_on_every_capture() {
    use rover::drivers::nmea_decode::{compare_with_gpsd, DecodedFix};
    let dir = repo("tests/data/nmea");
    let mut total = 0;
    for entry in std::fs::read_dir(&dir).expect("testdata") {
        let path = entry.expect("entry").path();
        if path.extension().and_then(|e| e.to_str()) != Some("log") {
            continue;
        }
        let out = comeback(&["gps-decode", path.to_str().expect("utf8")]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{}: {err}", path.display());
        let fixes: Vec<DecodedFix> = String::from_utf8_lossy(&out.stdout)
            .lines()
            .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
            .collect();
        let log = std::fs::read(&path).expect("log");
        let chk = std::fs::read(path.with_extension("log.chk")).expect("chk");
        let compared = compare_with_gpsd(&log, &chk, &fixes)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(compared >= 1, "{}: nothing compared", path.display());
        total += compared;
        assert!(err.contains("refused"), "{err}");
        if path.ends_with("garmin48.log") {
            assert!(err.contains("no_checksum 1"), "the cut checksum: {err}");
        }
    }
    assert!(total >= 50, "{total} fixes compared");
}

#[test]
fn gps_decode_reads_stdin_and_prints_rfc3339_once_the_date_is_known() {
    use std::io::Write;
    let mut child = Command::new(env!("CARGO_BIN_EXE_comeback"))
        .arg("gps-decode")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawns");
    let mut capture = b"$GPGGA,093802,5213.1439,N,02100.6511,E,2,10,0.9,137.2,M,36.2,M,,*43\r\n\
                   $GPRMC,093803,A,5213.1439,N,02100.6511,E,000.0,226.0,160305,004.2,E,D*14\r\n\
                   $GPGGA,093803,5213.1439,N,02100.6511,E,2,10,0.9,137.2,M,36.2,M,,*44\r\n"
        .to_vec();
    capture.extend(b"\xff\xfegarbage\r\n");
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(&capture)
        .expect("write");
    let out = child.wait_with_output().expect("runs");
    assert_eq!(out.status.code(), Some(0));
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    assert_eq!(lines.len(), 2, "the GGA with a bad checksum is refused");
    assert_eq!(lines[0]["time"], "09:38:02.000");
    assert_eq!(lines[0]["source"], "GGA");
    assert_eq!(lines[0]["alt_m"], 137.2);
    assert_eq!(lines[1]["time"], "2005-03-16T09:38:03.000Z");
    assert_eq!(lines[1]["source"], "RMC");
    assert!((lines[1]["lat"].as_f64().expect("lat") - 52.219065).abs() < 1e-9);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("checksum 1"), "{err}");
    let o = comeback(&["gps-decode", "nope.log"]);
    assert_bad_input(&o, &["nope.log"]);
}

#[test]
fn tls_flags_that_do_not_fit_are_refused_naming_the_file() {
    // A certificate without its key is refused by the parser.
    let out = comeback(&["sim", "--bind", "127.0.0.1:0", "--tls-cert", "cert.pem"]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("--tls-key"));
    // Files that are not there: the error names the flag and the file,
    // before any mission starts.
    let out = comeback(&[
        "sim",
        "--bind",
        "127.0.0.1:0",
        "--tls-cert",
        "/nonexistent/cert.pem",
        "--tls-key",
        "/nonexistent/key.pem",
    ]);
    assert_bad_input(&out, &["--tls-cert", "/nonexistent/cert.pem"]);
}
