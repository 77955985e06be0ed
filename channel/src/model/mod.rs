//! The acoustic link model: pure, deterministic, no IPC, no clock, no I/O.
//!
//! Time advances in windows of whole ticks. After a window the model *ingests* what every node
//! did in it (the packets handed to its modem at each tick and its true positions), and before
//! the next window it *finalises* the reception attempts due in it. Nothing a node sends in a
//! window can be due inside that same window, as long as the window is no longer than
//! [`ChannelConfig::min_latency_s`] (see [`safe_window_ticks`]).
//!
//! Parts, in the spirit of ns-3's UAN module (PropModel, NoiseModel, Phy, Mac):
//! * `propagation`: delay from the distance to the receiver where it is when the sound
//!   arrives ([`LinkModel::arrival_time`]), range;
//! * `phy`: half-duplex, collisions of overlapping arrivals, SINR and bit errors (airtime,
//!   levels and noise come from the configuration and [`crate::acoustics`]);
//! * `losses` (independent and Gilbert–Elliott) and `outages`;
//! * `queue`: one modem per node with a bounded FIFO queue (or `queue_policy = "newest"`);
//! * [`mac`]: when a packet goes on the air (ALOHA, TDMA, CSMA), behind the [`mac::Mac`] trait;
//! * [`stats`]: drop reasons, counters and records.
//!
//! [`LinkModel`] only orchestrates: handing a packet runs the queue, the MAC, then propagation
//! and the loss draws of every linked receiver; finalising judges each due attempt and counts it.
//!
//! Where a decision needs the future (a receiver's position after the last report, a
//! transmission that begins later in the window of the delivery), the model uses what it knows
//! at the synchronisation point: positions are extrapolated at the last reported velocity, and
//! interference is judged against the transmissions handed before the window of the delivery.
//! With a window of one tick this is exact; see ARCHITECTURE.md.

mod interface;
mod losses;
pub mod mac;
mod outages;
mod phy;
mod propagation;
mod queue;
pub mod stats;

pub use interface::{
    latency_ticks, safe_window_ticks, tick_at_or_after, Delivery, NodeSpec, TickReport,
};
pub use losses::CHANNEL_RNG_STREAM;
pub use mac::MAC_RNG_STREAM;
pub use stats::{ChannelStats, Counters, DropCounts, DropReason, PacketRecord};

use crate::config::{ChannelConfig, QueuePolicy};
use losses::Losses;
use mac::{Mac, MacContext, MacDecision, Sensing};
use outages::Outages;
use phy::{Arrival, Attempt, Reception};
use propagation::Propagation;
use queue::Modem;
use shoal_base::codec::MAX_PACKET_BYTES;
use std::collections::VecDeque;
use std::rc::Rc;

/// The link model of the whole fleet.
pub struct LinkModel {
    cfg: ChannelConfig,
    tick_s: f64,
    n: usize,
    adj: Vec<Vec<bool>>,
    outages: Outages,
    /// The channel's random stream and the links' Gilbert–Elliott states.
    losses: Losses,
    prop: Propagation,
    /// Per node: own transmissions (queue, half-duplex, carrier sense).
    modems: Vec<Modem>,
    /// Per receiver: physical arrivals of in-range transmissions, for interference.
    arrivals: Vec<VecDeque<Arrival>>,
    pending: Vec<Attempt>,
    next_seq: Vec<u32>,
    dead: Vec<bool>,
    records: Vec<PacketRecord>,
    stats: ChannelStats,
    noise_db: f64,
    /// Owns its state and its own random stream, so the MAC does not shift the loss pattern.
    mac: Box<dyn Mac>,
}

impl LinkModel {
    /// `seed` is the scenario's; the channel and the MAC draw from their own streams of it.
    pub fn new(cfg: &ChannelConfig, nodes: &[NodeSpec], tick_s: f64, seed: u64) -> Self {
        let n = nodes.len();
        let names: Vec<String> = nodes.iter().map(|s| s.name.clone()).collect();
        Self {
            adj: cfg.adjacency(&names),
            cfg: cfg.clone(),
            tick_s,
            n,
            outages: Outages::from_config(cfg, &names),
            losses: Losses::new(seed, n),
            prop: Propagation::new(nodes, cfg.sound_speed(), cfg.max_range_m, tick_s),
            modems: vec![Modem::default(); n],
            arrivals: vec![VecDeque::new(); n],
            pending: Vec::new(),
            next_seq: vec![0; n],
            dead: vec![false; n],
            records: Vec::new(),
            stats: ChannelStats::new(n),
            noise_db: cfg.band_noise_db(),
            mac: mac::from_config(cfg, &names, seed),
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

    /// Time the first sound of a transmission from `src_pos` at `t_start` reaches node `dst`,
    /// and the distance then: the receiver is caught where it is when the sound meets it.
    pub fn arrival_time(&self, dst: usize, src_pos: [f64; 2], t_start: f64) -> (f64, f64) {
        self.prop.arrival_time(dst, src_pos, t_start)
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
        assert_eq!(reports.len(), self.n);
        for k in 0..ticks as usize {
            let t = (window_start + k as u64) as f64 * self.tick_s;
            for (i, up) in reports.iter().enumerate() {
                if let Some(tr) = up.and_then(|u| u.get(k)) {
                    for p in &tr.packets {
                        self.hand_to_modem(i, t, p);
                    }
                }
            }
            // Record the positions at the end of tick k, after the packets handed at its start.
            for (i, up) in reports.iter().enumerate() {
                self.prop.record(i, up.and_then(|u| u.get(k)));
            }
        }
    }

    /// A packet handed to `src`'s modem at `t`: size check, queue, MAC, then on the air.
    fn hand_to_modem(&mut self, src: usize, t: f64, bytes: &[u8]) {
        let seq = self.next_seq[src];
        self.next_seq[src] += 1;
        self.stats.as_sender[src].handed += 1;
        let len = bytes.len();
        if len > self.cfg.max_payload_bytes as usize {
            self.drop_at_sender(src, seq, t, len, DropReason::TooLong);
            return;
        }
        if self.cfg.queue_policy == QueuePolicy::Newest {
            self.supersede_waiting(src, t);
        }
        if self.modems[src].is_full(t, self.cfg.queue_capacity as usize) {
            self.drop_at_sender(src, seq, t, len, DropReason::QueueFull);
            return;
        }
        let airtime = self.cfg.airtime_s(len);
        let ctx = MacContext {
            src,
            t_handed: t,
            free: self.modems[src].free_at(t),
            airtime,
            sensing: Sensing::new(&self.arrivals[src], &self.modems[src]),
        };
        match self.mac.decide(&ctx) {
            MacDecision::Start(start) => self.transmit(src, seq, t, start, airtime, bytes),
            MacDecision::Drop(reason) => self.drop_at_sender(src, seq, t, len, reason),
        }
    }

    /// Put a packet on the air at `start`: its sound reaches every node (interference), and
    /// every linked node gets a reception attempt with its chances drawn now.
    fn transmit(&mut self, src: usize, seq: u32, t: f64, start: f64, airtime: f64, bytes: &[u8]) {
        let len = bytes.len();
        let end = start + airtime;
        self.modems[src].push(start, end);
        self.stats.as_sender[src].transmitted += 1;
        let malformed = len == 0 || len > MAX_PACKET_BYTES;
        if malformed {
            self.stats.malformed_transmissions += 1;
        }
        let src_pos = self.prop.position_at(src, start);
        let payload: Rc<[u8]> = bytes.into();
        for dst in 0..self.n {
            if dst == src {
                continue;
            }
            let (arrive, distance) = self.prop.arrival_time(dst, src_pos, start);
            let in_range = self.prop.in_range(distance);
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
            let d = self.losses.draw(&self.cfg, src, dst);
            let t_rx = arrive + airtime + self.cfg.extra_delay_s + self.cfg.processing_s + d.jitter;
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
                lost: d.lost,
                burst_lost: d.burst_lost,
                malformed,
                level_db,
                u_bit: d.u_bit,
                bytes: payload.clone(),
            });
        }
    }

    /// Drop every packet of `src` still waiting (not started) at `t`: a newer one replaces them.
    fn supersede_waiting(&mut self, src: usize, t: f64) {
        while let Some(start) = self.modems[src].pop_waiting(t) {
            self.stats.as_sender[src].transmitted -= 1;
            self.stats.as_sender[src]
                .sender_drops
                .add(DropReason::Superseded);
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
        self.stats.as_sender[src].sender_drops.add(reason);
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

    /// What the reception judgement reads of the model.
    fn reception(&self) -> Reception<'_> {
        Reception {
            cfg: &self.cfg,
            noise_db: self.noise_db,
            dead: &self.dead,
            outages: &self.outages,
            modems: &self.modems,
            arrivals: &self.arrivals,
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
            let reason = self.reception().judge(&a);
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
        for m in &mut self.modems {
            m.prune(horizon);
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
