//! The fuzz corpora replayed on stable Rust, so every machine runs them:
//! each target's seeds in `fuzz/corpus/<target>/` and the inputs a fuzzer
//! once crashed on in `fuzz/regressions/<target>/`, through the same
//! functions the fuzz targets call (`backend::untrusted`). A seed named
//! `ok-*` must be accepted and one named `bad-*` refused, so a parser that
//! starts refusing good input or taking bad input fails here too; any
//! other file (a fuzzer's find) must simply not panic.

use backend::untrusted::{Verdict, TARGETS};
use std::path::{Path, PathBuf};

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz")
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(Result::ok).map(|e| e.path()).collect())
        .unwrap_or_default();
    out.retain(|p| p.is_file() && p.file_name().is_some_and(|n| n != "README.md"));
    out.sort();
    out
}

#[test]
fn every_seed_and_regression_gets_the_verdict_its_name_says() {
    let mut failures = Vec::new();
    for (target, run) in TARGETS {
        let seeds = files(&fuzz_dir().join("corpus").join(target));
        let named = |prefix: &str| {
            seeds
                .iter()
                .filter(|p| {
                    p.file_name()
                        .is_some_and(|n| n.to_string_lossy().starts_with(prefix))
                })
                .count()
        };
        assert!(
            named("ok-") > 0 && named("bad-") > 0,
            "{target}: the corpus needs at least one ok- and one bad- seed"
        );
        let regressions = files(&fuzz_dir().join("regressions").join(target));
        for path in seeds.iter().chain(&regressions) {
            let bytes = std::fs::read(path).expect("read a corpus file");
            let verdict = run(&bytes);
            let name = path.file_name().expect("a file").to_string_lossy();
            let wrong = (name.starts_with("ok-") && !verdict.is_accepted())
                || (name.starts_with("bad-") && verdict.is_accepted());
            if wrong {
                failures.push(format!("{}: {verdict:?}", path.display()));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn every_target_has_a_fuzz_target_and_a_corpus() {
    for (target, _) in TARGETS {
        let source = fuzz_dir().join("fuzz_targets").join(format!("{target}.rs"));
        let text = std::fs::read_to_string(&source)
            .unwrap_or_else(|e| panic!("{}: {e}", source.display()));
        assert!(
            text.contains(&format!("untrusted::{target}(")),
            "{} does not call untrusted::{target}",
            source.display()
        );
        let manifest = std::fs::read_to_string(fuzz_dir().join("Cargo.toml")).expect("manifest");
        assert!(
            manifest.contains(&format!("name = \"{target}\"")),
            "fuzz/Cargo.toml has no [[bin]] {target}"
        );
    }
}

#[test]
fn refusals_say_what_is_wrong() {
    let cases: [(&str, &[u8], &str); 4] = [
        ("calibration_body", br#"{"vision":{}}"#, "vision"),
        (
            "ws_message",
            br#"{"type":"subscribe","logs":{"level":"loud"}}"#,
            "logs.level",
        ),
        ("import_file", b"\xff", "UTF-8"),
        ("map_file", b"{}", "fuzz.json"),
    ];
    for (target, input, needle) in cases {
        let (_, run) = TARGETS.iter().find(|(t, _)| *t == target).expect("target");
        match run(input) {
            Verdict::Refused(why) => assert!(why.contains(needle), "{target}: {why}"),
            Verdict::Accepted => panic!("{target} accepted {input:?}"),
        }
    }
}
