//! The shipped configurations (one per row of thesis Table 3-1) load, and
//! self-configuration over the devices each one opens in simulation infers
//! the tasks the thesis describes.

use super::support::*;
use rover::controller::self_config::Acquisition;
use rover::mission::setup_sim;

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
    assert_eq!(s.outcome, "success", "{s:?}");
    assert!(s.phases.iter().all(|p| p.behavior == 3), "{s:?}");
}

#[test]
fn the_opencv_hardware_config_names_the_webcam_and_keeps_the_vision() {
    let hw = config("opencv_blob_hardware");
    let cam = &hw.devices[&rover::devices::DeviceKind::Blobfinder];
    assert_eq!(
        (cam.driver.as_str(), cam.port.as_deref()),
        ("opencv", Some("/dev/video0"))
    );
    assert_eq!(hw.devices.len(), 1, "the camera alone");
    // The field's camera is the simulated one's: same vision, same weights.
    let sim = config("opencv_blob");
    assert_eq!(hw.vision, sim.vision);
    assert_eq!(hw.weights, sim.weights);
    assert_eq!(hw.camera_attract, sim.camera_attract);
}
