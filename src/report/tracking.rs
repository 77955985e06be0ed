//! Target tracking figures of a run (chapters 5 and 6), from the traces.

use crate::rundata::RunData;
use crate::scenario::Scenario;
use serde::Serialize;
use std::collections::BTreeMap;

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
    /// From the traces `trace` gives by node index.
    fn read<'a>(
        trace: &dyn Fn(usize) -> &'a shoal_runtime::trace::Trace,
        s: &Scenario,
    ) -> Option<Self> {
        use shoal_agents::config::PathConfig;
        let t = s.tracking.as_ref()?;
        let names = s.node_names();
        let target = trace(names.iter().position(|n| *n == t.target)?);
        let times_s = target.pairs("t_s", "t_s").iter().map(|x| x.0).collect();
        let target_m = target.pairs("x_m", "y_m");
        let trackers = (0..s.vehicles.len())
            .filter(|&i| s.is_tracker(i))
            .map(|i| {
                let v = &s.vehicles[i];
                let trace = trace(i);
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
    TrackingTraces::read(&|i| data.trace(i), s).map_or_else(Vec::new, |t| t.distances())
}

/// `summary.json` → `tracking`.
#[derive(Debug, Clone, Serialize)]
pub struct TrackingReport {
    pub target: String,
    pub ideal: bool,
    pub trackers: BTreeMap<String, TrackerReport>,
    /// Largest departure of an angular gap between trackers about the target from 2π/N.
    pub spread_error_final_window_rad: Option<f64>,
}

/// `summary.json` → `tracking.trackers.<name>`.
#[derive(Debug, Clone, Serialize)]
pub struct TrackerReport {
    /// [min, max] of its distance to the true target less the circle's radius, m.
    pub distance_minus_radius_final_window_m: Option<[f64; 2]>,
    /// Its belief of the target's position against the truth, m.
    pub target_belief_error_m: Option<BeliefError>,
}

#[derive(Debug, Clone, Serialize)]
pub struct BeliefError {
    pub mean: f64,
    pub max: f64,
}

pub fn tracking_report(
    data: &RunData,
    s: &Scenario,
    t: &shoal_agents::tracking::TrackingConfig,
) -> Option<TrackingReport> {
    let traces = TrackingTraces::read(&|i| data.summary_trace(i), s)?;
    let distances = traces.distances();
    let (times, target) = (&traces.times_s, &traces.target_m);
    let final_from = s.final_window_from_s();
    let mut per = BTreeMap::new();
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
        let report = TrackerReport {
            distance_minus_radius_final_window_m: lo.is_finite().then_some([lo, hi]),
            target_belief_error_m: (err_n > 0).then(|| BeliefError {
                mean: err_sum / err_n as f64,
                max: err_max,
            }),
        };
        per.insert(tr.name.clone(), report);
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
    Some(TrackingReport {
        target: t.target.clone(),
        ideal: t.ideal,
        trackers: per,
        spread_error_final_window_rad: (samples > 0).then_some(spread),
    })
}
