//! The shipped configurations (one per row of thesis Table 3-1, and their
//! hardware variants) load; self-configuration over the devices each one
//! opens in simulation infers the tasks the thesis describes, and on
//! hardware goes on without the devices that do not open.

use super::support::*;
use rover::controller::self_config::Acquisition;
use rover::devices::DeviceKind;
use rover::mission::{setup_hardware, setup_sim, HardwareMission};

#[test]
fn every_table_3_1_row_ships_and_self_configures() {
    let scenario = scenario("white_lake");
    for name in [
        "stage",
        "stage_beacon",
        "gps_cmps",
        "gps_cmps_beacon",
        "blob",
        "opencv_blob",
        "all",
    ] {
        let cfg = config(name);
        let setup = setup_sim(&scenario, &cfg, 1).unwrap_or_else(|e| panic!("{name}: {e}"));
        let t = setup.controller.tasks();
        match name {
            "gps_cmps_beacon" => {
                assert!(
                    t.long_game_out && t.long_game_home && t.planner,
                    "{name}: {t:?}"
                );
                assert_eq!(t.acquisition, Acquisition::DwellAtEstimate, "{name}");
            }
            "gps_cmps" => {
                assert!(!t.long_game_out && t.long_game_home, "{name}: {t:?}");
                assert_eq!(t.acquisition, Acquisition::NotPart, "{name}");
            }
            "stage_beacon" | "all" => assert!(t.long_game_out && t.long_game_home, "{name}: {t:?}"),
            "stage" => assert!(
                !t.long_game_out && t.long_game_home && t.sonar_avoidance,
                "{name}: {t:?}"
            ),
            _ => {}
        }
        assert!(!t.decisions.is_empty(), "{name}: decisions are recorded");
    }
}

#[test]
fn gps_cmps_alone_drives_home_to_the_flag() {
    let scenario = scenario("white_lake");
    let cfg = config("gps_cmps");
    let runs = TempRuns::new("gps-cmps");
    let s = run(&scenario, &cfg, 3, &runs);
    assert_eq!(
        s.outcome,
        rover::controller::outcome::Outcome::Success,
        "{s:?}"
    );
    assert!(s.phases.iter().all(|p| p.behavior == 3), "{s:?}");
}

/// Every file in configs/ loads; each `*_hardware` row keeps its sim
/// row's tasks, weights and vision and names a real driver and port for
/// every device.
#[test]
fn every_config_loads_and_hardware_rows_mirror_their_sim_rows() {
    let mut names = Vec::new();
    for entry in std::fs::read_dir(repo("configs")).expect("configs/") {
        let path = entry.expect("entry").path();
        if path.extension().and_then(|e| e.to_str()) != Some("toml") {
            continue;
        }
        let cfg = rover::controller::config::RoverConfig::load(&path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        let stem = path.file_stem().and_then(|s| s.to_str()).expect("name");
        assert_eq!(cfg.name, stem, "{}: name matches the file", path.display());
        names.push(stem.to_string());
    }
    for required in [
        "all_hardware",
        "gps_cmps_hardware",
        "gps_cmps_beacon_hardware",
        "blob_hardware",
    ] {
        assert!(
            names.iter().any(|n| n == required),
            "configs/{required}.toml"
        );
    }
    for name in names.iter().filter(|n| n.ends_with("_hardware")) {
        let hw = config(name);
        let sim = config(name.trim_end_matches("_hardware"));
        assert_eq!(hw.tasks, sim.tasks, "{name}");
        assert_eq!(hw.weights, sim.weights, "{name}");
        assert_eq!(hw.vision, sim.vision, "{name}");
        assert_eq!(hw.controller, sim.controller, "{name}");
        for (kind, entry) in &hw.devices {
            assert_ne!(entry.driver, "sim", "{name}: {kind}");
            assert!(entry.port.is_some(), "{name}: {kind} has a port");
            assert!(
                sim.devices.contains_key(kind),
                "{name}: {kind} is in the sim row"
            );
        }
        for kind in sim.devices.keys() {
            let real = hw.devices.contains_key(kind)
                || matches!(kind, DeviceKind::Basket | DeviceKind::Sonar);
            assert!(real, "{name}: the sim row's {kind} has no hardware entry");
        }
    }
}

/// A rover whose ports are all missing reports every device by its port
/// and configures itself without them; the devices that do open are used.
#[test]
fn devices_that_do_not_open_are_reported_and_left_out() {
    let mut cfg = config("all_hardware");
    for (kind, entry) in cfg.devices.iter_mut() {
        entry.port = Some(format!("/nonexistent/comeback-{kind}"));
    }
    let mission = HardwareMission {
        map: None,
        flag: rover::geo::LatLon::new(39.79055, -119.97285),
        ground_alt_m: 1230.0,
        time_limit_s: 60.0,
        start_bearing_deg: None,
    };
    let setup = setup_hardware(&mission, &cfg).expect("sets up without devices");
    assert!(setup.robot.present().is_empty());
    assert_eq!(setup.open_problems.len(), cfg.devices.len());
    for kind in cfg.devices.keys() {
        let port = format!("/nonexistent/comeback-{kind}");
        assert!(
            setup
                .open_problems
                .iter()
                .any(|p| p.starts_with(&format!("{kind}:")) && p.contains(&port)),
            "{kind}: {:?}",
            setup.open_problems
        );
    }
    assert!(setup.controller.tasks().nothing_to_do);

    // The GPS and compass on pseudo-terminals open; the rest stay missing.
    let (_gps_master, gps_slave) = serialport::TTYPort::pair().expect("pty");
    let (_cmp_master, cmp_slave) = serialport::TTYPort::pair().expect("pty");
    use serialport::SerialPort;
    cfg.devices.get_mut(&DeviceKind::Gps).expect("gps").port = gps_slave.name();
    cfg.devices
        .get_mut(&DeviceKind::Compass)
        .expect("compass")
        .port = cmp_slave.name();
    let setup = setup_hardware(&mission, &cfg).expect("sets up");
    assert_eq!(
        setup.robot.present(),
        vec![DeviceKind::Gps, DeviceKind::Compass]
    );
    assert_eq!(setup.open_problems.len(), cfg.devices.len() - 2);
    assert!(setup.controller.tasks().localization);
}
