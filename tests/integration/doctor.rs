//! `comeback doctor` against the device emulators: with every emulator
//! answering, each configured device is reported answering and the exit
//! code is 0; with the compass unplugged, the compass is named missing and
//! the exit code is 1. The emulators sit on pseudo-terminals (and a Unix
//! socket for the camera) exactly as in the hardware-in-the-loop tests, so
//! doctor goes through the real drivers.

use super::hil::ONE_AT_A_TIME;
use super::served::comeback_bin;
use super::support::repo;
use comeback_tests::emulators::world_loop::HilRig;
use rover::sim::Scenario;
use serde_json::Value;
use std::process::Command;

const DEVICES: [&str; 6] = ["drive", "gps", "compass", "beacon", "blobfinder", "arm"];

fn doctor(config: &std::path::Path, data: &std::path::Path) -> (Option<i32>, Value, String) {
    let out = Command::new(comeback_bin())
        .args([
            "doctor",
            "--config",
            &config.display().to_string(),
            "--json",
            "--listen-s",
            "3",
            "--bind",
            "127.0.0.1:0",
            "--data-dir",
            &data.display().to_string(),
        ])
        .current_dir(repo(""))
        .output()
        .expect("comeback doctor runs");
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let v: Value = serde_json::from_str(stdout.trim())
        .unwrap_or_else(|e| panic!("doctor --json printed one object ({e}): {stdout}\n{stderr}"));
    (out.status.code(), v, stderr)
}

fn check<'a>(report: &'a Value, name: &str) -> &'a Value {
    report["checks"]
        .as_array()
        .and_then(|a| a.iter().find(|c| c["name"] == name))
        .unwrap_or_else(|| panic!("no {name} check in {report}"))
}

#[test]
fn doctor_names_every_emulated_device_answering_then_the_one_unplugged() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let dir = std::env::temp_dir().join(format!("comeback-doctor-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let scenario = Scenario::load(&repo("scenarios/short_hil.toml")).expect("short_hil");
    let mut rig = HilRig::start(scenario, 7, &dir).expect("rig starts");
    let config = rig
        .write_config(&repo("configs/all.toml"))
        .expect("config written");
    let data = dir.join("data");

    let (code, report, stderr) = doctor(&config, &data);
    for name in DEVICES {
        let c = check(&report, name);
        assert_eq!(c["status"], "ok", "{name}: {c}\n{stderr}");
        assert_eq!(c["answered"], true, "{name}: {c}");
    }
    assert_eq!(code, Some(0), "{report}\n{stderr}");
    assert_eq!(report["ok"], true);
    assert_eq!(report["missing"], serde_json::json!([]));
    // What answered, as a team would read it.
    assert!(check(&report, "drive")["messages_good"].as_u64() > Some(0));
    assert!(
        check(&report, "gps")["fix_quality"].as_u64() >= Some(1),
        "{report}"
    );
    assert!(check(&report, "compass")["bearing_deg"].is_number());
    assert!(check(&report, "beacon")["packets"].as_u64() > Some(0));
    let cam = check(&report, "blobfinder");
    assert_eq!(
        (cam["frame_width"].as_u64(), cam["frame_height"].as_u64()),
        (Some(640), Some(480)),
        "{cam}"
    );
    assert_eq!(check(&report, "data_dir")["status"], "ok");
    assert!(data.join("runs").is_dir());
    assert_eq!(
        check(&report, "bind")["status"],
        "warn",
        "a loopback console is worth a look"
    );

    rig.compass.unplug();
    let (code, report, stderr) = doctor(&config, &data);
    assert_eq!(code, Some(1), "{report}\n{stderr}");
    assert_eq!(
        report["missing"],
        serde_json::json!(["compass"]),
        "{report}"
    );
    let c = check(&report, "compass");
    assert_eq!(c["status"], "fail");
    let link = rig.compass.link().display().to_string();
    assert!(
        c["detail"].as_str().is_some_and(|d| d.contains(&link)),
        "the unplugged port is named: {c}"
    );
    for name in DEVICES.iter().filter(|n| **n != "compass") {
        assert_eq!(check(&report, name)["status"], "ok", "{name}: {report}");
    }
    rig.stop();
    let _ = std::fs::remove_dir_all(&dir);
}
