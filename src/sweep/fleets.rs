//! The fleets of a sweep, several at once, each a `shoal run` of its own.

use super::args::SweepArgs;
use super::grid::Point;
use super::table::{figures, Figures};
use serde_json::Value;
use std::path::Path;
use std::process::Command;
use std::sync::{Arc, Mutex};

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

/// Run every (point, seed) fleet, `--jobs` at once, each as `shoal run` into its own folder
/// under `out/runs`; the figures in (point, seed) order. The first failure stops the sweep
/// (fleets already started finish).
pub(super) fn run_fleets(
    a: &SweepArgs,
    points: &[Point],
    out: &Path,
) -> Result<Vec<Figures>, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let jobs: Vec<(usize, u64)> = (0..points.len())
        .flat_map(|i| (1..=a.seeds).map(move |s| (i, s)))
        .collect();
    let bar = progress_bar(jobs.len());
    let results: Arc<Mutex<Vec<Option<Figures>>>> = Arc::new(Mutex::new(vec![None; jobs.len()]));
    let next = Arc::new(Mutex::new(0usize));
    let failure: Arc<Mutex<Option<String>>> = Arc::new(Mutex::new(None));
    std::thread::scope(|scope| {
        for _ in 0..a.jobs.min(jobs.len()) {
            scope.spawn(|| loop {
                let k = {
                    let mut n = next.lock().unwrap();
                    if *n >= jobs.len() || failure.lock().unwrap().is_some() {
                        return;
                    }
                    *n += 1;
                    *n - 1
                };
                let (pi, seed) = jobs[k];
                let dir = out.join("runs").join(format!("p{pi:04}-s{seed}"));
                match run_fleet(a, &exe, &points[pi], seed, &dir) {
                    Some(f) => results.lock().unwrap()[k] = Some(f),
                    None => {
                        *failure.lock().unwrap() =
                            Some(format!("run {} failed (see {})", k, dir.display()))
                    }
                }
                bar.inc(1);
            });
        }
    });
    bar.finish_and_clear();
    if let Some(e) = failure.lock().unwrap().take() {
        return Err(e);
    }
    let results = results.lock().unwrap().clone();
    Ok(results.into_iter().flatten().collect())
}

/// One fleet: `shoal run` of the point with this seed into `dir`; its figures, or None if it
/// failed or wrote no readable summary.
fn run_fleet(a: &SweepArgs, exe: &Path, point: &Point, seed: u64, dir: &Path) -> Option<Figures> {
    let mut cmd = Command::new(exe);
    cmd.arg("run")
        .arg(&a.scenario)
        .arg("--out")
        .arg(dir)
        .arg("-q")
        .arg("--seed")
        .arg(seed.to_string());
    for (key, v) in &point.settings {
        cmd.arg("--set").arg(format!("{key}={v}"));
    }
    if a.in_process {
        cmd.arg("--in-process");
    }
    let ok = cmd.status().map(|s| s.success()).unwrap_or(false);
    let fig = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<Value>(&t).ok())
        .map(|s| figures(&s));
    fig.filter(|_| ok)
}
