//! `replay.html`: a self-contained page (no network, no server) that plays a run back: vehicles
//! with their heading, fading trails, the paths, acoustic transmissions as spreading rings (the
//! speed of sound, scaled in time), and counters; play/pause, speed and a time slider.

use crate::rundata::RunData;
use crate::scenario::Scenario;
use serde_json::json;
use shoal_runtime::trace::Trace;
use std::path::Path;

/// Samples per second of simulated time kept for the replay.
const RATE_HZ: f64 = 2.0;

/// One sample of (t, x, y, heading) per 1/RATE_HZ of simulated time.
fn thinned(trace: &Trace) -> Vec<[f64; 4]> {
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
            next += 1.0 / RATE_HZ;
        }
    }
    v
}

pub fn write_replay(out: &Path, s: &Scenario, data: &RunData) -> std::io::Result<()> {
    let names = s.node_names();
    let kinds: Vec<&str> = (0..names.len())
        .map(|i| crate::fleet::node_kind(s, i))
        .collect();
    let tracks: Vec<Vec<[f64; 4]>> = (0..names.len()).map(|i| thinned(data.trace(i))).collect();
    let paths: Vec<serde_json::Value> = crate::fleet::drawn_paths(s)
        .iter()
        .map(|(_, p)| p.to_json())
        .collect();
    // Transmissions: (t_tx, src index, outcome counts) from packets.csv (first row per packet).
    let mut tx: Vec<(f64, usize)> = Vec::new();
    let mut drops: std::collections::BTreeMap<&str, u64> = Default::default();
    let mut seen = std::collections::BTreeSet::new();
    for r in &data.packets {
        if let Some(reason) = r.reason {
            *drops.entry(reason.as_str()).or_default() += 1;
        }
        if let Some(t) = r.t_tx {
            if seen.insert((r.src, r.seq)) {
                tx.push((t, r.src as usize));
            }
        }
    }
    tx.sort_by(|a, b| a.0.total_cmp(&b.0));
    let data = json!({
        "scenario": s.name, "duration_s": s.sim.duration_s, "sound_speed_mps": s.channel.sound_speed(),
        "names": names, "kinds": kinds, "tracks": tracks, "paths": paths,
        "tx": tx.iter().map(|(t, i)| json!([t, i])).collect::<Vec<_>>(), "drops": drops,
    });
    let page = TEMPLATE
        .replace("/*PALETTE*/null", &crate::figure::palette_js())
        .replace("/*DATA*/null", &serde_json::to_string(&data).expect("json"));
    std::fs::write(out.join("replay.html"), page)
}

const TEMPLATE: &str = r##"<!doctype html>
<html><head><meta charset="utf-8"><title>Shoal replay</title>
<style>body{font-family:sans-serif;margin:10px}#c{border:1px solid #999;background:#fbfdff}
#bar{margin:6px 0}#info{font-family:monospace;white-space:pre}</style></head>
<body><h3 id="title">Shoal replay</h3>
<div id="bar"><button id="play">pause</button> speed <select id="speed"><option>1</option><option>5</option><option selected>20</option><option>100</option></select>x
<input id="slider" type="range" min="0" max="1000" value="0" style="width:480px"> <span id="time"></span></div>
<canvas id="c" width="900" height="560"></canvas><div id="info"></div>
<script>
"use strict";
const D = /*DATA*/null;
const cv = document.getElementById("c"), g = cv.getContext("2d");
const colors = /*PALETTE*/null;
document.getElementById("title").textContent = "Shoal replay: " + D.scenario;
let xs = [], ys = [];
for (const tr of D.tracks) for (const p of tr) { if (isFinite(p[1])) { xs.push(p[1]); ys.push(p[2]); } }
for (const pa of D.paths) if (pa.anchor === null) for (const p of pa.pts) { xs.push(p[0]); ys.push(p[1]); }
let x0 = Math.min(...xs), x1 = Math.max(...xs), y0 = Math.min(...ys), y1 = Math.max(...ys);
const pad = 0.08 * Math.max(x1 - x0, y1 - y0, 1);
x0 -= pad; x1 += pad; y0 -= pad; y1 += pad;
const sc = Math.min(cv.width / (x1 - x0), cv.height / (y1 - y0));
const X = x => (x - x0) * sc, Y = y => cv.height - (y - y0) * sc;
let t = 0, playing = true, last = null;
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
function draw() {
  g.clearRect(0, 0, cv.width, cv.height);
  delete document.body.dataset.carried;
  g.setLineDash([4, 3]); g.strokeStyle = "#bbb";
  for (const pa of D.paths) {
    const a = pa.anchor === null ? null : at(D.tracks[pa.anchor], t);
    if (pa.anchor !== null && !a) continue;
    const pts = placed(pa, a, t);
    if (a && !document.body.dataset.carried) {
      // For tests: the first carried path's first point and its anchor, now.
      document.body.dataset.carried = [pts[0][0], pts[0][1], a[0], a[1]].map(v => v.toFixed(3)).join(",");
    }
    g.beginPath(); pts.forEach((p, k) => k ? g.lineTo(X(p[0]), Y(p[1])) : g.moveTo(X(p[0]), Y(p[1]))); g.stroke();
  }
  g.setLineDash([]);
  // Rings: sound spreading from each transmission (2 s of sound shown, scaled to the view).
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
    g.beginPath(); g.arc(X(p[0]), Y(p[1]), age * D.sound_speed_mps * sc / 100, 0, 2 * Math.PI); g.stroke();
  }
  g.globalAlpha = 1;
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
    g.fillStyle = "#222"; g.fillText(D.names[i], X(p[0]) + 8, Y(p[1]) - 8);
  });
  document.getElementById("time").textContent = "t = " + t.toFixed(1) + " s of " + D.duration_s + " s";
  document.getElementById("info").textContent = "transmissions so far: " + sent + "\nreception drops (whole run): " + JSON.stringify(D.drops);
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
