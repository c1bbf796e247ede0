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
    /// A camera but no drive: track the blob where the rover stands until
    /// it would count as reached (or a timeout), then cycle the arm if any.
    TrackInPlace,
    /// Only the arm: pick up whatever is in front of the rover.
    ArmInPlace,
    /// No means to find or hold it: the mission does not include it.
    NotPart,
}

/// How a pickup is confirmed (thesis 4.2: trusting the arm took a blob on
/// the hills home as the CanSat).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verification {
    /// The basket sensor says the CanSat is aboard.
    Basket,
    /// The camera no longer sees the parachute on the ground where it was.
    Camera,
    /// Nothing can tell: the arm's cycle is trusted.
    TrustArm,
}

impl Verification {
    pub fn name(self) -> &'static str {
        match self {
            Verification::Basket => "basket",
            Verification::Camera => "camera",
            Verification::TrustArm => "trust_arm",
        }
    }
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
    pub verification: Verification,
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
    let allowed = |n: u8| {
        let ok = res.requested.allows(n);
        if !ok {
            tracing::info!(target: "self_config", behavior = n, "excluded by the task request");
        }
        ok
    };
    let long_game_out = mobile && localization && has(DeviceKind::Beacon) && allowed(1);
    decide(
        "long_game_out",
        if long_game_out {
            "beacon present with localization and drive: behaviour 1 drives out to the CanSat"
                .into()
        } else if !res.requested.allows(1) {
            "behaviour 1 excluded by the task request".into()
        } else {
            format!(
                "behaviour 1 unavailable (beacon {})",
                presence(has(DeviceKind::Beacon))
            )
        },
    );
    let camera = has(DeviceKind::Blobfinder) && allowed(2);
    let short_game = mobile && camera;
    decide(
        "short_game",
        if short_game {
            "blobfinder present with drive: behaviour 2 blob-tracks the parachute".into()
        } else if !res.requested.allows(2) {
            "behaviour 2 excluded by the task request".into()
        } else if camera {
            "blobfinder but no drive: behaviour 2 tracks in place".into()
        } else {
            format!(
                "behaviour 2 unavailable (blobfinder {})",
                presence(has(DeviceKind::Blobfinder))
            )
        },
    );
    let arm = has(DeviceKind::Arm) && res.requested.arm && res.requested.allows(2);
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
    let acquisition = match (short_game, camera, arm, long_game_out) {
        (true, _, true, _) => Acquisition::ArmAfterBlob,
        (true, _, false, _) => Acquisition::DwellAfterBlob,
        (false, true, _, _) => Acquisition::TrackInPlace,
        (false, false, true, false) if res.requested.allows(2) => Acquisition::ArmInPlace,
        (false, false, _, true) => Acquisition::DwellAtEstimate,
        _ => Acquisition::NotPart,
    };
    decide("acquisition", format!("{acquisition:?}"));
    let verification = if !arm {
        Verification::TrustArm
    } else if has(DeviceKind::Basket) {
        Verification::Basket
    } else if camera {
        Verification::Camera
    } else {
        Verification::TrustArm
    };
    if arm {
        decide(
            "verification",
            format!("pickups confirmed by {}", verification.name()),
        );
    }
    let long_game_home = mobile && localization && res.flag_known && res.requested.allows(3);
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
    let nothing_to_do = acquisition == Acquisition::NotPart && !long_game_home;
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
        verification,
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
                behaviors: None,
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
        // opencv_blob: a camera alone cannot move: it tracks in place.
        let t = infer_with(&[Blobfinder, Arm], true);
        assert_eq!(t.acquisition, Acquisition::TrackInPlace);
        assert_eq!(t.verification, Verification::Camera);
        assert!(!t.nothing_to_do);
        let t = infer_with(&[Blobfinder], false);
        assert_eq!(t.acquisition, Acquisition::TrackInPlace);
        // Only an arm: pick up what is in front.
        assert_eq!(
            infer_with(&[Arm], true).acquisition,
            Acquisition::ArmInPlace
        );
        // Nothing at all.
        assert!(infer_with(&[], true).nothing_to_do);
        assert!(infer_with(&[Gps, Compass, Sonar], true).nothing_to_do);
        // all: every phase, picked up with the arm.
        let t = infer_with(&[Drive, Gps, Compass, Beacon, Blobfinder, Arm], true);
        assert!(t.long_game_out && t.short_game && t.long_game_home && t.pickup_with_arm);
        assert_eq!(t.acquisition, Acquisition::ArmAfterBlob);
        assert_eq!(t.verification, Verification::Camera);
        let t = infer_with(
            &[Drive, Gps, Compass, Beacon, Blobfinder, Arm, Basket],
            true,
        );
        assert_eq!(t.verification, Verification::Basket);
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
                    || t.acquisition != Acquisition::NotPart;
                assert_eq!(t.nothing_to_do, !something, "{devices:?}");
                assert_eq!(
                    t.verification == Verification::Basket,
                    t.pickup_with_arm && has(Basket),
                    "{devices:?}"
                );
                assert!(!t.decisions.is_empty());
            }
        }
    }

    #[test]
    fn task_requests_narrow_the_mission() {
        let all = [Drive, Gps, Compass, Beacon, Blobfinder, Arm];
        let with = |b: &[u8]| {
            infer(&Resources {
                devices: all.into_iter().collect(),
                requested: TaskRequest {
                    arm: true,
                    astar: true,
                    behaviors: Some(b.to_vec()),
                },
                map_loaded: true,
                flag_known: true,
            })
        };
        let t = with(&[3]);
        assert!(!t.long_game_out && !t.short_game && t.long_game_home);
        assert_eq!(t.acquisition, Acquisition::NotPart);
        let t = with(&[1, 3]);
        assert!(t.long_game_out && !t.short_game && t.long_game_home && !t.pickup_with_arm);
        assert_eq!(t.acquisition, Acquisition::DwellAtEstimate);
        let t = with(&[2]);
        assert!(!t.long_game_out && t.short_game && !t.long_game_home);
        assert_eq!(t.acquisition, Acquisition::ArmAfterBlob);
        assert_eq!(TaskRequest::parse_behaviors("3, 1"), Ok(vec![1, 3]));
        assert!(TaskRequest::parse_behaviors("4").is_err());
    }

    #[test]
    fn planner_needs_request_and_map() {
        let mut res = Resources {
            devices: [Drive, Gps, Compass, Beacon].into_iter().collect(),
            requested: TaskRequest {
                arm: false,
                astar: false,
                behaviors: None,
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
