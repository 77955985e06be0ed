//! `shoal run --view`: a page on localhost showing the fleet live, from the odometry stream
//! every node publishes over iceoryx2 (outside the acoustic channel) and the emulator's
//! counters. A small HTTP server on its own thread; the launcher feeds it the latest samples.
//! It listens on loopback only and answers only requests that carry the run's token and name
//! it by its loopback address (issue 24): see [`refusal`].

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
    /// Per node, the senders it should hear (one light per link).
    pub links: Vec<Vec<usize>>,
    /// Per coordinated vehicle, its neighbours in the coordination graph (zeta, (4.20)).
    pub zeta_neighbours: Vec<Option<Vec<usize>>>,
    /// Per vehicle, gamma units per lap of its path (0: open), to wrap differences (4.20).
    pub gamma_laps: Vec<f64>,
    /// A link is amber once its news is older than this, red past [`ViewState::red_s`], s.
    pub amber_s: f64,
    pub red_s: f64,
    /// Per node, its positions since the start, one per second of mission time at most, m.
    pub trails: Vec<Vec<[f64; 2]>>,
    trail_t_s: Vec<Option<f64>>,
}

impl ViewState {
    /// The page's state for scenario `s`, before any sample.
    pub fn for_scenario(s: &crate::scenario::Scenario) -> Self {
        use shoal_agents::coordination::PolicyConfig;
        let n = s.node_count();
        let nv = s.vehicles.len();
        let adj = s.channel.adjacency(&s.node_names());
        // The longest a sender is silent by design, s: its policy's period or heartbeat.
        let coordination_silence_s = s.coordination.as_ref().map(|c| match &c.policy {
            PolicyConfig::Continuous(_) => s.sim.tick_s,
            PolicyConfig::Periodic(p) => p.period_s,
            PolicyConfig::Event(e) if e.max_silence_s > 0.0 => e.max_silence_s,
            PolicyConfig::Decaying(d) if d.max_silence_s > 0.0 => d.max_silence_s,
            _ => 30.0,
        });
        let talks = |j: usize| -> Option<f64> {
            let period = if j < nv {
                s.vehicles[j].state_period_s()
            } else {
                s.targets[j - nv].broadcast_period_s
            };
            let coord = (j < nv && crate::fleet::coordinated(s, j))
                .then_some(coordination_silence_s)
                .flatten();
            match (coord, period > 0.0) {
                (Some(c), true) => Some(c.min(period)),
                (Some(c), false) => Some(c),
                (None, true) => Some(period),
                (None, false) => None,
            }
        };
        let silence = (0..n).filter_map(talks).fold(0.0, f64::max);
        let amber_s = (1.5 * silence).max(10.0);
        let links = (0..n)
            .map(|i| {
                (0..n)
                    .filter(|&j| j != i && adj[i][j] && talks(j).is_some())
                    .collect()
            })
            .collect();
        let graph = crate::fleet::vehicle_graph(s);
        let zeta_neighbours = (0..n)
            .map(|i| {
                (i < nv && crate::fleet::coordinated(s, i)).then(|| {
                    (0..nv)
                        .filter(|&j| j != i && graph[i][j] && crate::fleet::coordinated(s, j))
                        .collect()
                })
            })
            .collect();
        Self {
            names: s.node_names(),
            kinds: (0..n).map(|i| crate::fleet::node_kind(s, i)).collect(),
            odometry: vec![None; n],
            dead: vec![false; n],
            paths: paths_json(s),
            links,
            zeta_neighbours,
            gamma_laps: s
                .vehicles
                .iter()
                .map(|cfg| {
                    let path = cfg.path.as_ref().map(|p| p.build(cfg.speed_mps));
                    shoal_agents::vehicle::gamma_map(cfg, path.as_ref()).lap()
                })
                .collect(),
            amber_s,
            red_s: 3.0 * amber_s,
            trails: vec![Vec::new(); n],
            trail_t_s: vec![None; n],
            ..Default::default()
        }
    }

    /// Take a node's newest odometry (and extend its trail, a point per second at most).
    pub fn record(&mut self, i: usize, o: Odometry) {
        if self.trail_t_s[i].is_none_or(|t| o.t_s >= t + 1.0) {
            self.trails[i].push([o.x_m, o.y_m]);
            self.trail_t_s[i] = Some(o.t_s);
        }
        self.odometry[i] = Some(o);
    }

    /// The light of a link whose newest news is `age_s` old (negative: never heard) at `t_s`.
    fn light(&self, age_s: f64, t_s: f64) -> &'static str {
        // Never heard: as old as the run.
        let age = if age_s < 0.0 { t_s } else { age_s };
        if age > self.red_s {
            "red"
        } else if age > self.amber_s {
            "amber"
        } else {
            "green"
        }
    }
}

/// The vehicles' drawn paths for the pages, each with its vehicle's index (its colour).
pub fn paths_json(s: &crate::scenario::Scenario) -> Vec<serde_json::Value> {
    let names = s.node_names();
    crate::fleet::drawn_paths(s)
        .iter()
        .map(|(name, p)| {
            let mut j = p.to_json();
            j["vehicle"] = json!(names.iter().position(|n| n == name));
            j
        })
        .collect()
}

fn state_json(s: &ViewState) -> String {
    let gammas: Vec<Option<f64>> = s
        .odometry
        .iter()
        .map(|o| o.map(|o| o.gamma).filter(|g| g.is_finite()))
        .collect();
    let nodes: Vec<_> = (0..s.names.len())
        .map(|i| {
            let o = s.odometry[i];
            let links: Vec<_> = s
                .links
                .get(i)
                .map_or(&[][..], |l| l)
                .iter()
                .map(|&j| {
                    let age = o.and_then(|o| o.link_news_age_s.get(j).copied());
                    let light = match (o, age) {
                        (Some(o), Some(a)) => s.light(a, o.t_s),
                        _ => "grey",
                    };
                    json!({"from": s.names[j], "age_s": age.filter(|a| *a >= 0.0), "light": light})
                })
                .collect();
            // The node's own light: red once its process died, amber while it has heard
            // nobody for longer than `amber_s`; each link has its own light beside it.
            let light = if s.dead[i] {
                "red"
            } else {
                match o {
                    Some(o) if o.news_age_s >= 0.0 && o.news_age_s <= s.amber_s => "green",
                    _ => "amber",
                }
            };
            // (4.20) on the latest samples.
            let zeta = s.zeta_neighbours[i].as_ref().and_then(|nb| {
                let g = gammas[i]?;
                let nb: Option<Vec<f64>> = nb.iter().map(|&j| gammas[j]).collect();
                Some(shoal_agents::coordination::coordination_error(
                    g,
                    &nb?,
                    s.gamma_laps[i],
                ))
            });
            json!({
                "name": s.names[i], "kind": s.kinds[i], "light": light, "links": links, "zeta": zeta,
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
        "amber_s": s.amber_s, "red_s": s.red_s,
    })
    .to_string()
}

/// The answer to one request: status line, content type, body. Reads only by GET; the pace
/// changes only by POST; any other path is 404. (The request is authorised already.)
fn respond(
    state: &Mutex<ViewState>,
    token: &str,
    method: &str,
    path: &str,
    body: &str,
) -> (&'static str, &'static str, String) {
    const JSON: &str = "application/json";
    let path = path.split('?').next().unwrap_or(path);
    match (method, path) {
        ("GET", "/") | ("GET", "/index.html") => (
            "200 OK",
            "text/html; charset=utf-8",
            PAGE.replace("/*CANVAS*/", crate::figure::CANVAS_JS)
                .replace("/*PALETTE*/null", &crate::figure::palette_js())
                .replace("/*TOKEN*/\"\"", &json!(token).to_string()),
        ),
        ("GET", "/state") => ("200 OK", JSON, state_json(&state.lock().unwrap())),
        ("GET", "/trails") => (
            "200 OK",
            JSON,
            serde_json::to_string(&state.lock().unwrap().trails).unwrap_or_default(),
        ),
        ("POST", "/speed") => {
            let f = body
                .trim()
                .strip_prefix("f=")
                .and_then(|f| f.parse::<f64>().ok())
                .filter(|f| shoal_runtime::pacing::factor_in_range(*f));
            match f {
                Some(f) => {
                    state.lock().unwrap().pending_factor = Some(f);
                    ("200 OK", JSON, "{}".into())
                }
                None => (
                    "400 Bad Request",
                    JSON,
                    json!({"error": format!("expected f=FACTOR, {}", shoal_runtime::pacing::factor_range())})
                        .to_string(),
                ),
            }
        }
        (_, "/speed") => (
            "405 Method Not Allowed",
            JSON,
            "{\"error\":\"POST only\"}".into(),
        ),
        _ => (
            "404 Not Found",
            "text/plain",
            format!("not found: {path}\n"),
        ),
    }
}

/// The live view's listening socket, bound before anything of the run starts (a busy port is
/// bad input, found before the folder is touched), and the run's token.
#[derive(Debug)]
pub struct Bound {
    listener: TcpListener,
    port: u16,
    token: String,
}

/// Bind the live view on 127.0.0.1:`port` (0: any free port). Loopback only: the page shows
/// the fleet and takes commands, and is for the user at this machine (or an ssh tunnel).
pub fn bind(port: u16) -> Result<Bound, String> {
    let listener = TcpListener::bind(("127.0.0.1", port)).map_err(|e| {
        if e.kind() == std::io::ErrorKind::AddrInUse {
            format!("command line --port {port}: 127.0.0.1:{port} is in use (another live view, or another program): give another --port, or --port 0 for any free one")
        } else {
            format!("command line --port {port}: cannot listen on 127.0.0.1:{port}: {e}")
        }
    })?;
    let port = listener
        .local_addr()
        .map_err(|e| format!("live view: {e}"))?
        .port();
    Ok(Bound {
        listener,
        port,
        token: token()?,
    })
}

impl Bound {
    /// The page's address with its token, as the user is shown it.
    pub fn url(&self) -> String {
        format!("http://127.0.0.1:{}/?token={}", self.port, self.token)
    }
}

/// A per-run secret from the operating system's random source (not the simulation's, which is
/// seeded): 128 bits as hex. Whoever lacks it (another user of the machine, a web page in the
/// user's browser) gets 403 for every request.
fn token() -> Result<String, String> {
    let mut b = [0u8; 16];
    // SAFETY: getrandom(2) writes at most `b.len()` bytes into `b`.
    let n = unsafe { libc::getrandom(b.as_mut_ptr().cast(), b.len(), 0) };
    if n != b.len() as isize {
        use std::io::Read;
        std::fs::File::open("/dev/urandom")
            .and_then(|mut f| f.read_exact(&mut b))
            .map_err(|e| format!("live view: no random token: {e}"))?;
    }
    Ok(b.iter().map(|x| format!("{x:02x}")).collect())
}

/// One HTTP request: method, target (path and query), headers (names in lower case), body.
struct Request {
    method: String,
    target: String,
    headers: Vec<(String, String)>,
    body: String,
}

impl Request {
    fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }
    /// The value of `name` in the target's query, if any.
    fn query(&self, name: &str) -> Option<&str> {
        self.target
            .split_once('?')?
            .1
            .split('&')
            .find_map(|kv| kv.strip_prefix(name)?.strip_prefix('='))
    }
}

/// Read one request: its head (at most 8 KiB) and a body of at most 1 KiB, as its
/// Content-Length says (a body may come in a packet of its own).
fn read_request(conn: &mut std::net::TcpStream) -> Option<Request> {
    const HEAD: usize = 8192;
    // One deadline for the whole request (a client sending a byte at a time would otherwise
    // hold the one serving thread, and the run's end, for as long as it likes).
    let deadline = std::time::Instant::now() + REQUEST_DEADLINE;
    let read = |conn: &mut std::net::TcpStream, chunk: &mut [u8]| -> Option<usize> {
        let left = deadline.checked_duration_since(std::time::Instant::now())?;
        conn.set_read_timeout(Some(left.max(std::time::Duration::from_millis(1))))
            .ok()?;
        conn.read(chunk).ok()
    };
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 2048];
    let head_end = loop {
        if let Some(k) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            break k;
        }
        if buf.len() > HEAD {
            return None;
        }
        let n = read(conn, &mut chunk)?;
        if n == 0 {
            return None;
        }
        buf.extend_from_slice(&chunk[..n]);
    };
    let head = String::from_utf8_lossy(&buf[..head_end]).into_owned();
    let mut lines = head.split("\r\n");
    let mut first = lines.next()?.split_whitespace();
    let method = first.next()?.to_string();
    let target = first.next()?.to_string();
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(n, v)| (n.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    let len: usize = headers
        .iter()
        .find(|(n, _)| n == "content-length")
        .map_or(Some(0), |(_, v)| v.parse().ok())?;
    if len > 1024 {
        return None;
    }
    let mut body = buf[head_end + 4..].to_vec();
    while body.len() < len {
        let n = read(conn, &mut chunk)?;
        if n == 0 {
            break;
        }
        body.extend_from_slice(&chunk[..n]);
    }
    body.truncate(len);
    Some(Request {
        method,
        target,
        headers,
        body: String::from_utf8_lossy(&body).into_owned(),
    })
}

/// How long a client has to send its whole request, and to take the answer.
pub const REQUEST_DEADLINE: std::time::Duration = std::time::Duration::from_secs(2);

/// Equal strings, compared in time independent of where they differ.
fn same_secret(a: &str, b: &str) -> bool {
    a.len() == b.len() && a.bytes().zip(b.bytes()).fold(0u8, |d, (x, y)| d | (x ^ y)) == 0
}

/// Why a request is refused (403), if it is: a Host that is not a loopback name (DNS
/// rebinding: a page of another site that resolves its name to 127.0.0.1), an Origin that is
/// not a loopback page on a request that is not a GET (another site's page posting a pace),
/// or no valid token (another local user; any page guessing the port). Any port goes with a
/// loopback name: an ssh tunnel (`-L 9000:127.0.0.1:PORT`) gives its own.
fn refusal(req: &Request, port: u16, token: &str) -> Option<String> {
    let ours = |host: &str| {
        let host = host.to_ascii_lowercase();
        let name = match host.rsplit_once(':') {
            Some((name, p)) if !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()) => name,
            _ => return false,
        };
        ["127.0.0.1", "localhost", "[::1]"].contains(&name)
    };
    match req.header("host") {
        Some(h) if ours(h) => {}
        Some(h) => {
            return Some(format!(
                "Host {h:?} is not this live view's (127.0.0.1:{port} or localhost:{port}, or a loopback tunnel's port)"
            ))
        }
        None => return Some("no Host header".into()),
    }
    if req.method != "GET" {
        if let Some(o) = req.header("origin") {
            if !o.strip_prefix("http://").is_some_and(ours) {
                return Some(format!("Origin {o:?} is not this live view's"));
            }
        }
    }
    if !req.query("token").is_some_and(|t| same_secret(t, token)) {
        return Some(
            "a valid token is needed: open the address with ?token= that shoal printed".into(),
        );
    }
    None
}

/// Serve the page from `bound` until `stop`.
pub fn serve(
    bound: &Bound,
    state: Arc<Mutex<ViewState>>,
    stop: Arc<AtomicBool>,
) -> std::io::Result<std::thread::JoinHandle<()>> {
    let listener = bound.listener.try_clone()?;
    let (port, token) = (bound.port, bound.token.clone());
    listener.set_nonblocking(true)?;
    let handle = std::thread::spawn(move || {
        while !stop.load(Ordering::Relaxed) {
            match listener.accept() {
                Ok((mut conn, _)) => {
                    let _ = conn.set_nonblocking(false);
                    let _ = conn.set_write_timeout(Some(REQUEST_DEADLINE));
                    let (status, ctype, body) = match read_request(&mut conn) {
                        None => ("400 Bad Request", "text/plain", "bad request\n".to_string()),
                        Some(req) => match refusal(&req, port, &token) {
                            Some(why) => ("403 Forbidden", "text/plain", format!("{why}\n")),
                            None => respond(&state, &token, &req.method, &req.target, &req.body),
                        },
                    };
                    let _ = write!(conn, "HTTP/1.1 {status}\r\nContent-Type: {ctype}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nX-Content-Type-Options: nosniff\r\nX-Frame-Options: DENY\r\nReferrer-Policy: no-referrer\r\nConnection: close\r\n\r\n{body}", body.len());
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                    std::thread::sleep(std::time::Duration::from_millis(10))
                }
                Err(_) => std::thread::sleep(std::time::Duration::from_millis(10)),
            }
        }
    });
    Ok(handle)
}

const PAGE: &str = r##"<!doctype html>
<html><head><meta charset="utf-8"><title>Shoal live</title>
<style>body{font-family:sans-serif;margin:10px;font-size:14px}#c{border:1px solid #999;background:#fbfdff}
.light{display:inline-block;width:11px;height:11px;border-radius:6px;margin:0 2px 0 8px;vertical-align:middle}
.green{background:#009E73}.amber{background:#E69F00}.red{background:#D55E00}.grey{background:#bbb}
table{border-collapse:collapse;margin:6px 0}td,th{padding:2px 8px;text-align:right}th{border-bottom:1px solid #999}
td.l{text-align:left}.sw{display:inline-block;width:14px;height:4px;vertical-align:middle;margin-right:4px}#legend{color:#444}</style></head>
<body><h3>Shoal live view <span id="time"></span></h3>
<div>pace <button onclick="speed(1)">1x</button><button onclick="speed(5)">5x</button><button onclick="speed(20)">20x</button><button onclick="speed(100)">100x</button>
<button id="pause" onclick="togglePause()">pause view</button> <span id="paused"></span></div>
<div id="legend"></div>
<table id="nodes"></table>
<div id="counters"></div>
<canvas id="c" width="900" height="540"></canvas>
<script>
"use strict";
const colors = /*PALETTE*/null;
const TOKEN = /*TOKEN*/"", T = "?token=" + encodeURIComponent(TOKEN);
const cv = document.getElementById("c"), g = cv.getContext("2d");
let trails = null, rings = [], lastB = {}, box = null, S = null, paused = false;
function speed(f) { fetch("/speed" + T, { method: "POST", body: "f=" + f }); }
function togglePause() {
  paused = !paused;
  document.getElementById("pause").textContent = paused ? "resume view" : "pause view";
  document.getElementById("paused").textContent = paused ? "view paused (the fleet runs on; trails keep growing)" : "";
  document.body.dataset.paused = paused;
}
/*CANVAS*/
function fit(x, y) {
  if (x === null) return;
  if (!box) box = [x, x, y, y];
  box = [Math.min(box[0], x), Math.max(box[1], x), Math.min(box[2], y), Math.max(box[3], y)];
}
const fmt = (v, d) => v === null || v === undefined ? "-" : v.toFixed(d);
function draw() {
  if (!S || !box) return;
  const pad = 0.1 * Math.max(box[1] - box[0], box[3] - box[2], 10);
  const M = 40;  // margin for the axes, px
  const x0 = box[0] - pad, x1 = box[1] + pad, y0 = box[2] - pad, y1 = box[3] + pad;
  const sc = Math.min((cv.width - M) / (x1 - x0), (cv.height - M) / (y1 - y0));
  const X = x => M + (x - x0) * sc, Y = y => cv.height - M - (y - y0) * sc;
  g.clearRect(0, 0, cv.width, cv.height);
  // Axes: grid and ticks in metres (equal scale on both).
  const step = niceStep(Math.max((cv.width - M) / sc, (cv.height - M) / sc));
  const ticks = metreAxes(g, cv, M, X, Y, x0, y0, sc, step);
  document.body.dataset.axisTicks = ticks; document.body.dataset.scaleBarM = step;
  S.paths.forEach((pa, k) => {
    const n = pa.anchor === null ? null : S.nodes[pa.anchor];
    if (n && n.x === null) return;
    const h = pa.h0 + pa.w * (S.t_s || 0), c = Math.cos(h), s = Math.sin(h);
    const pts = n ? pa.pts.map(p => [n.x + c * p[0] - s * p[1], n.y + s * p[0] + c * p[1]]) : pa.pts;
    // For tests: the first carried path's first point and its anchor.
    if (n) document.body.dataset.carried = [pts[0][0], pts[0][1], n.x, n.y].map(v => v.toFixed(3)).join(",");
    g.setLineDash([4, 3]); g.strokeStyle = colors[(pa.vehicle === undefined ? k : pa.vehicle) % colors.length]; g.globalAlpha = 0.5;
    g.beginPath(); pts.forEach((p, k) => k ? g.lineTo(X(p[0]), Y(p[1])) : g.moveTo(X(p[0]), Y(p[1]))); g.stroke();
    g.globalAlpha = 1;
  });
  g.setLineDash([]);
  const now = performance.now();
  rings = rings.filter(r => now - r.t0 < 3000);
  for (const r of rings) {
    const age = (now - r.t0) / 1000;
    g.strokeStyle = r.c; g.globalAlpha = 1 - age / 3;
    g.beginPath(); g.arc(X(r.x), Y(r.y), age * 15 * sc, 0, 2 * Math.PI); g.stroke();
  }
  g.globalAlpha = 1;
  S.nodes.forEach((n, i) => {
    const c = colors[i % colors.length], tr = (trails && trails[i]) || [];
    g.strokeStyle = c; g.lineWidth = 1.5; g.beginPath();
    tr.forEach((p, k) => k ? g.lineTo(X(p[0]), Y(p[1])) : g.moveTo(X(p[0]), Y(p[1]))); g.stroke(); g.lineWidth = 1;
    if (n.x === null) return;
    g.save(); g.translate(X(n.x), Y(n.y)); g.rotate(-(n.heading || 0)); g.fillStyle = c; g.beginPath();
    if (n.kind === "target") g.arc(0, 0, 6, 0, 2 * Math.PI); else { g.moveTo(10, 0); g.lineTo(-6, 5); g.lineTo(-6, -5); g.closePath(); }
    g.fill(); g.restore(); g.fillStyle = "#222"; g.font = "12px sans-serif"; g.fillText(n.name, X(n.x) + 8, Y(n.y) - 8 - 12 * (i % 2));
  });
  document.body.dataset.trailPoints = trails ? trails.map(t => t.length).join(",") : "";
}
function table() {
  const rows = S.nodes.map((n, i) => {
    const links = n.links.map(l => `<span class="light ${l.light}" title="news from ${l.from}: ${l.age_s === null ? "never heard" : l.age_s.toFixed(1) + " s old"}" data-link="${n.name}-from-${l.from}" data-light="${l.light}"></span>${l.from} ${l.age_s === null ? "never" : l.age_s.toFixed(0) + " s"}`).join(" ");
    return `<tr><td class="l"><span class="sw" style="background:${colors[i % colors.length]}"></span>${n.name}</td><td class="l">${n.kind}</td>` +
      `<td class="l"><span class="light ${n.light}" data-node="${n.name}" data-light="${n.light}"></span></td>` +
      `<td>${fmt(n.speed, 2)}</td><td>${n.broadcasts === null ? "-" : n.broadcasts}</td><td>${fmt(n.zeta, 3)}</td><td class="l">${links || "-"}</td></tr>`;
  }).join("");
  document.getElementById("nodes").innerHTML = "<tr><th>node</th><th>kind</th><th>process</th><th>speed (m/s)</th><th>broadcasts</th><th>zeta (4.20)</th><th>links: news age from each sender it should hear</th></tr>" + rows;
  const drops = Object.entries(S.drops).map(([k, v]) => k + " " + v).join(", ") || "none";
  document.getElementById("counters").textContent = "receptions delivered " + (S.delivered === null ? "-" : S.delivered) + "; dropped: " + drops;
  document.getElementById("legend").innerHTML = `lights: <span class="light green"></span>news at most ${S.amber_s} s old <span class="light amber"></span>older than ${S.amber_s} s ` +
    `<span class="light red"></span>older than ${S.red_s} s or never heard <span class="light grey"></span>no sample yet; ` +
    `a node's own light is red once its process died, amber while it hears nobody`;
}
async function poll() {
  try {
    if (trails === null) trails = await (await fetch("/trails" + T)).json();
    const r = await fetch("/state" + T); S = await r.json();
    S.nodes.forEach((n, i) => {
      if (n.x === null) return;
      fit(n.x, n.y);
      const tr = trails[i] = trails[i] || [], last = tr[tr.length - 1];
      if (!last || Math.hypot(last[0] - n.x, last[1] - n.y) > 0.2) tr.push([n.x, n.y]);
      if (lastB[n.name] !== undefined && n.broadcasts > lastB[n.name]) rings.push({ x: n.x, y: n.y, t0: performance.now(), c: colors[i % colors.length] });
      lastB[n.name] = n.broadcasts;
    });
    trails.forEach(t => t.forEach(p => fit(p[0], p[1])));
    document.getElementById("time").textContent = "t = " + (S.t_s === null ? "-" : S.t_s.toFixed(1)) + " s, pace " + (S.realtime_factor === null ? "-" : S.realtime_factor.toFixed(1)) + "x real time" + (S.finished ? " (finished)" : "");
    if (!paused) {
      table();
      document.body.dataset.positions = S.nodes.map(n => n.x === null ? "-" : n.x.toFixed(3) + "," + n.y.toFixed(3)).join(";");
      document.body.dataset.t = S.t_s;
    }
  } catch (e) { document.body.dataset.error = String(e); }
  if (!paused) draw();
  setTimeout(poll, 250);
}
poll();
</script></body></html>
"##;
