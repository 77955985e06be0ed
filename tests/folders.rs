//! Run folders: unique default names, one writer per folder, nothing left from an earlier run.

mod common;

use common::{unique_out, SHOAL};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name)
}

/// A short two-lines mission.
fn short_run(out: Option<&Path>, cwd: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(SHOAL);
    c.current_dir(cwd)
        .arg("run")
        .arg(shipped("two-lines.toml"))
        .args(["-q", "--in-process", "--no-plots", "--duration", "20"])
        .args(extra);
    if let Some(o) = out {
        c.arg("--out").arg(o);
    }
    c
}

#[test]
fn five_runs_started_at_once_land_in_five_folders() {
    let cwd = unique_out("folders-five");
    std::fs::create_dir_all(&cwd).unwrap();
    let children: Vec<_> = (0..5)
        .map(|_| {
            short_run(None, &cwd, &[])
                .stdout(Stdio::null())
                .spawn()
                .unwrap()
        })
        .collect();
    for mut c in children {
        assert!(c.wait().unwrap().success());
    }
    let runs: Vec<_> = std::fs::read_dir(cwd.join("runs")).unwrap().collect();
    assert_eq!(runs.len(), 5, "one folder per run");
    for r in runs {
        let r = r.unwrap().path();
        assert!(r.join("summary.json").exists(), "{}", r.display());
        assert!(
            !r.join(".shoal.lock").exists(),
            "the lock goes when the run ends"
        );
    }
    std::fs::remove_dir_all(&cwd).unwrap();
}

#[test]
fn a_second_run_on_a_folder_in_use_is_refused() {
    let out = unique_out("folders-busy");
    let cwd = std::env::temp_dir();
    // The first run is paced so that it is still writing when the second one starts.
    let mut first = short_run(Some(&out), &cwd, &["--realtime=10"])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let lock = out.join(".shoal.lock");
    let t0 = std::time::Instant::now();
    while !lock.exists() && t0.elapsed() < std::time::Duration::from_secs(20) {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let second = short_run(Some(&out), &cwd, &["--force"]).output().unwrap();
    assert_eq!(second.status.code(), Some(2));
    let err = String::from_utf8_lossy(&second.stderr);
    assert!(
        err.contains(&format!("in use by another shoal run (pid {})", first.id())),
        "{err}"
    );
    assert!(
        first.wait().unwrap().success(),
        "the first run is not disturbed"
    );
    let s = common::read_summary(&out);
    assert_eq!(s["completed"], true);
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn leftovers_of_an_earlier_run_are_refused_or_forced_away() {
    let out = unique_out("folders-left");
    let cwd = std::env::temp_dir();
    // An earlier run's folder, with a figure that this run would not draw again.
    let o = short_run(Some(&out), &cwd, &[]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::remove_file(out.join("summary.json")).unwrap();
    std::fs::write(out.join("fig-coordination.svg"), "<svg/>").unwrap();
    let o = short_run(Some(&out), &cwd, &[]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force to empty it first"));
    assert!(!out.join("summary.json").exists(), "nothing was started");
    let o = short_run(Some(&out), &cwd, &["--force"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        !out.join("fig-coordination.svg").exists(),
        "the stale figure is gone"
    );
    assert!(out.join("summary.json").exists());
    // A file is no folder.
    let o = short_run(Some(&out.join("summary.json")), &cwd, &[])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    std::fs::remove_dir_all(&out).unwrap();
}

/// Issue 24, item 1: `--force` empties only what shoal made, and a scenario's name cannot
/// point a run or a sweep outside its parent folder.
#[test]
fn force_never_empties_a_folder_shoal_did_not_make() {
    let root = unique_out("folders-victim");
    let victim = root.join("victim");
    std::fs::create_dir_all(victim.join("notes")).unwrap();
    std::fs::write(victim.join("thesis.tex"), "years of work").unwrap();
    let o = short_run(Some(&victim), &root, &["--force"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("--force empties only a folder shoal made"),
        "{e}"
    );
    assert_eq!(
        std::fs::read_to_string(victim.join("thesis.tex")).unwrap(),
        "years of work"
    );
    assert!(victim.join("notes").is_dir());
    // The crafted name of the report: `runs/../victim` for the sweep's default folder.
    let cwd = root.join("work");
    std::fs::create_dir_all(&cwd).unwrap();
    let crafted = cwd.join("crafted.toml");
    let text = std::fs::read_to_string(shipped("thesis/fig4-05-parallel-lines.toml")).unwrap();
    let first = text.lines().find(|l| l.starts_with("name")).unwrap();
    std::fs::write(&crafted, text.replacen(first, "name = \"../../victim\"", 1)).unwrap();
    for cmd in [
        &["sweep", "--kc", "0.2", "--seeds", "1", "--force"][..],
        &["run", "--force"],
    ] {
        let o = Command::new(SHOAL)
            .current_dir(&cwd)
            .arg(cmd[0])
            .arg(&crafted)
            .args(&cmd[1..])
            .arg("--in-process")
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{cmd:?}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            e.contains("crafted.toml:") && e.contains("a scenario name is"),
            "{e}"
        );
    }
    assert_eq!(
        std::fs::read_to_string(victim.join("thesis.tex")).unwrap(),
        "years of work"
    );
    assert!(!cwd.join("runs").exists(), "nothing was made");
    std::fs::remove_dir_all(&root).unwrap();
}

#[test]
fn a_sweep_owns_its_folder() {
    let out = unique_out("folders-sweep");
    let sweep = |extra: &[&str]| {
        Command::new(SHOAL)
            .arg("sweep")
            .arg(shipped("thesis/fig4-05-parallel-lines.toml"))
            .args(["--kc", "0.2", "--seeds", "1", "--in-process"])
            .args(["--vary", "sim.duration_s=20"])
            // --kc is the event policy's threshold; this scenario's policy is continuous.
            .args(["--vary", "coordination.policy.type=event"])
            .arg("--out")
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    let o = sweep(&[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let again = sweep(&[]);
    assert_eq!(
        again.status.code(),
        Some(2),
        "a re-run does not mix with the old one"
    );
    let forced = sweep(&["--force"]);
    assert!(
        forced.status.success(),
        "{}",
        String::from_utf8_lossy(&forced.stderr)
    );
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_run_says_what_made_it() {
    let out = unique_out("folders-provenance");
    let o = short_run(Some(&out), &std::env::temp_dir(), &["--seed", "3"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = common::read_summary(&out);
    assert_eq!(s["provenance"]["shoal_version"], env!("CARGO_PKG_VERSION"));
    let hash = s["provenance"]["scenario_resolved_fnv1a64"]
        .as_str()
        .unwrap();
    assert_eq!(hash.len(), 16);
    let p: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("processes.json")).unwrap())
            .unwrap();
    assert_eq!(p["provenance"]["scenario_resolved_fnv1a64"], hash);
    let cmd: Vec<&str> = p["provenance"]["command_line"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap())
        .collect();
    assert!(cmd.windows(2).any(|w| w == ["--seed", "3"]), "{cmd:?}");
    assert!(!p["provenance"]["git_commit"].as_str().unwrap().is_empty());
    std::fs::remove_dir_all(&out).unwrap();
}
