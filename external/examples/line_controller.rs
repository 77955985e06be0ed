//! A Rust external controller (docs/protocol.md): Shoal simulates the body; this process
//! steers it along the line y = Y (m, the first argument; default: the start's y) towards +x
//! with LOS guidance (3.15c), at the scenario's speed, and broadcasts its navigation state
//! once per second with promises (quiet until the next broadcast, whatever it hears; no
//! packet under 41 bytes), so Shoal can grant long windows.
//!
//! Run by Shoal: `external = { kind = "controller", command = ["target/release/examples/line_controller", "10"] }`.

use shoal_external::{Command, ExternalNode, Message, NodeKind, Reply, Report, Tick, Welcome};

struct LineController {
    line_y_m: Option<f64>,
    speed_mps: f64,
    lookahead_m: f64,
    period_ticks: u64,
    phase_ticks: u64,
}

impl LineController {
    fn next_broadcast(&self, from: u64) -> u64 {
        if from <= self.phase_ticks {
            return self.phase_ticks;
        }
        let k = (from - self.phase_ticks).div_ceil(self.period_ticks);
        self.phase_ticks + k * self.period_ticks
    }
}

impl ExternalNode for LineController {
    fn kind(&self) -> NodeKind {
        NodeKind::Controller
    }
    fn welcome(&mut self, w: &Welcome) {
        self.line_y_m.get_or_insert(w.position_m[1]);
        self.speed_mps = w.speed_mps;
        self.period_ticks = (1.0 / w.tick_s).round().max(1.0) as u64;
        self.phase_ticks = (w.index as u64 * 3) % self.period_ticks;
    }
    fn step(&mut self, t: &Tick) -> Reply {
        let m = &t.measurement;
        let y_line = self.line_y_m.unwrap_or(0.0);
        let error_m = m.position_m[1] - y_line;
        // LOS (3.15c): aim at a point lookahead_m ahead on the line.
        let heading = (-error_m).atan2(self.lookahead_m);
        let mut r = Reply::new(
            t.tick,
            Command::HeadingSpeed {
                heading_rad: heading,
                speed_mps: self.speed_mps,
            },
        );
        r.report = Report {
            cross_track_error_m: error_m,
            along_track_m: m.position_m[0],
            ..Report::default()
        };
        if t.tick == self.next_broadcast(t.tick) {
            r.messages.push(Message::State {
                stamp_s: t.t_s,
                x_m: m.position_m[0],
                y_m: m.position_m[1],
                heading_rad: m.heading_rad,
                speed_mps: m.surge_mps,
            });
        }
        r.quiet_until = self.next_broadcast(t.tick + 1);
        r.quiet_despite_receptions = true;
        r.min_packet_bytes = 41;
        r
    }
}

fn main() {
    let line_y_m = std::env::args().nth(1).map(|a| {
        a.parse::<f64>().unwrap_or_else(|_| {
            eprintln!("line_controller: {a:?} is not a line offset in m");
            std::process::exit(2)
        })
    });
    let mut node = LineController {
        line_y_m,
        speed_mps: 0.5,
        lookahead_m: 8.0,
        period_ticks: 10,
        phase_ticks: 0,
    };
    if let Err(e) = shoal_external::serve(&mut node) {
        eprintln!("line_controller: {e}");
        std::process::exit(1);
    }
}
