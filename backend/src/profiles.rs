//! Calibration profiles: `calibration/<name>.toml` files ("noon", "late
//! afternoon"), each one `rover::vision::Calibration`. Names are checked by
//! the API (`[A-Za-z0-9_-]{1,64}`) before they reach a path; files are
//! written atomically (a temporary file in the same folder, then a rename),
//! so a reader never sees half a profile.

use rover::vision::{Calibration, CalibrationError};
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One profile in a listing.
#[derive(Debug, Clone, Serialize)]
pub struct ProfileEntry {
    pub name: String,
    /// RFC 3339, the file's modification time.
    pub modified: Option<String>,
    /// The file parses (its values are checked when it is activated,
    /// against the running camera).
    pub valid: bool,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    #[error("no calibration profile {0:?}")]
    NotFound(String),
    #[error("calibration profile {name:?}: {error}")]
    Invalid {
        name: String,
        error: CalibrationError,
    },
    #[error("calibration profile {name:?}: {source}")]
    Io {
        name: String,
        source: std::io::Error,
    },
}

pub fn path(dir: &Path, name: &str) -> PathBuf {
    dir.join(format!("{name}.toml"))
}

/// Every `*.toml` in `dir`, by name; a missing folder is an empty list.
pub fn list(dir: &Path) -> Vec<ProfileEntry> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out: Vec<ProfileEntry> = entries
        .filter_map(Result::ok)
        .filter_map(|e| {
            let p = e.path();
            let name = p.file_name()?.to_str()?.strip_suffix(".toml")?.to_string();
            if name.starts_with('.') {
                return None;
            }
            let modified = e
                .metadata()
                .and_then(|m| m.modified())
                .ok()
                .map(|t| humantime::format_rfc3339_seconds(t).to_string());
            let error = std::fs::read_to_string(&p)
                .map_err(|e| e.to_string())
                .and_then(|text| Calibration::from_toml(&text).map_err(|e| e.to_string()))
                .err();
            Some(ProfileEntry {
                name,
                modified,
                valid: error.is_none(),
                error,
            })
        })
        .collect();
    out.sort_by(|a, b| a.name.cmp(&b.name));
    out
}

pub fn load(dir: &Path, name: &str) -> Result<Calibration, ProfileError> {
    let text = std::fs::read_to_string(path(dir, name)).map_err(|source| {
        if source.kind() == std::io::ErrorKind::NotFound {
            ProfileError::NotFound(name.to_string())
        } else {
            ProfileError::Io {
                name: name.to_string(),
                source,
            }
        }
    })?;
    Calibration::from_toml(&text).map_err(|error| ProfileError::Invalid {
        name: name.to_string(),
        error,
    })
}

pub fn exists(dir: &Path, name: &str) -> bool {
    path(dir, name).is_file()
}

/// Writes the profile atomically (creating the folder if need be).
pub fn save(dir: &Path, name: &str, calibration: &Calibration) -> Result<(), ProfileError> {
    let io = |source| ProfileError::Io {
        name: name.to_string(),
        source,
    };
    std::fs::create_dir_all(dir).map_err(io)?;
    let text = format!(
        "# Calibration profile {name:?}, written by the calibration page.\n{}",
        calibration.to_toml()
    );
    rover::atomic_write::write_atomic(&path(dir, name), text.as_bytes()).map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rover::vision::VisionConfig;

    #[test]
    fn saved_profiles_are_listed_and_load_back() {
        let dir = std::env::temp_dir().join(format!("comeback-profiles-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        assert!(list(&dir).is_empty());
        let mut cal = Calibration::of(&VisionConfig::default());
        cal.vision.min_area = 77;
        save(&dir, "noon", &cal).unwrap();
        std::fs::write(path(&dir, "broken"), "vision = 3\n").unwrap();
        std::fs::write(dir.join("notes.txt"), "not a profile").unwrap();
        let names: Vec<(String, bool)> =
            list(&dir).into_iter().map(|e| (e.name, e.valid)).collect();
        assert_eq!(
            names,
            [("broken".to_string(), false), ("noon".to_string(), true)]
        );
        assert_eq!(load(&dir, "noon").unwrap(), cal);
        assert!(matches!(
            load(&dir, "broken"),
            Err(ProfileError::Invalid { .. })
        ));
        assert!(matches!(load(&dir, "dusk"), Err(ProfileError::NotFound(_))));
        // No temporary file is left behind.
        assert!(std::fs::read_dir(&dir).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .contains("tmp")));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
