//! `shoal sweep`: run a Cartesian grid of fleets (k_c × loss × delay × any `--vary KEY=VALUES`,
//! each over several seeds), several at once, and tabulate broadcasts against coordination error
//! to choose the event-trigger threshold.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Arc, Mutex};

#[derive(clap::Args)]
pub struct SweepArgs {
    /// Scenario file (it needs a [coordination] table).
    scenario: PathBuf,
    /// Event thresholds k_c: `a,b,c` or `start:stop:step` (stop included).
    #[arg(long, default_value = "0.15")]
    kc: String,
    /// Loss probabilities, as for --kc.
    #[arg(long, default_value = "0")]
    loss: String,
    /// Extra delays, s, as for --kc.
    #[arg(long, default_value = "0")]
    delay: String,
    /// Sweep any scenario key too: KEY=VALUES (repeatable).
    #[arg(long = "vary", value_name = "KEY=VALUES")]
    vary: Vec<String>,
    /// Seeds per grid point (seeds 1..=N).
    #[arg(long, default_value_t = 1)]
    seeds: u64,
    /// Fleets run at once.
    #[arg(long, default_value_t = 2)]
    jobs: usize,
    /// Name, per channel condition, the k_c with the fewest broadcasts that keeps the
    /// coordination-error bound (worst over seeds) within this, gamma units.
    #[arg(long, value_name = "X")]
    max_coord_error: Option<f64>,
    /// Output folder (default runs/sweep-<scenario>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Run every fleet in-process (faster; identical results).
    #[arg(long)]
    in_process: bool,
}

/// `a,b,c` or `start:stop:step` with stop included; values keep the user's spelling.
pub fn parse_values(spec: &str) -> Result<Vec<String>, String> {
    if spec.contains(':') {
        let p: Vec<&str> = spec.split(':').collect();
        let num = |s: &str| {
            s.trim()
                .parse::<f64>()
                .map_err(|_| format!("{spec:?}: {s:?} is not a number"))
        };
        if p.len() != 3 {
            return Err(format!("{spec:?}: a range is start:stop:step"));
        }
        let (a, b, st) = (num(p[0])?, num(p[1])?, num(p[2])?);
        if st.is_nan() || st <= 0.0 || b < a {
            return Err(format!("{spec:?}: need step > 0 and stop >= start"));
        }
        let n = ((b - a) / st + 1e-9).floor() as usize;
        if n > 10_000 {
            return Err(format!("{spec:?}: more than 10000 values"));
        }
        // Round to the step's decimals so 0.1 + 0.2 prints as 0.3.
        let decimals = p[2]
            .trim()
            .split('.')
            .nth(1)
            .map_or(0, |d| d.len())
            .max(p[0].trim().split('.').nth(1).map_or(0, |d| d.len()));
        Ok((0..=n)
            .map(|k| format!("{:.*}", decimals, a + k as f64 * st))
            .collect())
    } else {
        let v: Vec<String> = spec
            .split(',')
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
            .collect();
        if v.is_empty() {
            return Err(format!("{spec:?}: no values"));
        }
        Ok(v)
    }
}

struct Point {
    /// (key, value) overrides of this grid point, in axis order.
    settings: Vec<(String, String)>,
}

fn field(v: &Value, path: &[&str]) -> Option<f64> {
    let mut x = v;
    for p in path {
        x = x.get(p)?;
    }
    x.as_f64()
}

/// Figures of one run.
#[derive(Clone, Default)]
struct Figures {
    broadcasts: f64,
    per_vehicle: Vec<f64>,
    delivered: f64,
    dropped: f64,
    zeta_bound: f64,
    zeta_rms: f64,
    cross_track_band: f64,
}

fn figures(s: &Value) -> Figures {
    let nodes = s["nodes"].as_object().cloned().unwrap_or_default();
    let vehicles: Vec<&Value> = nodes.values().filter(|n| n["kind"] == "vehicle").collect();
    let per_vehicle: Vec<f64> = vehicles
        .iter()
        .map(|n| n["broadcasts"].as_f64().unwrap_or(0.0))
        .collect();
    let band = vehicles
        .iter()
        .map(|n| {
            let c = &n["mission"]["cross_track_error_m"];
            c["max"]
                .as_f64()
                .unwrap_or(0.0)
                .abs()
                .max(c["min"].as_f64().unwrap_or(0.0).abs())
        })
        .fold(0.0, f64::max);
    Figures {
        broadcasts: per_vehicle.iter().sum(),
        per_vehicle,
        delivered: field(s, &["totals", "delivered"]).unwrap_or(0.0),
        dropped: s["totals"]["dropped"]
            .as_object()
            .map_or(0.0, |m| m.values().filter_map(|v| v.as_f64()).sum()),
        zeta_bound: field(s, &["coordination", "zeta_bound_final_window"]).unwrap_or(f64::NAN),
        zeta_rms: field(s, &["coordination", "zeta_rms_final_window"]).unwrap_or(f64::NAN),
        cross_track_band: band,
    }
}

fn stats(xs: &[f64]) -> (f64, f64, f64) {
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    (
        mean,
        xs.iter().cloned().fold(f64::INFINITY, f64::min),
        xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    )
}

pub fn run(a: &SweepArgs) -> i32 {
    match sweep(a) {
        Ok(()) => 0,
        Err((code, e)) => {
            eprintln!("error: {e}");
            code
        }
    }
}

fn sweep(a: &SweepArgs) -> Result<(), (i32, String)> {
    let bad = |e: String| (shoal_runtime::exit::BAD_INPUT, e);
    // Validate the scenario once, with the first grid point, before starting anything.
    let loaded = crate::scenario::load(&a.scenario, &[]).map_err(|e| bad(e.0))?;
    if loaded.scenario.coordination.is_none() {
        return Err(bad(format!(
            "{}: a sweep needs a [coordination] table",
            a.scenario.display()
        )));
    }
    let mut axes: Vec<(String, Vec<String>)> = vec![
        (
            "coordination.k_c".into(),
            parse_values(&a.kc).map_err(|e| bad(format!("--kc {e}")))?,
        ),
        (
            "channel.loss".into(),
            parse_values(&a.loss).map_err(|e| bad(format!("--loss {e}")))?,
        ),
        (
            "channel.extra_delay_s".into(),
            parse_values(&a.delay).map_err(|e| bad(format!("--delay {e}")))?,
        ),
    ];
    for v in &a.vary {
        let (k, vals) = v
            .split_once('=')
            .ok_or_else(|| bad(format!("--vary {v}: expected KEY=VALUES")))?;
        axes.push((
            k.trim().into(),
            parse_values(vals).map_err(|e| bad(format!("--vary {e}")))?,
        ));
    }
    if a.seeds == 0 || a.jobs == 0 {
        return Err(bad("--seeds and --jobs must be at least 1".into()));
    }
    // The Cartesian grid, first axis slowest.
    let mut points = vec![Point { settings: vec![] }];
    for (k, vals) in &axes {
        points = points
            .into_iter()
            .flat_map(|p| {
                vals.iter().map(move |v| Point {
                    settings: p
                        .settings
                        .iter()
                        .cloned()
                        .chain([(k.clone(), v.clone())])
                        .collect(),
                })
            })
            .collect();
    }
    // Every point must load: check them all before running any.
    for p in &points {
        let ov: Vec<crate::scenario::Override> = p
            .settings
            .iter()
            .map(|(k, v)| crate::scenario::Override {
                key: k.clone(),
                value: v.clone(),
                origin: format!("sweep {k}={v}"),
            })
            .collect();
        crate::scenario::load(&a.scenario, &ov).map_err(|e| bad(e.0))?;
    }
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("sweep-{}", loaded.scenario.name)));
    std::fs::create_dir_all(out.join("runs")).map_err(|e| {
        (
            shoal_runtime::exit::FAILURE,
            format!("{}: {e}", out.display()),
        )
    })?;
    let exe = std::env::current_exe().map_err(|e| (shoal_runtime::exit::FAILURE, e.to_string()))?;
    let jobs: Vec<(usize, u64)> = (0..points.len())
        .flat_map(|i| (1..=a.seeds).map(move |s| (i, s)))
        .collect();
    let bar = indicatif::ProgressBar::new(jobs.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} fleets  {elapsed_precise} elapsed, ETA {eta_precise}  {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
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
                let mut cmd = Command::new(&exe);
                cmd.arg("run")
                    .arg(&a.scenario)
                    .arg("--out")
                    .arg(&dir)
                    .arg("-q")
                    .arg("--seed")
                    .arg(seed.to_string());
                for (key, v) in &points[pi].settings {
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
                match (ok, fig) {
                    (true, Some(f)) => results.lock().unwrap()[k] = Some(f),
                    _ => {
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
        return Err((shoal_runtime::exit::FAILURE, e));
    }
    let results = results.lock().unwrap().clone();
    write_outputs(a, &axes, &points, &results, &out)
        .map_err(|e| (shoal_runtime::exit::FAILURE, e))?;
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

fn write_outputs(
    a: &SweepArgs,
    axes: &[(String, Vec<String>)],
    points: &[Point],
    results: &[Option<Figures>],
    out: &Path,
) -> Result<(), String> {
    let seeds = a.seeds as usize;
    let keys: Vec<&str> = axes.iter().map(|(k, _)| k.as_str()).collect();
    let mut csv = keys.join(",");
    csv.push_str(",seeds,broadcasts_mean,broadcasts_min,broadcasts_max,broadcasts_per_vehicle_mean,delivered_mean,dropped_mean,zeta_bound_mean,zeta_bound_min,zeta_bound_max,zeta_rms_mean,cross_track_band_max_m\n");
    let mut md = format!("| {} | broadcasts (min–max) | per vehicle | delivered | dropped | zeta bound (min–max) | zeta RMS | cross-track band, m |\n|{}\n", keys.join(" | "), "---|".repeat(keys.len() + 7));
    let mut rows = Vec::new();
    for (pi, p) in points.iter().enumerate() {
        let f: Vec<&Figures> = results[pi * seeds..(pi + 1) * seeds]
            .iter()
            .flatten()
            .collect();
        let col = |g: &dyn Fn(&Figures) -> f64| stats(&f.iter().map(|x| g(x)).collect::<Vec<_>>());
        let b = col(&|x| x.broadcasts);
        let z = col(&|x| x.zeta_bound);
        let per_vehicle: Vec<String> = (0..f[0].per_vehicle.len())
            .map(|v| {
                format!(
                    "{:.1}",
                    stats(&f.iter().map(|x| x.per_vehicle[v]).collect::<Vec<_>>()).0
                )
            })
            .collect();
        let (d, dr, r, band) = (
            col(&|x| x.delivered).0,
            col(&|x| x.dropped).0,
            col(&|x| x.zeta_rms).0,
            col(&|x| x.cross_track_band).2,
        );
        let vals: Vec<&str> = p.settings.iter().map(|(_, v)| v.as_str()).collect();
        csv.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            vals.join(","),
            seeds,
            b.0,
            b.1,
            b.2,
            per_vehicle.join(";"),
            d,
            dr,
            z.0,
            z.1,
            z.2,
            r,
            band
        ));
        md.push_str(&format!("| {} | {:.1} ({:.0}–{:.0}) | {} | {:.0} | {:.0} | {:.4} ({:.4}–{:.4}) | {:.4} | {:.3} |\n", vals.join(" | "), b.0, b.1, b.2, per_vehicle.join(" "), d, dr, z.0, z.1, z.2, r, band));
        rows.push((p, b.0, z.0, z.2));
    }
    if let Some(x) = a.max_coord_error {
        md.push_str(&format!(
            "\nFewest broadcasts with the coordination-error bound (worst seed) within {x}:\n\n"
        ));
        // Channel condition = every setting but k_c.
        let mut conditions: Vec<Vec<(String, String)>> = Vec::new();
        for (p, ..) in &rows {
            let c: Vec<(String, String)> = p.settings[1..].to_vec();
            if !conditions.contains(&c) {
                conditions.push(c);
            }
        }
        for c in conditions {
            let best = rows
                .iter()
                .filter(|(p, _, _, zmax)| p.settings[1..] == c[..] && *zmax <= x)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let cond: Vec<String> = c.iter().map(|(k, v)| format!("{k}={v}")).collect();
            md.push_str(&match best {
                Some((p, b, z, _)) => format!(
                    "- {}: k_c = {} ({:.1} broadcasts, zeta bound {:.4})\n",
                    cond.join(", "),
                    p.settings[0].1,
                    b,
                    z
                ),
                None => format!(
                    "- {}: no k_c in the sweep keeps the bound within {x}\n",
                    cond.join(", ")
                ),
            });
        }
    }
    std::fs::write(out.join("sweep.csv"), csv).map_err(|e| e.to_string())?;
    std::fs::write(out.join("sweep.md"), &md).map_err(|e| e.to_string())?;
    std::fs::write(out.join("broadcasts-vs-error.svg"), plot(&rows)).map_err(|e| e.to_string())?;
    Ok(())
}

/// Broadcasts (x) against the coordination-error bound (y): one curve per channel condition
/// (every swept setting but the first, k_c, which labels the points).
fn plot(rows: &[(&Point, f64, f64, f64)]) -> String {
    // Name a condition by the settings that vary across the sweep (the legend stays short).
    let varies = |i: usize| {
        rows.iter()
            .any(|r| r.0.settings[i] != rows[0].0.settings[i])
    };
    let varying: Vec<usize> = (1..rows.first().map_or(1, |r| r.0.settings.len()))
        .filter(|&i| varies(i))
        .collect();
    let condition = |p: &Point| {
        let rest: Vec<String> = varying
            .iter()
            .map(|&i| {
                let key = &p.settings[i].0;
                let short = key.rsplit('.').next().unwrap_or(key);
                format!("{short}={}", p.settings[i].1)
            })
            .collect();
        if rest.is_empty() {
            "all".to_string()
        } else {
            rest.join(" ")
        }
    };
    let mut groups: Vec<crate::figure::PointGroup> = Vec::new();
    for (p, broadcasts, bound, _) in rows {
        let name = condition(p);
        let point = (*broadcasts, *bound, p.settings[0].1.clone());
        match groups.iter_mut().find(|g| g.0 == name) {
            Some(g) => g.1.push(point),
            None => groups.push((name, vec![point])),
        }
    }
    for g in &mut groups {
        g.1.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    crate::figure::point_chart(
        &format!(
            "Broadcasts against the coordination-error bound (points: {})",
            rows.first().map_or("k_c", |r| r.0.settings[0].0.as_str())
        ),
        "broadcasts (all vehicles, mean over seeds)",
        "coordination-error bound |zeta| (rad on circles, m on lines)",
        &groups,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn value_lists_and_ranges() {
        assert_eq!(
            parse_values("0.05:0.2:0.05").unwrap(),
            vec!["0.05", "0.10", "0.15", "0.20"]
        );
        assert_eq!(parse_values("0,0.1,0.3").unwrap(), vec!["0", "0.1", "0.3"]);
        assert_eq!(parse_values("0:2:1").unwrap(), vec!["0", "1", "2"]);
        assert!(
            parse_values("1:0:1").is_err()
                && parse_values("a:b").is_err()
                && parse_values("").is_err()
        );
    }
}
