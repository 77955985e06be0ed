//! `shoal sweep merge DIR... --out DIR`: the shards of one sweep (each folder's sweep.json
//! must hold the same spec) into one sweep folder: every finished fleet's folder is copied
//! into `runs/`, then the same tables and figure are written as by the sweep on one machine.
//! A fleet that no shard finished is named by its settings and seed, with the shard to rerun.

use super::args::MergeArgs;
use super::spec::{self, Fleet, Manifest};
use super::{bad, failed, fleets, grid, SweepError};
use std::path::{Path, PathBuf};

pub(super) fn merge(m: &MergeArgs) -> Result<(), SweepError> {
    if m.jobs == 0 {
        return Err(bad("--jobs must be at least 1".into()));
    }
    // Every folder's manifest; a folder without one (a task that never started) only warns:
    // its fleets are reported missing below.
    let mut parts: Vec<(PathBuf, Manifest)> = Vec::new();
    for d in &m.dirs {
        match spec::read_manifest(d) {
            Ok(man) => parts.push((d.clone(), man)),
            Err(e) => eprintln!("warning: {} is not a sweep folder (yet?): {e}", d.display()),
        }
    }
    let Some((first_dir, first)) = parts.first().cloned() else {
        return Err(bad(
            "none of the folders holds a sweep (no sweep.json)".into()
        ));
    };
    for (d, man) in &parts {
        if man.spec != first.spec {
            return Err(bad(format!(
                "{} belongs to another sweep than {} (their sweep.json differ)",
                d.display(),
                first_dir.display()
            )));
        }
    }
    let spec = first.spec;
    let points = grid::grid(&spec.axes);
    let all = spec::all_fleets(points.len(), spec.seeds);
    // Where each fleet is done (the first folder that has it: runs are deterministic, so any
    // copy is the same).
    let mut found: Vec<(Fleet, PathBuf)> = Vec::new();
    let mut missing: Vec<Fleet> = Vec::new();
    for f in &all {
        match parts.iter().find(|(d, _)| fleets::is_done(d, *f)) {
            Some((d, _)) => found.push((*f, d.clone())),
            None => missing.push(*f),
        }
    }
    if !missing.is_empty() {
        return Err(failed(missing_report(
            &missing, &points, &parts, m, spec.seeds,
        )));
    }
    let _claim = crate::folder::claim(&m.out, m.force).map_err(|e| bad(e.0))?;
    for (f, d) in &found {
        let to = f.dir(&m.out);
        copy_dir(&f.dir(d), &to).map_err(|e| failed(format!("{}: {e}", to.display())))?;
    }
    spec::write_manifest(
        &m.out,
        &Manifest {
            shoal_version: crate::provenance::VERSION.to_string(),
            spec: spec.clone(),
            shard: None,
        },
    )
    .map_err(failed)?;
    let exec = fleets::Exec {
        jobs: m.jobs,
        in_process: false,
        allow_large: false,
        signals: crate::signals::Signals::register().map_err(failed)?,
    };
    let tabulated = super::tabulate(&spec, &points, &exec, &m.out);
    if let Some(code) = exec.signals.received() {
        return Err((
            code,
            format!(
                "interrupted by {}: the merge into {} is not complete; run the same command again with --force",
                crate::signals::name(code),
                m.out.display()
            ),
        ));
    }
    tabulated?;
    println!(
        "merged {} folders: a sweep of {} points x {} seeds in {}",
        parts.len(),
        points.len(),
        spec.seeds,
        m.out.display()
    );
    print!(
        "{}",
        std::fs::read_to_string(m.out.join("sweep.md")).unwrap_or_default()
    );
    Ok(())
}

/// The missing fleets by name, each with the shard that holds it and how to rerun that shard.
fn missing_report(
    missing: &[Fleet],
    points: &[grid::Point],
    parts: &[(PathBuf, Manifest)],
    m: &MergeArgs,
    seeds: u64,
) -> String {
    let n = parts.iter().find_map(|(_, man)| man.shard.map(|s| s.1));
    let mut text = format!(
        "{} of {} fleets are missing (no done.json in any of the {} folders):\n",
        missing.len(),
        points.len() * seeds as usize,
        m.dirs.len()
    );
    let mut shards: Vec<usize> = Vec::new();
    for f in missing {
        let shard = n.map(|n| spec::shard_of(*f, seeds, n));
        text.push_str(&format!(
            "  point {} ({}) seed {}{}\n",
            f.point,
            spec::point_name(&points[f.point]),
            f.seed,
            shard.map_or(String::new(), |k| format!(", shard {k}/{}", n.unwrap_or(0)))
        ));
        if let Some(k) = shard {
            if !shards.contains(&k) {
                shards.push(k);
            }
        }
    }
    if let Some(n) = n {
        let list: Vec<String> = shards.iter().map(|k| format!("{k}/{n}")).collect();
        text.push_str(&format!(
            "rerun shard{} {} with the same sweep arguments plus `--shard K/N --resume --out` its folder (only its unfinished fleets run), then merge again",
            if shards.len() == 1 { "" } else { "s" },
            list.join(", ")
        ));
    } else {
        text.push_str("rerun the sweep with --resume in its folder, then merge again");
    }
    text
}

/// Copy a folder and everything in it (a fleet's folder: a few small files when lean).
fn copy_dir(from: &Path, to: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(to)?;
    for e in std::fs::read_dir(from)? {
        let e = e?;
        let target = to.join(e.file_name());
        if e.file_type()?.is_dir() {
            copy_dir(&e.path(), &target)?;
        } else {
            std::fs::copy(e.path(), target)?;
        }
    }
    Ok(())
}
