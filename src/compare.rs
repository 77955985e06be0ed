//! `shoal compare RUN_A RUN_B`: the metrics of two finished runs that differ (every number in
//! their `summary.json`, by its dotted path, and in a small `links.csv`, by pair), and an overlay of their trajectories
//! (`compare-trajectories.svg`: A solid, B dashed, each node in its colour).

use crate::figure::{figure, node_color, Line, Panel};
use crate::rundata::RunData;
use serde_json::Value;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct CompareArgs {
    /// The first run's output folder.
    pub run_a: PathBuf,
    /// The second run's output folder.
    pub run_b: PathBuf,
    /// Where to write the overlay figure (default: compare-trajectories.svg in the current
    /// folder).
    #[arg(long, value_name = "FILE")]
    pub figure: Option<PathBuf>,
    /// Print every metric, not only those that differ.
    #[arg(long)]
    pub all: bool,
}

/// Every number of a JSON value by its dotted path; lists longer than 8 (per-tick series such
/// as broadcast instants) are summarised by their length.
fn flatten(prefix: &str, v: &Value, out: &mut Vec<(String, f64)>) {
    let join = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    match v {
        Value::Number(n) => out.extend(n.as_f64().map(|x| (prefix.to_string(), x))),
        Value::Bool(b) => out.push((prefix.to_string(), f64::from(u8::from(*b)))),
        Value::Object(m) => {
            for (k, x) in m {
                flatten(&join(k), x, out);
            }
        }
        Value::Array(a) if a.len() > 8 => out.push((join("len"), a.len() as f64)),
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                flatten(&join(&i.to_string()), x, out);
            }
        }
        _ => {}
    }
}

fn summary(run: &Path) -> Result<Vec<(String, f64)>, String> {
    let p = run.join("summary.json");
    let text = std::fs::read_to_string(&p).map_err(|e| format!("{}: {e}", p.display()))?;
    let v: Value = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))?;
    let mut out = Vec::new();
    // Provenance differs between any two runs and is no metric.
    for (k, x) in v.as_object().into_iter().flatten() {
        if k != "provenance" {
            flatten(k, x, &mut out);
        }
    }
    links(run, &mut out);
    Ok(out)
}

/// Most rows of `links.csv` whose numbers are compared pair by pair (`summary.json`'s `links`
/// summarises any table: its counts and worst pairs).
const MAX_LINK_ROWS: usize = 64;

/// Every number of each row of a small `links.csv`, as `links.csv.<src>.<dst>.<column>`.
fn links(run: &Path, out: &mut Vec<(String, f64)>) {
    let Some((header, rows)) = crate::report::links::read_table(run) else {
        return;
    };
    if rows.len() > MAX_LINK_ROWS {
        return;
    }
    for r in rows {
        let (Some(src), Some(dst)) = (r.first(), r.get(1)) else {
            continue;
        };
        for (col, v) in header.iter().zip(&r).skip(2) {
            if let Ok(x) = v.parse::<f64>() {
                out.push((format!("links.csv.{src}.{dst}.{col}"), x));
            }
        }
    }
}

/// The rows of the table: (metric, A, B) for every metric in either run that differs (or all).
pub fn differing(
    a: &[(String, f64)],
    b: &[(String, f64)],
    all: bool,
) -> Vec<(String, Option<f64>, Option<f64>)> {
    let mut keys: Vec<&String> = a.iter().chain(b).map(|(k, _)| k).collect();
    keys.sort();
    keys.dedup();
    let get = |v: &[(String, f64)], k: &str| v.iter().find(|(x, _)| x == k).map(|(_, y)| *y);
    keys.into_iter()
        .map(|k| (k.clone(), get(a, k), get(b, k)))
        .filter(|(_, x, y)| all || x != y)
        .collect()
}

fn fmt(v: Option<f64>) -> String {
    v.map_or("-".into(), |x| format!("{x}"))
}

pub fn run(args: &CompareArgs) -> i32 {
    let (a, b) = match (summary(&args.run_a), summary(&args.run_b)) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("error: {e}");
            return shoal_runtime::exit::BAD_INPUT;
        }
    };
    let rows = differing(&a, &b, args.all);
    println!("A = {}\nB = {}", args.run_a.display(), args.run_b.display());
    if rows.is_empty() {
        println!("no metric differs ({} compared)", a.len().max(b.len()));
    } else {
        let w = rows.iter().map(|r| r.0.len()).max().unwrap_or(6).max(6);
        println!(
            "{:<w$}  {:>22}  {:>22}  {:>14}",
            "metric", "A", "B", "B - A"
        );
        for (k, x, y) in &rows {
            let d = match (x, y) {
                (Some(x), Some(y)) => format!("{:.6}", y - x),
                _ => "-".into(),
            };
            println!("{k:<w$}  {:>22}  {:>22}  {d:>14}", fmt(*x), fmt(*y));
        }
        println!(
            "{} of {} metrics differ",
            rows.iter().filter(|r| r.1 != r.2).count(),
            a.len().max(b.len())
        );
    }
    let fig = args
        .figure
        .clone()
        .unwrap_or_else(|| PathBuf::from("compare-trajectories.svg"));
    match overlay(&args.run_a, &args.run_b) {
        Ok(svg) => match std::fs::write(&fig, svg) {
            Ok(()) => println!("overlay: {}", fig.display()),
            Err(e) => {
                eprintln!("error: {}: {e}", fig.display());
                return shoal_runtime::exit::FAILURE;
            }
        },
        Err(e) => {
            eprintln!("error: {e}");
            return shoal_runtime::exit::BAD_INPUT;
        }
    }
    0
}

/// Both runs' trajectories on one set of axes: A solid, B dashed.
fn overlay(run_a: &Path, run_b: &Path) -> Result<String, String> {
    let mut lines = Vec::new();
    for (run, tag, dash) in [(run_a, "A", None), (run_b, "B", Some("5 3"))] {
        let l = crate::scenario::load(&run.join("scenario.resolved.toml"), &[])
            .map_err(|e| e.to_string())?;
        let data = RunData::read_finished(run, &l.scenario);
        for (i, n) in l.scenario.node_names().iter().enumerate() {
            let mut line = Line::new(
                &format!("{n} ({tag})"),
                data.trace(i).pairs("x_m", "y_m"),
                node_color(i),
            );
            line.dash = dash;
            lines.push(line);
        }
    }
    Ok(figure(&[Panel {
        title: "Trajectories: A solid, B dashed".into(),
        x_label: "x (m)".into(),
        y_label: "y (m)".into(),
        lines,
        ..Default::default()
    }]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_differing_metrics_are_listed_with_nested_paths() {
        let a: Value = serde_json::json!({"totals": {"delivered": 10, "loss": 0.5}, "t": [1, 2]});
        let b: Value = serde_json::json!({"totals": {"delivered": 12, "loss": 0.5}, "t": [1, 3]});
        let (mut fa, mut fb) = (vec![], vec![]);
        flatten("", &a, &mut fa);
        flatten("", &b, &mut fb);
        let rows = differing(&fa, &fb, false);
        assert_eq!(
            rows,
            vec![
                ("t.1".to_string(), Some(2.0), Some(3.0)),
                ("totals.delivered".to_string(), Some(10.0), Some(12.0)),
            ]
        );
        assert_eq!(differing(&fa, &fb, true).len(), 4);
    }
}
