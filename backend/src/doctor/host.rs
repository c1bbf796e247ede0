//! The rover computer itself: its serial ports (with the USB adapter's
//! vendor, product and serial number from sysfs, which is what a udev rule
//! matches on) and video devices, the data folder, the clock, free disk,
//! real-time permission for the control loop, and the bind address.

use super::{Check, Status};
use crate::data_dir::Folders;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// A serial port the computer has.
#[derive(Debug, Clone, Serialize)]
pub struct SerialPortInfo {
    pub path: String,
    /// `vendor:product` (hex) of a USB adapter.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub usb_id: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub serial_number: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub product: Option<String>,
    /// The names under /dev/serial/by-id that point here.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub by_id: Vec<String>,
}

fn read_trimmed(p: &Path) -> Option<String> {
    let s = std::fs::read_to_string(p).ok()?;
    let s = s.trim();
    (!s.is_empty()).then(|| s.to_string())
}

/// The serial ports under /sys/class/tty that have a device behind them
/// (ttyS*, ttyUSB*, ttyACM*, ttyAMA*, ...), with USB ids where there are.
pub fn serial_ports(sys_class_tty: &Path, dev_serial_by_id: &Path) -> Vec<SerialPortInfo> {
    let mut by_id: Vec<(String, PathBuf)> = std::fs::read_dir(dev_serial_by_id)
        .map(|d| {
            d.flatten()
                .filter_map(|e| {
                    let target = std::fs::canonicalize(e.path()).ok()?;
                    Some((e.path().display().to_string(), target))
                })
                .collect()
        })
        .unwrap_or_default();
    by_id.sort();
    let mut out = Vec::new();
    let Ok(entries) = std::fs::read_dir(sys_class_tty) else {
        return out;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let device = e.path().join("device");
        // Virtual terminals and ptys have no device behind them.
        let Ok(real) = std::fs::canonicalize(&device) else {
            continue;
        };
        if !name.starts_with("tty") {
            continue;
        }
        // Walk up from the tty's device to the USB device holding idVendor.
        let mut usb = None;
        let mut dir = Some(real.as_path());
        while let Some(d) = dir {
            if let (Some(v), Some(p)) = (
                read_trimmed(&d.join("idVendor")),
                read_trimmed(&d.join("idProduct")),
            ) {
                usb = Some((
                    format!("{v}:{p}"),
                    read_trimmed(&d.join("serial")),
                    read_trimmed(&d.join("product")),
                ));
                break;
            }
            dir = d.parent();
        }
        let path = format!("/dev/{name}");
        let links = by_id
            .iter()
            .filter(|(_, t)| t == Path::new(&path))
            .map(|(l, _)| l.clone())
            .collect();
        let (usb_id, serial_number, product) = match usb {
            Some((id, s, p)) => (Some(id), s, p),
            None => (None, None, None),
        };
        out.push(SerialPortInfo {
            path,
            usb_id,
            serial_number,
            product,
            by_id: links,
        });
    }
    out.sort_by(|a, b| a.path.cmp(&b.path));
    out
}

pub fn serial_ports_check() -> Check {
    let ports = serial_ports(Path::new("/sys/class/tty"), Path::new("/dev/serial/by-id"));
    let detail = if ports.is_empty() {
        "none found".to_string()
    } else {
        ports
            .iter()
            .map(|p| match &p.usb_id {
                Some(id) => format!(
                    "{} (USB {id}{}{})",
                    p.path,
                    p.product
                        .as_deref()
                        .map(|s| format!(" {s}"))
                        .unwrap_or_default(),
                    p.serial_number
                        .as_deref()
                        .map(|s| format!(", serial {s}"))
                        .unwrap_or_default()
                ),
                None => p.path.clone(),
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    Check::new("serial_ports", Status::Info, false, detail).with("ports", &ports)
}

/// Video devices (/dev/video*), with the name the driver gives them.
pub fn video_devices_check() -> Check {
    let mut devices: Vec<(String, Option<String>)> = std::fs::read_dir("/sys/class/video4linux")
        .map(|d| {
            d.flatten()
                .map(|e| {
                    let name = e.file_name().to_string_lossy().to_string();
                    (format!("/dev/{name}"), read_trimmed(&e.path().join("name")))
                })
                .collect()
        })
        .unwrap_or_default();
    devices.sort();
    let detail = if devices.is_empty() {
        "none found".to_string()
    } else {
        devices
            .iter()
            .map(|(p, n)| match n {
                Some(n) => format!("{p} ({n})"),
                None => p.clone(),
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    let list: Vec<_> = devices
        .iter()
        .map(|(p, n)| serde_json::json!({ "path": p, "name": n }))
        .collect();
    Check::new("video_devices", Status::Info, false, detail).with("devices", list)
}

/// The data folder's parts can be created and written.
pub fn data_dir_check(folders: &Folders) -> Check {
    match folders.prepare(None) {
        Ok(()) => Check::new(
            "data_dir",
            Status::Ok,
            true,
            format!(
                "{} writable (runs: {}, maps: {}, calibration: {})",
                folders.data.root().display(),
                folders.runs.display(),
                folders.maps.display(),
                folders.calibration.display()
            ),
        ),
        Err(e) => Check::new("data_dir", Status::Fail, true, e.to_string()),
    }
    .with("path", folders.data.root())
}

/// The commit time of this build, seconds since 1970 (0 if unknown): a
/// clock earlier than that is certainly wrong.
pub fn built_after() -> u64 {
    env!("COMEBACK_COMMIT_UNIX").parse().unwrap_or(0)
}

/// The clock: run ids, log stamps and the console's times come from it;
/// a board without a battery-backed clock boots in the past.
pub fn clock_check(now_unix: u64) -> Check {
    clock_check_against(now_unix, built_after())
}

fn clock_check_against(now_unix: u64, built_after: u64) -> Check {
    let stamp = humantime::format_rfc3339_seconds(
        std::time::UNIX_EPOCH + std::time::Duration::from_secs(now_unix),
    );
    if built_after > 0 && now_unix + 86_400 < built_after {
        Check::new(
            "clock",
            Status::Fail,
            true,
            format!("system clock {stamp} is before this program was built: set the time (NTP, or `date -s`) so runs are stamped right"),
        )
    } else {
        Check::new("clock", Status::Ok, true, format!("system clock {stamp} (UTC)"))
    }
    .with("unix_s", now_unix)
}

/// Room for a run's record: a two-hour run logs some tens of MB at debug
/// level.
pub const RUN_RECORD_BYTES: u64 = 200 * 1024 * 1024;

pub fn disk_check(runs: &Path) -> Check {
    match nix::sys::statvfs::statvfs(runs) {
        Ok(s) => {
            #[allow(clippy::unnecessary_cast)] // c_ulong is u32 on 32-bit boards
            let free = s.blocks_available() as u64 * s.fragment_size() as u64;
            let mb = free / (1024 * 1024);
            let status = if free >= RUN_RECORD_BYTES {
                Status::Ok
            } else {
                Status::Fail
            };
            Check::new(
                "disk",
                status,
                true,
                format!(
                    "{mb} MB free under {} (a run's record needs up to {} MB)",
                    runs.display(),
                    RUN_RECORD_BYTES / (1024 * 1024)
                ),
            )
            .with("free_bytes", free)
        }
        Err(e) => Check::new(
            "disk",
            Status::Fail,
            true,
            format!("{}: cannot read free space: {e}", runs.display()),
        ),
    }
}

/// Whether the control loop may run at real-time (FIFO) priority, tried on
/// a short-lived thread exactly as the loop tries it.
pub fn realtime_check() -> Check {
    let allowed = std::thread::spawn(|| {
        use thread_priority::{
            set_thread_priority_and_policy, thread_native_id, RealtimeThreadSchedulePolicy,
            ThreadPriority, ThreadSchedulePolicy,
        };
        let fifo = ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo);
        let p = ThreadPriority::from_posix(thread_priority::ScheduleParams { sched_priority: 10 });
        set_thread_priority_and_policy(thread_native_id(), p, fifo).is_ok()
    })
    .join()
    .unwrap_or(false);
    if allowed {
        Check::new(
            "realtime",
            Status::Ok,
            false,
            "the control loop may run at real-time priority",
        )
    } else {
        Check::new(
            "realtime",
            Status::Warn,
            false,
            "no real-time priority (needs CAP_SYS_NICE: the service unit grants it); the control loop would run at normal priority",
        )
    }
}

/// The console's address: it can be bound now, and whether other hosts
/// (the team's laptop) can reach it.
pub fn bind_check(bind: &str) -> Check {
    let addrs: Vec<std::net::SocketAddr> = match std::net::ToSocketAddrs::to_socket_addrs(bind) {
        Ok(a) => a.collect(),
        Err(e) => return Check::new("bind", Status::Fail, true, format!("--bind {bind}: {e}")),
    };
    let Some(addr) = addrs.first().copied() else {
        return Check::new(
            "bind",
            Status::Fail,
            true,
            format!("--bind {bind}: no address"),
        );
    };
    let check = match std::net::TcpListener::bind(addr) {
        Ok(l) => {
            drop(l);
            if addr.ip().is_loopback() {
                Check::new(
                    "bind",
                    Status::Warn,
                    true,
                    format!("{addr} can be bound, but only this computer reaches it: serve the laptop with --bind 0.0.0.0:{}", addr.port()),
                )
            } else {
                Check::new(
                    "bind",
                    Status::Ok,
                    true,
                    format!("{addr} can be bound and is reachable from other hosts on its network"),
                )
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::AddrInUse => Check::new(
            "bind",
            Status::Fail,
            true,
            format!("{addr} is in use (is comeback already running? `systemctl status comeback`)"),
        ),
        Err(e) => Check::new("bind", Status::Fail, true, format!("{addr}: {e}")),
    };
    check
        .with("address", addr.to_string())
        .with("loopback", addr.ip().is_loopback())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn usb_ids_are_found_above_the_tty_in_sysfs() {
        // A fake sysfs: ttyUSB0 under a USB device with ids, ttyS0 with a
        // platform device, tty1 without a device.
        let root = std::env::temp_dir().join(format!("comeback-sysfs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let usb = root.join("devices/usb1/1-1");
        let iface = usb.join("1-1:1.0/ttyUSB0");
        std::fs::create_dir_all(&iface).unwrap();
        std::fs::write(usb.join("idVendor"), "0403\n").unwrap();
        std::fs::write(usb.join("idProduct"), "6001\n").unwrap();
        std::fs::write(usb.join("serial"), "A1B2C3\n").unwrap();
        std::fs::write(usb.join("product"), "FT232R USB UART\n").unwrap();
        let platform = root.join("devices/platform/serial8250");
        std::fs::create_dir_all(&platform).unwrap();
        let class = root.join("class/tty");
        for name in ["ttyUSB0", "ttyS0", "tty1"] {
            std::fs::create_dir_all(class.join(name)).unwrap();
        }
        std::os::unix::fs::symlink(&iface, class.join("ttyUSB0/device")).unwrap();
        std::os::unix::fs::symlink(&platform, class.join("ttyS0/device")).unwrap();
        let ports = serial_ports(&class, &root.join("no-by-id"));
        let names: Vec<_> = ports.iter().map(|p| p.path.as_str()).collect();
        assert_eq!(names, ["/dev/ttyS0", "/dev/ttyUSB0"]);
        assert_eq!(ports[1].usb_id.as_deref(), Some("0403:6001"));
        assert_eq!(ports[1].serial_number.as_deref(), Some("A1B2C3"));
        assert_eq!(ports[0].usb_id, None);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_clock_before_the_build_fails() {
        // A board that booted at 1970, or a day before the commit.
        let built = 1_800_000_000;
        let c = clock_check_against(0, built);
        assert_eq!(c.status, Status::Fail, "{}", c.detail);
        assert!(c.detail.contains("1970-01-01T00:00:00Z"), "{}", c.detail);
        let c = clock_check_against(built - 2 * 86_400, built);
        assert_eq!(c.status, Status::Fail, "{}", c.detail);
        let c = clock_check_against(built + 3600, built);
        assert_eq!(c.status, Status::Ok, "{}", c.detail);
        // Unknown build time: nothing to compare with.
        assert_eq!(clock_check_against(0, 0).status, Status::Ok);
    }

    #[test]
    fn a_loopback_bind_warns_and_a_taken_port_fails() {
        let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = taken.local_addr().unwrap().to_string();
        let c = bind_check(&addr);
        assert_eq!(c.status, Status::Fail);
        assert!(c.detail.contains("in use"), "{}", c.detail);
        drop(taken);
        let c = bind_check("127.0.0.1:0");
        assert_eq!(c.status, Status::Warn);
        assert!(c.detail.contains("0.0.0.0"), "{}", c.detail);
        let c = bind_check("nonsense");
        assert_eq!(c.status, Status::Fail);
    }
}
