//! The channel's outcomes do not depend on the synchronisation window: every shipped scenario,
//! run in-process with one-tick windows and with the default lookahead, gives the same
//! packets.csv, traces and summary.json byte for byte (the window count aside).

mod common;

use common::{unique_out, SHOAL};
use std::path::{Path, PathBuf};
use std::process::Command;

fn scenarios(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            scenarios(&p, out);
        } else if p.extension().is_some_and(|x| x == "toml") {
            out.push(p);
        }
    }
}

fn run(scenario: &Path, extra: &[&str]) -> PathBuf {
    let out = unique_out("exact");
    let o = Command::new(SHOAL)
        .arg("run")
        .arg(scenario)
        .args(["--in-process", "--quiet", "--no-plots", "--out"])
        .arg(&out)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}: {}",
        scenario.display(),
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

/// The differences between the two runs of `scenario`, by file.
fn compare(scenario: &Path) -> Vec<String> {
    let a = run(scenario, &[]);
    let b = run(scenario, &["--set", "sim.max_sync_window_ticks=1"]);
    let mut diffs = Vec::new();
    let mut files: Vec<String> = std::fs::read_dir(&a)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|f| f == "packets.csv" || (f.starts_with("trace-") && f.ends_with(".csv")))
        .collect();
    files.sort();
    assert!(files.iter().any(|f| f == "packets.csv"));
    for f in &files {
        if std::fs::read(a.join(f)).unwrap() != std::fs::read(b.join(f)).ok().unwrap_or_default() {
            diffs.push(format!("{}: {f}", scenario.display()));
        }
    }
    let summary = |d: &Path| -> serde_json::Value {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap())
                .unwrap();
        v.as_object_mut().unwrap().remove("sync_windows");
        v
    };
    if summary(&a) != summary(&b) {
        diffs.push(format!("{}: summary.json", scenario.display()));
    }
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
    diffs
}

#[test]
fn every_scenario_gives_the_same_outputs_for_any_window() {
    let mut all = Vec::new();
    scenarios(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios"),
        &mut all,
    );
    all.sort();
    assert!(all.len() > 20, "the shipped scenarios");
    // Two threads, each taking every other scenario.
    let diffs: Vec<String> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..2)
            .map(|k| {
                let mine: Vec<&PathBuf> = all.iter().skip(k).step_by(2).collect();
                s.spawn(move || {
                    mine.into_iter()
                        .flat_map(|p| compare(p))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    assert!(
        diffs.is_empty(),
        "outputs depend on the window:\n{}",
        diffs.join("\n")
    );
}
