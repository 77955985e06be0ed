//! A sweep handed to Slurm as a job array (issue 17): submitted with `--slurm --submit`, one
//! shard per task, merged by the dependent merge job, and the merged table identical to the
//! same sweep run locally. Needs a Slurm cluster this user can submit to (`.ci/slurm-up`
//! starts a one-node one as root); without one the test says it was skipped, but under CI
//! (env CI set) it fails.

mod common;

use common::{test_dir, thesis_scenario, SHOAL};
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// Why this machine cannot run Slurm jobs, if it cannot.
fn no_slurm() -> Option<String> {
    match Command::new("sinfo").args(["-h", "-o", "%T"]).output() {
        Err(e) => Some(format!("sinfo: {e}")),
        Ok(o) if !o.status.success() => Some(format!(
            "sinfo: {}",
            String::from_utf8_lossy(&o.stderr).trim()
        )),
        Ok(o) => {
            let states = String::from_utf8_lossy(&o.stdout);
            let usable = states.lines().any(|s| {
                ["idle", "mixed", "allocated"]
                    .iter()
                    .any(|u| s.starts_with(u))
            });
            (!usable).then(|| format!("no usable Slurm node (sinfo: {:?})", states.trim()))
        }
    }
}

const GRID: [&str; 12] = [
    "--kc",
    "0.2,0.4",
    "--loss",
    "0,0.2",
    "--delay",
    "0,2",
    "--seeds",
    "2",
    "--set",
    "sim.duration_s=120",
    "--max-coord-error",
    "100",
];

fn sweep(extra: &[&str], out: &Path) -> std::process::Output {
    let o = Command::new(SHOAL)
        .arg("sweep")
        .arg(thesis_scenario("fig4-ring-5-lines"))
        .args(GRID)
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

/// Whether any of the jobs is still pending or running.
fn queued(ids: &[String]) -> bool {
    let o = Command::new("squeue")
        .args(["-h", "-o", "%i", "-j", &ids.join(",")])
        .output()
        .unwrap();
    // A finished job is no longer listed (or, once purged, unknown: an error).
    o.status.success() && !String::from_utf8_lossy(&o.stdout).trim().is_empty()
}

#[test]
fn a_sharded_sweep_runs_as_a_slurm_array_and_merges_to_the_local_table() {
    if let Some(why) = no_slurm() {
        if std::env::var_os("CI").is_some() {
            panic!("CI needs Slurm for this test (.ci/run starts it with .ci/slurm-up): {why}");
        }
        eprintln!("skipped: {why} (a one-node cluster: sudo .ci/slurm-up)");
        return;
    }
    let d = test_dir("slurm");
    let local = d.join("local");
    sweep(&[], &local);
    let cluster = d.join("cluster");
    let o = sweep(&["--slurm", "--submit", "--shards", "3"], &cluster);
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let id = |what: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(what))
            .unwrap_or_else(|| panic!("no {what:?} in {text}"))
            .trim()
            .to_string()
    };
    let ids = [id("array job "), id("merge job ")];
    let t0 = Instant::now();
    while queued(&ids) {
        assert!(
            t0.elapsed() < Duration::from_secs(300),
            "jobs {ids:?} still queued after 300 s"
        );
        std::thread::sleep(Duration::from_millis(500));
    }
    let logs = || {
        let mut s = String::new();
        for e in std::fs::read_dir(cluster.join("logs")).unwrap() {
            let p = e.unwrap().path();
            s += &format!(
                "--- {}\n{}",
                p.display(),
                std::fs::read_to_string(&p).unwrap_or_default()
            );
        }
        s
    };
    let merged = cluster.join("merged");
    assert!(
        merged.join("sweep.csv").is_file(),
        "no merged table:\n{}",
        logs()
    );
    for k in 0..3 {
        assert!(
            cluster.join(format!("shard-{k}/sweep.json")).is_file(),
            "{}",
            logs()
        );
    }
    for f in ["sweep.csv", "sweep.md", "broadcasts-vs-error.svg"] {
        assert_eq!(
            std::fs::read_to_string(local.join(f)).unwrap(),
            std::fs::read_to_string(merged.join(f)).unwrap(),
            "{f}: the Slurm sweep = the local one"
        );
    }
}
