//! The one data folder (`--data-dir`): everything the program writes lives
//! under it, so the rest of the tree (and the root filesystem under the
//! service) can be read-only.
//!
//! ```text
//! <data-dir>/runs/         one folder per run: log.jsonl, summary.json
//! <data-dir>/maps/         map files the ground station lists and edits
//! <data-dir>/calibration/  the calibration page's profiles
//! <data-dir>/tls/          the server's certificate and key (TLS)
//! <data-dir>/imagery/      uploaded aerial imagery for the Map Tool
//! ```
//!
//! The default is `./data` while developing; the service uses
//! `/var/lib/comeback` (`deploy/comeback.service`). `--runs-dir`,
//! `--maps-dir` and `--calibration-dir` still override single folders.

use std::path::{Path, PathBuf};

/// `--data-dir`'s default: beside the working directory, for development.
pub const DEFAULT_DATA_DIR: &str = "data";

/// The data folder and the paths of its parts. Cheap to clone.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct DataDir {
    root: PathBuf,
}

#[derive(Debug, thiserror::Error)]
pub enum DataDirError {
    #[error("--data-dir {dir}: cannot create {what}: {source}")]
    Create {
        dir: String,
        what: String,
        source: std::io::Error,
    },
    #[error("--data-dir {dir}: {what} is not writable: {source}")]
    NotWritable {
        dir: String,
        what: String,
        source: std::io::Error,
    },
}

impl DataDir {
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Run records: `runs/<run_id>/log.jsonl` and `summary.json`.
    pub fn runs(&self) -> PathBuf {
        self.root.join("runs")
    }

    /// Map files (`<name>.json`).
    pub fn maps(&self) -> PathBuf {
        self.root.join("maps")
    }

    /// Calibration profiles (`<name>.toml`).
    pub fn calibration(&self) -> PathBuf {
        self.root.join("calibration")
    }

    /// The server's TLS certificate and key.
    pub fn tls(&self) -> PathBuf {
        self.root.join("tls")
    }

    /// Uploaded aerial imagery.
    pub fn imagery(&self) -> PathBuf {
        self.root.join("imagery")
    }

    /// Creates the folders the program writes to and proves each is
    /// writable (a probe file written atomically and removed), so a
    /// read-only or full folder is named at startup rather than at the
    /// end of a run. A `maps/` created here is seeded with the shipped
    /// maps found in `shipped_maps`, so a fresh folder lists them.
    pub fn prepare(&self, shipped_maps: Option<&Path>) -> Result<(), DataDirError> {
        let dir = self.root.display().to_string();
        let maps_existed = self.maps().is_dir();
        for (what, path) in [
            ("runs/", self.runs()),
            ("maps/", self.maps()),
            ("calibration/", self.calibration()),
        ] {
            ensure_writable(&path).map_err(|(creating, source)| {
                if creating {
                    DataDirError::Create {
                        dir: dir.clone(),
                        what: what.into(),
                        source,
                    }
                } else {
                    DataDirError::NotWritable {
                        dir: dir.clone(),
                        what: what.into(),
                        source,
                    }
                }
            })?;
        }
        if !maps_existed {
            if let Some(shipped) = shipped_maps {
                seed_maps(shipped, &self.maps());
            }
        }
        Ok(())
    }
}

/// Creates `path` if need be and writes/removes a probe file in it. The
/// flag says whether creating the folder failed (else writing did).
pub fn ensure_writable(path: &Path) -> Result<(), (bool, std::io::Error)> {
    std::fs::create_dir_all(path).map_err(|e| (true, e))?;
    let probe = path.join(format!(".write-probe-{}", std::process::id()));
    rover::atomic_write::write_atomic(&probe, b"ok").map_err(|e| (false, e))?;
    std::fs::remove_file(&probe).map_err(|e| (false, e))
}

/// Copies every `*.json` of the shipped maps folder that is not already in
/// `to`. A shipped map that cannot be copied is skipped with a warning:
/// the folder works without it.
fn seed_maps(from: &Path, to: &Path) {
    let Ok(entries) = std::fs::read_dir(from) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        if path.extension().and_then(|e| e.to_str()) != Some("json") {
            continue;
        }
        let Some(name) = path.file_name() else {
            continue;
        };
        let target = to.join(name);
        if target.exists() {
            continue;
        }
        let copied = std::fs::read(&path)
            .and_then(|bytes| rover::atomic_write::write_atomic(&target, &bytes));
        if let Err(e) = copied {
            eprintln!(
                "comeback: shipped map {} not copied to {}: {e}",
                path.display(),
                to.display()
            );
        }
    }
}

/// The command-line options of the data folder, shared by `sim` and `run`.
#[derive(Debug, Clone, clap::Args)]
pub struct DataDirArgs {
    /// The folder everything written goes to: runs/, maps/, calibration/
    /// (and tls/, imagery/). Created if missing.
    #[arg(
        long,
        env = "COMEBACK_DATA_DIR",
        default_value = DEFAULT_DATA_DIR,
        value_name = "DIR"
    )]
    pub data_dir: PathBuf,
    /// Run records go here instead of <data-dir>/runs.
    #[arg(long, value_name = "DIR")]
    pub runs_dir: Option<PathBuf>,
    /// Map files the ground station lists and edits, instead of <data-dir>/maps.
    #[arg(long, value_name = "DIR")]
    pub maps_dir: Option<PathBuf>,
    /// Calibration profiles (<name>.toml), instead of <data-dir>/calibration.
    #[arg(long, value_name = "DIR")]
    pub calibration_dir: Option<PathBuf>,
}

/// The folders a command writes to, after the overrides.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Folders {
    pub data: DataDir,
    pub runs: PathBuf,
    pub maps: PathBuf,
    pub calibration: PathBuf,
}

impl DataDirArgs {
    pub fn folders(&self) -> Folders {
        let data = DataDir::new(&self.data_dir);
        Folders {
            runs: self.runs_dir.clone().unwrap_or_else(|| data.runs()),
            maps: self.maps_dir.clone().unwrap_or_else(|| data.maps()),
            calibration: self
                .calibration_dir
                .clone()
                .unwrap_or_else(|| data.calibration()),
            data,
        }
    }
}

impl Folders {
    /// Creates and checks the runs folder only: all a headless mission
    /// writes.
    pub fn prepare_runs(&self) -> Result<(), DataDirError> {
        ensure_writable(&self.runs).map_err(|(_, source)| DataDirError::NotWritable {
            dir: self.data.root().display().to_string(),
            what: format!("the runs folder {}", self.runs.display()),
            source,
        })
    }

    /// Creates and checks each folder that will be written. Only the data
    /// folder's own parts are created inside it; an override is checked
    /// where it points.
    pub fn prepare(&self, shipped_maps: Option<&Path>) -> Result<(), DataDirError> {
        let all_inside = self.runs == self.data.runs()
            && self.maps == self.data.maps()
            && self.calibration == self.data.calibration();
        if all_inside {
            return self.data.prepare(shipped_maps);
        }
        let dir = self.data.root().display().to_string();
        let maps_existed = self.maps.is_dir();
        for (what, path) in [
            ("the runs folder", &self.runs),
            ("the maps folder", &self.maps),
            ("the calibration folder", &self.calibration),
        ] {
            ensure_writable(path).map_err(|(_, source)| DataDirError::NotWritable {
                dir: dir.clone(),
                what: format!("{what} {}", path.display()),
                source,
            })?;
        }
        if !maps_existed {
            if let Some(shipped) = shipped_maps {
                seed_maps(shipped, &self.maps);
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("comeback-datadir-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn prepare_creates_the_parts_and_seeds_maps_once() {
        let root = scratch("seed");
        let shipped = root.join("shipped");
        std::fs::create_dir_all(&shipped).unwrap();
        std::fs::write(shipped.join("a.json"), "{}").unwrap();
        std::fs::write(shipped.join("notes.txt"), "x").unwrap();
        let data = DataDir::new(root.join("data"));
        data.prepare(Some(&shipped)).unwrap();
        for p in [data.runs(), data.maps(), data.calibration()] {
            assert!(p.is_dir(), "{}", p.display());
        }
        assert_eq!(
            std::fs::read_to_string(data.maps().join("a.json")).unwrap(),
            "{}"
        );
        assert!(!data.maps().join("notes.txt").exists());
        // A map the team deleted is not brought back by the next start.
        std::fs::remove_file(data.maps().join("a.json")).unwrap();
        data.prepare(Some(&shipped)).unwrap();
        assert!(!data.maps().join("a.json").exists());
        let listed: Vec<_> = std::fs::read_dir(data.runs()).unwrap().collect();
        assert!(listed.is_empty(), "no probe left behind");
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_data_dir_that_cannot_be_created_is_named() {
        let root = scratch("blocked");
        std::fs::create_dir_all(&root).unwrap();
        // A file where the folder should be.
        std::fs::write(root.join("data"), "not a folder").unwrap();
        let e = DataDir::new(root.join("data"))
            .prepare(None)
            .expect_err("a file");
        let text = e.to_string();
        assert!(
            text.contains("--data-dir") && text.contains("runs/"),
            "{text}"
        );
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn overrides_replace_single_parts() {
        let args = DataDirArgs {
            data_dir: "/d".into(),
            runs_dir: Some("/r".into()),
            maps_dir: None,
            calibration_dir: None,
        };
        let f = args.folders();
        assert_eq!(f.runs, PathBuf::from("/r"));
        assert_eq!(f.maps, PathBuf::from("/d/maps"));
        assert_eq!(f.calibration, PathBuf::from("/d/calibration"));
        assert_eq!(f.data.tls(), PathBuf::from("/d/tls"));
        assert_eq!(f.data.imagery(), PathBuf::from("/d/imagery"));
    }
}
