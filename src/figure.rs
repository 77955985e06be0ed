//! Shoal's one figure layer: the palette every drawing uses (SVG figures, the replay page,
//! the live view) and the SVG charts (frame, nice axis ticks, grid, legend): line charts for
//! series, raster charts for events, and labelled point charts for sweeps.

use std::fmt::Write;

/// The palette, in order: series i takes colour i (mod 10).
pub const COLORS: [&str; 10] = [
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

/// The palette as a JavaScript array literal, for the pages that draw in the browser.
pub fn palette_js() -> String {
    let quoted: Vec<String> = COLORS.iter().map(|c| format!("\"{c}\"")).collect();
    format!("[{}]", quoted.join(","))
}

/// A named group of labelled points: (name, [(x, y, label)]).
#[allow(dead_code)] // The sweep figure now uses `range_point_chart`.
pub type PointGroup = (String, Vec<(f64, f64, String)>);

/// Labelled points joined by a line per named group.
#[allow(dead_code)] // The sweep figure now uses `range_point_chart`.
pub fn point_chart(title: &str, xl: &str, yl: &str, groups: &[PointGroup]) -> String {
    let finite = |p: &&(f64, f64, String)| p.0.is_finite() && p.1.is_finite();
    let mut f = Frame::new(
        groups
            .iter()
            .flat_map(|(_, p)| p.iter().filter(finite).map(|p| (p.0, p.1))),
        false,
    );
    // Counts and bounds start at zero.
    f.x0 = f.x0.min(0.0);
    f.y0 = f.y0.min(0.0);
    let mut s = String::new();
    axes(&mut s, &f, title, xl, yl);
    let mut names = Vec::new();
    for (i, (name, pts)) in groups.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        let line: Vec<(f64, f64)> = pts.iter().filter(finite).map(|p| (p.0, p.1)).collect();
        polyline(&mut s, &f, &line, c, false);
        for (x, y, label) in pts.iter().filter(finite) {
            let (px, py) = (f.sx(*x), f.sy(*y));
            let _ = writeln!(s, "<circle cx=\"{px:.1}\" cy=\"{py:.1}\" r=\"3\" fill=\"{c}\"><title>{label}</title></circle><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" fill=\"{c}\">{label}</text>", px + 4.0, py - 4.0);
        }
        names.push((name.clone(), c, false));
    }
    legend(&mut s, &names);
    s + "</svg>\n"
}

/// A point with its spread: (mean, min, max) on each axis, a label drawn beside it and a
/// tooltip (the sweep figure: one point per grid point, the spread over seeds).
pub struct RangePoint {
    pub x: (f64, f64, f64),
    pub y: (f64, f64, f64),
    pub label: String,
    pub tooltip: String,
}

/// A named curve of points with spreads.
pub type RangeGroup = (String, Vec<RangePoint>);

/// Labelled mean points joined by a line per named group, with min–max bars on both axes
/// (drawn only where min and max differ). The sweep's figure; separate from `point_chart`.
pub fn range_point_chart(title: &str, xl: &str, yl: &str, groups: &[RangeGroup]) -> String {
    let fin = |p: &&RangePoint| p.x.0.is_finite() && p.y.0.is_finite();
    let mut f = Frame::new(
        groups.iter().flat_map(|(_, pts)| {
            pts.iter()
                .filter(fin)
                .flat_map(|p| [(p.x.1, p.y.1), (p.x.2, p.y.2), (p.x.0, p.y.0)])
        }),
        false,
    );
    // Counts and bounds start at zero.
    f.x0 = f.x0.min(0.0);
    f.y0 = f.y0.min(0.0);
    let mut s = String::new();
    axes(&mut s, &f, title, xl, yl);
    let mut names = Vec::new();
    for (i, (name, pts)) in groups.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        let _ = writeln!(s, "<g class=\"curve\" data-name=\"{name}\">");
        let line: Vec<(f64, f64)> = pts.iter().filter(fin).map(|p| (p.x.0, p.y.0)).collect();
        polyline(&mut s, &f, &line, c, false);
        for p in pts.iter().filter(fin) {
            let (px, py) = (f.sx(p.x.0), f.sy(p.y.0));
            if p.y.2 > p.y.1 && p.y.1.is_finite() && p.y.2.is_finite() {
                let (a, b) = (f.sy(p.y.1), f.sy(p.y.2));
                let _ = writeln!(s, "<path class=\"range\" d=\"M{px:.1},{a:.1}V{b:.1}M{:.1},{a:.1}h6M{:.1},{b:.1}h6\" stroke=\"{c}\" fill=\"none\"/>", px - 3.0, px - 3.0);
            }
            if p.x.2 > p.x.1 && p.x.1.is_finite() && p.x.2.is_finite() {
                let (a, b) = (f.sx(p.x.1), f.sx(p.x.2));
                let _ = writeln!(s, "<path class=\"range\" d=\"M{a:.1},{py:.1}H{b:.1}M{a:.1},{:.1}v6M{b:.1},{:.1}v6\" stroke=\"{c}\" fill=\"none\"/>", py - 3.0, py - 3.0);
            }
            let _ = writeln!(s, "<circle cx=\"{px:.1}\" cy=\"{py:.1}\" r=\"3\" fill=\"{c}\"><title>{}</title></circle><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" fill=\"{c}\">{}</text>", p.tooltip, px + 4.0, py - 4.0, p.label);
        }
        let _ = writeln!(s, "</g>");
        names.push((name.clone(), c, false));
    }
    legend(&mut s, &names);
    s + "</svg>\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_palette_is_the_same_everywhere() {
        assert!(palette_js().starts_with("[\"#1f77b4\",\"#d62728\""));
        assert_eq!(palette_js().matches('#').count(), COLORS.len());
    }

    #[test]
    fn ticks_are_round_numbers() {
        assert_eq!(nice_step(100.0), 20.0);
        assert_eq!(nice_step(0.5), 0.1);
        assert_eq!(nice_step(7.0), 1.0, "1.4 a tick rounds down to 1");
        assert_eq!(nice_step(12.0), 2.0);
    }

    #[test]
    fn point_charts_draw_every_finite_point() {
        let svg = point_chart(
            "t",
            "x",
            "y",
            &[(
                "a".into(),
                vec![(1.0, 2.0, "p".into()), (f64::NAN, 1.0, "q".into())],
            )],
        );
        assert_eq!(svg.matches("<circle").count(), 1);
        assert!(svg.contains("<title>p</title>"));
    }
}
