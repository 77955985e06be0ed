//! `shoal sweep`: run a Cartesian grid of fleets (k_c × loss × delay × any `--vary KEY=VALUES`,
//! each over several seeds), several at once, and tabulate broadcasts against coordination error
//! to choose the event-trigger threshold. A sweep can run in disjoint shards (`--shard K/N`, on
//! as many machines), be resumed, be handed to Slurm as a job array (`--slurm`), and its shards
//! merged (`shoal sweep merge`) into the same table as on one machine.

mod args;
mod fleets;
mod grid;
mod merge;
mod slurm;
mod spec;
mod table;

pub use args::SweepArgs;
pub use grid::parse_values;
use spec::{Keep, Manifest, Spec};
use std::path::{Path, PathBuf};

pub fn run(a: &SweepArgs) -> i32 {
    let result = match &a.merge {
        Some(args::SweepCmd::Merge(m)) => merge::merge(m),
        None => sweep(a),
    };
    match result {
        Ok(()) => 0,
        Err((code, e)) => {
            eprintln!("error: {e}");
            code
        }
    }
}

/// An exit code and the message to print.
type SweepError = (i32, String);

fn bad(e: String) -> SweepError {
    (shoal_runtime::exit::BAD_INPUT, e)
}

fn failed(e: String) -> SweepError {
    (shoal_runtime::exit::FAILURE, e)
}

/// Check the scenario, the grid and every point; then write a Slurm array, or run this
/// sweep's (or shard's) fleets and, for a whole sweep, write the tables.
fn sweep(a: &SweepArgs) -> Result<(), SweepError> {
    let scenario = a
        .scenario
        .clone()
        .ok_or_else(|| bad("a sweep needs a scenario file".into()))?;
    // Validate the scenario once before starting anything.
    let loaded = crate::scenario::load(&scenario, &[]).map_err(|e| bad(e.0))?;
    if loaded.scenario.coordination.is_none() {
        return Err(bad(format!(
            "{}: a sweep needs a [coordination] table",
            scenario.display()
        )));
    }
    let axes = grid::axes(a).map_err(bad)?;
    if a.seeds == 0 || a.jobs == 0 || a.cpus_per_task == 0 {
        return Err(bad(
            "--seeds, --jobs and --cpus-per-task must be at least 1".into(),
        ));
    }
    let points = grid::grid(&axes);
    let sets = grid::parse_sets(&a.set).map_err(bad)?;
    grid::check_points(&scenario, &sets, &points, a.allow_large).map_err(bad)?;
    let keep = Keep::parse(&a.keep, points.len()).map_err(bad)?;
    if keep == Keep::Best && a.max_coord_error.is_none() {
        return Err(bad(
            "--keep best keeps the points --max-coord-error names: give --max-coord-error".into(),
        ));
    }
    let shard = a
        .shard
        .as_deref()
        .map(spec::parse_shard)
        .transpose()
        .map_err(bad)?;
    let abs = std::fs::canonicalize(&scenario)
        .map_err(|e| bad(format!("{}: {e}", scenario.display())))?;
    let bytes = crate::scenario::read_scenario(&abs).map_err(|e| bad(e.0))?;
    let spec = Spec {
        scenario: abs,
        scenario_fnv1a64: crate::provenance::fnv1a64(bytes.as_bytes()),
        axes,
        set: sets.iter().map(|(k, v)| format!("{k}={v}")).collect(),
        seeds: a.seeds,
        max_coord_error: a.max_coord_error,
        keep: a.keep.trim().to_string(),
    };
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("sweep-{}", loaded.scenario.name)));
    if a.slurm {
        if shard.is_some() || a.resume {
            return Err(bad(
                "--slurm writes one task per shard itself: drop --shard and --resume".into(),
            ));
        }
        return slurm::write(a, &spec, &out);
    }
    if a.submit || a.shards.is_some() || a.partition.is_some() || a.time.is_some() {
        return Err(bad(
            "--submit, --shards, --partition and --time go with --slurm".into(),
        ));
    }
    // The sweep owns its folder: no run folder of an earlier sweep stays beside its own,
    // unless it resumes this same sweep (or shard).
    let manifest = Manifest {
        shoal_version: crate::provenance::VERSION.to_string(),
        spec: spec.clone(),
        shard,
    };
    // From here on a signal stops the sweep with what it has done (see `interrupted`).
    let signals = crate::signals::Signals::register().map_err(failed)?;
    let _claim = if a.resume {
        let c = crate::folder::claim_to_resume(&out).map_err(|e| bad(e.0))?;
        check_resumable(&out, &manifest)?;
        c
    } else {
        crate::folder::claim(&out, a.force).map_err(|e| bad(e.0))?
    };
    std::fs::create_dir_all(out.join("runs"))
        .map_err(|e| failed(format!("{}: {e}", out.display())))?;
    spec::write_manifest(&out, &manifest).map_err(failed)?;
    let mine: Vec<spec::Fleet> = spec::all_fleets(points.len(), spec.seeds)
        .into_iter()
        .filter(|f| shard.is_none_or(|(k, n)| spec::shard_of(*f, spec.seeds, n) == k))
        .collect();
    let todo: Vec<spec::Fleet> = mine
        .iter()
        .copied()
        .filter(|f| !(a.resume && fleets::is_done(&out, *f)))
        .collect();
    if a.resume && todo.len() < mine.len() {
        eprintln!(
            "resuming: {} of {} fleets already done",
            mine.len() - todo.len(),
            mine.len()
        );
    }
    let exec = fleets::Exec {
        jobs: a.jobs,
        in_process: a.in_process,
        allow_large: a.allow_large,
        signals,
    };
    let ran = fleets::run_fleets(&spec, &points, &todo, &|f| keep.full(f.point), &exec, &out);
    interrupted(&exec, &out, &mine)?;
    ran.map_err(failed)?;
    if let Some((k, n)) = shard {
        println!(
            "shard {k}/{n} of a sweep of {} points x {} seeds: {} fleets in {}; merge the shards with `shoal sweep merge DIR... --out DIR`",
            points.len(),
            spec.seeds,
            mine.len(),
            out.display()
        );
        return Ok(());
    }
    let tabulated = tabulate(&spec, &points, &exec, &out);
    interrupted(&exec, &out, &mine)?;
    tabulated?;
    println!(
        "sweep of {} points x {} seeds: {}",
        points.len(),
        spec.seeds,
        out.display()
    );
    print!(
        "{}",
        std::fs::read_to_string(out.join("sweep.md")).unwrap_or_default()
    );
    Ok(())
}

/// After a signal (SIGINT, SIGTERM, SIGHUP): the error that says what was kept and how to go
/// on, with the signal's exit code (issue 24). Every fleet that finished is kept, marked done;
/// a fleet the signal stopped is not, and runs again on `--resume` (its folder emptied first).
fn interrupted(exec: &fleets::Exec, out: &Path, mine: &[spec::Fleet]) -> Result<(), SweepError> {
    let Some(code) = exec.signals.received() else {
        return Ok(());
    };
    let done = mine.iter().filter(|f| fleets::is_done(out, **f)).count();
    Err((
        code,
        format!(
            "interrupted by {}: {done} of {} fleets are done and kept in {} (each with {}); the other {} run when the sweep resumes:\n  {}",
            crate::signals::name(code),
            mine.len(),
            out.join("runs").display(),
            spec::DONE,
            mine.len() - done,
            resume_command()
        ),
    ))
}

/// This sweep's command line with `--resume` (and without `--force`, which would empty the
/// folder), quoted for a POSIX shell.
fn resume_command() -> String {
    let quote = |a: &str| {
        if !a.is_empty()
            && a.chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_./:=,+@%".contains(c))
        {
            a.to_string()
        } else {
            format!("'{}'", a.replace('\'', "'\\''"))
        }
    };
    let mut words: Vec<String> = vec!["shoal".into()];
    words.extend(
        // args_os: a path that is not UTF-8 is shown lossily, never a panic.
        std::env::args_os()
            .skip(1)
            .map(|a| a.to_string_lossy().into_owned())
            .filter(|a| a != "--force")
            .map(|a| quote(&a)),
    );
    if !words.iter().any(|w| w == "--resume") {
        words.push("--resume".into());
    }
    words.join(" ")
}

/// `--resume` in a folder that holds another sweep (or another shard) would mix them.
fn check_resumable(out: &Path, m: &Manifest) -> Result<(), SweepError> {
    if !out.join(spec::MANIFEST).exists() {
        return Ok(());
    }
    let old = spec::read_manifest(out).map_err(bad)?;
    if old.spec != m.spec || old.shard != m.shard {
        return Err(bad(format!(
            "--resume: {} holds another sweep or shard (its {} differs); give another --out",
            out.display(),
            spec::MANIFEST
        )));
    }
    Ok(())
}

/// Read every fleet's figures (all must be done), write the tables and the figure, and
/// re-run the chosen points with their full outputs if `--keep best`.
fn tabulate(
    spec: &Spec,
    points: &[grid::Point],
    exec: &fleets::Exec,
    out: &Path,
) -> Result<(), SweepError> {
    let mut results = Vec::new();
    for f in spec::all_fleets(points.len(), spec.seeds) {
        let path = f.dir(out).join("summary.json");
        let s: serde_json::Value = std::fs::read_to_string(&path)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .ok_or_else(|| failed(format!("{}: missing or unreadable", path.display())))?;
        results.push(table::figures(&s));
    }
    let chosen = table::write_outputs(spec, points, &results, out).map_err(failed)?;
    if Keep::parse(&spec.keep, points.len()).map_err(bad)? == Keep::Best && !chosen.is_empty() {
        // Runs are deterministic: the re-run writes the same summary, now with its traces,
        // figures and replay.
        let again: Vec<spec::Fleet> = spec::all_fleets(points.len(), spec.seeds)
            .into_iter()
            .filter(|f| chosen.contains(&f.point))
            .collect();
        fleets::run_fleets(spec, points, &again, &|_| true, exec, out).map_err(failed)?;
    }
    Ok(())
}
