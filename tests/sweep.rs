//! Sweeps: shards and their merge (the same table as on one machine), a failed shard resumed,
//! lean fleet folders and what `--keep` keeps, the table's columns, and the figure's curves.

mod common;

use common::{test_dir, thesis_scenario, SHOAL};
use std::path::Path;
use std::process::{Command, Output};

/// A small grid of the five-vehicle ring (event-triggered): 2 k_c x 2 loss levels x 2 seeds,
/// missions of 120 s.
const GRID: [&str; 10] = [
    "--kc",
    "0.2,0.4",
    "--loss",
    "0,0.2",
    "--seeds",
    "2",
    "--set",
    "sim.duration_s=120",
    "--max-coord-error",
    "100",
];

fn sweep(extra: &[&str], out: &Path) -> Output {
    Command::new(SHOAL)
        .arg("sweep")
        .arg(thesis_scenario("fig4-ring-5-lines"))
        .args(GRID)
        .args(["--in-process", "--jobs", "2"])
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

fn ok(o: &Output) {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

fn merge(dirs: &[&Path], out: &Path) -> Output {
    Command::new(SHOAL)
        .args(["sweep", "merge"])
        .args(dirs)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

fn read(dir: &Path, file: &str) -> String {
    std::fs::read_to_string(dir.join(file)).unwrap()
}

#[test]
fn shards_merge_into_the_local_table_and_a_failed_shard_resumes() {
    let d = test_dir("sweep-shards");
    let local = d.join("local");
    ok(&sweep(&[], &local));
    let shards: Vec<_> = (0..3).map(|k| d.join(format!("shard-{k}"))).collect();
    for (k, dir) in shards.iter().enumerate() {
        ok(&sweep(&["--shard", &format!("{k}/3")], dir));
    }
    // 8 fleets dealt round-robin: 3, 3, 2 (points 0..3 with seeds 1 and 2).
    let fleets = |dir: &Path| {
        let mut n = 0;
        for p in std::fs::read_dir(dir.join("runs")).unwrap() {
            n += std::fs::read_dir(p.unwrap().path()).unwrap().count();
        }
        n
    };
    assert_eq!(
        shards.iter().map(|s| fleets(s)).collect::<Vec<_>>(),
        vec![3, 3, 2]
    );
    // Shard 1 "failed" on one fleet (point 2 = k_c 0.4, loss 0; seed 1): its folder is gone.
    std::fs::remove_dir_all(shards[1].join("runs/p0002/s1")).unwrap();
    let refs: Vec<&Path> = shards.iter().map(|s| s.as_path()).collect();
    let m = merge(&refs, &d.join("merged"));
    assert_eq!(m.status.code(), Some(1));
    let err = String::from_utf8_lossy(&m.stderr);
    assert!(
        err.contains(
            "point 2 (coordination.policy.k_c=0.4, channel.loss=0, channel.extra_delay_s=0) seed 1, shard 1/3"
        ),
        "the missing fleet is named: {err}"
    );
    assert_eq!(err.matches("  point ").count(), 1, "{err}");
    // Rerun shard 1 alone: only its unfinished fleet runs.
    let again = sweep(&["--shard", "1/3", "--resume"], &shards[1]);
    ok(&again);
    assert!(String::from_utf8_lossy(&again.stderr).contains("resuming: 2 of 3 fleets already done"));
    // Resuming into another shard's folder is refused.
    let wrong = sweep(&["--shard", "2/3", "--resume"], &shards[1]);
    assert_eq!(wrong.status.code(), Some(2));
    let merged = d.join("merged");
    ok(&merge(&refs, &merged));
    for f in ["sweep.csv", "sweep.md", "broadcasts-vs-error.svg"] {
        assert_eq!(read(&local, f), read(&merged, f), "{f}: merged = local");
    }
    // Every row's run_folder holds its fleets.
    let csv = read(&merged, "sweep.csv");
    for line in csv.lines().skip(1) {
        let folder = line.rsplit(',').next().unwrap();
        for s in [1, 2] {
            assert!(merged
                .join(folder)
                .join(format!("s{s}/summary.json"))
                .is_file());
        }
    }
}

#[test]
fn the_table_counts_broadcasts_per_kind_and_per_vehicle_by_name() {
    let d = test_dir("sweep-columns");
    let out = d.join("s");
    ok(&sweep(&[], &out));
    let csv = read(&out, "sweep.csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no column {name}: {header:?}"))
    };
    let vehicles: Vec<String> = (1..=5).map(|i| format!("v{i}")).collect();
    for kind in ["state", "tracking", "exosystem", "fault"] {
        col(&format!("{kind}_broadcasts_mean"));
    }
    assert_eq!(*header.last().unwrap(), "run_folder");
    for (i, line) in lines.enumerate() {
        let c: Vec<&str> = line.split(',').collect();
        assert_eq!(c.len(), header.len());
        let f = |name: &str| c[col(name)].parse::<f64>().unwrap();
        let per_vehicle: f64 = vehicles
            .iter()
            .map(|v| f(&format!("coordination_broadcasts_mean.{v}")))
            .sum();
        assert!((per_vehicle - f("coordination_broadcasts_mean")).abs() < 1e-9);
        // The ring broadcasts only coordination messages (State is off): every packet is one.
        assert!(f("coordination_broadcasts_mean") > 0.0);
        assert_eq!(f("packets_mean"), f("coordination_broadcasts_mean"));
        assert_eq!(f("state_broadcasts_mean"), 0.0);
        assert_eq!(c[col("run_folder")], format!("runs/p{i:04}"));
        // Floats are written as floats (pandas keeps the column's type).
        for name in ["state_broadcasts_mean", "dropped_mean", "zeta_bound_mean"] {
            assert!(c[col(name)].contains('.'), "{name}: {}", c[col(name)]);
        }
    }
}

/// Size of a folder and everything in it, bytes.
fn du(p: &Path) -> u64 {
    if p.is_dir() {
        std::fs::read_dir(p)
            .unwrap()
            .map(|e| du(&e.unwrap().path()))
            .sum()
    } else {
        std::fs::metadata(p).unwrap().len()
    }
}

fn files(p: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(p)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn fleets_are_lean_unless_kept_and_keeping_changes_no_number() {
    let d = test_dir("sweep-keep");
    let lean = d.join("lean");
    ok(&sweep(&[], &lean));
    assert_eq!(
        files(&lean.join("runs/p0000/s1")),
        [
            "done.json",
            "processes.json",
            "scenario.resolved.toml",
            "summary.json"
        ]
    );
    // Issue 17's target: at most 10 MB per 100 fleets.
    let per_fleet = du(&lean.join("runs")) / 8;
    assert!(per_fleet < 100_000, "{per_fleet} bytes per fleet");
    // --keep 1: point 1's fleets keep traces, figures and the replay.
    let kept = d.join("kept");
    ok(&sweep(&["--keep", "1"], &kept));
    let full = files(&kept.join("runs/p0001/s2"));
    for f in [
        "trace-v1.csv",
        "replay.html",
        "fig-coordination.svg",
        "summary.json",
    ] {
        assert!(full.iter().any(|x| x == f), "{f} in {full:?}");
    }
    assert!(!files(&kept.join("runs/p0000/s1"))
        .iter()
        .any(|x| x.starts_with("trace")));
    // --keep best: the points the choice names are re-run in full (one per loss level here).
    let best = d.join("best");
    ok(&sweep(&["--keep", "best"], &best));
    let md = read(&best, "sweep.md");
    let mut full_points = 0;
    for p in 0..4 {
        let has_trace = files(&best.join(format!("runs/p{p:04}/s1")))
            .iter()
            .any(|x| x == "trace-v1.csv");
        if has_trace {
            full_points += 1;
            assert!(md.contains(&format!("runs/p{p:04})")), "{md}");
        }
    }
    assert_eq!(full_points, 2, "{md}");
    for dir in [&kept, &best] {
        assert_eq!(read(&lean, "sweep.csv"), read(dir, "sweep.csv"));
        assert_eq!(read(&lean, "sweep.md"), read(dir, "sweep.md"));
    }
    // --keep best without a rule to choose by is refused before anything runs.
    let o = Command::new(SHOAL)
        .arg("sweep")
        .arg(thesis_scenario("fig4-ring-5-lines"))
        .args(["--keep", "best", "--out"])
        .arg(d.join("refused"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn the_sweep_figure_draws_one_curve_per_delay_level_with_seed_ranges() {
    let d = test_dir("sweep-figure");
    let out = d.join("s");
    let o = Command::new(SHOAL)
        .arg("sweep")
        .arg(thesis_scenario("fig4-ring-5-lines"))
        .args(["--kc", "0.2,0.3,0.4", "--loss", "0.2", "--delay", "0,3"])
        .args([
            "--seeds",
            "2",
            "--set",
            "sim.duration_s=120",
            "--in-process",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    ok(&o);
    let svg = read(&out, "broadcasts-vs-error.svg");
    // One curve per delay level (loss is fixed: it names no curve), three k_c points each.
    let curves: Vec<&str> = svg.split("<g class=\"curve\"").skip(1).collect();
    assert_eq!(curves.len(), 2, "{svg}");
    for (curve, name) in curves.iter().zip(["delay=0", "delay=3"]) {
        assert!(
            curve.starts_with(&format!(" data-name=\"{name}\"")),
            "{curve}"
        );
        let body = curve.split("</g>").next().unwrap();
        assert_eq!(body.matches("<circle").count(), 3);
        assert_eq!(body.matches("<polyline").count(), 1);
    }
    // A legend entry per curve, a title, and min-max bars where seeds differ (loss 0.2).
    assert!(svg.contains(">delay=0</text>") && svg.contains(">delay=3</text>"));
    assert!(svg.contains("Broadcasts against the coordination-error bound"));
    assert!(svg.contains("class=\"range\""), "{svg}");
}

#[test]
fn the_slurm_scripts_run_by_hand_give_the_local_table() {
    // What Slurm would do, without Slurm: each array task is the script with its
    // SLURM_ARRAY_TASK_ID; the merge job is the merge script.
    let d = test_dir("sweep-slurm-scripts");
    let local = d.join("local");
    ok(&sweep(&[], &local));
    let cluster = d.join("cluster");
    let o = sweep(
        &[
            "--slurm",
            "--shards",
            "3",
            "--partition",
            "debug",
            "--time",
            "00:10:00",
        ],
        &cluster,
    );
    ok(&o);
    assert!(String::from_utf8_lossy(&o.stdout).contains("sbatch --dependency=afterany:$jid"));
    let array = read(&cluster, "sweep.sbatch");
    for line in [
        "#SBATCH --array=0-2",
        "#SBATCH --partition=debug",
        "#SBATCH --time=00:10:00",
        "#SBATCH --cpus-per-task=1",
    ] {
        assert!(array.lines().any(|l| l == line), "{line} in\n{array}");
    }
    assert!(
        !cluster.join("runs").exists(),
        "--slurm runs no fleet itself"
    );
    for k in 0..3 {
        let t = Command::new("bash")
            .arg(cluster.join("sweep.sbatch"))
            .env("SLURM_ARRAY_TASK_ID", k.to_string())
            .env("SLURM_CPUS_PER_TASK", "2")
            .output()
            .unwrap();
        ok(&t);
    }
    ok(&Command::new("bash")
        .arg(cluster.join("merge.sbatch"))
        .output()
        .unwrap());
    for f in ["sweep.csv", "sweep.md", "broadcasts-vs-error.svg"] {
        assert_eq!(read(&local, f), read(&cluster.join("merged"), f), "{f}");
    }
}
