//! `summary.json` (from the parts the emulator and nodes produced, and the series of the
//! run, read once) and the table on stdout.

use crate::rundata::{Parts, RunData};
use crate::scenario::Scenario;
use serde_json::{json, Map, Value};
use std::path::Path;

pub const SCHEMA_VERSION: u32 = 1;

/// Write `summary.json` from the parts and the run's series, remove `parts/` (if any), and
/// return the summary. `process_deaths` are nodes the launcher saw die, with how (e.g.
/// "killed by signal 9").
pub fn write_summary(
    out: &Path,
    s: &Scenario,
    process_deaths: &[(String, String)],
    parts: &Parts,
    data: &RunData,
) -> std::io::Result<Value> {
    let channel = parts.channel.as_ref();
    let names = s.node_names();
    let mut nodes = Map::new();
    for (i, name) in names.iter().enumerate() {
        let kind = if i < s.vehicles.len() {
            "vehicle"
        } else {
            "target"
        };
        let mut n = Map::new();
        n.insert("kind".into(), json!(kind));
        if let Some(c) = channel
            .as_ref()
            .and_then(|c| c["channel"]["nodes"].get(name))
        {
            for (k, v) in c.as_object().into_iter().flatten() {
                n.insert(k.clone(), v.clone());
            }
        }
        match parts.nodes.get(i).and_then(|p| p.as_ref()) {
            Some(p) => {
                for k in [
                    "broadcasts",
                    "broadcasts_by_kind",
                    "broadcast_times_s",
                    "received",
                    "decode_errors",
                    "news",
                    "mission",
                    "ticks",
                ] {
                    n.insert(k.into(), p[k].clone());
                }
                n.insert("process".into(), json!("finished"));
            }
            None => {
                n.insert("process".into(), json!("died"));
            }
        }
        nodes.insert(name.clone(), Value::Object(n));
    }
    let dead: Vec<Value> = channel
        .and_then(|c| c["dead_nodes"].as_array().cloned())
        .unwrap_or_default()
        .into_iter()
        .map(|mut d| {
            let name = d["name"].as_str().unwrap_or("").to_string();
            if let Some((_, how)) = process_deaths.iter().find(|(n, _)| *n == name) {
                d["how"] = json!(how);
            }
            d
        })
        .collect();
    let coordination = s
        .coordination
        .as_ref()
        .map(|c| coordination_summary(data, s, c.formation_threshold));
    if let Some(Value::Object(c)) = &coordination {
        for (name, v) in c
            .get("vehicles")
            .and_then(|v| v.as_object())
            .into_iter()
            .flatten()
        {
            if let Some(Value::Object(n)) = nodes.get_mut(name) {
                n.insert("coordination".into(), v.clone());
            }
        }
    }
    let tracking = s
        .tracking
        .as_ref()
        .map(|t| tracking_summary(data, s, t))
        .unwrap_or(Value::Null);
    let summary = json!({
        "schema_version": SCHEMA_VERSION,
        "scenario": s.name,
        "seed": s.seed,
        "duration_s": s.sim.duration_s,
        "tick_s": s.sim.tick_s,
        "completed": channel.map(|c| c["completed"].clone()).unwrap_or(json!(false)),
        "ticks_run": channel.map(|c| c["ticks_run"].clone()).unwrap_or(Value::Null),
        "latency_bound_ticks": channel.map(|c| c["latency_bound_ticks"].clone()).unwrap_or(Value::Null),
        "sync_windows": channel.map(|c| c["sync_windows"].clone()).unwrap_or(Value::Null),
        "dead_nodes": dead,
        "nodes": nodes,
        "links": channel.map(|c| c["channel"]["links"].clone()).unwrap_or(json!([])),
        "totals": channel.map(|c| c["channel"]["totals"].clone()).unwrap_or(Value::Null),
        "coordination": coordination.map(|mut c| { if let Some(o) = c.as_object_mut() { o.remove("vehicles"); } c }).unwrap_or(Value::Null),
        "tracking": tracking,
    });
    std::fs::write(
        out.join("summary.json"),
        serde_json::to_string_pretty(&summary).expect("json") + "\n",
    )?;
    let _ = std::fs::remove_dir_all(out.join("parts"));
    Ok(summary)
}

fn num(v: &Value) -> String {
    match v {
        Value::Number(n) => {
            if let Some(f) = n.as_f64().filter(|_| !n.is_u64()) {
                format!("{f:.3}")
            } else {
                n.to_string()
            }
        }
        Value::Null => "-".into(),
        v => v.to_string(),
    }
}

/// The short table printed at the end of a run.
pub fn table(summary: &Value) -> String {
    let mut out = format!(
        "{:<12} {:<8} {:>6} {:>6} {:>6} {:>8} {:>8} {:>9}  {}\n",
        "node",
        "kind",
        "sent",
        "bcasts",
        "coord",
        "rx_ok",
        "rx_drop",
        "xtrack_rms",
        "drops by reason"
    );
    if let Some(nodes) = summary["nodes"].as_object() {
        for (name, n) in nodes {
            let drops = n["dropped"]
                .as_object()
                .map(|m| {
                    m.iter()
                        .map(|(k, v)| format!("{k}={v}"))
                        .collect::<Vec<_>>()
                        .join(" ")
                })
                .unwrap_or_default();
            let rx_drop: u64 = n["dropped"]
                .as_object()
                .map(|m| m.values().filter_map(|v| v.as_u64()).sum())
                .unwrap_or(0);
            out.push_str(&format!(
                "{:<12} {:<8} {:>6} {:>6} {:>6} {:>8} {:>8} {:>9}  {}{}\n",
                name,
                n["kind"].as_str().unwrap_or(""),
                num(&n["sent"]),
                num(&n["broadcasts"]),
                num(&n["broadcasts_by_kind"]["coordination"]),
                num(&n["delivered"]),
                rx_drop,
                num(&n["mission"]["cross_track_error_m"]["rms"]),
                drops,
                if n["process"] == "died" {
                    "  [process died]"
                } else {
                    ""
                }
            ));
        }
    }
    let t = &summary["totals"];
    out.push_str(&format!(
        "delivered {} of {} reception attempts (ratio {}); {} synchronisations; completed: {}\n",
        num(&t["delivered"]),
        num(&t["reception_attempts"]),
        num(&t["delivered_ratio"]),
        num(&summary["sync_windows"]),
        summary["completed"]
    ));
    let c = &summary["coordination"];
    if c.is_object() {
        out.push_str(&format!(
            "coordination: |zeta| bound over the final window {}, formation from {} s\n",
            num(&c["zeta_bound_final_window"]),
            num(&c["time_to_formation_s"])
        ));
    }
    let tr = &summary["tracking"];
    if let Some(trackers) = tr["trackers"].as_object() {
        let (mut lo, mut hi, mut belief) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
        for v in trackers.values() {
            let d = &v["distance_minus_radius_final_window_m"];
            if let (Some(a), Some(b)) = (d[0].as_f64(), d[1].as_f64()) {
                lo = lo.min(a);
                hi = hi.max(b);
            }
            belief = belief.max(v["target_belief_error_m"]["mean"].as_f64().unwrap_or(0.0));
        }
        let band = if lo.is_finite() {
            format!("[{lo:+.3}, {hi:+.3}] m")
        } else {
            "-".into()
        };
        out.push_str(&format!(
            "tracking {}: distance to it less the radius {band}, spread error {} rad, belief error (mean, worst tracker) {belief:.3} m{}\n",
            tr["target"].as_str().unwrap_or(""),
            num(&tr["spread_error_final_window_rad"]),
            if tr["ideal"] == true { " (ideal knowledge)" } else { "" },
        ));
    }
    out
}

/// Per vehicle, (t, zeta_i(t)): the true coordination error zeta_i = gamma_i − mean of the
/// neighbours' gamma_j (4.20), from every vehicle's trace (ground truth, which no vehicle has),
/// over the ticks every trace has.
/// The coordination error (4.20) of every coordinated vehicle over time, by name.
pub fn zeta_series(data: &RunData, s: &Scenario) -> Vec<(String, Vec<(f64, f64)>)> {
    let adj = crate::fleet::vehicle_graph(s);
    let members: Vec<usize> = (0..s.vehicles.len())
        .filter(|&i| crate::fleet::coordinated(s, i))
        .collect();
    let gammas: Vec<Vec<(f64, f64)>> = members
        .iter()
        .map(|&i| data.trace(i).pairs("t_s", "gamma"))
        .collect();
    let ticks = gammas.iter().map(|g| g.len()).min().unwrap_or(0);
    (0..members.len())
        .map(|a| {
            let series = (0..ticks)
                .map(|k| {
                    let nb: Vec<f64> = (0..members.len())
                        .filter(|&b| adj[members[a]][members[b]])
                        .map(|b| gammas[b][k].1)
                        .collect();
                    (
                        gammas[a][k].0,
                        shoal_agents::coordination::coordination_error(gammas[a][k].1, &nb),
                    )
                })
                .collect();
            (s.vehicles[members[a]].name.clone(), series)
        })
        .collect()
}

/// Mission figures of target tracking, from the traces (ground truth): each tracker's
/// distance to the true target less the circle's radius, how well spread the trackers are
/// around it (the largest departure of an angular gap from 2π/N), and how far each tracker's
/// belief of the target was from the truth (what a lossy, slow channel costs).
/// The traces a tracking summary reads, read once: the target's true track and, per tracker,
/// its true track, its belief of the target and its circle's radius (None on other paths).
struct TrackingTraces {
    times_s: Vec<f64>,
    target_m: Vec<(f64, f64)>,
    trackers: Vec<TrackerTrace>,
}

struct TrackerTrace {
    name: String,
    radius_m: Option<f64>,
    position_m: Vec<(f64, f64)>,
    /// Row-aligned: None before the tracker heard of the target.
    belief_m: Vec<Option<(f64, f64)>>,
}

impl TrackingTraces {
    fn read(data: &RunData, s: &Scenario) -> Option<Self> {
        use shoal_agents::config::PathConfig;
        let t = s.tracking.as_ref()?;
        let names = s.node_names();
        let target = data.trace(names.iter().position(|n| *n == t.target)?);
        let times_s = target.pairs("t_s", "t_s").iter().map(|x| x.0).collect();
        let target_m = target.pairs("x_m", "y_m");
        let trackers = (0..s.vehicles.len())
            .filter(|&i| s.is_tracker(i))
            .map(|i| {
                let v = &s.vehicles[i];
                let trace = data.trace(i);
                TrackerTrace {
                    name: v.name.clone(),
                    radius_m: match &v.path {
                        _ if v.guidance.is_encircle() => Some(t.encircle.radius_m),
                        Some(PathConfig::Circle(c)) => Some(c.radius_m),
                        _ => None,
                    },
                    position_m: trace.pairs("x_m", "y_m"),
                    belief_m: trace.pairs_by_row("target_est_x_m", "target_est_y_m"),
                }
            })
            .collect();
        Some(Self {
            times_s,
            target_m,
            trackers,
        })
    }

    /// Per tracker on a circle, its distance to the true target less the radius over time.
    fn distances(&self) -> Vec<(String, Vec<(f64, f64)>)> {
        self.trackers
            .iter()
            .filter_map(|tr| {
                let r = tr.radius_m?;
                let d = tr
                    .position_m
                    .iter()
                    .zip(&self.target_m)
                    .zip(&self.times_s)
                    .map(|((q, c), w)| (*w, (q.0 - c.0).hypot(q.1 - c.1) - r))
                    .collect();
                Some((tr.name.clone(), d))
            })
            .collect()
    }
}

/// Per tracker on a circle, its distance to the true target less the radius over time, m:
/// the error in relation to {P} (Fig. 6.12), from the traces.
pub fn distance_series(data: &RunData, s: &Scenario) -> Vec<(String, Vec<(f64, f64)>)> {
    TrackingTraces::read(data, s).map_or_else(Vec::new, |t| t.distances())
}

fn tracking_summary(
    data: &RunData,
    s: &Scenario,
    t: &shoal_agents::tracking::TrackingConfig,
) -> Value {
    let Some(traces) = TrackingTraces::read(data, s) else {
        return Value::Null;
    };
    let distances = traces.distances();
    let (times, target) = (&traces.times_s, &traces.target_m);
    let final_from = s.sim.duration_s - s.sim.final_window_s;
    let mut per = Map::new();
    for tr in &traces.trackers {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        if let Some((_, d)) = distances.iter().find(|(n, _)| *n == tr.name) {
            for &(_, e) in d.iter().filter(|(when, _)| *when >= final_from) {
                lo = lo.min(e);
                hi = hi.max(e);
            }
        }
        let (mut err_sum, mut err_max, mut err_n) = (0.0, 0.0f64, 0u64);
        for (b, c) in tr.belief_m.iter().zip(target) {
            if let Some(b) = b {
                let e = (b.0 - c.0).hypot(b.1 - c.1);
                err_sum += e;
                err_max = err_max.max(e);
                err_n += 1;
            }
        }
        per.insert(
            tr.name.clone(),
            json!({
                "distance_minus_radius_final_window_m": lo.is_finite().then(|| json!([lo, hi])),
                "target_belief_error_m": (err_n > 0).then(|| json!({ "mean": err_sum / err_n as f64, "max": err_max })),
            }),
        );
    }
    // Spread: angular gaps of the trackers about the true target.
    let positions: Vec<&Vec<(f64, f64)>> = traces.trackers.iter().map(|t| &t.position_m).collect();
    let n = positions.len();
    let mut spread = 0.0f64;
    let mut samples = 0u64;
    if n >= 2 {
        let ticks = positions
            .iter()
            .map(|p| p.len())
            .min()
            .unwrap_or(0)
            .min(target.len());
        for k in 0..ticks {
            if times.get(k).copied().unwrap_or(0.0) < final_from {
                continue;
            }
            let c = target[k];
            let mut a: Vec<f64> = positions
                .iter()
                .map(|p| (p[k].1 - c.1).atan2(p[k].0 - c.0))
                .collect();
            a.sort_by(f64::total_cmp);
            let ideal = std::f64::consts::TAU / n as f64;
            for j in 0..n {
                let gap = if j + 1 < n {
                    a[j + 1] - a[j]
                } else {
                    a[0] + std::f64::consts::TAU - a[j]
                };
                spread = spread.max((gap - ideal).abs());
            }
            samples += 1;
        }
    }
    json!({
        "target": t.target,
        "ideal": t.ideal,
        "trackers": per,
        "spread_error_final_window_rad": (samples > 0).then_some(spread),
    })
}

/// Summary figures of the coordination error over the run.
// Indexing by tick across every vehicle's series reads better than zipped iterators here.
#[allow(clippy::needless_range_loop)]
fn coordination_summary(data: &RunData, s: &Scenario, threshold: f64) -> Value {
    let (names, zetas): (Vec<String>, Vec<Vec<(f64, f64)>>) =
        zeta_series(data, s).into_iter().unzip();
    let n = zetas.len();
    let ticks = zetas.iter().map(|g| g.len()).min().unwrap_or(0);
    let final_from = s.sim.duration_s - s.sim.final_window_s;
    let mut bound = vec![0.0f64; n];
    let mut sum_sq = vec![0.0f64; n];
    let mut count = 0u64;
    let mut last_bad: Option<f64> = None;
    let mut last_bad_i: Vec<Option<f64>> = vec![None; n];
    for k in 0..ticks {
        let t = zetas[0][k].0;
        let mut worst = 0.0f64;
        for i in 0..n {
            let z = zetas[i][k].1;
            worst = worst.max(z.abs());
            if z.abs() >= threshold {
                last_bad_i[i] = Some(t);
            }
            if t >= final_from {
                bound[i] = bound[i].max(z.abs());
                sum_sq[i] += z * z;
            }
        }
        if t >= final_from {
            count += 1;
        }
        if worst >= threshold {
            last_bad = Some(t);
        }
    }
    let end = if ticks > 0 {
        zetas[0][ticks - 1].0
    } else {
        0.0
    };
    let formation_time = |last: Option<f64>| match last {
        None if ticks > 0 => Some(0.0),
        Some(t) if t < end => Some(t + s.sim.tick_s),
        _ => None,
    };
    let formation = formation_time(last_bad);
    let vehicles: Map<String, Value> = names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            (
                name.clone(),
                json!({
                    "zeta_bound_final_window": (count > 0).then_some(bound[i]),
                    "zeta_rms_final_window": (count > 0).then(|| (sum_sq[i] / count as f64).sqrt()),
                    "time_to_formation_s": formation_time(last_bad_i[i]),
                }),
            )
        })
        .collect();
    json!({
        "graph_connected": shoal_agents::coordination::connected(&crate::fleet::vehicle_graph(s)),
        "formation_threshold": threshold,
        "time_to_formation_s": formation,
        "zeta_bound_final_window": (count > 0).then(|| bound.iter().cloned().fold(0.0, f64::max)),
        "zeta_rms_final_window": (count > 0).then(|| (sum_sq.iter().sum::<f64>() / (count as f64 * n as f64)).sqrt()),
        "final_window_from_s": final_from,
        "vehicles": vehicles,
    })
}
