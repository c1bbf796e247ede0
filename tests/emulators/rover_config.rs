//! The rover configuration a hardware-in-the-loop run hands to
//! `comeback run`: a shipped config's tasks, weights and vision (normally
//! `configs/all.toml`) with every device on a real driver whose `port` is
//! an emulator's stable link, and the serial line of each as
//! docs/devices.md gives it (`baud`, `data_bits`, `parity`, `stop_bits`,
//! `timeout_ms`). The team's pre-run camera calibration is done the way
//! `comeback sim` simulates it: the sample patch of a clean frame
//! rendered in the scenario's light becomes `[vision.reference]`.

use rover::controller::config::RoverConfig;
use rover::devices::DeviceKind;
use rover::sim::{render_scene, SceneSetup, SimWorld};
use rover::vision::{sample_patch, PatchStats};
use std::path::{Path, PathBuf};

/// One device's serial line, as written into the config.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SerialLine {
    pub baud: u32,
    pub data_bits: u8,
    pub parity: &'static str,
    pub stop_bits: u8,
    /// None: the device talks when it can (the beacon).
    pub timeout_ms: Option<u32>,
}

/// A device of the emulated rover: its kind, driver, port and line.
#[derive(Debug, Clone, PartialEq)]
pub struct DeviceSpec {
    pub kind: DeviceKind,
    pub driver: &'static str,
    pub port: PathBuf,
    /// None for the camera stream (not a serial line).
    pub line: Option<SerialLine>,
}

/// docs/devices.md's table: each driver's default line and timeout.
pub fn default_line(kind: DeviceKind) -> Option<SerialLine> {
    let line = |baud, data_bits, parity, timeout_ms| SerialLine {
        baud,
        data_bits,
        parity,
        stop_bits: 1,
        timeout_ms,
    };
    match kind {
        DeviceKind::Drive => Some(line(9600, 7, "even", Some(250))),
        DeviceKind::Gps => Some(line(4800, 8, "none", Some(3000))),
        DeviceKind::Compass => Some(line(9600, 8, "none", Some(200))),
        DeviceKind::Arm => Some(line(9600, 8, "none", Some(500))),
        DeviceKind::Beacon => Some(line(9600, 8, "none", None)),
        _ => None,
    }
}

/// The real driver for each kind an emulator exists for.
pub fn driver_for(kind: DeviceKind) -> Option<&'static str> {
    match kind {
        DeviceKind::Drive => Some("ax2550"),
        DeviceKind::Gps => Some("nmea_gps"),
        DeviceKind::Compass => Some("cmps03_board"),
        DeviceKind::Arm => Some("arm_board"),
        DeviceKind::Beacon => Some("xstream_beacon"),
        DeviceKind::Blobfinder => Some("frame_stream"),
        DeviceKind::Sonar | DeviceKind::Basket => None,
    }
}

/// The patch statistics of a clean frame in the world's light, as the
/// team samples them before a run.
pub fn calibrate(world: &SimWorld, base: &RoverConfig) -> PatchStats {
    let setup = world.camera_setup();
    let scene = SceneSetup {
        camera: setup.camera,
        lighting: setup.lighting,
        ..SceneSetup::default()
    };
    let (frame, _) = render_scene(&scene, 0, setup.seed);
    sample_patch(&frame, &base.vision)
}

/// Writes `<dir>/hil.toml`: `base_path` (a config file) with its devices
/// replaced by `devices` and the calibration added. Errors name the file.
pub fn write(
    base_path: &Path,
    devices: &[DeviceSpec],
    reference: &PatchStats,
    dir: &Path,
) -> Result<PathBuf, String> {
    let where_ = base_path.display();
    let text = std::fs::read_to_string(base_path).map_err(|e| format!("{where_}: {e}"))?;
    let mut table: toml::Table = text.parse().map_err(|e| format!("{where_}: {e}"))?;
    let base_name = table
        .get("name")
        .and_then(|v| v.as_str())
        .unwrap_or("config")
        .to_string();
    table.insert("name".into(), format!("{base_name}_hil").into());
    table.insert(
        "description".into(),
        format!("{base_name} on emulated devices (hardware-in-the-loop test)").into(),
    );
    let mut devs = toml::Table::new();
    for d in devices {
        let mut e = toml::Table::new();
        e.insert("driver".into(), d.driver.into());
        e.insert("port".into(), d.port.display().to_string().into());
        if let Some(l) = d.line {
            e.insert("baud".into(), i64::from(l.baud).into());
            e.insert("data_bits".into(), i64::from(l.data_bits).into());
            e.insert("parity".into(), l.parity.into());
            e.insert("stop_bits".into(), i64::from(l.stop_bits).into());
            if let Some(t) = l.timeout_ms {
                e.insert("timeout_ms".into(), i64::from(t).into());
            }
        }
        devs.insert(d.kind.name().into(), e.into());
    }
    table.insert("devices".into(), devs.into());
    let vision = table
        .entry("vision")
        .or_insert_with(|| toml::Table::new().into());
    let reference = toml::Value::try_from(reference).map_err(|e| format!("reference: {e}"))?;
    match vision.as_table_mut() {
        Some(v) => {
            v.insert("reference".into(), reference);
        }
        None => return Err(format!("{where_}: vision is not a table")),
    }
    let out = dir.join("hil.toml");
    let text = toml::to_string(&table).map_err(|e| format!("{}: {e}", out.display()))?;
    std::fs::write(&out, text).map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::emulators::test_support::scratch;

    fn repo(path: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(path)
    }

    #[test]
    fn keeps_the_base_config_and_names_every_emulated_device_and_its_line() {
        let dir = scratch("config");
        let base = RoverConfig::load(&repo("configs/all.toml")).expect("all.toml");
        let scenario =
            rover::sim::Scenario::load(&repo("scenarios/short_hil.toml")).expect("short_hil");
        let world = SimWorld::new(
            &scenario,
            1,
            rover::geo::UtmZone {
                number: 11,
                letter: 'S',
            },
        );
        let reference = calibrate(&world, &base);
        assert!(
            reference.valid_pixels > 0 && reference.mean_r > 0.3,
            "{reference:?}"
        );
        let devices: Vec<DeviceSpec> = [
            DeviceKind::Drive,
            DeviceKind::Gps,
            DeviceKind::Compass,
            DeviceKind::Arm,
            DeviceKind::Beacon,
            DeviceKind::Blobfinder,
        ]
        .into_iter()
        .map(|kind| DeviceSpec {
            kind,
            driver: driver_for(kind).expect("an emulator"),
            port: dir.join(kind.name()),
            line: default_line(kind),
        })
        .collect();
        let path = write(&repo("configs/all.toml"), &devices, &reference, &dir).expect("written");
        let text = std::fs::read_to_string(&path).expect("read back");
        let t: toml::Table = text.parse().expect("TOML");
        assert_eq!(t["name"].as_str(), Some("all_hil"));
        let drive = &t["devices"]["drive"];
        assert_eq!(drive["driver"].as_str(), Some("ax2550"));
        assert_eq!(
            drive["port"].as_str(),
            Some(dir.join("drive").to_str().expect("utf8"))
        );
        assert_eq!(
            (
                drive["baud"].as_integer(),
                drive["data_bits"].as_integer(),
                drive["parity"].as_str()
            ),
            (Some(9600), Some(7), Some("even"))
        );
        assert_eq!(t["devices"]["gps"]["baud"].as_integer(), Some(4800));
        assert!(t["devices"]["beacon"].get("timeout_ms").is_none());
        assert!(t["devices"]["blobfinder"].get("baud").is_none());
        assert!(
            t["devices"].get("basket").is_none(),
            "no emulator, no basket"
        );
        // Tasks, weights and vision come from the base.
        assert_eq!(t["tasks"], toml::Table::from_iter(base_tasks()).into());
        assert_eq!(
            t["weights"]["behavior_2"]["camera_attract"].as_float(),
            Some(1.0)
        );
        assert_eq!(t["vision"]["ignore_above_row"].as_integer(), Some(95));
        assert_eq!(
            t["vision"]["reference"]["mean_r"].as_float(),
            Some(reference.mean_r)
        );
        let _ = std::fs::remove_dir_all(dir);
    }

    fn base_tasks() -> Vec<(String, toml::Value)> {
        vec![("arm".into(), true.into()), ("astar".into(), true.into())]
    }
}
