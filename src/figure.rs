//! Shoal's one figure layer: the palette every drawing uses (SVG figures, the replay page,
//! the live view) and the SVG charts (frame, nice axis ticks, grid, legend): line charts for
//! series, raster charts for events, and labelled point charts for sweeps; and [`Panel`]s
//! (lines, markers, shaded bands; several stacked in one figure) for the run figures.
//!
//! Own SVG code rather than the `plotters` crate, measured (issue 15): plotters 0.3 with only
//! its SVG backend builds in 5 s and adds 8 crates, and writes every point of a series (3
//! series of 6000 points: 159 kB), while this layer thins to 2000 points per line at 0.1 px
//! (the same figure: 73 kB, a test); plotters has no per-element `<title>` tooltips and cannot
//! serve the pages that draw in the browser (replay, live view), which share this palette
//! and [`nice_step`]'s ticks through [`palette_js`]. So one small layer, kept here.

use std::fmt::Write;

/// The palette, in order: node i (vehicles, then targets) takes colour i (mod 8), in every
/// figure and page. Okabe & Ito's colour-blind-safe set, its yellow (unreadable on white)
/// replaced by a dark grey.
pub const COLORS: [&str; 8] = [
    "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#777777",
];

/// The colour of node `i` (vehicles, then targets): the same in every figure and page.
pub fn node_color(i: usize) -> &'static str {
    COLORS[i % COLORS.len()]
}
const W: f64 = 760.0;
const H: f64 = 440.0;
const L: f64 = 70.0;
const R: f64 = 150.0;
const T: f64 = 40.0;
const B: f64 = 55.0;

pub fn nice_step(span: f64) -> f64 {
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

/// A line chart of several named series (kept for src/sweep/ and others).
#[allow(dead_code)]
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

/// Events on one row per name: (row name, [(t, class)]), classes named in `classes` (kept for
/// src/sweep/ and others).
#[allow(dead_code)]
pub fn raster_chart(
    title: &str,
    rows: &[(String, Vec<(f64, usize)>)],
    classes: &[&str],
    t_end: f64,
) -> String {
    let styled: Vec<(&str, &str, Option<&'static str>)> = classes
        .iter()
        .enumerate()
        .map(|(i, c)| (*c, COLORS[i % COLORS.len()], None))
        .collect();
    raster_chart_styled(title, "", rows, &styled, t_end)
}

/// Events on one row per name, one mark each: (row name, [(t, class)]); each class
/// (name, colour, dash of its legend line) on its own level within the row.
pub fn raster_chart_styled(
    title: &str,
    row_label: &str,
    rows: &[(String, Vec<(f64, usize)>)],
    classes: &[(&str, &str, Option<&'static str>)],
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
    let mut k = 0.0;
    while k * step <= t_end + 1e-9 {
        let v = k * step;
        let x = f.sx(v);
        let _ = writeln!(s, "<line x1=\"{x:.1}\" y1=\"{T}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#eee\"/><text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>", H - B, H - B + 16.0, tick_label(v, step));
        k += 1.0;
    }
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">time (s)</text>",
        (L + W - R) / 2.0,
        H - 14.0
    );
    if !row_label.is_empty() {
        let _ = writeln!(
            s,
            "<text transform=\"translate(18,{}) rotate(-90)\" text-anchor=\"middle\">{row_label}</text>",
            (T + H - B) / 2.0
        );
    }
    let n = classes.len().max(1) as f64;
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
            let off = (*c as f64 - (n - 1.0) / 2.0) * band / n;
            let color = classes.get(*c).map_or("#777", |k| k.1);
            let _ = writeln!(
                s,
                "<line x1=\"{x:.1}\" y1=\"{:.1}\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"{color}\"/>",
                y + off - band / 2.0 / n * 1.6,
                y + off + band / 2.0 / n * 1.6,
            );
        }
    }
    for (i, (name, color, dash)) in classes.iter().enumerate() {
        let y = T + 10.0 + 18.0 * i as f64;
        let dash = dash.map_or(String::new(), |d| format!(" stroke-dasharray=\"{d}\""));
        let _ = writeln!(s, "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"{color}\" stroke-width=\"2\"{dash}/><text x=\"{}\" y=\"{}\">{name}</text>", W - R + 12.0, W - R + 32.0, W - R + 38.0, y + 4.0);
    }
    s + "</svg>\n"
}

/// The canvas drawing the browser pages share (replay, live view): `niceStep` (the rule of
/// [`nice_step`]) and `metreAxes` (grid, ticks, labels and a scale bar in metres), inserted at
/// their `/*CANVAS*/` mark, so both pages draw their axes with one piece of code.
pub const CANVAS_JS: &str = r##"function niceStep(span) {
  const raw = span / 5, mag = Math.pow(10, Math.floor(Math.log10(Math.max(Math.abs(raw), 1e-12)))), n = raw / mag;
  return mag * (n < 1.5 ? 1 : n < 3.5 ? 2 : n < 7.5 ? 5 : 10);
}
// Grid, ticks and labels in metres, and a scale bar of `step` m, on canvas `cv` (context
// `g`, margin `M` px) whose view starts at (x0, y0) m with `sc` px/m; X and Y map metres to px.
// Returns how many ticks it drew.
function metreAxes(g, cv, M, X, Y, x0, y0, sc, step) {
  g.font = "11px sans-serif"; g.fillStyle = "#555"; g.strokeStyle = "#eee"; g.lineWidth = 1;
  let ticks = 0;
  for (let v = Math.ceil(x0 / step) * step; X(v) <= cv.width; v += step) {
    g.beginPath(); g.moveTo(X(v), 0); g.lineTo(X(v), cv.height - M); g.stroke();
    g.fillText(Math.round(v * 100) / 100, X(v) - 8, cv.height - M + 14); ticks++;
  }
  for (let v = Math.ceil(y0 / step) * step; Y(v) >= 0; v += step) {
    g.beginPath(); g.moveTo(M, Y(v)); g.lineTo(cv.width, Y(v)); g.stroke();
    g.fillText(Math.round(v * 100) / 100, 2, Y(v) + 4); ticks++;
  }
  g.fillText("x (m)", cv.width / 2, cv.height - 8); g.fillText("y (m)", 2, 12);
  // Scale bar.
  g.strokeStyle = "#222"; g.lineWidth = 3; g.beginPath();
  g.moveTo(cv.width - 20 - step * sc, cv.height - M - 12); g.lineTo(cv.width - 20, cv.height - M - 12); g.stroke();
  g.fillStyle = "#222"; g.fillText(step + " m", cv.width - 20 - step * sc, cv.height - M - 18); g.lineWidth = 1;
  return ticks;
}
"##;

/// The palette as a JavaScript array literal, for the pages that draw in the browser.
pub fn palette_js() -> String {
    let quoted: Vec<String> = COLORS.iter().map(|c| format!("\"{c}\"")).collect();
    format!("[{}]", quoted.join(","))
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
/// (drawn only where min and max differ). The sweep's figure.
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

/// A marker's shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    Circle,
    Square,
    /// A small dot (time ticks along a trajectory).
    Dot,
}

/// A line of a panel; `name` None: no legend entry.
#[derive(Debug, Clone)]
pub struct Line {
    pub name: Option<String>,
    pub points: Vec<(f64, f64)>,
    pub color: String,
    /// An SVG `stroke-dasharray`, e.g. "4 3"; None: solid.
    pub dash: Option<&'static str>,
    pub width: f64,
}

impl Line {
    pub fn new(name: &str, points: Vec<(f64, f64)>, color: &str) -> Self {
        Self {
            name: Some(name.to_string()),
            points,
            color: color.to_string(),
            dash: None,
            width: 1.5,
        }
    }
    pub fn dashed(mut self, dash: &'static str) -> Self {
        self.dash = Some(dash);
        self
    }
    pub fn unnamed(mut self) -> Self {
        self.name = None;
        self
    }
}

/// A marker at a data point, with an optional label beside it and a tooltip.
#[derive(Debug, Clone)]
pub struct Marker {
    pub x: f64,
    pub y: f64,
    pub shape: Shape,
    pub color: String,
    pub label: Option<String>,
    pub tooltip: Option<String>,
}

/// A horizontal band [y0, y1] shaded across the panel, named in the legend.
#[derive(Debug, Clone)]
pub struct Band {
    pub y0: f64,
    pub y1: f64,
    pub color: String,
    pub name: String,
}

/// A legend entry that is not a line of the panel (a marker's meaning).
#[derive(Debug, Clone)]
pub struct LegendMark {
    pub name: String,
    pub shape: Shape,
    pub color: String,
}

/// One chart: axes with nice ticks and a grid, lines, markers, bands, a legend at its right.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub lines: Vec<Line>,
    pub markers: Vec<Marker>,
    pub bands: Vec<Band>,
    pub legend_marks: Vec<LegendMark>,
    /// Same metres per pixel on both axes.
    pub equal_aspect: bool,
    /// Fixed ranges; None: fitted to the data.
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    /// Plot-area height, px (0: the default 345).
    pub height: f64,
    /// Named rows in place of numeric y ticks: (y, name).
    pub y_names: Vec<(f64, String)>,
}

/// A figure of panels stacked top to bottom, each with its own axes and legend.
pub fn figure(panels: &[Panel]) -> String {
    let heights: Vec<f64> = panels
        .iter()
        .map(|p| if p.height > 0.0 { p.height } else { H - T - B })
        .collect();
    let total: f64 = heights.iter().map(|h| h + T + B).sum();
    let mut s = String::new();
    let _ = write!(s, "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{W}\" height=\"{total}\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n");
    let mut top = 0.0;
    for (p, h) in panels.iter().zip(&heights) {
        draw_panel(&mut s, p, top + T, *h);
        top += h + T + B;
    }
    s + "</svg>\n"
}

/// A data-to-pixel map for a plot area at (L, top) of `W - L - R` by `h` px.
struct Area {
    f: Frame,
    top: f64,
    h: f64,
}

impl Area {
    fn px(&self, x: f64) -> f64 {
        L + (x - self.f.x0) / (self.f.x1 - self.f.x0) * (W - L - R)
    }
    fn py(&self, y: f64) -> f64 {
        self.top + self.h - (y - self.f.y0) / (self.f.y1 - self.f.y0) * self.h
    }
}

/// Text for SVG: `&`, `<` and `>` escaped.
pub fn xml_escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A tick label: no more decimals than the step needs, and no "-0".
fn tick_label(v: f64, step: f64) -> String {
    let label = if step >= 1.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.*}", (-step.log10().floor()) as usize)
    };
    match label.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => label,
    }
}

fn fit(
    points: impl Iterator<Item = (f64, f64)>,
    x_range: Option<(f64, f64)>,
    y_range: Option<(f64, f64)>,
    equal: bool,
    h: f64,
) -> Frame {
    let mut f = Frame::new(points, false);
    if let Some((a, b)) = x_range {
        (f.x0, f.x1) = (a, b);
    }
    if let Some((a, b)) = y_range {
        (f.y0, f.y1) = (a, b);
    }
    if equal {
        let (sx, sy) = ((f.x1 - f.x0) / (W - L - R), (f.y1 - f.y0) / h);
        if sx > sy {
            let c = (f.y0 + f.y1) / 2.0;
            let half = sx * h / 2.0;
            (f.y0, f.y1) = (c - half, c + half);
        } else {
            let c = (f.x0 + f.x1) / 2.0;
            let half = sy * (W - L - R) / 2.0;
            (f.x0, f.x1) = (c - half, c + half);
        }
    }
    f
}

fn shape_svg(s: &mut String, shape: Shape, x: f64, y: f64, color: &str, tip: Option<&str>) {
    let tip = tip.map_or(String::new(), |t| format!("<title>{t}</title>"));
    let _ = match shape {
        Shape::Circle => writeln!(s, "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"4.5\" fill=\"white\" stroke=\"{color}\" stroke-width=\"2\">{tip}</circle>"),
        Shape::Square => writeln!(s, "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"8\" height=\"8\" fill=\"{color}\">{tip}</rect>", x - 4.0, y - 4.0),
        Shape::Dot => writeln!(s, "<circle cx=\"{x:.1}\" cy=\"{y:.1}\" r=\"2.2\" fill=\"{color}\">{tip}</circle>"),
    };
}

fn draw_panel(s: &mut String, p: &Panel, top: f64, h: f64) {
    let pts = p
        .lines
        .iter()
        .flat_map(|l| l.points.iter().copied())
        .chain(p.markers.iter().map(|m| (m.x, m.y)))
        .chain(
            p.bands
                .iter()
                .flat_map(|b| [(f64::NAN, b.y0), (f64::NAN, b.y1)]),
        );
    // Bands count for the y range only.
    let pts: Vec<(f64, f64)> = pts.collect();
    let xs = pts.iter().filter(|q| q.0.is_finite()).map(|q| q.0);
    let xmin = xs.fold(f64::INFINITY, f64::min);
    let xfill = if xmin.is_finite() { xmin } else { 0.0 };
    let f = fit(
        pts.iter()
            .map(|&(x, y)| (if x.is_finite() { x } else { xfill }, y)),
        p.x_range,
        p.y_range,
        p.equal_aspect,
        h,
    );
    let a = Area { f, top, h };
    let right = W - R;
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{:.1}\" text-anchor=\"middle\" font-size=\"14\">{}</text>",
        (L + right) / 2.0,
        top - 14.0,
        xml_escape(&p.title)
    );
    let _ = writeln!(s, "<clipPath id=\"clip{top:.0}\"><rect x=\"{L}\" y=\"{top:.1}\" width=\"{}\" height=\"{h:.1}\"/></clipPath>", right - L);
    // Grid and ticks.
    for (lo, hi, horizontal) in [(a.f.x0, a.f.x1, true), (a.f.y0, a.f.y1, false)] {
        let step = nice_step(hi - lo);
        let mut k = (lo / step).ceil();
        while k * step <= hi + step * 1e-9 {
            let v = k * step;
            let label = tick_label(v, step);
            if !horizontal && !p.y_names.is_empty() {
                break;
            }
            if horizontal {
                let x = a.px(v);
                let _ = writeln!(s, "<line x1=\"{x:.1}\" y1=\"{top:.1}\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"#e8e8e8\"/><text x=\"{x:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{label}</text>", top + h, top + h + 16.0);
            } else {
                let y = a.py(v);
                let _ = writeln!(s, "<line x1=\"{L}\" y1=\"{y:.1}\" x2=\"{right}\" y2=\"{y:.1}\" stroke=\"#e8e8e8\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{label}</text>", L - 5.0, y + 4.0);
            }
            k += 1.0;
        }
    }
    for (v, name) in &p.y_names {
        let y = a.py(*v);
        let _ = writeln!(s, "<line x1=\"{L}\" y1=\"{y:.1}\" x2=\"{right}\" y2=\"{y:.1}\" stroke=\"#ccc\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{name}</text>", L - 5.0, y + 4.0);
    }
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>",
        (L + right) / 2.0,
        top + h + 34.0,
        xml_escape(&p.x_label)
    );
    let _ = writeln!(
        s,
        "<text transform=\"translate(18,{:.1}) rotate(-90)\" text-anchor=\"middle\">{}</text>",
        top + h / 2.0,
        xml_escape(&p.y_label)
    );
    let _ = writeln!(s, "<g clip-path=\"url(#clip{top:.0})\">");
    for b in &p.bands {
        let (y0, y1) = (a.py(b.y1), a.py(b.y0));
        let _ = writeln!(s, "<rect x=\"{L}\" y=\"{y0:.1}\" width=\"{}\" height=\"{:.1}\" fill=\"{}\" fill-opacity=\"0.18\" stroke=\"{}\" stroke-dasharray=\"2 2\"/>", right - L, (y1 - y0).max(0.5), b.color, b.color);
    }
    for l in &p.lines {
        let step = (l.points.len() / 2000).max(1);
        let mut d = String::new();
        let mut last = None;
        for (i, (x, y)) in l.points.iter().enumerate() {
            // Keep the last point: a line ends where its data ends.
            if (i % step != 0 && i + 1 != l.points.len()) || !x.is_finite() || !y.is_finite() {
                continue;
            }
            let q = (format!("{:.1}", a.px(*x)), format!("{:.1}", a.py(*y)));
            if last.as_ref() != Some(&q) {
                let _ = write!(d, "{},{} ", q.0, q.1);
                last = Some(q);
            }
        }
        let dash = l
            .dash
            .map_or(String::new(), |d| format!(" stroke-dasharray=\"{d}\""));
        let _ = writeln!(
            s,
            "<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"{}\"{dash} points=\"{}\"/>",
            l.color,
            l.width,
            d.trim_end()
        );
    }
    for m in &p.markers {
        if m.x.is_finite() && m.y.is_finite() {
            shape_svg(
                s,
                m.shape,
                a.px(m.x),
                a.py(m.y),
                &m.color,
                m.tooltip.as_deref(),
            );
        }
    }
    let _ = writeln!(s, "</g>");
    for m in &p.markers {
        if let (Some(label), true) = (&m.label, m.x.is_finite() && m.y.is_finite()) {
            let _ = writeln!(
                s,
                "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"10\" fill=\"{}\" stroke=\"white\" stroke-width=\"3\" paint-order=\"stroke\">{label}</text>",
                a.px(m.x) + 5.0,
                a.py(m.y) - 5.0,
                m.color
            );
        }
    }
    let _ = writeln!(
        s,
        "<rect x=\"{L}\" y=\"{top:.1}\" width=\"{}\" height=\"{h:.1}\" fill=\"none\" stroke=\"#333\"/>",
        right - L
    );
    // Legend: lines, then bands, then marker meanings.
    let mut y = top + 10.0;
    let lx = right + 12.0;
    for l in p.lines.iter().filter(|l| l.name.is_some()) {
        let dash = l
            .dash
            .map_or(String::new(), |d| format!(" stroke-dasharray=\"{d}\""));
        let _ = writeln!(s, "<line x1=\"{lx}\" y1=\"{y:.1}\" x2=\"{}\" y2=\"{y:.1}\" stroke=\"{}\" stroke-width=\"2\"{dash}/><text x=\"{}\" y=\"{:.1}\">{}</text>", lx + 20.0, l.color, lx + 26.0, y + 4.0, xml_escape(l.name.as_deref().unwrap_or("")));
        y += 18.0;
    }
    for b in &p.bands {
        let _ = writeln!(s, "<rect x=\"{lx}\" y=\"{:.1}\" width=\"20\" height=\"10\" fill=\"{}\" fill-opacity=\"0.18\" stroke=\"{}\" stroke-dasharray=\"2 2\"/><text x=\"{}\" y=\"{:.1}\">{}</text>", y - 5.0, b.color, b.color, lx + 26.0, y + 4.0, xml_escape(&b.name));
        y += 18.0;
    }
    for m in &p.legend_marks {
        shape_svg(s, m.shape, lx + 10.0, y, &m.color, None);
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{:.1}\">{}</text>",
            lx + 26.0,
            y + 4.0,
            m.name
        );
        y += 18.0;
    }
}

/// Events binned into rates: per row (bottom to top) and class, a step curve of events per
/// second in bins of `bin_s`, all rows on one scale (the row height is `max_rate`).
pub fn rate_chart(
    title: &str,
    row_label: &str,
    rows: &[(String, Vec<(f64, usize)>)],
    classes: &[(&str, &str, Option<&'static str>)],
    t_end: f64,
    bin_s: f64,
) -> String {
    let bins = (t_end / bin_s).ceil().max(1.0) as usize;
    let counts: Vec<Vec<Vec<u32>>> = rows
        .iter()
        .map(|(_, ev)| {
            let mut c = vec![vec![0u32; bins]; classes.len()];
            for &(t, k) in ev {
                let b = ((t / bin_s) as usize).min(bins - 1);
                if let Some(row) = c.get_mut(k) {
                    row[b] += 1;
                }
            }
            c
        })
        .collect();
    let max_count = counts
        .iter()
        .flatten()
        .flatten()
        .copied()
        .max()
        .unwrap_or(0)
        .max(1);
    let max_rate = max_count as f64 / bin_s;
    let n = rows.len().max(1) as f64;
    let mut lines = Vec::new();
    for (r, per_class) in counts.iter().enumerate() {
        for (k, c) in per_class.iter().enumerate() {
            if c.iter().all(|&x| x == 0) {
                continue;
            }
            let mut pts = Vec::with_capacity(2 * bins);
            for (b, &x) in c.iter().enumerate() {
                let y = r as f64 - 0.42 + 0.84 * x as f64 / max_count as f64;
                pts.push((b as f64 * bin_s, y));
                pts.push((((b + 1) as f64 * bin_s).min(t_end), y));
            }
            let mut l = Line::new("", pts, classes[k].1).unnamed();
            l.dash = classes[k].2;
            lines.push(l);
        }
    }
    for (name, color, dash) in classes {
        let mut l = Line::new(name, vec![], color);
        l.dash = *dash;
        lines.push(l);
    }
    let p = Panel {
        title: title.to_string(),
        x_label: format!(
            "time (s); rates in {bin_s} s bins, a row's height = {} /s",
            tick_label(max_rate, nice_step(max_rate) / 10.0)
        ),
        y_label: row_label.to_string(),
        lines,
        x_range: Some((0.0, t_end)),
        y_range: Some((-0.5, n - 0.5)),
        y_names: rows
            .iter()
            .enumerate()
            .map(|(r, (name, _))| (r as f64 - 0.42, name.clone()))
            .collect(),
        ..Default::default()
    };
    figure(&[p])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_palette_is_the_same_everywhere() {
        assert!(palette_js().starts_with("[\"#0072B2\",\"#D55E00\""));
        assert_eq!(palette_js().matches('#').count(), COLORS.len());
    }

    #[test]
    fn long_series_are_thinned_to_a_small_figure() {
        // The figure plotters was measured on (3 lines of 6000 points: 159 kB there).
        let lines: Vec<Line> = (0..3)
            .map(|k| {
                let pts = (0..6000)
                    .map(|i| (i as f64 * 0.1, (i as f64 * 0.01 + k as f64).sin()))
                    .collect();
                Line::new(&format!("v{k}"), pts, node_color(k))
            })
            .collect();
        let svg = figure(&[Panel {
            lines,
            ..Default::default()
        }]);
        println!("3 x 6000 points: {} bytes", svg.len());
        assert!(svg.len() < 100_000, "{} bytes", svg.len());
        assert_eq!(svg.matches("<polyline").count(), 3);
    }

    #[test]
    fn ticks_are_round_numbers() {
        assert_eq!(nice_step(100.0), 20.0);
        assert_eq!(nice_step(0.5), 0.1);
        assert_eq!(nice_step(7.0), 1.0, "1.4 a tick rounds down to 1");
        assert_eq!(nice_step(12.0), 2.0);
    }

    #[test]
    fn range_point_charts_draw_every_finite_point() {
        let point = |x: f64, tooltip: &str| RangePoint {
            x: (x, x, x),
            y: (2.0, 1.5, 2.5),
            label: tooltip.into(),
            tooltip: tooltip.into(),
        };
        let svg = range_point_chart(
            "t",
            "x",
            "y",
            &[("a".into(), vec![point(1.0, "p"), point(f64::NAN, "q")])],
        );
        assert_eq!(svg.matches("<circle").count(), 1);
        assert!(svg.contains("<title>p</title>"));
    }
}
