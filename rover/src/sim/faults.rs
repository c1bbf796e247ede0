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
