//! The channel's outcomes do not depend on the synchronisation window: every shipped scenario,
//! run in-process with one-tick windows and with the default lookahead, gives the same
//! packets.csv, traces and summary.json byte for byte (the window count and the resolved
//! scenario's hash aside).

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
    compare_with(scenario, &[])
}

/// As [`compare`], both runs with the overrides `sets` (KEY=VALUE).
fn compare_with(scenario: &Path, sets: &[&str]) -> Vec<String> {
    let mut extra: Vec<&str> = sets.iter().flat_map(|s| ["--set", s]).collect();
    let a = run(scenario, &extra);
    extra.extend(["--set", "sim.max_sync_window_ticks=1"]);
    let b = run(scenario, &extra);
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
            diffs.push(format!("{} {sets:?}: {f}", scenario.display()));
        }
    }
    let summary = |d: &Path| -> serde_json::Value {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap())
                .unwrap();
        // The window count, and the resolved scenario's hash (its window cap differs).
        v.as_object_mut().unwrap().remove("sync_windows");
        v.as_object_mut().unwrap().remove("provenance");
        v
    };
    if summary(&a) != summary(&b) {
        diffs.push(format!("{} {sets:?}: summary.json", scenario.display()));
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

/// The shipped scenarios use ALOHA, FIFO queues and no modulation, and half of them the ideal
/// option (one-tick windows anyway with continuous broadcasts): the channel's other parts are
/// checked here, on the
/// event-triggered ring and the chapter-6 mission known through the channel.
#[test]
fn every_mac_queue_policy_and_physical_layer_gives_the_same_outputs_for_any_window() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/thesis");
    let ring = dir.join("fig4-ring-5-lines.toml");
    let cmpf = dir.join("fig6-05-cmpf-medusa.toml");
    let outage = unique_out("exact-outage");
    std::fs::create_dir_all(&outage).unwrap();
    let with_outage = outage.join("ring-outage.toml");
    std::fs::write(
        &with_outage,
        std::fs::read_to_string(&ring).unwrap()
            + "\n[[channel.outage]]\nnode = \"v2\"\nfrom_s = 100.0\nto_s = 160.5\n[[channel.outage]]\nlink = [\"v3\", \"v4\"]\nfrom_s = 50.0\nto_s = 300.0\n",
    )
    .unwrap();
    let cases: Vec<(&Path, Vec<&str>)> = vec![
        (
            &ring,
            vec!["channel.mac={ type = \"csma\", backoff_s = 0.7 }"],
        ),
        (
            &ring,
            vec!["channel.mac={ type = \"tdma\", slot_s = 1.0, guard_s = 0.1, order = [\"v3\"] }"],
        ),
        (
            &ring,
            vec![
                "channel.queue_policy=\"newest\"",
                "channel.jitter_s=0.5",
                "channel.extra_delay_s=1.0",
            ],
        ),
        (&ring, vec!["channel.modem=\"nanomodem\""]),
        (
            &ring,
            vec![
                "channel.loss=0.2",
                "channel.burst={ p_good_to_bad = 0.1, p_bad_to_good = 0.3 }",
            ],
        ),
        (&with_outage, vec![]),
        (
            &cmpf,
            vec![
                "tracking.ideal=false",
                "channel.collisions=true",
                "sim.duration_s=200",
            ],
        ),
    ];
    let diffs: Vec<String> = std::thread::scope(|s| {
        let handles: Vec<_> = cases
            .iter()
            .map(|(p, sets)| s.spawn(move || compare_with(p, sets)))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap())
            .collect()
    });
    let _ = std::fs::remove_dir_all(&outage);
    assert!(
        diffs.is_empty(),
        "outputs depend on the window:\n{}",
        diffs.join("\n")
    );
}
