//! The acoustic link model: pure, deterministic, no IPC, no clock, no I/O.
//!
//! Time advances in windows of whole ticks. After a window the model *ingests* what every node
//! did in it (the packets handed to its modem at each tick and its true positions), and before
//! the next window it *finalises* the reception attempts due in it. Nothing a node sends in a
//! window can be due inside that same window, as long as the window is no longer than
//! [`ChannelConfig::min_latency_s`] (see [`safe_window_ticks`]).
//!
//! Layers, in the spirit of ns-3's UAN module:
//! * propagation: delay from the distance to the receiver where it is when the sound arrives
//!   ([`LinkModel::arrival_time`]), range;
//! * PHY: airtime, half-duplex, collisions of overlapping arrivals, loss (independent and
//!   Gilbert–Elliott), outages, malformed payloads;
//! * MAC: one modem per node with a bounded FIFO queue (ALOHA: transmit when the modem is free).
//!
//! Where a decision needs the future (a receiver's position after the last report, a
//! transmission that begins later in the window of the delivery), the model uses what it knows
//! at the synchronisation point: positions are extrapolated at the last reported velocity, and
//! interference is judged against the transmissions handed before the window of the delivery.
//! With a window of one tick this is exact; see ARCHITECTURE.md.

use crate::config::ChannelConfig;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use shoal_base::codec::MAX_PACKET_BYTES;
use std::collections::VecDeque;

/// Why a packet or a reception attempt did not make it. The list is open for later issues.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DropReason {
    /// Sender: the modem's queue was full.
    QueueFull,
    /// Receiver: independent random loss.
    Loss,
    /// Receiver: the link's Gilbert–Elliott state lost it.
    Burst,
    /// Receiver: another arrival overlapped it.
    Collision,
    /// Receiver: it was transmitting itself while the packet arrived.
    HalfDuplex,
    /// Receiver: farther than `max_range_m` when the sound arrived.
    Range,
    /// Receiver: a scheduled node or link outage.
    Outage,
    /// Receiver: the frame is malformed (empty, or longer than the 1024 bytes of a packet).
    /// What is inside a well-framed packet is the receiving node's to judge.
    DecodeError,
    /// Receiver: the receiving node's process had died.
    NodeDead,
    /// Receiver: still in the water when the mission ended.
    InFlight,
    /// Sender: longer than the modem's `max_payload_bytes` (or than a TDMA slot).
    TooLong,
    /// Receiver: bit errors at the received SNR (`modulation` not "none").
    BitError,
    /// Sender: CSMA found the channel busy through every back-off.
    BackoffExhausted,
    /// Sender: replaced in the queue by a newer packet (`queue_policy = "newest"`).
    Superseded,
}

impl DropReason {
    pub const ALL: [DropReason; 14] = [
        DropReason::Superseded,
        DropReason::TooLong,
        DropReason::BitError,
        DropReason::BackoffExhausted,
        DropReason::QueueFull,
        DropReason::Loss,
        DropReason::Burst,
        DropReason::Collision,
        DropReason::HalfDuplex,
        DropReason::Range,
        DropReason::Outage,
        DropReason::DecodeError,
        DropReason::NodeDead,
        DropReason::InFlight,
    ];
    pub fn as_str(self) -> &'static str {
        match self {
            DropReason::QueueFull => "queue_full",
            DropReason::Loss => "loss",
            DropReason::Burst => "burst",
            DropReason::Collision => "collision",
            DropReason::HalfDuplex => "half_duplex",
            DropReason::Range => "range",
            DropReason::Outage => "outage",
            DropReason::DecodeError => "decode_error",
            DropReason::NodeDead => "node_dead",
            DropReason::InFlight => "in_flight",
            DropReason::TooLong => "too_long",
            DropReason::BitError => "bit_error",
            DropReason::BackoffExhausted => "backoff_exhausted",
            DropReason::Superseded => "superseded",
        }
    }
}

/// One row of `packets.csv`: a reception attempt, or a packet dropped at its sender (`dst` None).
#[derive(Debug, Clone, PartialEq)]
pub struct PacketRecord {
    pub t_handed: f64,
    /// Start of the transmission, s (None when dropped at the sender).
    pub t_tx: Option<f64>,
    pub src: u32,
    pub dst: Option<u32>,
    pub seq: u32,
    pub bytes: u32,
    /// Delivery time (last bit in, plus extra delay and jitter), s; None when dropped at sender.
    pub t_rx: Option<f64>,
    pub reason: Option<DropReason>,
}

/// What one node did in one tick, as the channel sees it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct TickReport {
    /// Packets handed to the modem at the start of the tick, in order: bytes with a size.
    pub packets: Vec<Vec<u8>>,
    /// True position at the end of the tick, m (ground truth for the channel, never forwarded).
    pub position_m: [f64; 2],
    /// True velocity over ground at the end of the tick, m/s (to extrapolate within a window).
    pub velocity_mps: [f64; 2],
}

/// One packet delivered to a node at a given tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Delivery {
    /// Tick at whose start the node sees the packet (first tick with t >= t_rx).
    pub tick: u64,
    /// Sender's node index.
    pub src: u32,
    /// Sender's packet sequence number (counts every packet the sender handed its modem).
    pub seq: u32,
    /// Start of the transmission, s.
    pub t_tx: f64,
    /// Arrival of the last bit, s.
    pub t_rx: f64,
    /// The packet as the sender handed it.
    pub bytes: Vec<u8>,
}

/// A node as the channel knows it.
#[derive(Debug, Clone)]
pub struct NodeSpec {
    pub name: String,
    pub initial_position_m: [f64; 2],
}

/// The first tick whose time is at or after `t` (tolerant to float rounding of whole ticks).
pub fn tick_at_or_after(t: f64, tick_s: f64) -> u64 {
    let x = t / tick_s;
    let r = x.round();
    if (x - r).abs() < 1e-9 {
        r.max(0.0) as u64
    } else {
        x.ceil().max(0.0) as u64
    }
}

/// Ticks from handing a packet of at least `min_bytes` to its earliest possible delivery:
/// ceil((airtime + extra delay) / tick), at least 1 (distance and jitter only add).
pub fn latency_ticks(cfg: &ChannelConfig, tick_s: f64, min_bytes: usize) -> u64 {
    let ratio = (cfg.airtime_s(min_bytes.max(1)) + cfg.extra_delay_s) / tick_s;
    ((ratio - 1e-9).ceil().max(1.0)) as u64
}

/// The longest window (in ticks) the nodes may run between synchronisations without a packet
/// sent in it becoming due in it: ceil(min_latency / tick), at least 1, at most `cap`.
pub fn safe_window_ticks(cfg: &ChannelConfig, tick_s: f64, cap: u32) -> u32 {
    let ratio = cfg.min_latency_s() / tick_s;
    let w = (ratio - 1e-9).ceil();
    (w.max(1.0) as u32).min(cap.max(1))
}

#[derive(Debug, Clone, Copy)]
struct Sample {
    position: [f64; 2],
    velocity: [f64; 2],
}

/// Ground-truth track of one node, one sample per tick boundary.
#[derive(Debug, Clone)]
struct Track {
    first_tick: u64,
    samples: VecDeque<Sample>,
}

/// Samples kept per node; older ones are never queried (queries are at or after the oldest
/// unfinished transmission).
const TRACK_KEEP: usize = 20_000;

impl Track {
    fn position_at(&self, t: f64, tick_s: f64) -> [f64; 2] {
        let x = t / tick_s - self.first_tick as f64;
        if x <= 0.0 {
            return self.samples[0].position;
        }
        let last = self.samples.len() - 1;
        let i = x.floor() as usize;
        if i >= last {
            // Beyond the last report: extrapolate at the reported velocity.
            let s = self.samples[last];
            let dt = (x - last as f64) * tick_s;
            return [
                s.position[0] + s.velocity[0] * dt,
                s.position[1] + s.velocity[1] * dt,
            ];
        }
        let f = x - i as f64;
        let (a, b) = (self.samples[i].position, self.samples[i + 1].position);
        [a[0] + (b[0] - a[0]) * f, a[1] + (b[1] - a[1]) * f]
    }
    fn push(&mut self, s: Sample) {
        self.samples.push_back(s);
        if self.samples.len() > TRACK_KEEP {
            self.samples.pop_front();
            self.first_tick += 1;
        }
    }
}

/// A physical arrival of sound at a receiver (for interference), seconds.
#[derive(Debug, Clone, Copy)]
struct Arrival {
    start: f64,
    end: f64,
    /// Received level, dB re µPa (interference in the SINR).
    level_db: f64,
    /// Sender: one modem's packets are sequential and never interfere with each other.
    src: u32,
    /// Start of the transmission at the sender, s (identifies it with `src`).
    t_tx: f64,
}

#[derive(Debug, Clone)]
struct Attempt {
    src: u32,
    dst: u32,
    seq: u32,
    t_handed: f64,
    t_tx: f64,
    arrival_start: f64,
    arrival_end: f64,
    t_rx: f64,
    delivery_tick: u64,
    in_range: bool,
    lost: bool,
    burst_lost: bool,
    malformed: bool,
    level_db: f64,
    u_bit: f64,
    bytes: std::rc::Rc<[u8]>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum OutageScope {
    Node(u32),
    Link(u32, u32),
}

/// Counters of one node or one link. `sent = transmitted + dropped at sender`;
/// `attempts = delivered + sum(dropped)`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Counters {
    pub handed: u64,
    pub transmitted: u64,
    pub sender_drops: std::collections::BTreeMap<&'static str, u64>,
    pub attempts: u64,
    pub delivered: u64,
    pub drops: std::collections::BTreeMap<&'static str, u64>,
    pub latency_sum_s: f64,
    pub latency_min_s: f64,
    pub latency_max_s: f64,
}

impl Counters {
    fn count_attempt(&mut self, reason: Option<DropReason>, latency: f64) {
        self.attempts += 1;
        match reason {
            None => {
                if self.delivered == 0 {
                    self.latency_min_s = latency;
                    self.latency_max_s = latency;
                } else {
                    self.latency_min_s = self.latency_min_s.min(latency);
                    self.latency_max_s = self.latency_max_s.max(latency);
                }
                self.delivered += 1;
                self.latency_sum_s += latency;
            }
            Some(r) => *self.drops.entry(r.as_str()).or_default() += 1,
        }
    }
    pub fn dropped(&self) -> u64 {
        self.drops.values().sum()
    }
}

/// Everything the model counted.
#[derive(Debug, Clone, Default)]
pub struct ChannelStats {
    /// Per node: as sender (handed, transmitted, sender drops) and as receiver (attempts...).
    pub as_sender: Vec<Counters>,
    pub as_receiver: Vec<Counters>,
    /// Per directed link, `links[src][dst]`, receiver-side counters.
    pub links: Vec<Vec<Counters>>,
    /// Transmissions whose frame was malformed (empty or over 1024 bytes).
    pub malformed_transmissions: u64,
}

/// The link model of the whole fleet.
pub struct LinkModel {
    cfg: ChannelConfig,
    tick_s: f64,
    n: usize,
    adj: Vec<Vec<bool>>,
    outages: Vec<(OutageScope, f64, f64)>,
    rng: ChaCha8Rng,
    tracks: Vec<Track>,
    /// Per node: own transmissions [start, end), oldest first (half-duplex, queue).
    own_tx: Vec<VecDeque<(f64, f64)>>,
    /// Per receiver: physical arrivals of in-range transmissions, for interference.
    arrivals: Vec<VecDeque<Arrival>>,
    pending: Vec<Attempt>,
    ge_bad: Vec<bool>,
    next_seq: Vec<u32>,
    dead: Vec<bool>,
    records: Vec<PacketRecord>,
    stats: ChannelStats,
    sound_speed_mps: f64,
    noise_db: f64,
    /// MAC back-offs draw from their own stream, so the MAC does not shift the loss pattern.
    mac_rng: ChaCha8Rng,
    /// TDMA slot index of each node.
    tdma_slot: Vec<usize>,
}

/// Seed stream of the channel's generator (nodes use their own streams).
pub const CHANNEL_RNG_STREAM: u64 = 1;
/// Seed stream of the MAC's back-offs.
pub const MAC_RNG_STREAM: u64 = 2;

impl LinkModel {
    /// `seed` is the scenario's; the channel draws from its own ChaCha8 stream of it.
    pub fn new(cfg: &ChannelConfig, nodes: &[NodeSpec], tick_s: f64, seed: u64) -> Self {
        let n = nodes.len();
        let names: Vec<String> = nodes.iter().map(|s| s.name.clone()).collect();
        let idx = |s: &String| names.iter().position(|m| m == s).map(|i| i as u32);
        let outages = cfg
            .outages
            .iter()
            .filter_map(|o| {
                let scope = match (&o.node, &o.link) {
                    (Some(a), _) => OutageScope::Node(idx(a)?),
                    (None, Some([a, b])) => OutageScope::Link(idx(a)?, idx(b)?),
                    _ => return None,
                };
                Some((scope, o.from_s, o.to_s))
            })
            .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(CHANNEL_RNG_STREAM);
        let mut mac_rng = ChaCha8Rng::seed_from_u64(seed);
        mac_rng.set_stream(MAC_RNG_STREAM);
        let tdma_slot = (0..n)
            .map(|i| {
                if cfg.tdma_order.is_empty() {
                    i
                } else {
                    cfg.tdma_order
                        .iter()
                        .position(|m| *m == names[i])
                        .unwrap_or(cfg.tdma_order.len() + i)
                }
            })
            .collect();
        let zero = Sample {
            position: [0.0; 2],
            velocity: [0.0; 2],
        };
        Self {
            adj: cfg.adjacency(&names),
            cfg: cfg.clone(),
            tick_s,
            n,
            outages,
            rng,
            tracks: nodes
                .iter()
                .map(|s| Track {
                    first_tick: 0,
                    samples: VecDeque::from([Sample {
                        position: s.initial_position_m,
                        ..zero
                    }]),
                })
                .collect(),
            own_tx: vec![VecDeque::new(); n],
            arrivals: vec![VecDeque::new(); n],
            pending: Vec::new(),
            ge_bad: vec![false; n * n],
            next_seq: vec![0; n],
            dead: vec![false; n],
            records: Vec::new(),
            sound_speed_mps: cfg.sound_speed(),
            noise_db: cfg.band_noise_db(),
            mac_rng,
            tdma_slot,
            stats: ChannelStats {
                as_sender: vec![Counters::default(); n],
                as_receiver: vec![Counters::default(); n],
                links: vec![vec![Counters::default(); n]; n],
                malformed_transmissions: 0,
            },
        }
    }

    pub fn config(&self) -> &ChannelConfig {
        &self.cfg
    }
    pub fn adjacency(&self) -> &[Vec<bool>] {
        &self.adj
    }
    pub fn stats(&self) -> &ChannelStats {
        &self.stats
    }
    /// Rows recorded since the last call, in a deterministic order.
    pub fn drain_records(&mut self) -> Vec<PacketRecord> {
        std::mem::take(&mut self.records)
    }

    /// The node's process died before tick `_tick`: from now on nothing reaches it.
    pub fn mark_dead(&mut self, node: usize) {
        self.dead[node] = true;
    }

    fn in_outage(&self, a: u32, b: u32, t_send: f64, t_arrive: f64) -> bool {
        self.outages.iter().any(|&(scope, from, to)| match scope {
            OutageScope::Node(x) => {
                (x == a && t_send >= from && t_send < to)
                    || (x == b && t_arrive >= from && t_arrive < to)
            }
            OutageScope::Link(x, y) => {
                ((x == a && y == b) || (x == b && y == a)) && t_arrive >= from && t_arrive < to
            }
        })
    }

    /// Time the first sound of a transmission from `src_pos` at `t_start` reaches node `dst`,
    /// with the receiver where it is at that instant: solve t = t_start + |p_dst(t) − src|/c by
    /// fixed-point iteration (a contraction: receivers move far slower than sound).
    pub fn arrival_time(&self, dst: usize, src_pos: [f64; 2], t_start: f64) -> (f64, f64) {
        let c = self.sound_speed_mps;
        let mut t = t_start;
        let mut d = 0.0;
        for _ in 0..4 {
            let p = self.tracks[dst].position_at(t, self.tick_s);
            d = ((p[0] - src_pos[0]).powi(2) + (p[1] - src_pos[1]).powi(2)).sqrt();
            t = t_start + d / c;
        }
        (t, d)
    }

    /// Ingest one window `[window_start, window_start + ticks)`: `reports[i]` is node i's
    /// report of each tick (None for a dead node). Packets are handed in tick order, then node
    /// order, then the node's own order, so the outcome does not depend on process scheduling.
    pub fn ingest_window(
        &mut self,
        window_start: u64,
        ticks: u32,
        reports: &[Option<&[TickReport]>],
    ) {
        let uplinks = reports;
        assert_eq!(uplinks.len(), self.n);
        for k in 0..ticks as usize {
            let t = (window_start + k as u64) as f64 * self.tick_s;
            for (i, up) in uplinks.iter().enumerate() {
                if let Some(tr) = up.and_then(|u| u.get(k)) {
                    for p in &tr.packets {
                        self.hand_to_modem(i, t, p);
                    }
                }
            }
            // Record the positions at the end of tick k, after the packets handed at its start.
            for (i, up) in uplinks.iter().enumerate() {
                let track = &mut self.tracks[i];
                let s = match up.and_then(|u| u.get(k)) {
                    Some(tr) => Sample {
                        position: tr.position_m,
                        velocity: tr.velocity_mps,
                    },
                    // A dead node stays where it was last seen.
                    None => Sample {
                        velocity: [0.0; 2],
                        ..*track.samples.back().expect("a track is never empty")
                    },
                };
                track.push(s);
            }
        }
    }

    fn hand_to_modem(&mut self, src: usize, t: f64, bytes: &[u8]) {
        let seq = self.next_seq[src];
        self.next_seq[src] += 1;
        self.stats.as_sender[src].handed += 1;
        let len = bytes.len();
        if len > self.cfg.max_payload_bytes as usize {
            self.drop_at_sender(src, seq, t, len, DropReason::TooLong);
            return;
        }
        if self.cfg.queue_policy == crate::config::QueuePolicy::Newest {
            self.supersede_waiting(src, t);
        }
        // FIFO modem: packets waiting = own transmissions not yet started at t.
        let own = &self.own_tx[src];
        let waiting = own.iter().rev().take_while(|&&(s, _)| s > t).count();
        if waiting >= self.cfg.queue_capacity as usize && own.back().is_some_and(|&(_, e)| e > t) {
            self.drop_at_sender(src, seq, t, len, DropReason::QueueFull);
            return;
        }
        let free = own.back().map_or(t, |&(_, e)| e.max(t));
        let airtime = self.cfg.airtime_s(len);
        let start = match self.mac_start(src, free, airtime) {
            Ok(s) => s,
            Err(reason) => {
                self.drop_at_sender(src, seq, t, len, reason);
                return;
            }
        };
        let end = start + airtime;
        self.own_tx[src].push_back((start, end));
        self.stats.as_sender[src].transmitted += 1;
        let malformed = len == 0 || len > MAX_PACKET_BYTES;
        if malformed {
            self.stats.malformed_transmissions += 1;
        }
        let src_pos = self.tracks[src].position_at(start, self.tick_s);
        let payload: std::rc::Rc<[u8]> = bytes.into();
        for dst in 0..self.n {
            if dst == src {
                continue;
            }
            let (arrive, distance) = self.arrival_time(dst, src_pos, start);
            let in_range = distance <= self.cfg.max_range_m;
            let level_db = self.cfg.received_level_db(distance);
            if in_range {
                self.arrivals[dst].push_back(Arrival {
                    start: arrive,
                    end: arrive + airtime,
                    level_db,
                    src: src as u32,
                    t_tx: start,
                });
            }
            if !self.adj[src][dst] {
                continue;
            }
            // Draw the same numbers for every linked attempt, whatever its fate, so that one
            // setting (collisions, range) does not shift another's random pattern.
            let jitter = self.rng.random::<f64>() * self.cfg.jitter_s;
            let lost = self.rng.random::<f64>() < self.cfg.loss;
            let (u_state, u_loss) = (self.rng.random::<f64>(), self.rng.random::<f64>());
            let u_bit = self.rng.random::<f64>();
            let burst_lost = match &self.cfg.burst {
                None => false,
                Some(b) => {
                    let bad = &mut self.ge_bad[src * self.n + dst];
                    *bad = if *bad {
                        u_state >= b.p_bad_to_good
                    } else {
                        u_state < b.p_good_to_bad
                    };
                    u_loss < if *bad { b.loss_bad } else { b.loss_good }
                }
            };
            let t_rx = arrive + airtime + self.cfg.extra_delay_s + self.cfg.processing_s + jitter;
            self.pending.push(Attempt {
                src: src as u32,
                dst: dst as u32,
                seq,
                t_handed: t,
                t_tx: start,
                arrival_start: arrive,
                arrival_end: arrive + airtime,
                t_rx,
                delivery_tick: tick_at_or_after(t_rx, self.tick_s),
                in_range,
                lost,
                burst_lost,
                malformed,
                level_db,
                u_bit,
                bytes: payload.clone(),
            });
        }
    }

    /// Drop every packet of `src` still waiting (not started) at `t`: a newer one replaces them.
    fn supersede_waiting(&mut self, src: usize, t: f64) {
        while let Some(&(start, _)) = self.own_tx[src].back() {
            if start <= t {
                break;
            }
            self.own_tx[src].pop_back();
            self.stats.as_sender[src].transmitted -= 1;
            *self.stats.as_sender[src]
                .sender_drops
                .entry(DropReason::Superseded.as_str())
                .or_default() += 1;
            let s32 = src as u32;
            let mut info = None;
            self.pending.retain(|a| {
                let hit = a.src == s32 && a.t_tx == start;
                if hit {
                    info = Some((a.seq, a.t_handed, a.bytes.len()));
                }
                !hit
            });
            for q in &mut self.arrivals {
                q.retain(|x| !(x.src == s32 && x.t_tx == start));
            }
            if let Some((seq, t_handed, len)) = info {
                self.records.push(PacketRecord {
                    t_handed,
                    t_tx: None,
                    src: s32,
                    dst: None,
                    seq,
                    bytes: len as u32,
                    t_rx: None,
                    reason: Some(DropReason::Superseded),
                });
            }
        }
    }

    fn drop_at_sender(&mut self, src: usize, seq: u32, t: f64, len: usize, reason: DropReason) {
        *self.stats.as_sender[src]
            .sender_drops
            .entry(reason.as_str())
            .or_default() += 1;
        self.records.push(PacketRecord {
            t_handed: t,
            t_tx: None,
            src: src as u32,
            dst: None,
            seq,
            bytes: len as u32,
            t_rx: None,
            reason: Some(reason),
        });
    }

    fn judge(&self, a: &Attempt) -> Option<DropReason> {
        let dst = a.dst as usize;
        // Intervals that merely touch do not overlap: back-to-back packets of one sender can
        // overlap by microseconds at a receiver that moves in between; a modem shrugs that off.
        const TOUCH_S: f64 = 1e-3;
        let overlaps =
            |s: f64, e: f64| s < a.arrival_end - TOUCH_S && e > a.arrival_start + TOUCH_S;
        if self.dead[dst] {
            Some(DropReason::NodeDead)
        } else if self.in_outage(a.src, a.dst, a.t_tx, a.arrival_start) {
            Some(DropReason::Outage)
        } else if !a.in_range {
            Some(DropReason::Range)
        } else if self.own_tx[dst].iter().any(|&(s, e)| overlaps(s, e)) {
            Some(DropReason::HalfDuplex)
        } else if let Some(r) = self.phy_judgement(a, &overlaps) {
            Some(r)
        } else if a.burst_lost {
            Some(DropReason::Burst)
        } else if a.lost {
            Some(DropReason::Loss)
        } else if a.malformed {
            Some(DropReason::DecodeError)
        } else {
            None
        }
    }

    /// Collisions and bit errors. Without a modulation, any overlap destroys (when collisions
    /// are on). With one, the packet fails with probability PER(SINR) (interference from every
    /// overlapping in-range arrival added to the noise); a failure that the SNR alone would not
    /// have caused is a `collision`, otherwise a `bit_error`.
    fn phy_judgement(
        &self,
        a: &Attempt,
        overlaps: &dyn Fn(f64, f64) -> bool,
    ) -> Option<DropReason> {
        let others = || {
            self.arrivals[a.dst as usize]
                .iter()
                .filter(|x| x.src != a.src && overlaps(x.start, x.end))
        };
        if self.cfg.modulation == crate::config::Modulation::None {
            return (self.cfg.collisions && others().next().is_some())
                .then_some(DropReason::Collision);
        }
        let noise = 10f64.powf(self.noise_db / 10.0);
        let interference: f64 = if self.cfg.collisions {
            others().map(|x| 10f64.powf(x.level_db / 10.0)).sum()
        } else {
            0.0
        };
        let snr = a.level_db - self.noise_db;
        let sinr = a.level_db - 10.0 * (noise + interference).log10();
        let len = a.bytes.len();
        if a.u_bit < self.cfg.per(sinr, len) {
            Some(if a.u_bit >= self.cfg.per(snr, len) {
                DropReason::Collision
            } else {
                DropReason::BitError
            })
        } else {
            None
        }
    }

    /// When a packet ready at `free` (the modem is idle from then) may start, by the MAC.
    fn mac_start(&mut self, src: usize, free: f64, airtime: f64) -> Result<f64, DropReason> {
        use crate::config::Mac;
        match self.cfg.mac {
            Mac::Aloha => Ok(free),
            Mac::Tdma => {
                let slot = self.cfg.tdma_slot_s;
                let usable = slot - self.cfg.tdma_guard_s;
                if airtime > usable + 1e-12 {
                    return Err(DropReason::TooLong);
                }
                let slots = self.n.max(self.cfg.tdma_order.len()) as f64;
                let frame = slots * slot;
                let offset = self.tdma_slot[src] as f64 * slot;
                // The first own slot whose usable part still fits the packet from `free` on.
                let k = ((free - offset) / frame).floor().max(0.0);
                for kk in [k, k + 1.0, k + 2.0] {
                    let s0 = kk * frame + offset;
                    let start = free.max(s0);
                    if start + airtime <= s0 + usable + 1e-12 {
                        return Ok(start);
                    }
                }
                Ok((k + 1.0) * frame + offset)
            }
            Mac::Csma => {
                // Carrier sense with what is known when the packet is processed: in-range
                // arrivals at the sender overlapping the candidate start.
                let mut start = free;
                for _ in 0..=self.cfg.csma_max_backoffs {
                    let busy = self.arrivals[src]
                        .iter()
                        .any(|x| x.start <= start && x.end > start);
                    if !busy {
                        return Ok(start);
                    }
                    start += self.mac_rng.random::<f64>() * self.cfg.csma_backoff_s;
                }
                Err(DropReason::BackoffExhausted)
            }
        }
    }

    /// Finalise every attempt due before tick `until_tick` and return the deliveries per node,
    /// sorted by (tick, t_rx, src, seq). Call with the end of the window about to run.
    pub fn finalise_until(&mut self, until_tick: u64) -> Vec<Vec<Delivery>> {
        let mut due: Vec<Attempt> = Vec::new();
        let mut keep = Vec::with_capacity(self.pending.len());
        for a in self.pending.drain(..) {
            if a.delivery_tick < until_tick {
                due.push(a);
            } else {
                keep.push(a);
            }
        }
        self.pending = keep;
        due.sort_by(|x, y| {
            (x.delivery_tick, x.dst)
                .cmp(&(y.delivery_tick, y.dst))
                .then(x.t_rx.total_cmp(&y.t_rx))
                .then((x.src, x.seq).cmp(&(y.src, y.seq)))
        });
        let mut out = vec![Vec::new(); self.n];
        for a in due {
            let reason = self.judge(&a);
            self.account(&a, reason);
            if reason.is_none() {
                out[a.dst as usize].push(Delivery {
                    tick: a.delivery_tick,
                    src: a.src,
                    seq: a.seq,
                    t_tx: a.t_tx,
                    t_rx: a.t_rx,
                    bytes: a.bytes.to_vec(),
                });
            }
        }
        self.prune(until_tick);
        out
    }

    fn account(&mut self, a: &Attempt, reason: Option<DropReason>) {
        let latency = a.t_rx - a.t_tx;
        self.stats.as_receiver[a.dst as usize].count_attempt(reason, latency);
        self.stats.links[a.src as usize][a.dst as usize].count_attempt(reason, latency);
        self.records.push(PacketRecord {
            t_handed: a.t_handed,
            t_tx: Some(a.t_tx),
            src: a.src,
            dst: Some(a.dst),
            seq: a.seq,
            bytes: a.bytes.len() as u32,
            t_rx: Some(a.t_rx),
            reason,
        });
    }

    /// Per node, the earliest delivery tick among the attempts not yet finalised.
    pub fn earliest_pending_delivery(&self) -> Vec<Option<u64>> {
        let mut first = vec![None; self.n];
        for a in &self.pending {
            let f: &mut Option<u64> = &mut first[a.dst as usize];
            *f = Some(f.map_or(a.delivery_tick, |x| x.min(a.delivery_tick)));
        }
        first
    }

    /// Forget intervals that no unfinished attempt can overlap.
    fn prune(&mut self, until_tick: u64) {
        // Unfinished attempts arrive physically no earlier than this.
        let horizon = self.pending.iter().map(|a| a.arrival_start).fold(
            until_tick as f64 * self.tick_s - self.cfg.extra_delay_s - self.cfg.jitter_s,
            f64::min,
        ) - self.cfg.airtime_s(MAX_PACKET_BYTES);
        for q in &mut self.own_tx {
            while q.len() > 1 && q.front().is_some_and(|&(_, e)| e < horizon) {
                q.pop_front();
            }
        }
        for q in &mut self.arrivals {
            while q.front().is_some_and(|x| x.end < horizon) {
                q.pop_front();
            }
        }
    }

    /// The mission ended before tick `end_tick`: everything still in the water is `in_flight`.
    pub fn finish(&mut self, end_tick: u64) {
        // Windows never outrun the latency bound, so nothing pending is due before the end.
        debug_assert!(self.pending.iter().all(|a| a.delivery_tick >= end_tick));
        let mut left: Vec<Attempt> = std::mem::take(&mut self.pending);
        left.sort_by_key(|x| (x.src, x.seq, x.dst));
        for a in left {
            self.account(&a, Some(DropReason::InFlight));
        }
    }
}

#[cfg(test)]
mod tests;
