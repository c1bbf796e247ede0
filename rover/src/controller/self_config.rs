//! Self-configuration (thesis 3.2.3): inference rules over the devices that
//! actually opened and the tasks asked for decide what this mission will
//! do. Never over a configuration's file name, never over world truth.
//! Every decision is kept (and logged) so a run that behaves unexpectedly
//! can be traced to the devices that seemed to be available.

use super::config::TaskRequest;
use crate::devices::DeviceKind;
use serde::Serialize;
use std::collections::BTreeSet;

/// How the controller will come to believe it holds the CanSat.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Acquisition {
    /// Blob-track to it, then pick it up with the arm.
    ArmAfterBlob,
    /// Blob-track to it, stop, wait, assume acquired (no arm).
    DwellAfterBlob,
    /// Drive to the beacon's estimate, stop within range, wait, assume
    /// acquired (no camera: thesis 3.2.3).
    DwellAtEstimate,
    /// Only the arm: pick up whatever is in front of the rover.
    ArmInPlace,
    /// No means to find or hold it: the mission does not include it.
    NotPart,
}

/// What is available to reason about.
#[derive(Debug, Clone, PartialEq)]
pub struct Resources {
    pub devices: BTreeSet<DeviceKind>,
    pub requested: TaskRequest,
    pub map_loaded: bool,
    pub flag_known: bool,
}

/// One inference, for the log and `/api/config`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Decision {
    pub rule: &'static str,
    pub conclusion: String,
}

/// The tasks this mission will perform.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tasks {
    /// GPS + compass: the rover knows where it is and where it points.
    pub localization: bool,
    /// Abstract behaviour 1: drive out to the CanSat on the beacon's estimate.
    pub long_game_out: bool,
    /// Abstract behaviour 2: blob-track to the CanSat.
    pub short_game: bool,
    pub pickup_with_arm: bool,
    /// Abstract behaviour 3: drive back to the flag.
    pub long_game_home: bool,
    pub planner: bool,
    pub sonar_avoidance: bool,
    pub acquisition: Acquisition,
    /// Nothing can be done: the controller reports completion at once.
    pub nothing_to_do: bool,
    pub decisions: Vec<Decision>,
}

/// Applies the inference rules.
pub fn infer(res: &Resources) -> Tasks {
    let has = |k| res.devices.contains(&k);
    let mut decisions = Vec::new();
    let mut decide = |rule: &'static str, conclusion: String| {
        tracing::info!(target: "self_config", rule, conclusion = %conclusion, "decision");
        decisions.push(Decision { rule, conclusion });
    };
    let present: Vec<&str> = res.devices.iter().map(|k| k.name()).collect();
    decide(
        "devices",
        format!("devices opened: [{}]", present.join(", ")),
    );

    let mobile = has(DeviceKind::Drive);
    if !mobile {
        decide(
            "drive",
            "no drive: the rover cannot move; no driving task is possible".into(),
        );
    }
    let localization = has(DeviceKind::Gps) && has(DeviceKind::Compass);
    decide(
        "localization",
        if localization {
            "gps and compass present: waypoint navigation possible".into()
        } else {
            format!(
                "no localization (gps {}, compass {}): waypoint tracking will not be performed",
                presence(has(DeviceKind::Gps)),
                presence(has(DeviceKind::Compass))
            )
        },
    );
    let long_game_out = mobile && localization && has(DeviceKind::Beacon);
    decide(
        "long_game_out",
        if long_game_out {
            "beacon present with localization and drive: behaviour 1 drives out to the CanSat"
                .into()
        } else {
            format!(
                "behaviour 1 unavailable (beacon {})",
                presence(has(DeviceKind::Beacon))
            )
        },
    );
    let short_game = mobile && has(DeviceKind::Blobfinder);
    decide(
        "short_game",
        if short_game {
            "blobfinder present with drive: behaviour 2 blob-tracks the parachute".into()
        } else {
            format!(
                "behaviour 2 unavailable (blobfinder {})",
                presence(has(DeviceKind::Blobfinder))
            )
        },
    );
    let arm = has(DeviceKind::Arm) && res.requested.arm;
    if has(DeviceKind::Arm) && !res.requested.arm {
        decide(
            "arm",
            "arm present but not requested: it will not be used".into(),
        );
    } else if !has(DeviceKind::Arm) && res.requested.arm {
        decide(
            "arm",
            "arm requested but not present: acquisition will be assumed".into(),
        );
    }
    let acquisition = match (short_game, arm, long_game_out) {
        (true, true, _) => Acquisition::ArmAfterBlob,
        (true, false, _) => Acquisition::DwellAfterBlob,
        (false, true, false) => Acquisition::ArmInPlace,
        (false, _, true) => Acquisition::DwellAtEstimate,
        (false, false, false) => Acquisition::NotPart,
    };
    decide("acquisition", format!("{acquisition:?}"));
    let long_game_home = mobile && localization && res.flag_known;
    decide(
        "long_game_home",
        if long_game_home {
            "localization, drive and a flag waypoint: behaviour 3 returns to the flag".into()
        } else if !res.flag_known {
            "no flag waypoint: behaviour 3 unavailable".into()
        } else {
            "behaviour 3 unavailable without localization and drive".into()
        },
    );
    let planner = res.requested.astar && res.map_loaded && localization && mobile;
    decide(
        "planner",
        match (res.requested.astar, res.map_loaded) {
            (false, _) => "A* not requested: goals go straight to waypoint_attract".into(),
            (true, false) => {
                "A* requested but no map loaded: goals go straight to waypoint_attract".into()
            }
            (true, true) if planner => "A* plans around the map's no-go zones".into(),
            (true, true) => "A* has a map but no localization to plan from".into(),
        },
    );
    let sonar_avoidance = mobile && has(DeviceKind::Sonar);
    if sonar_avoidance {
        decide(
            "sonar",
            "sonar present: sonar_wander avoids unforeseen obstacles".into(),
        );
    }
    let nothing_to_do =
        !long_game_out && !short_game && acquisition != Acquisition::ArmInPlace && !long_game_home;
    if nothing_to_do {
        decide(
            "nothing_to_do",
            "no task can be performed with these devices: reporting completion".into(),
        );
    }
    Tasks {
        localization,
        long_game_out,
        short_game,
        pickup_with_arm: arm,
        long_game_home,
        planner,
        sonar_avoidance,
        acquisition,
        nothing_to_do,
        decisions,
    }
}

fn presence(p: bool) -> &'static str {
    if p {
        "present"
    } else {
        "absent"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use DeviceKind::*;

    fn infer_with(devices: &[DeviceKind], arm_requested: bool) -> Tasks {
        infer(&Resources {
            devices: devices.iter().copied().collect(),
            requested: TaskRequest {
                arm: arm_requested,
                astar: true,
            },
            map_loaded: true,
            flag_known: true,
        })
    }

    #[test]
    fn table_3_1_rows_infer_the_expected_tasks() {
        // gps_cmps_beacon: the long game without camera or arm.
        let t = infer_with(&[Drive, Gps, Compass, Beacon], true);
        assert!(t.long_game_out && t.long_game_home && t.planner && !t.short_game);
        assert_eq!(t.acquisition, Acquisition::DwellAtEstimate);
        // gps_cmps: only the way home.
        let t = infer_with(&[Drive, Gps, Compass], false);
        assert!(!t.long_game_out && t.long_game_home && !t.nothing_to_do);
        assert_eq!(t.acquisition, Acquisition::NotPart);
        // blob: the short game only.
        let t = infer_with(&[Drive, Blobfinder], false);
        assert!(t.short_game && !t.long_game_out && !t.long_game_home && !t.planner);
        assert_eq!(t.acquisition, Acquisition::DwellAfterBlob);
        // opencv_blob: a camera alone cannot move: nothing to do but the arm.
        let t = infer_with(&[Blobfinder, Arm], true);
        assert_eq!(t.acquisition, Acquisition::ArmInPlace);
        assert!(!t.nothing_to_do);
        let t = infer_with(&[Blobfinder], false);
        assert!(t.nothing_to_do);
        // all: every phase, picked up with the arm.
        let t = infer_with(&[Drive, Gps, Compass, Beacon, Blobfinder, Arm], true);
        assert!(t.long_game_out && t.short_game && t.long_game_home && t.pickup_with_arm);
        assert_eq!(t.acquisition, Acquisition::ArmAfterBlob);
        // The thesis's example: beacon, arm and blobfinder but no localization.
        let t = infer_with(&[Drive, Beacon, Blobfinder, Arm], true);
        assert!(!t.long_game_out && t.short_game && !t.long_game_home);
        assert_eq!(t.acquisition, Acquisition::ArmAfterBlob);
    }

    #[test]
    fn every_device_subset_gives_a_consistent_plan() {
        for mask in 0u32..(1 << DeviceKind::ALL.len()) {
            let devices: Vec<DeviceKind> = DeviceKind::ALL
                .iter()
                .enumerate()
                .filter(|(i, _)| mask & (1 << i) != 0)
                .map(|(_, k)| *k)
                .collect();
            for arm in [false, true] {
                let t = infer_with(&devices, arm);
                let has = |k| devices.contains(&k);
                assert_eq!(t.localization, has(Gps) && has(Compass), "{devices:?}");
                assert_eq!(
                    t.long_game_out,
                    has(Drive) && has(Gps) && has(Compass) && has(Beacon),
                    "{devices:?}"
                );
                assert_eq!(t.short_game, has(Drive) && has(Blobfinder), "{devices:?}");
                assert_eq!(t.pickup_with_arm, has(Arm) && arm, "{devices:?}");
                assert!(!t.planner || t.localization, "{devices:?}");
                // Some way to finish is always chosen: a task, or completion.
                let something = t.long_game_out
                    || t.short_game
                    || t.long_game_home
                    || t.acquisition == Acquisition::ArmInPlace;
                assert_eq!(t.nothing_to_do, !something, "{devices:?}");
                assert!(!t.decisions.is_empty());
            }
        }
    }

    #[test]
    fn planner_needs_request_and_map() {
        let mut res = Resources {
            devices: [Drive, Gps, Compass, Beacon].into_iter().collect(),
            requested: TaskRequest {
                arm: false,
                astar: false,
            },
            map_loaded: true,
            flag_known: true,
        };
        assert!(!infer(&res).planner);
        res.requested.astar = true;
        res.map_loaded = false;
        assert!(!infer(&res).planner);
        res.map_loaded = true;
        assert!(infer(&res).planner);
    }
}
