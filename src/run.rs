//! `shoal run`, both execution modes: the options, the output folder's layout, and what is
//! written once the fleet is done (summary and figures, from what the run produced).

use crate::rundata::{Parts, RunData};
use crate::scenario::{Loaded, Scenario};
use serde_json::Value;
use shoal_runtime::exit;
use std::path::{Path, PathBuf};

/// Execution options: they change how a run executes, never what it computes.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub out: PathBuf,
    pub realtime: Option<f64>,
    pub in_process: bool,
    pub quiet: bool,
    /// Skip the SVG figures (benchmarks).
    pub no_plots: bool,
    /// Serve the live view from this socket (bound before the run starts: a busy port is bad
    /// input, found before anything is written).
    pub view: Option<std::sync::Arc<crate::view::Bound>>,
}

/// Run a validated scenario with `opts`, in one process or as a fleet of processes.
/// Returns the exit code.
pub fn run(loaded: &Loaded, opts: &RunOptions) -> i32 {
    let result = prepare(loaded, &opts.out).and_then(|()| {
        if opts.in_process {
            crate::inprocess::run(loaded, opts)
        } else {
            crate::launcher::launch(loaded, opts)
        }
    });
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("shoal: {e}");
            exit::FAILURE
        }
    }
}

/// The output folder, with `parts/` for the processes and the resolved scenario; and, for the
/// child processes, the same resolved scenario as JSON (`parts/scenario.json`, gone with
/// `parts/`): each child decodes it in well under a millisecond, where parsing and locating
/// the TOML took tens of milliseconds per process at 128 nodes (start-up O(N²) in CPU).
fn prepare(loaded: &Loaded, out: &Path) -> Result<(), String> {
    std::fs::create_dir_all(out.join("parts")).map_err(|e| format!("{}: {e}", out.display()))?;
    std::fs::write(out.join("scenario.resolved.toml"), &loaded.resolved_toml)
        .map_err(|e| format!("scenario.resolved.toml: {e}"))?;
    let json = serde_json::to_vec(&loaded.scenario).map_err(|e| format!("scenario.json: {e}"))?;
    std::fs::write(out.join(CHILD_SCENARIO), json).map_err(|e| format!("scenario.json: {e}"))
}

/// The resolved scenario the child processes read, in the output folder.
pub const CHILD_SCENARIO: &str = "parts/scenario.json";

/// A node's trace file and its summary part.
pub fn node_paths(out: &Path, name: &str) -> (PathBuf, PathBuf) {
    (
        out.join(crate::fleet::trace_file(name)),
        out.join("parts").join(crate::fleet::node_part_file(name)),
    )
}

/// A node process's trace in binary form, which the launcher reads instead of the CSV.
pub fn binary_trace_path(out: &Path, name: &str) -> PathBuf {
    out.join("parts")
        .join(crate::fleet::binary_trace_file(name))
}

/// Write `summary.json` and (unless `no_plots`) the figures and the replay page; returns the
/// summary. The same for both modes. The summary is computed on a thread of its own while the
/// figures are drawn: they only read `data`, and the machine has more than one core.
pub fn write_outputs(
    out: &Path,
    s: &Scenario,
    process_deaths: &[(String, String)],
    parts: &Parts,
    data: &RunData,
    opts: &RunOptions,
) -> Result<Value, String> {
    let summary = std::thread::scope(|scope| {
        let summary =
            scope.spawn(|| crate::report::write_summary(out, s, process_deaths, parts, data));
        if !opts.no_plots {
            if let Err(e) = crate::plot::plot_run(out, s, data) {
                eprintln!("shoal: figures not drawn: {e}");
            }
        }
        summary.join().expect("the summary thread does not panic")
    });
    summary.map_err(|e| format!("summary.json: {e}"))
}

#[cfg(test)]
mod tests {
    use crate::scenario::{load, Scenario};
    use std::path::Path;

    fn shipped(dir: &Path, found: &mut Vec<std::path::PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.is_dir() {
                shipped(&p, found);
            } else if p.extension().is_some_and(|x| x == "toml") {
                found.push(p);
            }
        }
    }

    #[test]
    fn the_childrens_json_scenario_is_the_resolved_toml_one_for_every_shipped_scenario() {
        let mut files = Vec::new();
        shipped(
            &Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios"),
            &mut files,
        );
        assert!(files.len() > 5);
        let dir = std::env::temp_dir().join(format!("shoal-json-scenario-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for f in files {
            let loaded = load(&f, &[]).unwrap();
            let from_json: Scenario =
                serde_json::from_slice(&serde_json::to_vec(&loaded.scenario).unwrap()).unwrap();
            let resolved = dir.join("r.toml");
            std::fs::write(&resolved, &loaded.resolved_toml).unwrap();
            let from_toml = load(&resolved, &[]).unwrap().scenario;
            assert_eq!(from_json, from_toml, "{}", f.display());
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
