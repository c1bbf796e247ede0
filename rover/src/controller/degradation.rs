//! Degradation (thesis 3.2.3): the mission ends when a device its
//! remaining task needs has given nothing for too long.

use super::*;

impl Controller {
    /// Ends the mission when a device its remaining task needs has given
    /// nothing for longer than the configured timeout.
    pub(super) fn check_devices(&mut self, health: &[DeviceHealth], now: f64) -> Option<EndReason> {
        let needs_pose = self.tasks.long_game_out || self.tasks.long_game_home;
        let mut needed = vec![DeviceKind::Drive];
        if needs_pose {
            needed.extend([DeviceKind::Gps, DeviceKind::Compass]);
        }
        if self.tasks.long_game_out && !self.cansat_acquired && !self.pre.beacon_good {
            // The beacon is silent by nature until the CanSat is in range;
            // only a hard failure counts.
            needed.push(DeviceKind::Beacon);
        }
        let missing: Vec<&str> = health
            .iter()
            .filter(|h| needed.contains(&h.kind))
            .filter(|h| match h.kind {
                DeviceKind::Beacon | DeviceKind::Drive => h.status == DeviceStatus::Failed,
                _ => matches!(h.status, DeviceStatus::Failed | DeviceStatus::Stale),
            })
            .map(|h| h.name.as_str())
            .collect();
        if missing.is_empty() {
            if self.needed_missing_since.take().is_some() {
                tracing::info!(target: "controller", "needed devices are back");
            }
            return None;
        }
        let since = *self.needed_missing_since.get_or_insert_with(|| {
            tracing::warn!(target: "controller", devices = %missing.join(","), "needed devices failed or silent: holding still");
            now
        });
        (now - since > self.params.device_failure_timeout_s).then(|| {
            tracing::error!(target: "controller", devices = %missing.join(","), "needed devices gone too long");
            EndReason::DeviceFailure
        })
    }
}
