//! `shoal sweep`: run a Cartesian grid of fleets (k_c × loss × delay × any `--vary KEY=VALUES`,
//! each over several seeds), several at once, and tabulate broadcasts against coordination error
//! to choose the event-trigger threshold.

mod args;
mod fleets;
mod grid;
mod table;

pub use args::SweepArgs;
pub use grid::parse_values;
use std::path::PathBuf;

pub fn run(a: &SweepArgs) -> i32 {
    match sweep(a) {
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

/// Check the scenario, the grid and every point, run every fleet, write the tables.
fn sweep(a: &SweepArgs) -> Result<(), SweepError> {
    // Validate the scenario once, with the first grid point, before starting anything.
    let loaded = crate::scenario::load(&a.scenario, &[]).map_err(|e| bad(e.0))?;
    if loaded.scenario.coordination.is_none() {
        return Err(bad(format!(
            "{}: a sweep needs a [coordination] table",
            a.scenario.display()
        )));
    }
    let axes = grid::axes(a).map_err(bad)?;
    if a.seeds == 0 || a.jobs == 0 {
        return Err(bad("--seeds and --jobs must be at least 1".into()));
    }
    let points = grid::grid(&axes);
    grid::check_points(&a.scenario, &points).map_err(bad)?;
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("sweep-{}", loaded.scenario.name)));
    // The sweep owns its folder: no run folder of an earlier sweep stays beside its own.
    let _claim = crate::folder::claim(&out, a.force).map_err(|e| bad(e.0))?;
    std::fs::create_dir_all(out.join("runs"))
        .map_err(|e| failed(format!("{}: {e}", out.display())))?;
    let results = fleets::run_fleets(a, &points, &out).map_err(failed)?;
    table::write_outputs(a, &axes, &points, &results, &out).map_err(failed)?;
    println!(
        "sweep of {} points x {} seeds: {}",
        points.len(),
        a.seeds,
        out.display()
    );
    print!(
        "{}",
        std::fs::read_to_string(out.join("sweep.md")).unwrap_or_default()
    );
    Ok(())
}
