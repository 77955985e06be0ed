//! The figures of a run (`shoal run` writes them; `shoal plot RUN_DIR` redraws them): the
//! trajectories with the paths and the target, cross-track error, speeds, coordination error,
//! broadcast instants (as Fig. 6.16) and a channel timeline. Drawn with [`crate::figure`] from
//! the run's own series, so they are as deterministic as the run.

use crate::rundata::RunData;
use crate::scenario::Scenario;
use std::path::Path;

use crate::figure::{line_chart, raster_chart};

/// The figures written so far, in order, for the list `shoal plot` prints.
struct Written<'a> {
    out: &'a Path,
    files: Vec<String>,
}

impl Written<'_> {
    fn put(&mut self, name: &str, svg: String) -> std::io::Result<()> {
        std::fs::write(self.out.join(name), svg)?;
        self.files.push(name.to_string());
        Ok(())
    }
}

/// Draw every figure of the run in `out`; returns the files written.
pub fn plot_run(out: &Path, s: &Scenario, data: &RunData) -> std::io::Result<Vec<String>> {
    let names = s.node_names();
    let mut w = Written { out, files: vec![] };
    w.put("fig-trajectories.svg", trajectories(s, data, &names))?;
    if !s.vehicles.is_empty() {
        w.put("fig-cross-track.svg", cross_track(s, data, &names))?;
        w.put("fig-speeds.svg", speeds(s, data, &names))?;
    }
    let distances = crate::report::distance_series(data, s);
    if !distances.is_empty() {
        w.put("fig-target-distance.svg", target_distance(&distances))?;
    }
    if s.tracking.is_some() && s.vehicles.len() < names.len() {
        w.put("fig-target-speed.svg", target_speed(s, data, &names))?;
    }
    if s.coordination.is_some() {
        w.put("fig-coordination.svg", coordination(s, data))?;
    }
    w.put("fig-broadcasts.svg", broadcasts(s, data, &names))?;
    w.put("fig-channel.svg", channel(s, data, &names))?;
    crate::replay::write_replay(out, s, data)?;
    w.files.push("replay.html".to_string());
    Ok(w.files)
}

/// Trajectories with the paths (dashed) and the target.
fn trajectories(s: &Scenario, data: &RunData, names: &[String]) -> String {
    let mut series = Vec::new();
    let mut dashed = Vec::new();
    for (i, n) in names.iter().enumerate() {
        series.push((n.clone(), data.trace(i).pairs("x_m", "y_m")));
        dashed.push(false);
    }
    for (name, dp) in crate::fleet::drawn_paths(s) {
        // A tracker's path where its target ended the run.
        let pts = match dp.anchor {
            None => dp.points_m.clone(),
            Some(k) => {
                let end = data.trace(k).pairs("x_m", "y_m");
                let t_end = data.trace(k).pairs("t_s", "t_s");
                match (end.last(), t_end.last()) {
                    (Some(p), Some(t)) => dp.placed([p.0, p.1], t.0),
                    _ => continue,
                }
            }
        };
        let label = if dp.anchor.is_some() {
            format!("path {} (at the end)", name)
        } else {
            format!("path {name}")
        };
        series.push((label, pts.into_iter().map(|q| (q[0], q[1])).collect()));
        dashed.push(true);
    }
    line_chart(
        "Trajectories (dashed: paths)",
        "x (m)",
        "y (m)",
        &series,
        true,
        &dashed,
    )
}

/// One series per vehicle of the trace column `col` against time.
fn per_vehicle(
    s: &Scenario,
    data: &RunData,
    names: &[String],
    col: &str,
) -> Vec<(String, Vec<(f64, f64)>)> {
    (0..s.vehicles.len())
        .map(|i| (names[i].clone(), data.trace(i).pairs("t_s", col)))
        .collect()
}

fn cross_track(s: &Scenario, data: &RunData, names: &[String]) -> String {
    line_chart(
        "Cross-track error",
        "time (s)",
        "cross-track error e (m)",
        &per_vehicle(s, data, names, "cross_track_error_m"),
        false,
        &[],
    )
}

fn speeds(s: &Scenario, data: &RunData, names: &[String]) -> String {
    line_chart(
        "Surge speed",
        "time (s)",
        "surge u (m/s)",
        &per_vehicle(s, data, names, "surge_mps"),
        false,
        &[],
    )
}

fn target_distance(distances: &[(String, Vec<(f64, f64)>)]) -> String {
    line_chart(
        "Distance to the target less the radius (error in relation to {P}, Fig. 6.12)",
        "time (s)",
        "distance - R (m)",
        distances,
        false,
        &[],
    )
}

/// Target speeds (Algorithm 1 lowers them, Fig. 6.15a).
fn target_speed(s: &Scenario, data: &RunData, names: &[String]) -> String {
    let targets: Vec<(String, Vec<(f64, f64)>)> = (s.vehicles.len()..names.len())
        .map(|i| (names[i].clone(), data.trace(i).pairs("t_s", "speed_mps")))
        .collect();
    line_chart(
        "Target speed (Algorithm 1, Fig. 6.15a)",
        "time (s)",
        "speed (m/s)",
        &targets,
        false,
        &[],
    )
}

fn coordination(s: &Scenario, data: &RunData) -> String {
    let zeta = crate::report::zeta_series(data, s);
    line_chart(
        "Coordination error zeta_i = gamma_i - mean of neighbours (4.20)",
        "time (s)",
        "zeta (gamma units)",
        &zeta,
        false,
        &[],
    )
}

/// Broadcast instants.
fn broadcasts(s: &Scenario, data: &RunData, names: &[String]) -> String {
    let rows: Vec<(String, Vec<(f64, usize)>)> = names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let times = data.broadcast_times_s.get(i).map_or(&[][..], |t| t);
            (n.clone(), times.iter().map(|&t| (t, 0)).collect())
        })
        .collect();
    raster_chart(
        "Broadcast instants (as Fig. 6.16)",
        &rows,
        &["broadcast"],
        s.sim.duration_s,
    )
}

/// Channel timeline: per receiver, deliveries and drops by reason, at t_rx (or t_handed).
fn channel(s: &Scenario, data: &RunData, names: &[String]) -> String {
    let mut classes: Vec<String> = vec!["delivered".into()];
    let mut rows: Vec<(String, Vec<(f64, usize)>)> =
        names.iter().map(|n| (n.clone(), vec![])).collect();
    for r in &data.packets {
        let class = r.reason.map_or("delivered", |x| x.as_str());
        let c = match classes.iter().position(|x| x == class) {
            Some(c) => c,
            None => {
                classes.push(class.to_string());
                classes.len() - 1
            }
        };
        let (who, t) = match r.dst {
            None => (r.src, r.t_handed),
            Some(d) => (d, r.t_rx.unwrap_or(0.0)),
        };
        if let Some(row) = rows.get_mut(who as usize) {
            row.1.push((t, c));
        }
    }
    let class_refs: Vec<&str> = classes.iter().map(|c| c.as_str()).collect();
    raster_chart(
        "Channel: receptions by outcome (sender drops on the sender's row)",
        &rows,
        &class_refs,
        s.sim.duration_s,
    )
}
