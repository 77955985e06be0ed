//! SVG figures of a run (`shoal run` writes them; `shoal plot RUN_DIR` redraws them): the
//! trajectories with the paths and the target, cross-track error, speeds, coordination error,
//! broadcast instants (as Fig. 6.16) and a channel timeline. Drawn from the run's own files, so
//! they are as deterministic as the run.

use crate::rundata::RunData;
use crate::scenario::Scenario;
use std::fmt::Write;
use std::path::Path;

const COLORS: [&str; 10] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf",
];
const W: f64 = 760.0;
const H: f64 = 440.0;
const L: f64 = 70.0;
const R: f64 = 150.0;
const T: f64 = 40.0;
const B: f64 = 55.0;

fn nice_step(span: f64) -> f64 {
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.abs().max(1e-12).log10().floor());
    let n = raw / mag;
    mag * if n < 1.5 {
        1.0
    } else if n < 3.5 {
        2.0
    } else if n < 7.5 {
        5.0
    } else {
        10.0
    }
}

struct Frame {
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Frame {
    fn new(points: impl Iterator<Item = (f64, f64)>, equal: bool) -> Frame {
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for (x, y) in points.filter(|(x, y)| x.is_finite() && y.is_finite()) {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if !x0.is_finite() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        if x1 - x0 < 1e-9 {
            x1 = x0 + 1.0;
        }
        if y1 - y0 < 1e-9 {
            y0 -= 0.5;
            y1 += 0.5;
        }
        let (px, py) = ((x1 - x0) * 0.03, (y1 - y0) * 0.05);
        let mut f = Frame {
            x0: x0 - px,
            x1: x1 + px,
            y0: y0 - py,
            y1: y1 + py,
        };
        if equal {
            // Same metres per pixel on both axes.
            let (sx, sy) = ((f.x1 - f.x0) / (W - L - R), (f.y1 - f.y0) / (H - T - B));
            if sx > sy {
                let c = (f.y0 + f.y1) / 2.0;
                let h = sx * (H - T - B) / 2.0;
                (f.y0, f.y1) = (c - h, c + h);
            } else {
                let c = (f.x0 + f.x1) / 2.0;
                let w = sy * (W - L - R) / 2.0;
                (f.x0, f.x1) = (c - w, c + w);
            }
        }
        f
    }
    fn sx(&self, x: f64) -> f64 {
        L + (x - self.x0) / (self.x1 - self.x0) * (W - L - R)
    }
    fn sy(&self, y: f64) -> f64 {
        H - B - (y - self.y0) / (self.y1 - self.y0) * (H - T - B)
    }
}

/// The SVG header, the title and the plot-area frame every figure shares.
fn frame_open(s: &mut String, title: &str) {
    let _ = write!(s, "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{H}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n");
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"15\">{title}</text>",
        (L + W - R) / 2.0
    );
    let _ = writeln!(
        s,
        "<rect x=\"{L}\" y=\"{T}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#333\"/>",
        W - L - R,
        H - T - B
    );
}

fn axes(s: &mut String, f: &Frame, title: &str, xl: &str, yl: &str) {
    frame_open(s, title);
    for (lo, hi, horizontal) in [(f.x0, f.x1, true), (f.y0, f.y1, false)] {
        let step = nice_step(hi - lo);
        let mut v = (lo / step).ceil() * step;
        while v <= hi + 1e-12 {
            let label = if step >= 1.0 {
                format!("{v:.0}")
            } else {
                format!("{v:.*}", (-step.log10().floor()) as usize)
            };
            // A tick a rounding error below zero reads "-0".
            let label = match label.strip_prefix('-') {
                Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
                _ => label,
            };
            if horizontal {
                let x = f.sx(v);
                let _ = writeln!(s, "<line x1=\"{x:.1}\" y1=\"{T}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#eee\"/><text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{label}</text>", H - B, H - B + 16.0);
            } else {
                let y = f.sy(v);
                let _ = writeln!(s, "<line x1=\"{L}\" y1=\"{y:.1}\" x2=\"{}\" y2=\"{y:.1}\" stroke=\"#eee\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{label}</text>", W - R, L - 5.0, y + 4.0);
            }
            v += step;
        }
    }
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{xl}</text>",
        (L + W - R) / 2.0,
        H - 14.0
    );
    let _ = writeln!(
        s,
        "<text transform=\"translate(18,{}) rotate(-90)\" text-anchor=\"middle\">{yl}</text>",
        (T + H - B) / 2.0
    );
}

fn legend(s: &mut String, names: &[(String, &str, bool)]) {
    for (i, (n, c, dashed)) in names.iter().enumerate() {
        let y = T + 10.0 + 18.0 * i as f64;
        let dash = if *dashed {
            " stroke-dasharray=\"4 3\""
        } else {
            ""
        };
        let _ = writeln!(s, "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"{c}\" stroke-width=\"2\"{dash}/><text x=\"{}\" y=\"{}\">{n}</text>", W - R + 12.0, W - R + 32.0, W - R + 38.0, y + 4.0);
    }
}

fn polyline(s: &mut String, f: &Frame, pts: &[(f64, f64)], color: &str, dashed: bool) {
    // At most ~2000 points per line.
    let step = (pts.len() / 2000).max(1);
    let mut d = String::new();
    for (x, y) in pts
        .iter()
        .step_by(step)
        .filter(|(x, y)| x.is_finite() && y.is_finite())
    {
        let _ = write!(d, "{:.1},{:.1} ", f.sx(*x), f.sy(*y));
    }
    let dash = if dashed {
        " stroke-dasharray=\"4 3\""
    } else {
        ""
    };
    let _ = writeln!(
        s,
        "<polyline fill=\"none\" stroke=\"{color}\" stroke-width=\"1.5\"{dash} points=\"{}\"/>",
        d.trim_end()
    );
}

/// A line chart of several named series.
pub fn line_chart(
    title: &str,
    xl: &str,
    yl: &str,
    series: &[(String, Vec<(f64, f64)>)],
    equal: bool,
    dashed: &[bool],
) -> String {
    let f = Frame::new(series.iter().flat_map(|(_, p)| p.iter().copied()), equal);
    let mut s = String::new();
    axes(&mut s, &f, title, xl, yl);
    let mut names = Vec::new();
    for (i, (n, p)) in series.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        let d = dashed.get(i).copied().unwrap_or(false);
        polyline(&mut s, &f, p, c, d);
        names.push((n.clone(), c, d));
    }
    legend(&mut s, &names);
    s + "</svg>\n"
}

/// Events on one row per name: (row name, [(t, class)]), classes named in `classes`.
pub fn raster_chart(
    title: &str,
    rows: &[(String, Vec<(f64, usize)>)],
    classes: &[&str],
    t_end: f64,
) -> String {
    let f = Frame {
        x0: 0.0,
        x1: t_end.max(1e-9),
        y0: -0.5,
        y1: rows.len() as f64 - 0.5,
    };
    let mut s = String::new();
    frame_open(&mut s, title);
    let step = nice_step(t_end);
    let mut v = 0.0;
    while v <= t_end + 1e-9 {
        let x = f.sx(v);
        let _ = writeln!(s, "<line x1=\"{x:.1}\" y1=\"{T}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#eee\"/><text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{v:.0}</text>", H - B, H - B + 16.0);
        v += step;
    }
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">time (s)</text>",
        (L + W - R) / 2.0,
        H - 14.0
    );
    let band = (H - T - B) / rows.len().max(1) as f64 * 0.35;
    for (r, (name, ev)) in rows.iter().enumerate() {
        let y = f.sy(r as f64);
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{name}</text>",
            L - 5.0,
            y + 4.0
        );
        for (t, c) in ev {
            let x = f.sx(*t);
            let off = (*c as f64 - (classes.len() as f64 - 1.0) / 2.0) * band
                / classes.len().max(1) as f64;
            let _ = writeln!(
                s,
                "<line x1=\"{x:.1}\" y1=\"{:.1}\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"{}\"/>",
                y + off - band / 2.0 / classes.len().max(1) as f64 * 1.6,
                y + off + band / 2.0 / classes.len().max(1) as f64 * 1.6,
                COLORS[c % COLORS.len()]
            );
        }
    }
    let names: Vec<(String, &str, bool)> = classes
        .iter()
        .enumerate()
        .map(|(i, c)| (c.to_string(), COLORS[i % COLORS.len()], false))
        .collect();
    legend(&mut s, &names);
    s + "</svg>\n"
}

/// Draw every figure of the run in `out`; returns the files written.
pub fn plot_run(out: &Path, s: &Scenario, data: &RunData) -> std::io::Result<Vec<String>> {
    let names = s.node_names();
    let mut written = Vec::new();
    let mut put = |name: &str, svg: String| -> std::io::Result<()> {
        std::fs::write(out.join(name), svg)?;
        written.push(name.to_string());
        Ok(())
    };
    // Trajectories with the paths (dashed) and the target.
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
    put(
        "fig-trajectories.svg",
        line_chart(
            "Trajectories (dashed: paths)",
            "x (m)",
            "y (m)",
            &series,
            true,
            &dashed,
        ),
    )?;
    let vehicles: Vec<usize> = (0..s.vehicles.len()).collect();
    let per = |col: &str| -> Vec<(String, Vec<(f64, f64)>)> {
        vehicles
            .iter()
            .map(|&i| (names[i].clone(), data.trace(i).pairs("t_s", col)))
            .collect()
    };
    if !vehicles.is_empty() {
        put(
            "fig-cross-track.svg",
            line_chart(
                "Cross-track error",
                "time (s)",
                "cross-track error e (m)",
                &per("cross_track_error_m"),
                false,
                &[],
            ),
        )?;
        put(
            "fig-speeds.svg",
            line_chart(
                "Surge speed",
                "time (s)",
                "surge u (m/s)",
                &per("surge_mps"),
                false,
                &[],
            ),
        )?;
    }
    // Target speeds (Algorithm 1 lowers them, Fig. 6.15a).
    let targets: Vec<(String, Vec<(f64, f64)>)> = (s.vehicles.len()..names.len())
        .map(|i| (names[i].clone(), data.trace(i).pairs("t_s", "speed_mps")))
        .collect();
    let distances = crate::report::distance_series(data, s);
    if !distances.is_empty() {
        put(
            "fig-target-distance.svg",
            line_chart(
                "Distance to the target less the radius (error in relation to {P}, Fig. 6.12)",
                "time (s)",
                "distance - R (m)",
                &distances,
                false,
                &[],
            ),
        )?;
    }
    if s.tracking.is_some() && !targets.is_empty() {
        put(
            "fig-target-speed.svg",
            line_chart(
                "Target speed (Algorithm 1, Fig. 6.15a)",
                "time (s)",
                "speed (m/s)",
                &targets,
                false,
                &[],
            ),
        )?;
    }
    if s.coordination.is_some() {
        let zeta = crate::report::zeta_series(data, s);
        put(
            "fig-coordination.svg",
            line_chart(
                "Coordination error zeta_i = gamma_i - mean of neighbours (4.20)",
                "time (s)",
                "zeta (gamma units)",
                &zeta,
                false,
                &[],
            ),
        )?;
    }
    // Broadcast instants.
    let rows: Vec<(String, Vec<(f64, usize)>)> = names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let times = data.broadcast_times_s.get(i).map_or(&[][..], |t| t);
            (n.clone(), times.iter().map(|&t| (t, 0)).collect())
        })
        .collect();
    put(
        "fig-broadcasts.svg",
        raster_chart(
            "Broadcast instants (as Fig. 6.16)",
            &rows,
            &["broadcast"],
            s.sim.duration_s,
        ),
    )?;
    // Channel timeline: per receiver, deliveries and drops by reason, at t_rx (or t_handed).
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
    put(
        "fig-channel.svg",
        raster_chart(
            "Channel: receptions by outcome (sender drops on the sender's row)",
            &rows,
            &class_refs,
            s.sim.duration_s,
        ),
    )?;
    crate::replay::write_replay(out, s, data)?;
    written.push("replay.html".to_string());
    Ok(written)
}
