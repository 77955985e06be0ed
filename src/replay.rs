//! `replay.html`: a self-contained page (no network, no server) that plays a run back: vehicles
//! with their heading, fading trails, the paths in their vehicles' colours, acoustic
//! transmissions as spreading rings (sound slowed [`RING_SLOWDOWN`] times, as the page says),
//! each reception's outcome at its receiver (delivered, lost, collided: three marks), axes and
//! a scale bar, a view that follows the fleet (or the whole run) with a zoom, labels placed
//! apart, and counters; play/pause, speed and a time slider.

use crate::rundata::RunData;
use crate::scenario::Scenario;
use shoal_runtime::trace::Trace;
use std::path::Path;

/// Samples per second of simulated time kept for the replay...
const RATE_HZ: f64 = 2.0;
/// ...but at most this many per node: a 24 h mission at 2 Hz made a 25 MB page (the
/// longest shipped scenario has 3000).
const MAX_SAMPLES: f64 = 20_000.0;
/// Most per-packet receptions the page carries (a continuous-coordination run has 10^5).
const MAX_RECEPTIONS: usize = 20_000;
/// The rings spread at the speed of sound divided by this (at the true speed a ring crosses
/// the view in a fraction of a frame); the page says so.
const RING_SLOWDOWN: f64 = 100.0;

/// One sample of (t, x, y, heading) per 1/RATE_HZ of simulated time (fewer past
/// [`MAX_SAMPLES`] over `duration_s`).
fn thinned(trace: &Trace, duration_s: f64) -> Vec<[f64; 4]> {
    let rate_hz = RATE_HZ.min(MAX_SAMPLES / duration_s.max(1.0));
    let cols = ["t_s", "x_m", "y_m", "heading_rad"].map(|c| trace.column_index(c));
    let [Some(it), Some(ix), Some(iy), Some(ip)] = cols else {
        return vec![];
    };
    let mut next = 0.0;
    let mut v = Vec::new();
    for k in 0..trace.len() {
        let r = trace.row(k);
        let t = r[it];
        if t + 1e-9 >= next {
            v.push([t, r[ix], r[iy], r[ip]]);
            next += 1.0 / rate_hz;
        }
    }
    v
}

pub fn write_replay(out: &Path, s: &Scenario, data: &RunData) -> std::io::Result<()> {
    let names = s.node_names();
    let kinds: Vec<&str> = (0..names.len())
        .map(|i| crate::fleet::node_kind(s, i))
        .collect();
    let tracks: Vec<Vec<[f64; 4]>> = (0..names.len())
        .map(|i| thinned(data.trace(i), s.sim.duration_s))
        .collect();
    // Transmissions: (t_tx, src index), once per packet; receptions: (t, src, dst, outcome)
    // per packet row, at its reception time (a drop without one: at its handing time, on the
    // sender), at most MAX_RECEPTIONS of them (drops first).
    let mut tx: Vec<(f64, usize)> = Vec::new();
    let mut drops: std::collections::BTreeMap<&str, u64> = Default::default();
    let mut seen = std::collections::HashSet::new();
    let mut outcomes: Vec<&str> = vec!["delivered"];
    let mut rx: Vec<(f64, u32, i64, usize)> = Vec::new();
    for r in &data.packets {
        let class = r.reason.map_or("delivered", |x| x.as_str());
        if let Some(reason) = r.reason {
            *drops.entry(reason.as_str()).or_default() += 1;
        }
        let c = match outcomes.iter().position(|o| *o == class) {
            Some(c) => c,
            None => {
                outcomes.push(class);
                outcomes.len() - 1
            }
        };
        // A drop has no reception time: drawn when it was sent.
        let t = r
            .t_rx
            .filter(|_| r.reason.is_none())
            .or(r.t_tx)
            .unwrap_or(r.t_handed);
        rx.push((t, r.src, r.dst.map_or(-1, i64::from), c));
        if let Some(t) = r.t_tx {
            if seen.insert((r.src, r.seq)) {
                tx.push((t, r.src as usize));
            }
        }
    }
    let receptions_total = rx.len();
    if rx.len() > MAX_RECEPTIONS {
        // Keep every drop (they are what one looks for), then deliveries, in time order.
        rx.sort_by_key(|r| r.3 == 0);
        rx.truncate(MAX_RECEPTIONS);
    }
    rx.sort_by(|a, b| a.0.total_cmp(&b.0));
    tx.sort_by(|a, b| a.0.total_cmp(&b.0));
    let rx: Vec<(f64, u32, i64, usize)> = rx
        .into_iter()
        .map(|(t, a, b, c)| ((t * 1000.0).round() / 1000.0, a, b, c))
        .collect();
    // Serialised straight from the vectors (a `serde_json::Value` per sample cost most of
    // the page's time); the fields in the order a JSON object's sorted keys give, so the text
    // is the one `json!` wrote.
    #[derive(serde::Serialize)]
    struct Data<'a> {
        drops: &'a std::collections::BTreeMap<&'a str, u64>,
        duration_s: f64,
        kinds: &'a [&'a str],
        names: &'a [String],
        outcomes: &'a [&'a str],
        paths: Vec<serde_json::Value>,
        receptions_total: usize,
        ring_slowdown: f64,
        rx: &'a [(f64, u32, i64, usize)],
        scenario: &'a str,
        sound_speed_mps: f64,
        tracks: &'a [Vec<[f64; 4]>],
        tx: &'a [(f64, usize)],
    }
    let data = Data {
        drops: &drops,
        duration_s: s.sim.duration_s,
        kinds: &kinds,
        names: &names,
        outcomes: &outcomes,
        paths: crate::view::paths_json(s),
        receptions_total,
        ring_slowdown: RING_SLOWDOWN,
        rx: &rx,
        scenario: &s.name,
        sound_speed_mps: s.channel.sound_speed(),
        tracks: &tracks,
        tx: &tx,
    };
    let page = TEMPLATE
        .replace("/*CANVAS*/", crate::figure::CANVAS_JS)
        .replace("/*PALETTE*/null", &crate::figure::palette_js())
        .replace("/*DATA*/null", &serde_json::to_string(&data).expect("json"));
    std::fs::write(out.join("replay.html"), page)
        .map_err(|e| std::io::Error::new(e.kind(), format!("replay.html: {e}")))
}

const TEMPLATE: &str = r##"<!doctype html>
<html><head><meta charset="utf-8"><title>Shoal replay</title>
<style>body{font-family:sans-serif;margin:10px;font-size:14px}#c{border:1px solid #999;background:#fbfdff}
#bar{margin:6px 0}#info{white-space:pre;font-size:13px}#legend{color:#444;font-size:13px}</style></head>
<body><h3 id="title">Shoal replay</h3>
<div id="bar"><button id="play">pause</button> speed <select id="speed"><option>1</option><option>5</option><option selected>20</option><option>100</option></select>x
<input id="slider" type="range" min="0" max="1000" value="0" style="width:420px"> <span id="time"></span>
view <select id="view"><option value="follow" selected>follow the fleet</option><option value="all">whole run</option></select>
zoom <select id="zoom"><option>0.5</option><option selected>1</option><option>2</option><option>4</option></select>x</div>
<div id="legend"></div>
<canvas id="c" width="900" height="560"></canvas><div id="info"></div>
<script>
"use strict";
const D = /*DATA*/null;
const cv = document.getElementById("c"), g = cv.getContext("2d");
const colors = /*PALETTE*/null;
const M = 40;  // margin for the axes, px
document.getElementById("title").textContent = "Shoal replay: " + D.scenario;
let xs = [], ys = [];
for (const tr of D.tracks) for (const p of tr) { if (isFinite(p[1])) { xs.push(p[1]); ys.push(p[2]); } }
for (const pa of D.paths) if (pa.anchor === null) for (const p of pa.pts) { xs.push(p[0]); ys.push(p[1]); }
const whole = [Math.min(...xs), Math.max(...xs), Math.min(...ys), Math.max(...ys)];
let t = 0, playing = true, last = null;
// Per outcome, how many marks the page has drawn, and the mark it uses (for tests).
const drawn = {};
const style = o => o === "delivered" ? "dot" : o === "collision" || o === "half_duplex" ? "burst" : "cross";
document.getElementById("legend").innerHTML =
  "rings: each transmission's sound, spreading at 1/" + D.ring_slowdown + " of its speed (" + (D.sound_speed_mps / D.ring_slowdown).toFixed(1) + " m/s shown for " + D.sound_speed_mps + " m/s); " +
  "at a receiver, for 2 s after it: ● delivered (the sender's colour), ✕ lost (loss, burst, range, ...), ✺ collided (collision, half_duplex), with the reason" +
  (D.rx.length < D.receptions_total ? "; " + D.rx.length + " of " + D.receptions_total + " receptions carried (every drop first)" : "");
function at(tr, t) {
  if (!tr.length) return null;
  let i = Math.min(tr.length - 1, Math.max(0, Math.floor(t * 2)));
  while (i > 0 && tr[i][0] > t) i--;
  const a = tr[i], b = tr[Math.min(i + 1, tr.length - 1)];
  const f = b[0] > a[0] ? Math.min(1, Math.max(0, (t - a[0]) / (b[0] - a[0]))) : 0;
  return [a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2]), a[3] + f * (b[3] - a[3])];
}
// A path in {U}: fixed, or carried by its target's frame (6.4).
function placed(pa, a, t) {
  if (pa.anchor === null) return pa.pts;
  const h = pa.h0 + pa.w * t, c = Math.cos(h), s = Math.sin(h);
  return pa.pts.map(p => [a[0] + c * p[0] - s * p[1], a[1] + s * p[0] + c * p[1]]);
}
/*CANVAS*/
// The view: the fleet's box now (follow) or the whole run's, padded, zoomed, equal scale.
function viewBox() {
  let b = whole;
  if (document.getElementById("view").value === "follow") {
    const ps = D.tracks.map(tr => at(tr, t)).filter(p => p);
    if (ps.length) b = [Math.min(...ps.map(p => p[0])), Math.max(...ps.map(p => p[0])), Math.min(...ps.map(p => p[1])), Math.max(...ps.map(p => p[1]))];
  }
  const zoom = Number(document.getElementById("zoom").value);
  const half = Math.max(b[1] - b[0], b[3] - b[2], 20) * 0.6 / zoom;
  const cx = (b[0] + b[1]) / 2, cy = (b[2] + b[3]) / 2;
  const sc = Math.min((cv.width - M) / (2 * half), (cv.height - M) / (2 * half));
  const x0 = cx - (cv.width - M) / sc / 2, y0 = cy - (cv.height - M) / sc / 2;
  return { sc, x0, y0, X: x => M + (x - x0) * sc, Y: y => cv.height - M - (y - y0) * sc };
}
function draw() {
  const V = viewBox(), X = V.X, Y = V.Y, sc = V.sc;
  g.clearRect(0, 0, cv.width, cv.height);
  // Axes: grid and ticks in metres, and a scale bar.
  const step = niceStep((cv.width - M) / sc);
  const ticks = metreAxes(g, cv, M, X, Y, V.x0, V.y0, sc, step);
  document.body.dataset.axisTicks = ticks;
  delete document.body.dataset.carried;
  D.paths.forEach((pa, k) => {
    const a = pa.anchor === null ? null : at(D.tracks[pa.anchor], t);
    if (pa.anchor !== null && !a) return;
    const pts = placed(pa, a, t);
    if (a && !document.body.dataset.carried) {
      // For tests: the first carried path's first point and its anchor, now.
      document.body.dataset.carried = [pts[0][0], pts[0][1], a[0], a[1]].map(v => v.toFixed(3)).join(",");
    }
    g.setLineDash([4, 3]); g.strokeStyle = colors[(pa.vehicle === null || pa.vehicle === undefined ? k : pa.vehicle) % colors.length]; g.globalAlpha = 0.5;
    g.beginPath(); pts.forEach((p, k) => k ? g.lineTo(X(p[0]), Y(p[1])) : g.moveTo(X(p[0]), Y(p[1]))); g.stroke();
    g.globalAlpha = 1;
  });
  g.setLineDash([]);
  // Rings: sound spreading from each transmission, slowed by ring_slowdown.
  let sent = 0;
  const lastRing = {};
  for (const [tt, i] of D.tx) {
    if (tt > t) break;
    sent++;
    const age = t - tt;
    if (age > 3) continue;
    // At most one ring per node per second: a fast link would otherwise fill the view.
    if (lastRing[i] !== undefined && tt - lastRing[i] < 1) continue;
    lastRing[i] = tt;
    const p = at(D.tracks[i], tt); if (!p) continue;
    g.strokeStyle = colors[i % colors.length]; g.globalAlpha = Math.max(0, 1 - age / 3);
    g.beginPath(); g.arc(X(p[0]), Y(p[1]), age * D.sound_speed_mps * sc / D.ring_slowdown, 0, 2 * Math.PI); g.stroke();
  }
  g.globalAlpha = 1;
  // Per-packet outcomes at the receiver (a sender's own drop: at the sender) for 2 s.
  const sofar = {};
  const marked = new Set();
  for (const [tr, src, dst, o] of D.rx) {
    if (tr > t) break;
    const name = D.outcomes[o];
    sofar[name] = (sofar[name] || 0) + 1;
    if (t - tr > 2) continue;
    const who = dst < 0 ? src : dst, p = at(D.tracks[who], tr);
    if (!p) continue;
    // One mark per receiver, sender and outcome at a time.
    const key = who + "/" + src + "/" + o;
    if (marked.has(key)) continue;
    marked.add(key);
    const off = 14 + 9 * (src % 4), px = X(p[0]) + off * Math.cos(src), py = Y(p[1]) + off * Math.sin(src);
    const c = colors[src % colors.length], st = style(name);
    g.globalAlpha = Math.max(0.2, 1 - (t - tr) / 2); g.strokeStyle = c; g.fillStyle = c; g.lineWidth = 2;
    if (st === "dot") { g.beginPath(); g.arc(px, py, 3, 0, 2 * Math.PI); g.fill(); }
    else if (st === "cross") { g.strokeStyle = "#D55E00"; g.beginPath(); g.moveTo(px - 5, py - 5); g.lineTo(px + 5, py + 5); g.moveTo(px + 5, py - 5); g.lineTo(px - 5, py + 5); g.stroke(); g.fillStyle = "#D55E00"; g.fillText(name, px + 6, py + 4); }
    else { g.strokeStyle = "#000"; for (let k = 0; k < 8; k++) { const a = k * Math.PI / 4; g.beginPath(); g.moveTo(px, py); g.lineTo(px + 6 * Math.cos(a), py + 6 * Math.sin(a)); g.stroke(); } g.fillStyle = "#000"; g.fillText(name, px + 7, py + 4); }
    g.lineWidth = 1; g.globalAlpha = 1;
    drawn[name] = (drawn[name] || 0) + 1;
  }
  document.body.dataset.drawn = Object.entries(drawn).map(([k, v]) => k + ":" + v + ":" + style(k)).join(",");
  // Nodes, with labels placed where they overlap no other label.
  const boxes = [];
  D.tracks.forEach((tr, i) => {
    const c = colors[i % colors.length];
    // Fading trail over the last 60 s.
    for (let k = 1; k < tr.length && tr[k][0] <= t; k++) {
      if (tr[k][0] < t - 60) continue;
      g.strokeStyle = c; g.globalAlpha = 1 - (t - tr[k][0]) / 60;
      g.beginPath(); g.moveTo(X(tr[k - 1][1]), Y(tr[k - 1][2])); g.lineTo(X(tr[k][1]), Y(tr[k][2])); g.stroke();
    }
    g.globalAlpha = 1;
    const p = at(tr, t); if (!p) return;
    g.save(); g.translate(X(p[0]), Y(p[1])); g.rotate(-p[2]); g.fillStyle = c;
    g.beginPath();
    if (D.kinds[i] === "target") { g.arc(0, 0, 6, 0, 2 * Math.PI); } else { g.moveTo(10, 0); g.lineTo(-6, 5); g.lineTo(-6, -5); g.closePath(); }
    g.fill(); g.restore();
    g.font = "12px sans-serif";
    const w = g.measureText(D.names[i]).width, h = 12;
    let pos = null;
    for (const [dx, dy] of [[8, -8], [8, 16], [-8 - w, -8], [-8 - w, 16], [8, -22], [-8 - w, -22], [8, 30], [-8 - w, 30]]) {
      const b = [X(p[0]) + dx, Y(p[1]) + dy - h, w, h];
      if (!boxes.some(o => b[0] < o[0] + o[2] && o[0] < b[0] + b[2] && b[1] < o[1] + o[3] && o[1] < b[1] + b[3])) { pos = b; break; }
    }
    if (!pos) pos = [X(p[0]) + 8, Y(p[1]) - 8 - h, w, h];
    boxes.push(pos);
    g.fillStyle = "#222"; g.fillText(D.names[i], pos[0], pos[1] + h);
  });
  document.body.dataset.labels = boxes.map(b => b.map(v => v.toFixed(0)).join(" ")).join(";");
  document.getElementById("time").textContent = "t = " + t.toFixed(1) + " s of " + D.duration_s + " s";
  const sf = Object.entries(sofar).map(([k, v]) => k + " " + v).join(", ") || "none";
  const all = Object.entries(D.drops).map(([k, v]) => k + " " + v).join(", ") || "none";
  document.getElementById("info").textContent = "transmissions so far: " + sent + "\nreceptions so far: " + sf + "\nreception drops over the whole run: " + all;
  document.getElementById("slider").value = Math.round(1000 * t / D.duration_s);
  document.body.dataset.t = t.toFixed(2);
}
// Driven by a timer and performance.now() rather than animation frames: a hidden or headless
// page may get no animation frames at all, but its timers (and virtual time) still run.
function frame() {
  const ts = performance.now();
  if (last !== null && playing) t = Math.min(D.duration_s, t + (ts - last) / 1000 * Number(document.getElementById("speed").value));
  last = ts; draw(); setTimeout(frame, 40);
}
document.getElementById("play").onclick = () => { playing = !playing; document.getElementById("play").textContent = playing ? "pause" : "play"; };
document.getElementById("slider").oninput = e => { t = D.duration_s * e.target.value / 1000; draw(); };
draw();
frame();
</script></body></html>
"##;
