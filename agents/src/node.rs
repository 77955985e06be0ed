//! The node side of a tick, shared by both execution modes.
//!
//! A [`NodeLogic`] is a pure state machine: at each tick it reads the packets delivered to it,
//! decides what to send, and integrates its physics to the next tick. [`NodeRunner`] drives it
//! through one synchronisation window at a time, turning a [`Downlink`] into an [`Uplink`];
//! the iceoryx2 shell ([`crate::process`]) and the in-process runner only move those frames.

use crate::config::{FaultConfig, FaultKind};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use shoal_channel::wire::{self, Downlink, Message, TickReport, Uplink};
use std::collections::BTreeMap;

/// A packet as the receiving node sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct Received {
    pub src: u32,
    pub seq: u32,
    /// Start of the transmission at the sender, s (the modem's time stamp).
    pub t_tx: f64,
    /// Time of delivery, s.
    pub t_rx: f64,
    pub message: Message,
}

/// Ground truth the node reports to the emulator at the end of each tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    pub position_m: [f64; 2],
    pub velocity_mps: [f64; 2],
}

/// A vehicle or a target: pure, deterministic, driven one tick at a time.
pub trait NodeLogic {
    /// One tick starting at `t_s`: read `inbox`, decide (guidance, control), push encoded
    /// packets for the modem onto `outbox`, append one trace row for the state and commands
    /// at `t_s` to `trace`, then integrate the physics to `t_s + tick_s`.
    fn step(
        &mut self,
        tick: u64,
        t_s: f64,
        inbox: &[Received],
        outbox: &mut Vec<Vec<u8>>,
        trace: &mut String,
    );
    /// True position and velocity now.
    fn truth(&self) -> Truth;
    /// Column names of this node's trace CSV.
    fn trace_header(&self) -> &'static str;
    /// Mission figures for `summary.json`.
    fn mission_summary(&self) -> serde_json::Value;
    /// The earliest tick at or after `next_tick` at which the node may hand a packet to its
    /// modem, provided it receives nothing before then (`u64::MAX`: never). The default makes
    /// no promise. A promise must hold: the emulator relies on it to grant longer windows.
    fn quiet_until(&self, next_tick: u64) -> u64 {
        next_tick
    }
    /// The `ideal` option: the true states the emulator hands over at a window's start
    /// (thesis reproduction only; default: ignored).
    fn oracle(&mut self, _states: &[shoal_channel::wire::OracleState]) {}
    /// The shortest packet the node may ever hand its modem, bytes (default 1: no promise).
    fn min_packet_bytes(&self) -> usize {
        1
    }
}

/// Append one CSV row of numbers (shortest round-trip form, `NaN` for a missing value).
/// Formatting is most of the cost of a tick, so this avoids `write!`'s machinery.
pub fn push_csv_row(out: &mut String, values: &[f64]) {
    let mut buf = ryu::Buffer::new();
    for (i, v) in values.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        if v.is_finite() {
            let s = buf.format_finite(*v);
            // "3.0" → "3": integers print without a fraction, as in `Display`.
            out.push_str(s.strip_suffix(".0").unwrap_or(s));
        } else if !v.is_nan() {
            out.push_str(if *v > 0.0 { "inf" } else { "-inf" });
        }
    }
    out.push('\n');
}

/// Fires at ticks `phase, phase + period, ...` (both in ticks); period 0 never fires.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Periodic {
    pub period_ticks: u64,
    pub phase_ticks: u64,
}

impl Periodic {
    pub fn from_seconds(period_s: f64, phase_s: f64, tick_s: f64) -> Self {
        let period_ticks = (period_s / tick_s).round() as u64;
        let phase_ticks = if period_ticks == 0 {
            0
        } else {
            ((phase_s / tick_s).round() as u64) % period_ticks
        };
        Self {
            period_ticks,
            phase_ticks,
        }
    }
    /// The first tick at or after `tick` at which it fires (`u64::MAX`: never).
    pub fn next_fire(&self, tick: u64) -> u64 {
        if self.period_ticks == 0 {
            return u64::MAX;
        }
        if tick <= self.phase_ticks {
            return self.phase_ticks;
        }
        let k = (tick - self.phase_ticks).div_ceil(self.period_ticks);
        self.phase_ticks + k * self.period_ticks
    }
    pub fn fires(&self, tick: u64) -> bool {
        self.period_ticks > 0
            && tick >= self.phase_ticks
            && (tick - self.phase_ticks).is_multiple_of(self.period_ticks)
    }
}

/// Age of information of one neighbour: how old the newest news from it is, sampled per tick.
#[derive(Debug, Clone, Default)]
struct NewsAge {
    newest_t_tx: Option<f64>,
    sum_s: f64,
    max_s: f64,
    samples: u64,
    received: u64,
}

/// What `summary.json` says of one node.
#[derive(Debug, Clone, Serialize)]
pub struct NodeSummary {
    pub name: String,
    pub kind: &'static str,
    /// Packets the node handed its modem (including faulty ones).
    pub broadcasts: u64,
    /// Times of the broadcasts, s.
    pub broadcast_times_s: Vec<f64>,
    /// Packets delivered to the node that decoded.
    pub received: u64,
    /// Packets delivered to the node that did not decode (should be 0: the channel drops them).
    pub decode_errors: u64,
    /// Per neighbour (by name): packets received and age of information, s.
    pub news: BTreeMap<String, NewsSummary>,
    pub mission: serde_json::Value,
    /// Ticks the node ran.
    pub ticks: u64,
}

#[derive(Debug, Clone, Serialize)]
pub struct NewsSummary {
    pub received: u64,
    /// Mean and max over the ticks after the first reception of how old the newest news was.
    pub age_mean_s: Option<f64>,
    pub age_max_s: Option<f64>,
}

/// Seed stream of node i's generator: 100 + i (the channel uses stream 1).
pub fn node_rng_stream(index: usize) -> u64 {
    100 + index as u64
}

/// Drives one node through synchronisation windows.
pub struct NodeRunner {
    pub index: usize,
    names: Vec<String>,
    kind: &'static str,
    logic: Box<dyn NodeLogic>,
    tick_s: f64,
    faults: Vec<(FaultConfig, Periodic)>,
    rng: ChaCha8Rng,
    news: Vec<NewsAge>,
    broadcast_times: Vec<f64>,
    received: u64,
    decode_errors: u64,
    ticks_run: u64,
    trace: String,
    inbox: Vec<Received>,
}

impl NodeRunner {
    /// `names` are all nodes' names in index order; `faults` are this node's.
    pub fn new(
        index: usize,
        names: Vec<String>,
        kind: &'static str,
        logic: Box<dyn NodeLogic>,
        tick_s: f64,
        seed: u64,
        faults: Vec<FaultConfig>,
    ) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(node_rng_stream(index));
        let mut trace = String::new();
        trace.push_str(logic.trace_header());
        trace.push('\n');
        let faults = faults
            .into_iter()
            .map(|f| {
                let p = Periodic::from_seconds(f.period_s, f.from_s, tick_s);
                (f, p)
            })
            .collect();
        Self {
            index,
            news: vec![NewsAge::default(); names.len()],
            names,
            kind,
            logic,
            tick_s,
            faults,
            rng,
            broadcast_times: Vec::new(),
            received: 0,
            decode_errors: 0,
            ticks_run: 0,
            trace,
            inbox: Vec::new(),
        }
    }

    /// Run the window the downlink grants and report it.
    pub fn run_window(&mut self, down: &Downlink) -> Uplink {
        if !down.oracle.is_empty() {
            self.logic.oracle(&down.oracle);
        }
        let mut ticks = Vec::with_capacity(down.window_len as usize);
        let mut next = 0;
        for k in 0..down.window_len as u64 {
            let tick = down.window_start + k;
            let t = tick as f64 * self.tick_s;
            self.inbox.clear();
            while next < down.deliveries.len() && down.deliveries[next].tick <= tick {
                let d = &down.deliveries[next];
                next += 1;
                match wire::decode::<Message>(&d.bytes) {
                    Ok(message) => {
                        self.received += 1;
                        let n = &mut self.news[d.src as usize];
                        n.received += 1;
                        n.newest_t_tx = Some(n.newest_t_tx.map_or(d.t_tx, |x: f64| x.max(d.t_tx)));
                        self.inbox.push(Received {
                            src: d.src,
                            seq: d.seq,
                            t_tx: d.t_tx,
                            t_rx: d.t_rx,
                            message,
                        });
                    }
                    Err(_) => self.decode_errors += 1,
                }
            }
            for n in &mut self.news {
                if let Some(tx) = n.newest_t_tx {
                    let age = t - tx;
                    n.sum_s += age;
                    n.max_s = n.max_s.max(age);
                    n.samples += 1;
                }
            }
            let mut packets = Vec::new();
            self.logic
                .step(tick, t, &self.inbox, &mut packets, &mut self.trace);
            for (f, p) in &self.faults {
                if f.kind == FaultKind::GarbagePackets
                    && t >= f.from_s
                    && t < f.to_s
                    && p.fires(tick)
                {
                    let len = self.rng.random_range(1..=40);
                    packets.push((0..len).map(|_| self.rng.random::<u8>()).collect());
                }
            }
            self.broadcast_times
                .extend(std::iter::repeat_n(t, packets.len()));
            let truth = self.logic.truth();
            ticks.push(TickReport {
                packets,
                position_m: truth.position_m,
                velocity_mps: truth.velocity_mps,
            });
            self.ticks_run += 1;
        }
        let next = down.window_start + down.window_len as u64;
        let mut quiet_until = self.logic.quiet_until(next);
        let mut min_packet_bytes = self.logic.min_packet_bytes();
        for (f, p) in &self.faults {
            let fire = p.next_fire(next);
            if fire != u64::MAX && (fire as f64 * self.tick_s) < f.to_s {
                quiet_until = quiet_until.min(fire);
                min_packet_bytes = 1;
            }
        }
        Uplink {
            window_start: down.window_start,
            ticks,
            quiet_until,
            min_packet_bytes: min_packet_bytes as u32,
        }
    }

    /// What the viewer shows of this node now: its odometry.
    pub fn odometry(&self, t_s: f64) -> shoal_channel::wire::Odometry {
        let tr = self.logic.truth();
        let news_age_s = self
            .news
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != self.index)
            .filter_map(|(_, n)| n.newest_t_tx.map(|tx| t_s - tx))
            .fold(f64::INFINITY, f64::min);
        shoal_channel::wire::Odometry {
            t_s,
            x_m: tr.position_m[0],
            y_m: tr.position_m[1],
            heading_rad: tr.velocity_mps[1].atan2(tr.velocity_mps[0]),
            speed_mps: tr.velocity_mps[0].hypot(tr.velocity_mps[1]),
            broadcasts: self.broadcast_times.len() as u64,
            news_age_s: if news_age_s.is_finite() {
                news_age_s
            } else {
                -1.0
            },
        }
    }

    /// Trace text produced since the last call (CSV rows), for the shell to write out.
    pub fn take_trace(&mut self) -> String {
        std::mem::take(&mut self.trace)
    }

    pub fn summary(&self) -> NodeSummary {
        let news = self
            .news
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != self.index)
            .map(|(j, n)| {
                let (mean, max) = if n.samples > 0 {
                    (Some(n.sum_s / n.samples as f64), Some(n.max_s))
                } else {
                    (None, None)
                };
                (
                    self.names[j].clone(),
                    NewsSummary {
                        received: n.received,
                        age_mean_s: mean,
                        age_max_s: max,
                    },
                )
            })
            .collect();
        NodeSummary {
            name: self.names[self.index].clone(),
            kind: self.kind,
            broadcasts: self.broadcast_times.len() as u64,
            broadcast_times_s: self.broadcast_times.clone(),
            received: self.received,
            decode_errors: self.decode_errors,
            news,
            mission: self.logic.mission_summary(),
            ticks: self.ticks_run,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_rows_are_short_and_round_trip() {
        let mut s = String::new();
        push_csv_row(&mut s, &[0.0, 3.0, -0.25, 0.1 + 0.2, 1e-7, f64::NAN]);
        assert_eq!(s, "0,3,-0.25,0.30000000000000004,1e-7,\n");
    }

    #[test]
    fn periodic_fires_on_its_phase() {
        let p = Periodic::from_seconds(1.0, 0.3, 0.1);
        let fired: Vec<u64> = (0..25).filter(|k| p.fires(*k)).collect();
        assert_eq!(fired, vec![3, 13, 23]);
        assert!(!(0..100).any(|k| Periodic::from_seconds(0.0, 0.0, 0.1).fires(k)));
        for from in 0..40 {
            let next = p.next_fire(from);
            assert!(
                p.fires(next) && (from..next).all(|k| !p.fires(k)),
                "from {from}: {next}"
            );
        }
        assert_eq!(Periodic::from_seconds(0.0, 0.0, 0.1).next_fire(5), u64::MAX);
    }
}
