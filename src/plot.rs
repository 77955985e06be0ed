//! The figures of a run (`shoal run` writes them; `shoal plot RUN_DIR` redraws them): the
//! trajectories with the paths and the target, cross-track error, speeds, coordination error,
//! broadcast instants (as Fig. 6.16) and a channel timeline. Drawn with [`crate::figure`] from
//! the run's own series, so they are as deterministic as the run.

use crate::rundata::RunData;
use crate::scenario::Scenario;
use std::path::Path;

use crate::figure::{
    figure, nice_step, node_color, raster_chart_styled, rate_chart, Band, LegendMark, Line, Marker,
    Panel, Shape,
};

/// The figures written so far, in order, for the list `shoal plot` prints.
struct Written<'a> {
    out: &'a Path,
    files: Vec<String>,
}

impl Written<'_> {
    fn put(&mut self, name: &str, svg: String) -> std::io::Result<()> {
        std::fs::write(self.out.join(name), svg)
            .map_err(|e| std::io::Error::new(e.kind(), format!("{name}: {e}")))?;
        self.files.push(name.to_string());
        Ok(())
    }
}

/// Draw every figure of the run in `out`; returns the files written. The replay page is
/// built on a second thread while the figures are drawn (each reads `data` only), so that
/// the post-run outputs of a run use both cores.
pub fn plot_run(out: &Path, s: &Scenario, data: &RunData) -> std::io::Result<Vec<String>> {
    std::thread::scope(|scope| {
        let replay = scope.spawn(|| crate::replay::write_replay(out, s, data));
        let figures = figures(out, s, data);
        let replay = replay.join().expect("the replay thread does not panic");
        let mut files = figures?;
        replay?;
        files.push("replay.html".to_string());
        Ok(files)
    })
}

/// Every SVG figure of the run, in order.
fn figures(out: &Path, s: &Scenario, data: &RunData) -> std::io::Result<Vec<String>> {
    let names = s.node_names();
    let mut w = Written { out, files: vec![] };
    w.put("fig-trajectories.svg", trajectories(s, data, &names))?;
    if !s.vehicles.is_empty() {
        w.put("fig-cross-track.svg", cross_track(s, data, &names))?;
        w.put("fig-speeds.svg", speeds(s, data, &names))?;
    }
    let distances = crate::report::distance_series(data, s);
    if !distances.is_empty() {
        w.put(
            "fig-target-distance.svg",
            target_distance(&names, &distances),
        )?;
    }
    if s.tracking.is_some() && s.vehicles.len() < names.len() {
        w.put("fig-target-speed.svg", target_speed(s, data, &names))?;
    }
    if s.coordination.is_some() {
        w.put("fig-coordination.svg", coordination(s, data, &names))?;
    }
    w.put("fig-broadcasts.svg", broadcasts(s, data, &names))?;
    w.put("fig-channel.svg", channel(s, data, &names))?;
    Ok(w.files)
}

/// Above this many events a timeline is drawn as rates in bins, not one mark per event (an
/// SVG stays well under 500 kB).
const MAX_EVENT_MARKS: usize = 1500;

/// The index of node `name`.
fn index_of(names: &[String], name: &str) -> usize {
    names.iter().position(|n| n == name).unwrap_or(0)
}

/// Trajectories in each node's colour, each vehicle's path dashed in its colour, start (circle)
/// and end (square) markers and a dot every few tens of seconds. Equal aspect unless that
/// would flatten the fleet (a span over 3 times the other's in plot proportions).
fn trajectories(s: &Scenario, data: &RunData, names: &[String]) -> String {
    let mut lines = Vec::new();
    let mut markers = Vec::new();
    let every_s = nice_step(s.sim.duration_s.max(1e-9)).max(s.sim.tick_s);
    for (i, n) in names.iter().enumerate() {
        let c = node_color(i);
        let tr = data.trace(i);
        let xy = tr.pairs("x_m", "y_m");
        let txy: Vec<(f64, (f64, f64))> = tr
            .pairs_by_row("x_m", "y_m")
            .into_iter()
            .zip(tr.column("t_s"))
            .filter_map(|(p, t)| Some((t, p?)))
            .collect();
        if let (Some(first), Some(last)) = (txy.first(), txy.last()) {
            for (shape, (t, (x, y))) in [(Shape::Circle, first), (Shape::Square, last)] {
                markers.push(Marker {
                    x: *x,
                    y: *y,
                    shape,
                    color: c.to_string(),
                    label: None,
                    tooltip: Some(format!("{n} at t = {t} s")),
                });
            }
        }
        // A dot every `every_s`; the first vehicle's labelled with the time.
        let mut next = every_s;
        for (t, (x, y)) in &txy {
            if *t + 1e-9 >= next {
                markers.push(Marker {
                    x: *x,
                    y: *y,
                    shape: Shape::Dot,
                    color: c.to_string(),
                    label: (i == 0).then(|| format!("{next} s")),
                    tooltip: Some(format!("{n} at t = {next} s")),
                });
                next += every_s;
            }
        }
        lines.push(Line::new(n, xy, c));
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
        let c = node_color(index_of(names, &name));
        let mut l = Line::new("", pts.into_iter().map(|q| (q[0], q[1])).collect(), c)
            .dashed("5 4")
            .unnamed();
        l.width = 1.0;
        lines.push(l);
    }
    let anchored = crate::fleet::drawn_paths(s)
        .iter()
        .any(|(_, p)| p.anchor.is_some());
    // Equal aspect unless the fleet would be flattened.
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in lines.iter().flat_map(|l| l.points.iter()) {
        if x.is_finite() && y.is_finite() {
            (x0, x1, y0, y1) = (x0.min(*x), x1.max(*x), y0.min(*y), y1.max(*y));
        }
    }
    let ratio = ((x1 - x0).max(1e-9) / 540.0) / ((y1 - y0).max(1e-9) / 345.0);
    let equal = (1.0 / 3.0..=3.0).contains(&ratio);
    let grey = "#555";
    let title = format!(
        "Trajectories; dashed: each vehicle's path{}{}",
        if anchored {
            " (trackers': where the target ended)"
        } else {
            ""
        },
        if equal { "" } else { "; axes not to scale" }
    );
    figure(&[Panel {
        title,
        x_label: "x (m)".into(),
        y_label: "y (m)".into(),
        lines,
        markers,
        legend_marks: vec![
            LegendMark {
                name: "start".into(),
                shape: Shape::Circle,
                color: grey.into(),
            },
            LegendMark {
                name: "end".into(),
                shape: Shape::Square,
                color: grey.into(),
            },
            LegendMark {
                name: format!("every {every_s} s"),
                shape: Shape::Dot,
                color: grey.into(),
            },
        ],
        equal_aspect: equal,
        ..Default::default()
    }])
}

/// One line per vehicle (in its colour) of the trace column `col` against time.
fn per_vehicle(s: &Scenario, data: &RunData, names: &[String], col: &str) -> Vec<Line> {
    (0..s.vehicles.len())
        .map(|i| Line::new(&names[i], data.trace(i).pairs("t_s", col), node_color(i)))
        .collect()
}

fn time_panel(title: &str, y_label: &str, lines: Vec<Line>) -> Panel {
    Panel {
        title: title.into(),
        x_label: "time (s)".into(),
        y_label: y_label.into(),
        lines,
        ..Default::default()
    }
}

fn cross_track(s: &Scenario, data: &RunData, names: &[String]) -> String {
    figure(&[time_panel(
        "Cross-track error",
        "cross-track error e (m)",
        per_vehicle(s, data, names, "cross_track_error_m"),
    )])
}

fn speeds(s: &Scenario, data: &RunData, names: &[String]) -> String {
    let mut p = time_panel(
        "Surge speed",
        "surge u (m/s)",
        per_vehicle(s, data, names, "surge_mps"),
    );
    p.y_range = from_zero(&p.lines);
    figure(&[p])
}

/// An axis from 0 (a little above the largest value) for values that are never negative.
fn from_zero(lines: &[Line]) -> Option<(f64, f64)> {
    let ys = lines.iter().flat_map(|l| l.points.iter().map(|p| p.1));
    let (lo, hi) = ys
        .filter(|y| y.is_finite())
        .fold((f64::MAX, f64::MIN), |(a, b), y| (a.min(y), b.max(y)));
    (lo >= 0.0 && hi > 0.0).then_some((0.0, hi * 1.1))
}

fn target_distance(names: &[String], distances: &[(String, Vec<(f64, f64)>)]) -> String {
    let lines = distances
        .iter()
        .map(|(n, p)| Line::new(n, p.clone(), node_color(index_of(names, n))))
        .collect();
    figure(&[time_panel(
        "Distance to the target less the radius (error in relation to {P}, Fig. 6.12)",
        "distance - R (m)",
        lines,
    )])
}

/// Target speeds; Algorithm 1 (Fig. 6.15a) named only where a target runs it.
fn target_speed(s: &Scenario, data: &RunData, names: &[String]) -> String {
    let lines: Vec<Line> = (s.vehicles.len()..names.len())
        .map(|i| {
            Line::new(
                &names[i],
                data.trace(i).pairs("t_s", "speed_mps"),
                node_color(i),
            )
        })
        .collect();
    let algorithm1 = s.targets.iter().any(|t| t.speed_adjust.is_some());
    let mut p = time_panel(
        if algorithm1 {
            "Target speed (lowered by Algorithm 1, Fig. 6.15a)"
        } else {
            "Target speed"
        },
        "speed (m/s)",
        lines,
    );
    p.y_range = from_zero(&p.lines);
    figure(&[p])
}

/// The unit of gamma: rad on circles and ellipses (gamma = S/R), m on lines, waypoints and
/// lawn-mowers (gamma = S), unless `gamma_scale` says otherwise.
fn gamma_unit(s: &Scenario) -> String {
    use shoal_agents::config::PathConfig;
    let mut units: Vec<String> = (0..s.vehicles.len())
        .filter(|&i| crate::fleet::coordinated(s, i))
        .map(|i| {
            let v = &s.vehicles[i];
            match (&v.path, v.gamma_scale) {
                (Some(PathConfig::Circle(_) | PathConfig::Ellipse(_)), None) => "rad".to_string(),
                (_, None) => "m".to_string(),
                (_, Some(1.0)) => "m".to_string(),
                (_, Some(k)) => format!("{k} m"),
            }
        })
        .collect();
    units.dedup();
    match units.as_slice() {
        [u] => u.clone(),
        _ => "rad on circles, m on lines".to_string(),
    }
}

/// Coordination error (4.20) over the run, and a second panel on the final window with its
/// band (the largest |zeta| there) shaded, as Fig. 6.5b and 6.16b/d read it.
fn coordination(s: &Scenario, data: &RunData, names: &[String]) -> String {
    let zeta = crate::report::zeta_series(data, s);
    let unit = gamma_unit(s);
    let lines: Vec<Line> = zeta
        .iter()
        .map(|(n, p)| Line::new(n, p.clone(), node_color(index_of(names, n))))
        .collect();
    let from = s.final_window_from_s();
    let final_lines: Vec<Line> = lines
        .iter()
        .map(|l| {
            let mut l = l.clone();
            l.points.retain(|p| p.0 >= from);
            l
        })
        .collect();
    let bound = final_lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.1.abs()))
        .filter(|z| z.is_finite())
        .fold(0.0, f64::max);
    let mut whole = time_panel(
        "Coordination error zeta_i = gamma_i - mean of neighbours (4.20)",
        &format!("zeta ({unit})"),
        lines,
    );
    whole.height = 250.0;
    whole.bands = vec![Band {
        y0: -bound,
        y1: bound,
        color: "#444".into(),
        name: "final band".into(),
    }];
    let mut last = time_panel(
        &format!("Final window, from {from} s: |zeta| ≤ {bound:.3} {unit}"),
        &format!("zeta ({unit})"),
        final_lines,
    );
    last.height = 200.0;
    last.x_range = Some((from, s.sim.duration_s));
    last.bands = vec![Band {
        y0: -bound,
        y1: bound,
        color: "#444".into(),
        name: format!("±{bound:.3}"),
    }];
    figure(&[whole, last])
}

/// The styles of a reception's outcome: delivered in grey, each drop reason its own colour
/// and dash (told apart without colour too).
fn outcome_style(class: &str) -> (&'static str, Option<&'static str>) {
    match class {
        "delivered" => ("#999999", None),
        "loss" => ("#0072B2", Some("6 2")),
        "collision" => ("#D55E00", None),
        "half_duplex" => ("#009E73", Some("2 2")),
        "burst" => ("#CC79A7", Some("6 2 2 2")),
        "range" => ("#E69F00", Some("4 4")),
        "queue_full" => ("#000000", Some("1 3")),
        "in_flight" => ("#56B4E9", Some("8 3")),
        _ => ("#777777", Some("3 1")),
    }
}

/// Events per row: drawn one mark each, or (above [`MAX_EVENT_MARKS`]) binned into rates.
fn timeline(
    s: &Scenario,
    title: &str,
    row_label: &str,
    rows: &[(String, Vec<(f64, usize)>)],
    classes: &[(&str, &str, Option<&'static str>)],
) -> String {
    let events: usize = rows.iter().map(|r| r.1.len()).sum();
    if events <= MAX_EVENT_MARKS {
        raster_chart_styled(title, row_label, rows, classes, s.sim.duration_s)
    } else {
        let bin_s = nice_step(s.sim.duration_s / 20.0).max(s.sim.tick_s);
        rate_chart(title, row_label, rows, classes, s.sim.duration_s, bin_s)
    }
}

/// Broadcast instants (as Fig. 6.16).
fn broadcasts(s: &Scenario, data: &RunData, names: &[String]) -> String {
    let rows: Vec<(String, Vec<(f64, usize)>)> = names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let times = data.broadcast_times_s.get(i).map_or(&[][..], |t| t);
            (n.clone(), times.iter().map(|&t| (t, 0)).collect())
        })
        .collect();
    timeline(
        s,
        "Broadcast instants (as Fig. 6.16)",
        "sender",
        &rows,
        &[("broadcast", "#0072B2", None)],
    )
}

/// Channel timeline: per receiver, deliveries and drops by reason, at t_rx (or t_handed).
fn channel(s: &Scenario, data: &RunData, names: &[String]) -> String {
    let mut classes: Vec<&str> = vec!["delivered"];
    let mut rows: Vec<(String, Vec<(f64, usize)>)> =
        names.iter().map(|n| (n.clone(), vec![])).collect();
    for r in &data.packets {
        let class = r.reason.map_or("delivered", |x| x.as_str());
        let c = match classes.iter().position(|x| *x == class) {
            Some(c) => c,
            None => {
                classes.push(class);
                classes.len() - 1
            }
        };
        let (who, t) = match r.dst {
            None => (r.src, r.t_handed),
            // A drop has no reception time: drawn when it was sent.
            Some(d) => (
                d,
                r.t_rx
                    .filter(|_| r.reason.is_none())
                    .or(r.t_tx)
                    .unwrap_or(r.t_handed),
            ),
        };
        if let Some(row) = rows.get_mut(who as usize) {
            row.1.push((t, c));
        }
    }
    let styled: Vec<(&str, &str, Option<&'static str>)> = classes
        .iter()
        .map(|c| {
            let (color, dash) = outcome_style(c);
            (*c, color, dash)
        })
        .collect();
    timeline(
        s,
        "Channel: each receiver's receptions by outcome",
        "receiver (sender for its queue drops)",
        &rows,
        &styled,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use shoal_channel::model::{DropReason, PacketRecord};

    fn scenario(toml: &str) -> Scenario {
        toml::from_str(toml).expect("scenario")
    }

    /// A fleet of 6 nodes with a packet every 0.1 s for 600 s at every receiver: 180 000
    /// events, as continuous coordination gives.
    fn dense() -> (Scenario, RunData, Vec<String>) {
        let mut text = "name = \"dense\"\n[sim]\nduration_s = 600.0\n".to_string();
        for i in 0..6 {
            text += &format!("[[vehicle]]\nname = \"v{i}\"\nposition_m = [0.0, {i}.0]\n");
        }
        let s = scenario(&text);
        let names = s.node_names();
        let mut packets = Vec::new();
        for k in 0..6000u32 {
            for d in 0..6u32 {
                let src = k % 6;
                if src == d {
                    continue;
                }
                let t = k as f64 * 0.1;
                packets.push(PacketRecord {
                    t_handed: t,
                    t_tx: Some(t),
                    src,
                    dst: Some(d),
                    seq: k,
                    bytes: 40,
                    t_rx: (k % 7 != 0).then_some(t + 0.5),
                    reason: match k % 7 {
                        0 => Some(DropReason::Loss),
                        3 => Some(DropReason::Collision),
                        _ => None,
                    },
                });
            }
        }
        let data = RunData {
            traces: vec![],
            packets,
            broadcast_times_s: (0..6)
                .map(|i| {
                    (0..6000)
                        .map(|k| k as f64 * 0.1 + i as f64 * 0.01)
                        .collect()
                })
                .collect(),
            summary_traces: None,
        };
        (s, data, names)
    }

    #[test]
    fn dense_events_are_binned_into_rates_and_stay_small() {
        let (s, data, names) = dense();
        for (name, svg) in [
            ("broadcasts", broadcasts(&s, &data, &names)),
            ("channel", channel(&s, &data, &names)),
        ] {
            assert!(svg.len() < 100_000, "{name}: {} bytes", svg.len());
            assert!(svg.contains("rates in 5 s bins"), "{name} is binned");
        }
        let ch = channel(&s, &data, &names);
        // Every reason in the legend with its own style.
        for reason in ["delivered", "loss", "collision"] {
            assert!(ch.contains(&format!(">{reason}</text>")), "{reason}");
        }
        assert!(ch.contains("receiver"), "the rows say they are receivers");
    }

    #[test]
    fn sparse_events_are_drawn_one_mark_each() {
        let (s, mut data, names) = dense();
        data.broadcast_times_s = vec![vec![1.0, 2.0, 3.0]];
        let svg = broadcasts(&s, &data, &names);
        assert!(!svg.contains("bins"));
        assert_eq!(
            svg.matches("stroke=\"#0072B2\"").count(),
            3 + 1,
            "3 marks and the legend"
        );
    }

    #[test]
    fn the_target_speed_names_algorithm_1_only_where_it_runs() {
        let base = "name = \"t\"\n[[vehicle]]\nname = \"v1\"\nposition_m = [0.0, 0.0]\n[[target]]\nname = \"target\"\nposition_m = [0.0, 8.0]\n";
        let s = scenario(base);
        let names = s.node_names();
        let data = RunData::default();
        assert!(!target_speed(&s, &data, &names).contains("Algorithm 1"));
        let s = scenario(&format!(
            "{base}speed_adjust = {{ decrease_rate = 0.1, threshold1_m = 1.2, threshold2_m = 2.0, min_speed_mps = 0.05, reset_below_m = 0.65 }}\n"
        ));
        assert!(target_speed(&s, &data, &names).contains("Algorithm 1"));
    }
}
