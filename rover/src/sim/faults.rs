//! The scenario's fault schedule, asked by the simulated devices "what is
//! wrong with me at time t?". Availability faults (error, silence) are
//! applied by the device handles; value faults (stuck, bias) by the world
//! when it samples, so a stuck compass freezes for every reader alike.

use super::scenario::{Fault, FaultDevice, FaultKind};
use crate::devices::{DeviceError, DeviceErrorKind};

/// How a device answers at some moment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Availability {
    Normal,
    /// Calls fail with an I/O error.
    Error,
    /// Reads return nothing, commands are swallowed.
    Silent,
}

#[derive(Debug, Clone, Default)]
pub struct FaultSchedule {
    faults: Vec<Fault>,
}

impl FaultSchedule {
    pub fn new(faults: &[Fault]) -> Self {
        Self {
            faults: faults.to_vec(),
        }
    }

    fn active(&self, device: FaultDevice, t: f64) -> impl Iterator<Item = &Fault> {
        self.faults
            .iter()
            .filter(move |f| f.device == device && f.active_at(t))
    }

    /// An error outranks silence: a dead port says so.
    pub fn availability(&self, device: FaultDevice, t: f64) -> Availability {
        let mut out = Availability::Normal;
        for f in self.active(device, t) {
            match f.kind {
                FaultKind::Error => return Availability::Error,
                FaultKind::Silence => out = Availability::Silent,
                FaultKind::Stuck | FaultKind::Bias => {}
            }
        }
        out
    }

    pub fn stuck(&self, device: FaultDevice, t: f64) -> bool {
        self.active(device, t).any(|f| f.kind == FaultKind::Stuck)
    }

    /// Sum of the active bias faults, degrees.
    pub fn bias_deg(&self, device: FaultDevice, t: f64) -> f64 {
        self.active(device, t)
            .filter(|f| f.kind == FaultKind::Bias)
            .filter_map(|f| f.value_deg)
            .sum()
    }
}

/// The error a faulted device returns.
pub fn injected_error(device: FaultDevice, t: f64) -> DeviceError {
    DeviceError::new(
        device.name(),
        DeviceErrorKind::Io,
        format!("simulated fault: device not responding (t = {t:.2} s)"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fault(device: FaultDevice, kind: FaultKind, at_s: f64, duration_s: Option<f64>) -> Fault {
        Fault {
            device,
            at_s,
            duration_s,
            kind,
            value_deg: (kind == FaultKind::Bias).then_some(30.0),
        }
    }

    #[test]
    fn faults_apply_only_in_their_window_and_to_their_device() {
        let s = FaultSchedule::new(&[
            fault(FaultDevice::Gps, FaultKind::Silence, 10.0, Some(5.0)),
            fault(FaultDevice::Gps, FaultKind::Error, 12.0, Some(1.0)),
            fault(FaultDevice::Compass, FaultKind::Bias, 20.0, None),
        ]);
        assert_eq!(s.availability(FaultDevice::Gps, 9.9), Availability::Normal);
        assert_eq!(s.availability(FaultDevice::Gps, 10.0), Availability::Silent);
        assert_eq!(s.availability(FaultDevice::Gps, 12.5), Availability::Error);
        assert_eq!(s.availability(FaultDevice::Gps, 15.0), Availability::Normal);
        assert_eq!(
            s.availability(FaultDevice::Compass, 12.5),
            Availability::Normal
        );
        assert_eq!(s.bias_deg(FaultDevice::Compass, 19.0), 0.0);
        assert_eq!(s.bias_deg(FaultDevice::Compass, 1e6), 30.0);
        assert!(!s.stuck(FaultDevice::Compass, 30.0));
    }
}

#[cfg(test)]
mod world_tests {
    use crate::devices::{DeviceErrorKind, DriveCommand};
    use crate::sim::scenario::{Fault, FaultDevice, FaultKind};
    use crate::sim::test_support::{white_lake, zone};
    use crate::sim::SimWorld;

    fn fault(
        device: FaultDevice,
        kind: FaultKind,
        at_s: f64,
        duration_s: Option<f64>,
        value_deg: Option<f64>,
    ) -> Fault {
        Fault {
            device,
            at_s,
            duration_s,
            kind,
            value_deg,
        }
    }

    #[test]
    fn scenario_faults_hit_devices_at_their_time() {
        let mut s = white_lake();
        s.compass.noise_sigma_deg = 0.0;
        s.faults = vec![
            fault(FaultDevice::Gps, FaultKind::Error, 10.0, Some(5.0), None),
            fault(
                FaultDevice::Compass,
                FaultKind::Bias,
                20.0,
                None,
                Some(90.0),
            ),
            fault(FaultDevice::Beacon, FaultKind::Silence, 30.0, None, None),
            fault(FaultDevice::Drive, FaultKind::Error, 40.0, None, None),
        ];
        let w = SimWorld::new(&s, 1, zone());
        let mut gps = w.open_gps();
        let mut compass = w.open_compass();
        let mut beacon = w.open_beacon();
        let mut drive = w.open_drive();

        assert!(gps.read(9.9).expect("before the fault").is_some());
        let e = gps.read(10.0).expect_err("gps fails at 10 s");
        assert_eq!(e.kind(), DeviceErrorKind::Io);
        assert_eq!(e.device, "gps");
        assert!(gps.read(15.0).expect("recovered").is_some());

        let before = compass
            .read(19.9)
            .expect("ok")
            .expect("reading")
            .value
            .bearing_deg;
        let after = compass
            .read(20.1)
            .expect("ok")
            .expect("reading")
            .value
            .bearing_deg;
        assert!(
            before.abs() < 1e-9 || (before - 360.0).abs() < 1e-9,
            "{before}"
        );
        assert!((after - 90.0).abs() < 1e-9, "{after}");

        let heard_before = (20..30)
            .filter(|k| beacon.read(*k as f64).expect("ok").is_some())
            .count();
        assert!(heard_before > 3);
        let heard_after = (30..200)
            .filter(|k| beacon.read(*k as f64).expect("ok").is_some())
            .count();
        assert_eq!(heard_after, 0);

        drive
            .command(
                DriveCommand {
                    speed: 1.0,
                    turn: 0.0,
                },
                39.0,
            )
            .expect("ok");
        assert!(drive.command(DriveCommand::STOP, 40.0).is_err());
    }

    #[test]
    fn a_stuck_compass_repeats_its_last_value() {
        let mut s = white_lake();
        s.faults = vec![fault(
            FaultDevice::Compass,
            FaultKind::Stuck,
            5.0,
            Some(3.0),
            None,
        )];
        let w = SimWorld::new(&s, 1, zone());
        let mut compass = w.open_compass();
        let values: Vec<(f64, f64)> = (0..100)
            .filter_map(|k| compass.read(k as f64 * 0.1).expect("ok"))
            .map(|r| (r.stamp, r.value.bearing_deg))
            .collect();
        let frozen: Vec<f64> = values
            .iter()
            .filter(|(t, _)| (5.0..8.0).contains(t))
            .map(|v| v.1)
            .collect();
        assert_eq!(frozen.len(), 30, "stuck still reports at its rate");
        assert!(frozen.iter().all(|b| *b == frozen[0]));
        let live: Vec<f64> = values
            .iter()
            .filter(|(t, _)| *t >= 8.0)
            .map(|v| v.1)
            .collect();
        assert!(live.windows(2).any(|p| p[0] != p[1]));
    }

    #[test]
    fn a_silent_drive_lets_the_watchdog_stop_the_rover() {
        let mut s = white_lake();
        s.faults = vec![fault(
            FaultDevice::Drive,
            FaultKind::Silence,
            5.0,
            None,
            None,
        )];
        let w = SimWorld::new(&s, 1, zone());
        let mut drive = w.open_drive();
        for k in 0..200 {
            drive
                .command(
                    DriveCommand {
                        speed: 1.0,
                        turn: 0.0,
                    },
                    k as f64 * 0.1,
                )
                .expect("silence is not an error");
        }
        w.step_to(20.0);
        assert_eq!(w.truth().speed_mps, 0.0);
        assert!(w.truth().watchdog_stopped);
    }
}
