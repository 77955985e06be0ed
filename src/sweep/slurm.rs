//! `shoal sweep ... --slurm`: the sweep as a Slurm job array. Writes into --out (on a folder
//! every node sees) `sweep.sbatch`, an array with one shard per task (`shoal sweep ...
//! --shard $SLURM_ARRAY_TASK_ID/N --resume --out OUT/shard-K`), and `merge.sbatch`, which
//! merges the shards into `OUT/merged`; with `--submit`, submits both (the merge after the
//! array, whatever its tasks' outcome, so that it names what is missing) and prints the ids.

use super::args::SweepArgs;
use super::spec::{Manifest, Spec};
use super::{bad, failed, SweepError};
use std::path::Path;
use std::process::Command;

/// Slurm's default MaxArraySize is 1001: at most 1000 tasks by default.
const MAX_DEFAULT_SHARDS: usize = 1000;

/// A word for bash, in single quotes.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', "'\\''"))
}

fn path_str(p: &Path) -> String {
    quote(&p.to_string_lossy())
}

/// The sweep's arguments, from its spec (the same grid, settings, seeds, choice and keep).
fn sweep_words(spec: &Spec) -> Vec<String> {
    let mut w = vec![path_str(&spec.scenario)];
    for (i, flag) in ["--kc", "--loss", "--delay"].iter().enumerate() {
        w.push(flag.to_string());
        w.push(quote(&spec.axes[i].1.join(",")));
    }
    for (k, vals) in &spec.axes[3..] {
        w.push("--vary".into());
        w.push(quote(&format!("{k}={}", vals.join(","))));
    }
    for s in &spec.set {
        w.push("--set".into());
        w.push(quote(s));
    }
    w.push("--seeds".into());
    w.push(spec.seeds.to_string());
    if let Some(x) = spec.max_coord_error {
        w.push("--max-coord-error".into());
        w.push(format!("{x}"));
    }
    w.push("--keep".into());
    w.push(quote(&spec.keep));
    w
}

fn header(a: &SweepArgs, name: &str, out: &Path, log: &str) -> String {
    let mut h = format!(
        "#!/bin/bash\n# Written by `shoal sweep --slurm` ({}).\n#SBATCH --job-name={name}\n#SBATCH --chdir={}\n#SBATCH --output={}\n",
        crate::provenance::VERSION,
        out.display(),
        out.join("logs").join(log).display()
    );
    if let Some(p) = &a.partition {
        h.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(t) = &a.time {
        h.push_str(&format!("#SBATCH --time={t}\n"));
    }
    h
}

pub(super) fn write(a: &SweepArgs, spec: &Spec, out: &Path) -> Result<(), SweepError> {
    let points = super::grid::grid(&spec.axes).len();
    let fleets = points * spec.seeds as usize;
    let n = a.shards.unwrap_or(fleets.min(MAX_DEFAULT_SHARDS));
    if n == 0 || n > fleets {
        return Err(bad(format!(
            "--shards {n}: between 1 and the sweep's {fleets} fleets"
        )));
    }
    for (flag, v) in [("--partition", &a.partition), ("--time", &a.time)] {
        if v.as_deref().is_some_and(|v| {
            v.is_empty()
                || v.chars()
                    .any(|c| c.is_whitespace() || c == '\'' || c == '"')
        }) {
            return Err(bad(format!("{flag}: a value without spaces or quotes")));
        }
    }
    // #SBATCH lines take no quotes: the folder's path must have no spaces.
    if out.to_string_lossy().chars().any(char::is_whitespace) {
        return Err(bad(format!(
            "--out {}: with --slurm, a path without spaces (#SBATCH --output takes no quotes)",
            out.display()
        )));
    }
    let claim = crate::folder::claim(out, a.force).map_err(|e| bad(e.0))?;
    let out = std::fs::canonicalize(out).map_err(|e| failed(format!("{}: {e}", out.display())))?;
    std::fs::create_dir_all(out.join("logs"))
        .map_err(|e| failed(format!("{}: {e}", out.display())))?;
    super::spec::write_manifest(
        &out,
        &Manifest {
            shoal_version: crate::provenance::VERSION.to_string(),
            spec: spec.clone(),
            shard: None,
        },
    )
    .map_err(failed)?;
    let exe = std::env::current_exe()
        .and_then(std::fs::canonicalize)
        .map_err(|e| failed(e.to_string()))?;
    let stem = spec
        .scenario
        .file_stem()
        .map_or("sweep".into(), |s| s.to_string_lossy().into_owned());
    let c = a.cpus_per_task;
    let mut array = header(a, &format!("shoal-sweep-{stem}"), &out, "shard-%a.out");
    array.push_str(&format!(
        "#SBATCH --array=0-{}\n#SBATCH --cpus-per-task={c}\n#SBATCH --ntasks=1\nset -euo pipefail\nK=$SLURM_ARRAY_TASK_ID\n# One shard per task; --resume: a task that is rerun (or requeued) runs only its\n# unfinished fleets.\nexec {} sweep {} {}--shard \"$K/{n}\" --resume --jobs \"${{SLURM_CPUS_PER_TASK:-{c}}}\" --out {}/shard-\"$K\"\n",
        n - 1,
        path_str(&exe),
        sweep_words(spec).join(" "),
        if a.in_process { "--in-process " } else { "" },
        path_str(&out)
    ));
    let mut merge = header(a, &format!("shoal-merge-{stem}"), &out, "merge.out");
    merge.push_str(&format!(
        "#SBATCH --ntasks=1\nset -euo pipefail\nshards=()\nfor k in $(seq 0 {}); do shards+=({}/shard-\"$k\"); done\nexec {} sweep merge \"${{shards[@]}}\" --out {}/merged --force\n",
        n - 1,
        path_str(&out),
        path_str(&exe),
        path_str(&out)
    ));
    let (array_file, merge_file) = (out.join("sweep.sbatch"), out.join("merge.sbatch"));
    for (f, text) in [(&array_file, &array), (&merge_file, &merge)] {
        std::fs::write(f, text).map_err(|e| failed(format!("{}: {e}", f.display())))?;
    }
    drop(claim);
    println!(
        "a sweep of {points} points x {} seeds = {fleets} fleets as a Slurm array of {n} tasks:\n  {}\n  {} (merges into {})",
        spec.seeds,
        array_file.display(),
        merge_file.display(),
        out.join("merged").display()
    );
    if !a.submit {
        println!(
            "submit with:\n  jid=$(sbatch --parsable {})\n  sbatch --dependency=afterany:$jid {}",
            array_file.display(),
            merge_file.display()
        );
        return Ok(());
    }
    let array_id = sbatch(&[], &array_file)?;
    let merge_id = sbatch(&[format!("--dependency=afterany:{array_id}")], &merge_file)?;
    println!("array job {array_id}");
    println!("merge job {merge_id}");
    println!(
        "follow with `squeue -j {array_id},{merge_id}`; logs in {}",
        out.join("logs").display()
    );
    Ok(())
}

/// `sbatch --parsable [extra] FILE`: the job id.
fn sbatch(extra: &[String], file: &Path) -> Result<String, SweepError> {
    let o = Command::new("sbatch")
        .arg("--parsable")
        .args(extra)
        .arg(file)
        .output()
        .map_err(|e| {
            failed(format!(
                "sbatch: {e} (is Slurm installed here? the scripts are written: submit {} by hand)",
                file.display()
            ))
        })?;
    if !o.status.success() {
        return Err(failed(format!(
            "sbatch {}: {}",
            file.display(),
            String::from_utf8_lossy(&o.stderr).trim()
        )));
    }
    let text = String::from_utf8_lossy(&o.stdout);
    // --parsable prints "ID" or "ID;CLUSTER".
    let id = text.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        return Err(failed(format!("sbatch printed no job id: {text:?}")));
    }
    Ok(id)
}
