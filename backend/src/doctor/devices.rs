//! Opening each device a configuration names, through the drivers
//! `comeback run` uses, and listening to it for a few seconds: the AX2550's
//! command echo, NMEA sentences and the fix quality, the compass's bearing,
//! the beacon's packets, the arm board's position, the camera's frames.
//! The devices are probed side by side, so the whole takes one listening
//! window, and each is closed (its driver thread stopped) before the
//! report is printed.

use super::{Check, Status};
use rover::controller::config::{DeviceEntry, RoverConfig};
use rover::devices::{Blobfinder, DeviceKind, DriveCommand};
use rover::drivers::{open_device, Opened, OpenedDevice};
use std::time::{Duration, Instant};

/// How often each device is read while listening.
const POLL: Duration = Duration::from_millis(50);

/// Probes every hardware device of `config` for `listen`; `sim` devices
/// are reported as not probed.
pub fn probe_all(config: &RoverConfig, listen: Duration) -> Vec<Check> {
    let entries: Vec<(DeviceKind, &DeviceEntry)> =
        config.devices.iter().map(|(k, e)| (*k, e)).collect();
    std::thread::scope(|s| {
        let handles: Vec<_> = entries
            .iter()
            .map(|(kind, entry)| s.spawn(move || probe(*kind, entry, config, listen)))
            .collect();
        handles
            .into_iter()
            .zip(&entries)
            .map(|(h, (kind, _))| {
                h.join().unwrap_or_else(|_| {
                    Check::new(kind.name(), Status::Fail, true, "the probe failed")
                })
            })
            .collect()
    })
}

fn probe(kind: DeviceKind, entry: &DeviceEntry, config: &RoverConfig, listen: Duration) -> Check {
    let name = kind.name();
    let port = entry.port.clone().unwrap_or_default();
    if entry.is_sim() {
        return Check::new(
            name,
            Status::Info,
            false,
            "simulated (driver \"sim\"): not probed",
        )
        .with("driver", "sim");
    }
    let opened = match open_device(kind, entry, &config.vision) {
        Ok(o) => o,
        Err(e) => {
            return Check::new(
                name,
                Status::Fail,
                true,
                format!("{} on {port}: does not open: {}", entry.driver, e),
            )
            .with("driver", &entry.driver)
            .with("port", &port)
        }
    };
    let description = opened.description.clone();
    let heard = listen_to(opened, listen);
    let status = if heard.answered {
        if heard.warning.is_some() {
            Status::Warn
        } else {
            Status::Ok
        }
    } else if kind == DeviceKind::Beacon && heard.error.is_none() {
        // The beacon only speaks when the CanSat's radio is on: an open
        // port and silence is worth a look, not a missing device.
        Status::Warn
    } else {
        Status::Fail
    };
    let mut detail = format!("{} on {description}: {}", entry.driver, heard.summary);
    if let Some(w) = &heard.warning {
        detail.push_str(&format!("; {w}"));
    }
    if let Some(e) = &heard.error {
        detail.push_str(&format!("; last error: {e}"));
    }
    let mut check = Check::new(name, status, true, detail)
        .with("driver", &entry.driver)
        .with("port", &port)
        .with("answered", heard.answered);
    for (k, v) in heard.data {
        check.data.insert(k, v);
    }
    check
}

/// What one device said while listened to.
#[derive(Debug, Default)]
struct Heard {
    answered: bool,
    summary: String,
    warning: Option<String>,
    error: Option<String>,
    data: serde_json::Map<String, serde_json::Value>,
}

impl Heard {
    fn put(&mut self, key: &str, value: impl serde::Serialize) {
        if let Ok(v) = serde_json::to_value(value) {
            self.data.insert(key.to_string(), v);
        }
    }
}

fn listen_to(opened: Opened, listen: Duration) -> Heard {
    let link = opened.link.clone();
    let start = Instant::now();
    let mut heard = Heard::default();
    let mut readings = 0u64;
    let mut last_error = None;
    let mut device = opened.device;
    // What each kind reports, updated by its readings.
    let mut gps_fix = None;
    let mut bearing = None;
    let mut beacon_packets = 0u64;
    let mut frame_size = None;
    let mut arm_position = None;
    let deadline = start + listen;
    while Instant::now() < deadline {
        let now = start.elapsed().as_secs_f64();
        let got = match &mut device {
            OpenedDevice::Drive(d) => d.command(DriveCommand::STOP, now).map(|()| false),
            OpenedDevice::Gps(d) => d
                .read(now)
                .map(|r| r.map(|r| gps_fix = Some(r.value)).is_some()),
            OpenedDevice::Compass(d) => d
                .read(now)
                .map(|r| r.map(|r| bearing = Some(r.value.bearing_deg)).is_some()),
            OpenedDevice::Beacon(d) => d
                .read(now)
                .map(|r| r.map(|_| beacon_packets += 1).is_some()),
            OpenedDevice::Arm(d) => d
                .status(now)
                .map(|r| r.map(|r| arm_position = Some(r.value)).is_some()),
            OpenedDevice::Blobfinder(d) => d.read(now).map(|r| {
                r.map(|r| frame_size = Some((r.value.width, r.value.height)))
                    .is_some()
            }),
        };
        match got {
            Ok(true) => readings += 1,
            Ok(false) => {}
            Err(e) => last_error = Some(e.to_string()),
        }
        std::thread::sleep(POLL);
    }
    let snap = link.as_ref().map(|l| l.snapshot());
    let good = snap.as_ref().map_or(0, |s| s.good);
    let refused = snap.as_ref().map_or(0, |s| s.refused);
    heard.put("readings", readings);
    heard.put("messages_good", good);
    heard.put("messages_refused", refused);
    if let Some(s) = &snap {
        for (k, v) in &s.values {
            heard.put(k, v);
        }
    }
    let refused_note = if refused > 0 {
        format!(", {refused} refused")
    } else {
        String::new()
    };
    match device {
        OpenedDevice::Drive(_) => {
            heard.answered = good > 0;
            heard.summary = format!("{good} commands echoed{refused_note}");
            if let Some(v) = snap.as_ref().and_then(|s| s.values.get("battery_v")) {
                heard.summary.push_str(&format!(", battery {v:.1} V"));
            }
        }
        OpenedDevice::Gps(_) => {
            heard.answered = good > 0;
            heard.summary = format!("{good} NMEA sentences{refused_note}");
            match gps_fix {
                Some(f) => {
                    heard.summary.push_str(&format!(
                        ", fix quality {} ({}), {} satellites, HDOP {:.1}, at {:.6},{:.6}",
                        f.quality,
                        fix_quality_name(f.quality),
                        f.sats,
                        f.hdop,
                        f.position.lat,
                        f.position.lon
                    ));
                    heard.put("fix_quality", f.quality);
                    heard.put("sats", f.sats);
                    heard.put("hdop", f.hdop);
                    if f.quality == 0 {
                        heard.warning = Some("no fix yet".into());
                    }
                }
                None if good > 0 => {
                    heard.summary.push_str(", no fix");
                    heard.put("fix_quality", 0);
                    heard.warning =
                        Some("no fix yet (under open sky it takes a minute or so)".into());
                }
                None => {}
            }
        }
        OpenedDevice::Compass(_) => {
            heard.answered = bearing.is_some();
            heard.summary = match bearing {
                Some(b) => format!("{readings} readings, bearing {b:.1} deg{refused_note}"),
                None => format!("no reading{refused_note}"),
            };
            if let Some(b) = bearing {
                heard.put("bearing_deg", b);
            }
        }
        OpenedDevice::Beacon(_) => {
            heard.answered = beacon_packets > 0;
            heard.summary = format!("{beacon_packets} beacon packets{refused_note}");
            if beacon_packets == 0 {
                heard.warning = Some("no packet (is the CanSat's radio on?)".into());
            }
            heard.put("packets", beacon_packets);
        }
        OpenedDevice::Arm(_) => {
            heard.answered = arm_position.is_some();
            heard.summary = match arm_position {
                Some(p) => format!("{readings} status reports, arm {p:?}{refused_note}"),
                None => format!("no status report{refused_note}"),
            };
            if let Some(p) = arm_position {
                heard.put("position", format!("{p:?}").to_lowercase());
            }
        }
        OpenedDevice::Blobfinder(_) => {
            heard.answered = frame_size.is_some();
            heard.summary = match frame_size {
                Some((w, h)) => format!("{readings} frames of {w}x{h}"),
                None => "no frame".to_string(),
            };
            if let Some((w, h)) = frame_size {
                heard.put("frame_width", w);
                heard.put("frame_height", h);
            }
        }
    }
    if !heard.answered {
        heard.error = last_error;
        heard
            .summary
            .push_str(&format!(" in {:.1} s", listen.as_secs_f64()));
    }
    heard
}

fn fix_quality_name(q: u8) -> &'static str {
    match q {
        0 => "none",
        1 => "GPS",
        2 => "DGPS",
        4 => "RTK",
        5 => "float RTK",
        6 => "estimated",
        _ => "other",
    }
}
