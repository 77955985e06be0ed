//! The fleets of a sweep, several at once, each a `shoal run` of its own into
//! `runs/pPOINT/sSEED`. A lean fleet (the default) keeps only what the sweep's table needs and
//! what says how it was made (summary.json, scenario.resolved.toml, processes.json); a kept
//! one keeps its whole run folder (traces, figures, replay).

use super::grid::Point;
use super::spec::{Fleet, Spec, DONE};
use std::path::Path;
use std::process::Command;
use std::sync::Mutex;

/// What a lean fleet keeps of its run folder.
const LEAN_FILES: [&str; 3] = ["summary.json", "scenario.resolved.toml", "processes.json"];

fn progress_bar(len: usize) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} fleets  {elapsed_precise} elapsed, ETA {eta_precise}  {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

/// How the fleets are executed (never what they compute).
pub(super) struct Exec {
    pub(super) jobs: usize,
    pub(super) in_process: bool,
    /// Pass `--allow-large` to every fleet's run.
    pub(super) allow_large: bool,
    /// SIGINT, SIGTERM, SIGHUP: no fleet starts after one, and the running ones are stopped.
    pub(super) signals: crate::signals::Signals,
}

/// Whether a fleet finished in an earlier attempt (its folder has `done.json`).
pub(super) fn is_done(out: &Path, f: Fleet) -> bool {
    f.dir(out).join(DONE).is_file()
}

/// Run `fleets`, `jobs` at once; `full(f)` says which keep their whole folder. The first
/// failure stops the sweep (fleets already started finish); fleets that finished stay done,
/// so a rerun with `--resume` runs only the rest. A signal stops it too: the running fleets
/// are sent SIGTERM and end with their partial outputs, not marked done (the caller then
/// looks at `exec.signals`).
pub(super) fn run_fleets(
    spec: &Spec,
    points: &[Point],
    fleets: &[Fleet],
    full: &(dyn Fn(Fleet) -> bool + Sync),
    exec: &Exec,
    out: &Path,
) -> Result<(), String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let bar = progress_bar(fleets.len());
    let next = Mutex::new(0usize);
    let failure: Mutex<Option<String>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..exec.jobs.min(fleets.len()) {
            scope.spawn(|| loop {
                let k = {
                    let mut n = next.lock().unwrap();
                    if *n >= fleets.len()
                        || failure.lock().unwrap().is_some()
                        || exec.signals.received().is_some()
                    {
                        return;
                    }
                    *n += 1;
                    *n - 1
                };
                let f = fleets[k];
                if let Err(e) = run_fleet(spec, &exe, &points[f.point], f, full(f), exec, out) {
                    *failure.lock().unwrap() = Some(e);
                }
                bar.inc(1);
            });
        }
    });
    bar.finish_and_clear();
    match failure.into_inner().unwrap() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// One fleet: `shoal run` of the point with this seed into its folder (emptied first), pruned
/// to the lean files unless `full`, then marked done.
fn run_fleet(
    spec: &Spec,
    exe: &Path,
    point: &Point,
    f: Fleet,
    full: bool,
    exec: &Exec,
    out: &Path,
) -> Result<(), String> {
    let dir = f.dir(out);
    if dir.exists() {
        std::fs::remove_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let mut cmd = Command::new(exe);
    cmd.arg("run")
        .arg(&spec.scenario)
        .arg("--out")
        .arg(&dir)
        .arg("-q")
        .arg("--seed")
        .arg(f.seed.to_string());
    for s in &spec.set {
        cmd.arg("--set").arg(s);
    }
    for (key, v) in &point.settings {
        cmd.arg("--set").arg(format!("{key}={v}"));
    }
    if exec.in_process {
        cmd.arg("--in-process");
    }
    if exec.allow_large {
        cmd.arg("--allow-large");
    }
    if !full {
        cmd.arg("--no-plots");
    }
    let failed = |why: String| {
        format!(
            "fleet {} seed {} failed: {why} (see {})",
            super::spec::point_name(point),
            f.seed,
            dir.display()
        )
    };
    let mut child = cmd.spawn().map_err(|e| failed(e.to_string()))?;
    let mut stopped = false;
    let status = loop {
        if let Some(s) = child.try_wait().map_err(|e| failed(e.to_string()))? {
            break s;
        }
        if !stopped && exec.signals.received().is_some() {
            // The fleet's launcher stops its fleet and writes what it has; it is not done.
            // SAFETY: signalling our own child, not yet reaped.
            unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
            stopped = true;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    // Only a fleet this thread stopped is "stopped": one that had ended well just before the
    // signal is done, and is kept as such.
    if let (true, Some(code)) = (stopped, exec.signals.received()) {
        return Err(failed(format!("stopped by {}", crate::signals::name(code))));
    }
    if !status.success() {
        return Err(failed(status.to_string()));
    }
    std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .ok_or_else(|| failed("no readable summary.json".into()))?;
    if !full {
        prune(&dir).map_err(failed)?;
    }
    let settings: serde_json::Map<String, serde_json::Value> = point
        .settings
        .iter()
        .map(|(k, v)| (k.clone(), serde_json::Value::from(v.clone())))
        .collect();
    let done =
        serde_json::json!({ "point": f.point, "seed": f.seed, "settings": settings, "full": full });
    std::fs::write(dir.join(DONE), format!("{done:#}\n")).map_err(|e| failed(e.to_string()))
}

/// Remove everything but the lean files from a fleet's folder.
fn prune(dir: &Path) -> Result<(), String> {
    for e in std::fs::read_dir(dir).map_err(|e| e.to_string())? {
        let p = e.map_err(|e| e.to_string())?.path();
        let keep = p
            .file_name()
            .and_then(|n| n.to_str())
            .is_some_and(|n| LEAN_FILES.contains(&n));
        if keep {
            continue;
        }
        let gone = if p.is_dir() {
            std::fs::remove_dir_all(&p)
        } else {
            std::fs::remove_file(&p)
        };
        gone.map_err(|e| format!("{}: {e}", p.display()))?;
    }
    Ok(())
}
