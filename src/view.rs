//! `shoal run --view`: a page on localhost showing the fleet live, from the odometry stream
//! every node publishes over iceoryx2 (outside the acoustic channel) and the emulator's
//! counters. A small HTTP server on its own thread; the launcher feeds it the latest samples.

use serde_json::json;
use shoal_runtime::frames::{Odometry, ViewStatus};
use std::io::{Read, Write};
use std::net::TcpListener;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

#[derive(Default)]
pub struct ViewState {
    pub names: Vec<String>,
    pub kinds: Vec<&'static str>,
    pub odometry: Vec<Option<Odometry>>,
    pub dead: Vec<bool>,
    pub status: Option<ViewStatus>,
    /// A pacing factor asked for from the page, not yet passed to the emulator.
    pub pending_factor: Option<f64>,
    pub finished: bool,
    /// The vehicles' paths, sampled, m (drawn dashed), as [`crate::fleet::DrawnPath::to_json`].
    pub paths: Vec<serde_json::Value>,
}

/// News older than this turns a vehicle's light amber, s.
const STALE_S: f64 = 30.0;

fn state_json(s: &ViewState) -> String {
    let nodes: Vec<_> = (0..s.names.len())
        .map(|i| {
            let o = s.odometry[i];
            let light = if s.dead[i] {
                "red"
            } else {
                match o {
                    Some(o) if o.news_age_s >= 0.0 && o.news_age_s <= STALE_S => "green",
                    _ => "amber",
                }
            };
            json!({
                "name": s.names[i], "kind": s.kinds[i], "light": light,
                "x": o.map(|o| o.x_m), "y": o.map(|o| o.y_m), "heading": o.map(|o| o.heading_rad),
                "speed": o.map(|o| o.speed_mps), "broadcasts": o.map(|o| o.broadcasts), "news_age_s": o.map(|o| o.news_age_s),
            })
        })
        .collect();
    let reasons: Vec<&str> = shoal_channel::DropReason::ALL
        .iter()
        .map(|r| r.as_str())
        .collect();
    let drops: serde_json::Map<String, serde_json::Value> = s
        .status
        .map(|st| {
            reasons
                .iter()
                .enumerate()
                .filter(|(k, _)| st.drops[*k] > 0)
                .map(|(k, r)| (r.to_string(), json!(st.drops[k])))
                .collect()
        })
        .unwrap_or_default();
    json!({
        "t_s": s.status.map(|x| x.t_s), "delivered": s.status.map(|x| x.delivered), "drops": drops,
        "realtime_factor": s.status.map(|x| x.realtime_factor), "finished": s.finished, "nodes": nodes, "paths": s.paths,
    })
    .to_string()
}

/// Serve the page on 127.0.0.1:`port` (0: any free port) until `stop`; returns the port.
pub fn serve(
    port: u16,
    state: Arc<Mutex<ViewState>>,
    stop: Arc<AtomicBool>,
) -> std::io::Result<(u16, std::thread::JoinHandle<()>)> {
    let listener = TcpListener::bind(("127.0.0.1", port))?;
    let port = listener.local_addr()?.port();
    listener.set_nonblocking(true)?;
    let handle = std::thread::spawn(move || {
        while !stop.load(Ordering::Relaxed) {
            match listener.accept() {
                Ok((mut conn, _)) => {
                    let _ = conn.set_nonblocking(false);
                    let _ = conn.set_read_timeout(Some(std::time::Duration::from_millis(500)));
                    let mut buf = [0u8; 2048];
                    let n = conn.read(&mut buf).unwrap_or(0);
                    let req = String::from_utf8_lossy(&buf[..n]);
                    let path = req.split_whitespace().nth(1).unwrap_or("/").to_string();
                    let (ctype, body) = if path == "/state" {
                        ("application/json", state_json(&state.lock().unwrap()))
                    } else if let Some(f) = path.strip_prefix("/speed?f=") {
                        if let Ok(f) = f.parse::<f64>() {
                            if f.is_finite() && f > 0.0 && f <= 10_000.0 {
                                state.lock().unwrap().pending_factor = Some(f);
                            }
                        }
                        ("application/json", "{}".into())
                    } else {
                        (
                            "text/html; charset=utf-8",
                            PAGE.replace("/*PALETTE*/null", &crate::figure::palette_js()),
                        )
                    };
                    let _ = write!(conn, "HTTP/1.1 200 OK\r\nContent-Type: {ctype}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n{body}", body.len());
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    std::thread::sleep(std::time::Duration::from_millis(10))
                }
                Err(_) => std::thread::sleep(std::time::Duration::from_millis(10)),
            }
        }
    });
    Ok((port, handle))
}

const PAGE: &str = r##"<!doctype html>
<html><head><meta charset="utf-8"><title>Shoal live</title>
<style>body{font-family:sans-serif;margin:10px}#c{border:1px solid #999;background:#fbfdff}
.light{display:inline-block;width:12px;height:12px;border-radius:6px;margin:0 4px 0 12px}
.green{background:#2ca02c}.amber{background:#ff9f0e}.red{background:#d62728}#info{font-family:monospace;white-space:pre}</style></head>
<body><h3>Shoal live view</h3>
<div>pace <button onclick="speed(1)">1x</button><button onclick="speed(5)">5x</button><button onclick="speed(20)">20x</button><button onclick="speed(100)">100x</button> <span id="time"></span></div>
<div id="lights"></div>
<canvas id="c" width="900" height="540"></canvas><div id="info"></div>
<script>
"use strict";
const colors = /*PALETTE*/null;
const cv = document.getElementById("c"), g = cv.getContext("2d");
let trails = {}, rings = [], lastB = {}, box = null, S = null;
function speed(f) { fetch("/speed?f=" + f); }
function fit(nodes) {
  for (const n of nodes) if (n.x !== null) {
    if (!box) box = [n.x, n.x, n.y, n.y];
    box = [Math.min(box[0], n.x), Math.max(box[1], n.x), Math.min(box[2], n.y), Math.max(box[3], n.y)];
  }
}
function draw() {
  if (!S || !box) return;
  const pad = 0.1 * Math.max(box[1] - box[0], box[3] - box[2], 10);
  const x0 = box[0] - pad, x1 = box[1] + pad, y0 = box[2] - pad, y1 = box[3] + pad;
  const sc = Math.min(cv.width / (x1 - x0), cv.height / (y1 - y0));
  const X = x => (x - x0) * sc, Y = y => cv.height - (y - y0) * sc;
  g.clearRect(0, 0, cv.width, cv.height);
  g.setLineDash([4, 3]); g.strokeStyle = "#bbb";
  for (const pa of S.paths) {
    const n = pa.anchor === null ? null : S.nodes[pa.anchor];
    if (n && n.x === null) continue;
    const h = pa.h0 + pa.w * (S.t_s || 0), c = Math.cos(h), s = Math.sin(h);
    const pts = n ? pa.pts.map(p => [n.x + c * p[0] - s * p[1], n.y + s * p[0] + c * p[1]]) : pa.pts;
    // For tests: the first carried path's first point and its anchor.
    if (n) document.body.dataset.carried = [pts[0][0], pts[0][1], n.x, n.y].map(v => v.toFixed(3)).join(",");
    g.beginPath(); pts.forEach((p, k) => k ? g.lineTo(X(p[0]), Y(p[1])) : g.moveTo(X(p[0]), Y(p[1]))); g.stroke();
  }
  g.setLineDash([]);
  const now = performance.now();
  rings = rings.filter(r => now - r.t0 < 3000);
  for (const r of rings) {
    const age = (now - r.t0) / 1000;
    g.strokeStyle = r.c; g.globalAlpha = 1 - age / 3;
    g.beginPath(); g.arc(X(r.x), Y(r.y), age * 15 * sc, 0, 2 * Math.PI); g.stroke();
  }
  S.nodes.forEach((n, i) => {
    const c = colors[i % colors.length], tr = trails[n.name] || [];
    for (let k = 1; k < tr.length; k++) {
      g.strokeStyle = c; g.globalAlpha = k / tr.length;
      g.beginPath(); g.moveTo(X(tr[k - 1][0]), Y(tr[k - 1][1])); g.lineTo(X(tr[k][0]), Y(tr[k][1])); g.stroke();
    }
    g.globalAlpha = 1;
    if (n.x === null) return;
    g.save(); g.translate(X(n.x), Y(n.y)); g.rotate(-(n.heading || 0)); g.fillStyle = c; g.beginPath();
    if (n.kind === "target") g.arc(0, 0, 6, 0, 2 * Math.PI); else { g.moveTo(10, 0); g.lineTo(-6, 5); g.lineTo(-6, -5); g.closePath(); }
    g.fill(); g.restore(); g.fillStyle = "#222"; g.fillText(n.name, X(n.x) + 8, Y(n.y) - 8);
  });
}
async function poll() {
  try {
    const r = await fetch("/state"); S = await r.json();
    fit(S.nodes);
    S.nodes.forEach((n, i) => {
      if (n.x === null) return;
      const tr = trails[n.name] = trails[n.name] || []; tr.push([n.x, n.y]); if (tr.length > 200) tr.shift();
      if (lastB[n.name] !== undefined && n.broadcasts > lastB[n.name]) rings.push({ x: n.x, y: n.y, t0: performance.now(), c: colors[i % colors.length] });
      lastB[n.name] = n.broadcasts;
    });
    document.getElementById("lights").innerHTML = S.nodes.map(n => `<span class="light ${n.light}" data-node="${n.name}" data-light="${n.light}"></span>${n.name}`).join("");
    document.getElementById("time").textContent = "t = " + (S.t_s === null ? "-" : S.t_s.toFixed(1)) + " s, pace " + (S.realtime_factor || "-") + "x" + (S.finished ? " (finished)" : "");
    document.getElementById("info").textContent = "delivered " + S.delivered + "  drops " + JSON.stringify(S.drops) + "\nbroadcasts " + S.nodes.map(n => n.name + "=" + n.broadcasts).join(" ");
    document.body.dataset.positions = S.nodes.map(n => n.x === null ? "-" : n.x.toFixed(3) + "," + n.y.toFixed(3)).join(";");
    document.body.dataset.t = S.t_s;
  } catch (e) { document.body.dataset.error = String(e); }
  draw();
  setTimeout(poll, 250);
}
poll();
</script></body></html>
"##;
