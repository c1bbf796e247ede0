//! Build script: rebuilds when the console's files change (`include_dir!`
//! embeds web/ but cargo does not track files added inside it), and stamps
//! the git commit into `comeback --version`.
//!
//! The commit comes from `COMEBACK_GIT_COMMIT` when set (a Docker build or
//! a source tarball has no `.git`; `scripts/build-release` sets it), else
//! from `git rev-parse`, else it is "unknown": the build never fails for
//! want of git.

use std::path::{Path, PathBuf};
use std::process::Command;

fn git(args: &[&str], dir: &Path) -> Option<String> {
    let out = Command::new("git")
        .args(args)
        .current_dir(dir)
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    let s = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!s.is_empty()).then_some(s)
}

fn main() {
    println!("cargo:rerun-if-changed=../web");
    println!("cargo:rerun-if-env-changed=COMEBACK_GIT_COMMIT");
    let manifest =
        PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".into()));
    let from_env = std::env::var("COMEBACK_GIT_COMMIT")
        .ok()
        .filter(|s| !s.trim().is_empty());
    let commit = from_env.or_else(|| {
        // Rebuild when HEAD moves: HEAD itself (a checkout) and the
        // branch's ref (a commit), wherever this worktree keeps them.
        // Only paths that exist: cargo reruns the script on every build
        // for one that does not.
        let watch = |p: PathBuf| {
            if p.exists() {
                println!("cargo:rerun-if-changed={}", p.display());
            }
        };
        if let Some(git_dir) = git(&["rev-parse", "--absolute-git-dir"], &manifest) {
            let git_dir = PathBuf::from(git_dir);
            watch(git_dir.join("HEAD"));
            if let Some(r) = git(&["symbolic-ref", "-q", "HEAD"], &manifest) {
                let common = git(&["rev-parse", "--git-common-dir"], &manifest)
                    .map(|c| manifest.join(c))
                    .unwrap_or(git_dir.clone());
                watch(common.join(&r));
                watch(common.join("packed-refs"));
            }
        }
        git(&["rev-parse", "--short=12", "HEAD"], &manifest)
    });
    println!(
        "cargo:rustc-env=COMEBACK_GIT_COMMIT={}",
        commit.as_deref().unwrap_or("unknown")
    );
    // The commit's time, for `doctor`'s clock check (a clock earlier than
    // the code it runs is wrong): SOURCE_DATE_EPOCH, else git, else 0.
    println!("cargo:rerun-if-env-changed=SOURCE_DATE_EPOCH");
    let commit_unix = std::env::var("SOURCE_DATE_EPOCH")
        .ok()
        .filter(|s| s.trim().parse::<u64>().is_ok())
        .or_else(|| git(&["log", "-1", "--format=%ct"], &manifest))
        .filter(|s| s.trim().parse::<u64>().is_ok())
        .unwrap_or_else(|| "0".into());
    println!(
        "cargo:rustc-env=COMEBACK_COMMIT_UNIX={}",
        commit_unix.trim()
    );
}
