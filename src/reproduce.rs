//! `shoal reproduce`: the thesis' Tables 6.1–6.3 (cross-track error convergence regions of
//! cooperative moving-path following with MEDUSA vehicles), run again and printed beside the
//! thesis' bounds. Every run is the shipped Fig. 6.5 scenario with one condition changed; the
//! runs are independent and go in parallel, in memory (the in-process mode's code paths).

use crate::scenario::{self, Scenario};
use serde_json::{json, Value};
use shoal_agents::config::{EllipsePath, PathConfig};

/// The base scenario (embedded, so that the command works from any folder).
const BASE_FILE: &str = "scenarios/thesis/fig6-05-cmpf-medusa.toml";
const BASE: &str = include_str!("../scenarios/thesis/fig6-05-cmpf-medusa.toml");

/// The agreement the issue asks of Tables 6.1 (R = 4..10 m) and 6.2, m.
pub const TOLERANCE_M: f64 = 0.10;
/// Table 6.3's ellipse: semi-axes along the x and y axes of {P}, m.
pub const ELLIPSE_SEMI_AXES_M: [f64; 2] = [4.5, 5.5];
/// The agreement asked of Table 6.3 (the ellipse), m.
pub const ELLIPSE_TOLERANCE_M: f64 = 0.25;

/// The tolerance a table's rows are judged by, m.
fn tolerance_m(table: &str) -> f64 {
    if table == "6.3" {
        ELLIPSE_TOLERANCE_M
    } else {
        TOLERANCE_M
    }
}

#[derive(Debug, Clone)]
struct Case {
    table: &'static str,
    condition: String,
    /// The thesis' lower and upper bound, m.
    thesis: (f64, f64),
    /// Whether the issue expects agreement within the tolerance.
    expected: bool,
    radius_m: f64,
    ellipse: bool,
    target_velocity_mps: [f64; 2],
    frame_rate_rad_s: f64,
}

fn cases(table: Option<&str>) -> Vec<Case> {
    let mut v = Vec::new();
    let base = |t: &'static str, condition: String, thesis, expected| Case {
        table: t,
        condition,
        thesis,
        expected,
        radius_m: 5.0,
        ellipse: false,
        target_velocity_mps: [0.05, 0.05],
        frame_rate_rad_s: 0.0,
    };
    let t61 = [
        (2.0, -0.12, 1.25),
        (3.0, -1.50, 1.31),
        (4.0, -0.47, 0.45),
        (5.0, -0.40, 0.40),
        (6.0, -0.30, 0.29),
        (7.0, -0.26, 0.24),
        (8.0, -0.23, 0.21),
        (9.0, -0.20, 0.18),
        (10.0, -0.18, 0.16),
    ];
    for (r, lo, hi) in t61 {
        v.push(Case {
            radius_m: r,
            ..base("6.1", format!("R = {r} m"), (lo, hi), r >= 4.0)
        });
    }
    let t62 = [
        (0.05, -0.40, 0.40),
        (0.07, -0.63, 0.63),
        (0.10, -0.95, 0.95),
        (0.12, -1.22, 1.20),
        (0.15, -1.63, 1.56),
    ];
    for (s, lo, hi) in t62 {
        v.push(Case {
            target_velocity_mps: [s, s],
            ..base("6.2", format!("v_P = [{s:.2}, {s:.2}] m/s"), (lo, hi), true)
        });
    }
    let t63 = [
        (0.00, 0.00, -0.90, 0.90),
        (0.00, 0.05, -1.00, 1.00),
        (0.02, 0.05, -1.75, 1.50),
        (0.02, 0.10, -2.30, 2.00),
        (0.02, 0.15, -2.80, 2.60),
        (0.06, 0.05, -1.75, 1.50),
        (0.10, 0.05, -1.75, 1.85),
    ];
    for (w, s, lo, hi) in t63 {
        v.push(Case {
            ellipse: true,
            target_velocity_mps: [s, s],
            frame_rate_rad_s: w,
            ..base(
                "6.3",
                format!("ellipse, omega_P = {w:.2} rad/s, v_P = [{s:.2}, {s:.2}] m/s"),
                (lo, hi),
                // The rows without rotation agree; the rotating ones do not (docs/fidelity-ch4-ch6.md).
                w == 0.0,
            )
        });
    }
    v.retain(|c| table.is_none_or(|t| t == c.table));
    v
}

/// The Fig. 6.5 scenario under one case's condition. The speeds stay those of the thesis in
/// m/s (v_r = 0.6, k_e = 0.2), so their values in gamma's units (rad/s) scale with 1/R.
fn scenario_for(c: &Case, overrides: &[scenario::Override]) -> Result<Scenario, String> {
    let mut s = scenario::load_str(BASE_FILE, BASE, overrides)
        .map_err(|e| e.to_string())?
        .scenario;
    let scale = c.radius_m;
    let coord = s
        .coordination
        .as_mut()
        .ok_or("the base has [coordination]")?;
    coord.v_r = 0.6 / scale;
    if let shoal_agents::coordination::LawConfig::Tanh(law) = &mut coord.law {
        law.k_e = 0.2 / scale;
    }
    let n = s.vehicles.len();
    for (i, v) in s.vehicles.iter_mut().enumerate() {
        let Some(PathConfig::Circle(circle)) = &mut v.path else {
            return Err("the base's vehicles follow circles".into());
        };
        if c.ellipse {
            // "axis lengths of 4.5 m and 5.5 m", read as semi-axes about the R = 5 m circle, in
            // that order along x and y. The thesis gives no orientation; it matters only for the
            // translating rows (v_P = [0.05, 0.05] at 45° to the axes), and the one of them that
            // does not rotate picks it: [4.5, 5.5] gives [−1.08, +1.00] m against ±1.00, the
            // major axis along x [−1.15, +1.49] (docs/fidelity-ch4-ch6.md, Table 6.3).
            v.path = Some(PathConfig::Ellipse(EllipsePath {
                center_m: circle.center_m,
                semi_axes_m: ELLIPSE_SEMI_AXES_M,
                rotation_deg: 0.0,
                clockwise: circle.clockwise,
                speeds_mps: circle.speeds_mps.clone(),
            }));
        } else {
            circle.radius_m = c.radius_m;
        }
        // Uniform formation: vehicle i a third of the path ahead of vehicle i − 1.
        let lap_m = v
            .path
            .as_ref()
            .map_or(0.0, |p| p.build(v.speed_mps).length_m());
        v.gamma_offset = -(i as f64) * lap_m / n as f64 / v.gamma_scale_m();
    }
    let t = s.targets.first_mut().ok_or("the base has a target")?;
    t.velocity_mps = c.target_velocity_mps;
    t.frame_rate_rad_s = c.frame_rate_rad_s;
    Ok(s)
}

/// The fleet's cross-track band over the final window: the lowest minimum and highest maximum.
fn band(s: &Scenario) -> Result<(f64, f64), String> {
    let nodes = crate::inprocess::simulate(s)?;
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for n in &nodes {
        let shoal_agents::Mission::Vehicle(m) = &n.mission else {
            continue;
        };
        let e = &m.cross_track_error_m;
        let (Some(a), Some(b)) = (e.min, e.max) else {
            return Err(format!("{}: no steady-state window", n.name));
        };
        lo = lo.min(a);
        hi = hi.max(b);
    }
    Ok((lo, hi))
}

/// One run's band, or why it has none.
type BandResult = Result<(f64, f64), String>;

pub struct ReproduceArgs {
    pub table: Option<String>,
    pub overrides: Vec<scenario::Override>,
    pub json: bool,
    pub jobs: usize,
}

pub fn run(a: &ReproduceArgs) -> i32 {
    if let Some(t) = &a.table {
        if !["6.1", "6.2", "6.3"].contains(&t.as_str()) {
            eprintln!("shoal reproduce: --table {t:?}: allowed 6.1, 6.2, 6.3");
            return shoal_runtime::exit::BAD_INPUT;
        }
    }
    if let Err(e) = scenario::load_str(BASE_FILE, BASE, &a.overrides) {
        eprintln!("{e}");
        return shoal_runtime::exit::BAD_INPUT;
    }
    let cases = cases(a.table.as_deref());
    let t0 = std::time::Instant::now();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: std::sync::Mutex<Vec<Option<BandResult>>> =
        std::sync::Mutex::new(vec![None; cases.len()]);
    let jobs = a.jobs.max(1).min(cases.len().max(1));
    std::thread::scope(|sc| {
        for _ in 0..jobs {
            sc.spawn(|| loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                let Some(c) = cases.get(k) else { break };
                let r = scenario_for(c, &a.overrides).and_then(|s| band(&s));
                results.lock().expect("no panics while held")[k] = Some(r);
            });
        }
    });
    let results = results.into_inner().expect("threads joined");
    let mut rows = Vec::new();
    let mut failed = false;
    for (c, r) in cases.iter().zip(results) {
        match r.expect("every case ran") {
            Ok((lo, hi)) => {
                let d = (lo - c.thesis.0, hi - c.thesis.1);
                let tol = tolerance_m(c.table);
                let within = d.0.abs() <= tol && d.1.abs() <= tol;
                rows.push(json!({
                    "table": c.table, "condition": c.condition,
                    "thesis_m": [c.thesis.0, c.thesis.1], "shoal_m": [lo, hi],
                    "difference_m": [d.0, d.1], "tolerance_m": tol, "within_tolerance": within,
                    "tolerance_expected": c.expected,
                }));
            }
            Err(e) => {
                failed = true;
                eprintln!("shoal reproduce: {}: {e}", c.condition);
            }
        }
    }
    let wall = t0.elapsed().as_secs_f64();
    let parameters = match scenario::load_str(BASE_FILE, BASE, &a.overrides) {
        Ok(l) => parameters(&l.scenario),
        Err(e) => json!(e.to_string()),
    };
    let worst = worst_per_table(&rows);
    if a.json {
        let doc = json!({
            "tolerance_m": TOLERANCE_M, "wall_s": wall, "jobs": jobs,
            "parameters": parameters, "worst_per_table": worst, "rows": rows,
        });
        println!("{}", serde_json::to_string_pretty(&doc).expect("json"));
    } else {
        print!("{}", table(&rows));
        println!();
        for w in &worst {
            println!(
                "Table {}: worst deviation {:.3} m ({}) against {:.2} m over the {} rows expected",
                w["table"].as_str().unwrap_or(""),
                w["worst_m"].as_f64().unwrap_or(f64::NAN),
                w["worst_row"].as_str().unwrap_or(""),
                w["tolerance_m"].as_f64().unwrap_or(f64::NAN),
                w["rows"],
            );
        }
        println!(
            "{} runs of the Fig. 6.5 scenario in {wall:.1} s on {jobs} threads, with {}",
            rows.len(),
            describe(&parameters)
        );
    }
    if failed {
        shoal_runtime::exit::FAILURE
    } else {
        shoal_runtime::exit::OK
    }
}

/// The parameters the runs actually used (the base scenario after `--set`): the local law of
/// every tracker, its heading loop, the tick and the speeds of the coordination.
fn parameters(s: &Scenario) -> Value {
    use shoal_agents::config::{GuidanceConfig, LocalLaw, ModelConfig};
    let vehicles: Vec<Value> = s
        .vehicles
        .iter()
        .map(|v| {
            let local = match &v.guidance {
                GuidanceConfig::Cmpf(c) => match &c.local {
                    LocalLaw::Maurya(m) => json!({
                        "law": "maurya", "omega_n_rad_s": m.omega_n_rad_s, "zeta": m.zeta,
                    }),
                    LocalLaw::Los(l) => json!({ "law": "los", "lookahead_m": l.lookahead_m }),
                },
                other => json!(format!("{other:?}")),
            };
            let model = match &v.model {
                ModelConfig::Medusa(m) => {
                    let (psi, r, vmax, tau) = m.limits();
                    json!({
                        "type": "medusa", "psi_max_deg": psi, "r_max_rad_s": r,
                        "v_max_mps": vmax, "tau_max_nm": tau,
                    })
                }
                ModelConfig::Unicycle(_) => json!({ "type": "unicycle" }),
            };
            json!({ "name": v.name, "local": local, "model": model })
        })
        .collect();
    let coord = s.coordination.as_ref();
    json!({
        "tick_s": s.sim.tick_s,
        "duration_s": s.sim.duration_s,
        "final_window_s": s.sim.final_window_s,
        "v_r_mps": coord.map(|c| c.v_r * BASE_RADIUS_M),
        "vehicles": vehicles,
    })
}

/// The radius of the base scenario's circles, m (its speeds are written in rad/s on it).
const BASE_RADIUS_M: f64 = 5.0;

/// One line for the footer: the local law's parameters (one value if every tracker shares
/// it) and the heading loop.
fn describe(p: &Value) -> String {
    let vehicles = p["vehicles"].as_array().cloned().unwrap_or_default();
    let field = |f: &dyn Fn(&Value) -> String| {
        let mut all: Vec<String> = vehicles.iter().map(f).collect();
        all.dedup();
        if all.len() == 1 {
            all.remove(0)
        } else {
            format!("[{}]", all.join(", "))
        }
    };
    let local = field(&|v: &Value| {
        let l = &v["local"];
        match l["law"].as_str() {
            Some("maurya") => format!(
                "P. Maurya omega_n = {} rad/s, zeta = {}",
                l["omega_n_rad_s"], l["zeta"]
            ),
            Some("los") => format!("LOS d = {} m", l["lookahead_m"]),
            _ => l.to_string(),
        }
    });
    let model = field(&|v: &Value| {
        let m = &v["model"];
        match m["type"].as_str() {
            Some("medusa") => format!(
                "MEDUSA heading loop psi_max = {} deg, r_max = {} rad/s, v_max = {} m/s, tau_max = {} N m",
                m["psi_max_deg"], m["r_max_rad_s"], m["v_max_mps"], m["tau_max_nm"]
            ),
            _ => m.to_string(),
        }
    });
    format!("{local}; {model}; tick {} s", p["tick_s"])
}

/// The worst deviation from the thesis per table, over the rows expected to agree.
fn worst_per_table(rows: &[Value]) -> Vec<Value> {
    let mut out: Vec<Value> = Vec::new();
    for t in ["6.1", "6.2", "6.3"] {
        let mut worst: Option<(f64, &str)> = None;
        let mut n = 0;
        for r in rows.iter().filter(|r| r["table"] == t) {
            let counted = t == "6.3" || r["tolerance_expected"].as_bool() == Some(true);
            if !counted {
                continue;
            }
            n += 1;
            let d = &r["difference_m"];
            let w = d[0]
                .as_f64()
                .unwrap_or(f64::NAN)
                .abs()
                .max(d[1].as_f64().unwrap_or(f64::NAN).abs());
            if worst.is_none_or(|(m, _)| w > m) {
                worst = Some((w, r["condition"].as_str().unwrap_or("")));
            }
        }
        if let Some((w, row)) = worst {
            let tol = tolerance_m(t);
            out.push(json!({
                "table": t, "worst_m": w, "worst_row": row, "tolerance_m": tol,
                "within_tolerance": w <= tol, "rows": n,
            }));
        }
    }
    out
}

fn table(rows: &[Value]) -> String {
    let mut s = String::new();
    let mut last = "";
    for r in rows {
        let t = r["table"].as_str().unwrap_or("");
        if t != last {
            let within = format!("within {:.2} m", tolerance_m(t));
            s.push_str(&format!(
                "\nTable {t}: cross-track error convergence region, m\n{:<52} {:>15} {:>15} {:>15}  {within}\n",
                "condition", "thesis", "shoal", "difference"
            ));
            last = t;
        }
        let pair = |k: &str| {
            format!(
                "[{:+.2}, {:+.2}]",
                r[k][0].as_f64().unwrap_or(f64::NAN),
                r[k][1].as_f64().unwrap_or(f64::NAN)
            )
        };
        let verdict = match (
            r["within_tolerance"].as_bool(),
            r["tolerance_expected"].as_bool(),
        ) {
            (Some(true), _) => "yes",
            (Some(false), Some(true)) => "NO",
            _ => "no (not expected)",
        };
        s.push_str(&format!(
            "{:<52} {:>15} {:>15} {:>15}  {verdict}\n",
            r["condition"].as_str().unwrap_or(""),
            pair("thesis_m"),
            pair("shoal_m"),
            pair("difference_m"),
        ));
    }
    s
}
