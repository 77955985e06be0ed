//! The coordination error of a run (thesis (4.20)), from the traces: its series for the
//! figure and its figures for `summary.json`.

use crate::rundata::RunData;
use crate::scenario::Scenario;
use serde::Serialize;

/// The coordination error (4.20) of every coordinated vehicle over time, by name: per vehicle,
/// (t, zeta_i(t)), zeta_i = gamma_i − mean of the neighbours' gamma_j, each difference to the
/// nearest lap on a closed path, with every gamma from the vehicle's true projection (the
/// trace's `along_track_m`, on the path in the frame it follows; ground truth, which no
/// vehicle has), not from its navigation gamma; NaN where a vehicle has no projection yet
/// (a tracker on its approach). Over the ticks every trace has.
pub fn zeta_series(data: &RunData, s: &Scenario) -> Vec<(String, Vec<(f64, f64)>)> {
    zeta_series_of(&|i| data.trace(i), s)
}

/// [`zeta_series`] of the traces `trace` gives by node index.
fn zeta_series_of<'a>(
    trace: &dyn Fn(usize) -> &'a shoal_runtime::trace::Trace,
    s: &Scenario,
) -> Vec<(String, Vec<(f64, f64)>)> {
    use shoal_agents::coordination::{coordination_error, GammaTrack};
    use shoal_agents::vehicle::gamma_map;
    let adj = crate::fleet::vehicle_graph(s);
    let members: Vec<usize> = (0..s.vehicles.len())
        .filter(|&i| crate::fleet::coordinated(s, i))
        .collect();
    let maps: Vec<_> = members
        .iter()
        .map(|&i| {
            let cfg = &s.vehicles[i];
            let path = cfg.path.as_ref().map(|p| p.build(cfg.speed_mps));
            gamma_map(cfg, path.as_ref())
        })
        .collect();
    let gammas: Vec<Vec<(f64, f64)>> = members
        .iter()
        .zip(&maps)
        .map(|(&i, map)| {
            let mut track = GammaTrack::new(*map);
            let trace = trace(i);
            // Row by row (a tracker's approach has no projection), so that tick k is the
            // same instant in every vehicle's series.
            trace
                .pairs_by_row("t_s", "t_s")
                .into_iter()
                .zip(trace.pairs_by_row("t_s", "along_track_m"))
                .filter_map(|(t, along)| {
                    let (t, _) = t?;
                    Some((t, along.map_or(f64::NAN, |(_, a)| track.gamma(a))))
                })
                .collect()
        })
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
                    let own = gammas[a][k].1;
                    (gammas[a][k].0, coordination_error(own, &nb, maps[a].lap()))
                })
                .collect();
            (s.vehicles[members[a]].name.clone(), series)
        })
        .collect()
}

/// `summary.json` → `coordination`: the fleet's coordination error over the run.
#[derive(Debug, Clone, Serialize)]
pub struct CoordinationReport {
    pub graph_connected: bool,
    pub formation_threshold: f64,
    /// After which every |zeta_i| stays below the threshold; None if never.
    pub time_to_formation_s: Option<f64>,
    pub zeta_bound_final_window: Option<f64>,
    pub zeta_rms_final_window: Option<f64>,
    pub final_window_from_s: f64,
    /// Per coordinated vehicle (`nodes.<name>.coordination`), by name.
    #[serde(skip)]
    pub vehicles: Vec<(String, VehicleCoordination)>,
}

/// `summary.json` → `nodes.<name>.coordination`.
#[derive(Debug, Clone, Serialize)]
pub struct VehicleCoordination {
    pub zeta_bound_final_window: Option<f64>,
    pub zeta_rms_final_window: Option<f64>,
    /// After which its |zeta_i| stays below the threshold.
    pub time_to_formation_s: Option<f64>,
}

/// Summary figures of the coordination error over the run.
// Indexing by tick across every vehicle's series reads better than zipped iterators here.
#[allow(clippy::needless_range_loop)]
pub fn coordination_report(data: &RunData, s: &Scenario, threshold: f64) -> CoordinationReport {
    let (names, zetas): (Vec<String>, Vec<Vec<(f64, f64)>>) =
        zeta_series_of(&|i| data.summary_trace(i), s)
            .into_iter()
            .unzip();
    let n = zetas.len();
    let ticks = zetas.iter().map(|g| g.len()).min().unwrap_or(0);
    let final_from = s.final_window_from_s();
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
            // No projection yet (NaN) is not formation.
            worst = if z.is_nan() {
                f64::INFINITY
            } else {
                worst.max(z.abs())
            };
            if z.is_nan() || z.abs() >= threshold {
                last_bad_i[i] = Some(t);
            }
            if t >= final_from && !z.is_nan() {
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
        // The tick after the last bad one, as every tick's time is stamped (not t + tick_s,
        // which rounds twice).
        Some(t) if t < end => Some(shoal_base::tick_time_s(
            (t / s.sim.tick_s).round() as u64 + 1,
            s.sim.tick_s,
        )),
        _ => None,
    };
    let formation = formation_time(last_bad);
    let vehicles = names
        .iter()
        .enumerate()
        .map(|(i, name)| {
            let v = VehicleCoordination {
                zeta_bound_final_window: (count > 0).then_some(bound[i]),
                zeta_rms_final_window: (count > 0).then(|| (sum_sq[i] / count as f64).sqrt()),
                time_to_formation_s: formation_time(last_bad_i[i]),
            };
            (name.clone(), v)
        })
        .collect();
    CoordinationReport {
        graph_connected: shoal_agents::coordination::connected(&crate::fleet::coordination_graph(
            s,
        )),
        formation_threshold: threshold,
        time_to_formation_s: formation,
        zeta_bound_final_window: (count > 0).then(|| bound.iter().cloned().fold(0.0, f64::max)),
        zeta_rms_final_window: (count > 0)
            .then(|| (sum_sq.iter().sum::<f64>() / (count as f64 * n as f64)).sqrt()),
        final_window_from_s: final_from,
        vehicles,
    }
}
