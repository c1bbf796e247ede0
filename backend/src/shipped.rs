//! The read-only files that ship with the program: `configs/`,
//! `scenarios/`, `maps/`. A relative path given on the command line
//! (`--config configs/stage.toml`) is used as given when it exists from the
//! working directory (the repository while developing); otherwise it is
//! looked up beside the binary, then in `../share/comeback/` beside it
//! (`/usr/local/bin/comeback` finds `/usr/local/share/comeback/configs/`:
//! the Docker image and `deploy/README.md` install them there).

use std::path::{Path, PathBuf};

/// Where the shipped files may sit, in the order they are tried after the
/// working directory.
pub fn search_roots() -> Vec<PathBuf> {
    let Ok(exe) = std::env::current_exe() else {
        return Vec::new();
    };
    let Some(bin) = exe.parent() else {
        return Vec::new();
    };
    vec![bin.to_path_buf(), bin.join("../share/comeback")]
}

/// `path` itself when it exists, is absolute, or is found nowhere else (so
/// the error names what the user typed); else the first root holding it.
pub fn resolve(path: &Path) -> PathBuf {
    resolve_in(path, &search_roots())
}

pub fn resolve_in(path: &Path, roots: &[PathBuf]) -> PathBuf {
    if path.is_absolute() || path.exists() {
        return path.to_path_buf();
    }
    roots
        .iter()
        .map(|r| r.join(path))
        .find(|p| p.exists())
        .unwrap_or_else(|| path.to_path_buf())
}

/// The shipped maps folder, if there is one (seeds a fresh data folder).
pub fn maps_dir() -> Option<PathBuf> {
    let p = resolve(Path::new("maps"));
    p.is_dir().then_some(p)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths_fall_back_to_the_roots_in_order() {
        let root = std::env::temp_dir().join(format!("comeback-shipped-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let (a, b) = (root.join("a"), root.join("b"));
        std::fs::create_dir_all(b.join("configs")).unwrap();
        std::fs::write(b.join("configs/x.toml"), "").unwrap();
        let roots = vec![a.clone(), b.clone()];
        assert_eq!(
            resolve_in(Path::new("configs/x.toml"), &roots),
            b.join("configs/x.toml")
        );
        std::fs::create_dir_all(a.join("configs")).unwrap();
        std::fs::write(a.join("configs/x.toml"), "").unwrap();
        assert_eq!(
            resolve_in(Path::new("configs/x.toml"), &roots),
            a.join("configs/x.toml")
        );
        // Found nowhere: the path as typed, for the error message.
        assert_eq!(
            resolve_in(Path::new("configs/none.toml"), &roots),
            PathBuf::from("configs/none.toml")
        );
        let _ = std::fs::remove_dir_all(&root);
    }
}
