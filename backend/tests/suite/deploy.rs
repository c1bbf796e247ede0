//! From a clone to a rover: what can be checked without a Docker engine or
//! a rover. The Dockerfile builds with the script the tests run, copies
//! only paths that exist, and its entrypoint's default arguments parse;
//! `--help` describes every flag and lists the exit codes; `--version`
//! names the commit; and a copy of the shipped tree that is never written
//! to, with only the data folder writable, still records a full mission.

use crate::common::{repo, scratch};

use std::path::{Path, PathBuf};
use std::process::Command;

fn comeback() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_comeback"));
    c.current_dir(repo(""));
    c
}

/// The Dockerfile's instructions, continuation lines joined.
fn dockerfile() -> Vec<(String, String)> {
    let text = std::fs::read_to_string(repo("Dockerfile")).expect("Dockerfile");
    let mut out = Vec::new();
    let mut pending = String::new();
    for line in text.lines() {
        let t = line.trim();
        if t.starts_with('#') || (t.is_empty() && pending.is_empty()) {
            continue;
        }
        if let Some(head) = t.strip_suffix('\\') {
            pending.push_str(head);
            pending.push(' ');
            continue;
        }
        pending.push_str(t);
        let full = std::mem::take(&mut pending);
        let (op, rest) = full.split_once(' ').unwrap_or((&full, ""));
        out.push((op.to_uppercase(), rest.trim().to_string()));
    }
    out
}

/// A JSON-array instruction's words (`["comeback", "sim"]`).
fn exec_form(rest: &str) -> Vec<String> {
    serde_json::from_str(rest).unwrap_or_else(|e| panic!("{rest}: not exec form: {e}"))
}

#[test]
fn the_dockerfile_builds_with_the_release_script_and_copies_what_exists() {
    let ins = dockerfile();
    let stages: Vec<&String> = ins
        .iter()
        .filter(|(op, _)| op == "FROM")
        .map(|(_, r)| r)
        .collect();
    assert_eq!(
        stages.len(),
        2,
        "multi-stage: build, then runtime: {stages:?}"
    );
    assert!(stages[0].ends_with("AS build"), "{}", stages[0]);
    // The build stage's only RUN is the script scripts/test runs.
    let build_runs: Vec<&String> = ins
        .iter()
        .skip_while(|(op, _)| op != "FROM")
        .skip(1)
        .take_while(|(op, _)| op != "FROM")
        .filter(|(op, _)| op == "RUN")
        .map(|(_, r)| r)
        .collect();
    assert_eq!(build_runs, vec!["scripts/build-release"]);
    let script = std::fs::read_to_string(repo("scripts/build-release")).expect("script");
    assert!(script.contains("cargo build --release --locked -p backend --bin comeback"));
    let test = std::fs::read_to_string(repo("scripts/test")).expect("scripts/test");
    assert!(
        test.lines().any(|l| l.trim() == "scripts/build-release"),
        "scripts/test runs the same build"
    );
    // Every COPY source exists in the build context; the one from the
    // build stage is where the script leaves the binary.
    let ignore = std::fs::read_to_string(repo(".dockerignore")).expect(".dockerignore");
    for (op, rest) in ins.iter().filter(|(op, _)| op == "COPY") {
        let words: Vec<&str> = rest.split_whitespace().collect();
        assert!(words.len() >= 2, "{op} {rest}");
        let sources = &words[..words.len() - 1];
        if let Some(from) = sources.first().and_then(|w| w.strip_prefix("--from=")) {
            assert_eq!(from, "build");
            assert_eq!(sources[1], "/src/target/release/comeback");
            continue;
        }
        for s in sources {
            assert!(repo(s).exists(), "COPY {s}: not in the repository");
            let top = s.trim_end_matches('/');
            assert!(
                !ignore
                    .lines()
                    .any(|l| l.trim().trim_end_matches('/') == top),
                "COPY {s} is excluded by .dockerignore"
            );
        }
    }
    for heavy in ["target/", "**/node_modules/", ".git/", "data/"] {
        assert!(
            ignore.lines().any(|l| l.trim() == heavy),
            ".dockerignore lacks {heavy}"
        );
    }
    // Non-root, the data folder on a volume, the console on every interface.
    let last = |op: &str| {
        ins.iter()
            .rev()
            .find(|(o, _)| o == op)
            .map(|(_, r)| r.clone())
            .unwrap_or_else(|| panic!("no {op}"))
    };
    let user = last("USER");
    assert!(user != "root" && user != "0", "USER {user}");
    assert_eq!(last("VOLUME"), "/var/lib/comeback");
    assert_eq!(last("EXPOSE"), "8080");
    let env = last("ENV");
    assert!(env.contains("COMEBACK_DATA_DIR=/var/lib/comeback"), "{env}");
    assert!(env.contains("COMEBACK_BIND=0.0.0.0:8080"), "{env}");
    let health = last("HEALTHCHECK");
    assert!(
        health.contains("http://127.0.0.1:8080/api/health"),
        "{health}"
    );
    let server = std::fs::read_to_string(repo("backend/src/server.rs")).expect("server.rs");
    assert!(
        server.contains(r#".route("/health""#),
        "the health route exists"
    );
}

#[test]
fn the_docker_entrypoint_default_arguments_parse() {
    let ins = dockerfile();
    let find = |op: &str| {
        ins.iter()
            .rev()
            .find(|(o, _)| o == op)
            .map(|(_, r)| exec_form(r))
            .unwrap_or_else(|| panic!("no {op}"))
    };
    let entry = find("ENTRYPOINT");
    assert_eq!(entry, vec!["comeback"]);
    let cmd = find("CMD");
    assert!(
        cmd.windows(2).any(|w| w == ["--bind", "0.0.0.0:8080"]),
        "{cmd:?}"
    );
    // `comeback <CMD> --help`: clap parses every argument before it, so an
    // unknown or malformed one fails here.
    let out = comeback().args(&cmd).arg("--help").output().expect("runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "comeback {cmd:?} --help: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // And a misspelt argument would have been caught.
    let out = comeback()
        .args(&cmd)
        .args(["--no-such-flag", "--help"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
}

/// The flags of one `--help` page whose description is missing.
fn undescribed_flags(help: &str) -> Vec<String> {
    let lines: Vec<&str> = help.lines().collect();
    let is_header = |l: &str| {
        let t = l.trim_start();
        (t.starts_with("--") || (t.starts_with('-') && t.chars().nth(2) == Some(',')))
            && l.starts_with("  ")
    };
    let mut missing = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        if !is_header(l) {
            continue;
        }
        let t = l.trim_start();
        // "  --flag <X>  description" or the description on the next line.
        let inline = t
            .split_once("  ")
            .is_some_and(|(_, d)| !d.trim().is_empty());
        let next = lines
            .get(i + 1)
            .is_some_and(|n| !n.trim().is_empty() && !is_header(n));
        if !inline && !next {
            missing.push(t.to_string());
        }
    }
    missing
}

#[test]
fn help_describes_every_flag_and_lists_the_exit_codes() {
    let pages = [
        vec!["sim"],
        vec!["run"],
        vec!["plan"],
        vec!["map", "build"],
        vec!["map", "check"],
        vec!["gps-decode"],
        vec!["doctor"],
    ];
    for page in &pages {
        let out = comeback().args(page).arg("--help").output().expect("runs");
        let help = String::from_utf8_lossy(&out.stdout);
        assert_eq!(out.status.code(), Some(0), "{page:?}");
        let missing = undescribed_flags(&help);
        assert!(
            missing.is_empty(),
            "comeback {page:?} --help: undescribed {missing:?}\n{help}"
        );
    }
    // Units and defaults where a flag has them.
    let run = String::from_utf8_lossy(
        &comeback()
            .args(["run", "--help"])
            .output()
            .expect("runs")
            .stdout,
    )
    .to_string();
    for needle in [
        "seconds",
        "[default: 7200]",
        "metres",
        "[default: data]",
        "HOST:PORT",
        "[default: 127.0.0.1:8080]",
    ] {
        assert!(run.contains(needle), "run --help lacks {needle:?}\n{run}");
    }
    let out = comeback().arg("--help").output().expect("runs");
    let top = String::from_utf8_lossy(&out.stdout);
    assert!(top.contains("Exit codes:"), "{top}");
    for code in ["  0  success", "  1  mission failure", "  2  bad input"] {
        assert!(top.contains(code), "{code:?} in\n{top}");
    }
    assert!(top.contains("doctor"), "{top}");
    // The check itself catches a bare flag.
    assert_eq!(
        undescribed_flags("Options:\n      --bare <X>\n      --ok  fine\n"),
        vec!["--bare <X>"]
    );
}

#[test]
fn version_names_the_commit() {
    let out = comeback().arg("--version").output().expect("runs");
    let v = String::from_utf8_lossy(&out.stdout).trim().to_string();
    assert_eq!(out.status.code(), Some(0));
    let commit = v
        .strip_prefix(concat!("comeback ", env!("CARGO_PKG_VERSION"), " (commit "))
        .and_then(|r| r.strip_suffix(')'))
        .unwrap_or_else(|| panic!("{v}"));
    let head = Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .current_dir(repo(""))
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    match head {
        // Built from this checkout: its commit.
        Some(h) if std::env::var_os("COMEBACK_GIT_COMMIT").is_none() => {
            assert_eq!(commit, h, "{v}")
        }
        _ => assert!(!commit.is_empty(), "{v}"),
    }
}

/// Every file under `dir` with its length and modification time.
fn listing(dir: &Path) -> Vec<(PathBuf, u64, std::time::SystemTime)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("read_dir").flatten() {
            let m = e.metadata().expect("metadata");
            if m.is_dir() {
                stack.push(e.path());
            }
            out.push((e.path(), m.len(), m.modified().expect("mtime")));
        }
    }
    out.sort();
    out
}

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).expect("mkdir");
    for e in std::fs::read_dir(from).expect("read_dir").flatten() {
        let target = to.join(e.file_name());
        if e.file_type().expect("type").is_dir() {
            copy_tree(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), &target).expect("copy");
        }
    }
}

fn set_read_only(dir: &Path, ro: bool) {
    for (p, _, _) in listing(dir)
        .into_iter()
        .chain([(dir.to_path_buf(), 0, std::time::UNIX_EPOCH)])
    {
        let mut perm = std::fs::metadata(&p).expect("metadata").permissions();
        perm.set_readonly(ro);
        std::fs::set_permissions(&p, perm).expect("chmod");
    }
}

/// The installed layout (`bin/comeback`, `share/comeback/{configs,
/// scenarios,maps}`), made read-only, run from its own folder: the
/// shipped files are found beside the binary and only the data folder is
/// written. Permissions alone would not show it when the tests run as
/// root, so the tree's listing is compared before and after too.
#[test]
fn a_read_only_tree_with_a_writable_data_dir_records_a_full_mission() {
    let dir = scratch("deploy", "read-only");
    let tree = dir.join("usr");
    std::fs::create_dir_all(tree.join("bin")).expect("bin");
    std::fs::copy(env!("CARGO_BIN_EXE_comeback"), tree.join("bin/comeback")).expect("binary");
    for part in ["configs", "scenarios", "maps"] {
        copy_tree(&repo(part), &tree.join("share/comeback").join(part));
    }
    set_read_only(&tree, true);
    let before = listing(&tree);
    let data = dir.join("data");
    let out = Command::new(tree.join("bin/comeback"))
        .args([
            "sim",
            "--headless",
            "--json",
            "--seed",
            "5",
            "--scenario",
            "scenarios/short_game.toml",
            "--config",
            "configs/stage_beacon.toml",
            "--data-dir",
            data.to_str().expect("utf8"),
        ])
        .current_dir(&tree)
        .output()
        .expect("runs");
    let stderr = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(matches!(out.status.code(), Some(0 | 1)), "{stderr}");
    let summary: serde_json::Value =
        serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("{e}: {stdout} {stderr}"));
    let id = summary["run_id"].as_str().expect("run_id");
    let run = data.join("runs").join(id);
    let log = std::fs::read_to_string(run.join("log.jsonl")).expect("the run's log");
    assert!(log.lines().count() > 10, "{log}");
    let written: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(run.join("summary.json")).expect("summary.json"),
    )
    .expect("summary json");
    assert_eq!(written["run_id"], id);
    assert_eq!(written["outcome"], summary["outcome"]);
    assert_eq!(
        listing(&tree),
        before,
        "nothing written into the read-only tree"
    );
    // A data folder that cannot be written is named before the mission.
    set_read_only(&tree, false);
    let blocked = dir.join("blocked");
    std::fs::write(&blocked, "a file, not a folder").expect("file");
    let out = Command::new(tree.join("bin/comeback"))
        .args([
            "sim",
            "--headless",
            "--data-dir",
            blocked.to_str().expect("utf8"),
        ])
        .current_dir(&tree)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("blocked"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}
