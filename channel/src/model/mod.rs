//! The acoustic link model: pure, deterministic, no IPC, no clock, no I/O.
//!
//! Time advances in windows of whole ticks. After a window the model *ingests* what every node
//! did in it (the packets handed to its modem at each tick and its true positions), and before
//! the next window it *finalises* the reception attempts due in it. The emulator bounds a
//! window so that nothing sent in it is due in it ([`safe_window_ticks`] and the nodes'
//! promises) and so that every reception due in it can be judged exactly
//! ([`LinkModel::first_blocked_delivery`]): outcomes never depend on the window.
//!
//! Parts, in the spirit of ns-3's UAN module (PropModel, NoiseModel, Phy, Mac):
//! * `propagation`: delay from the distance to the receiver where it is when the sound
//!   arrives (a fixed point: the receiver is caught where it is when the sound meets it), range;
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
//! Exactness: a reception is judged only once every transmission that could overlap it is
//! known (see [`LinkModel::first_blocked_delivery`], which the emulator's window rule reads),
//! so no outcome depends on the synchronisation window. What remains approximate, for any
//! window: a receiver's position after its last report is extrapolated at its last velocity
//! (arrivals are computed when a packet is handed); CSMA senses the arrivals known when its
//! packet is handed. See README.md, "What the channel guarantees".

mod finalise;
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
pub use stats::{ChannelStats, Counters, DropCounts, DropReason, LinkCounters, PacketRecord};

use crate::config::{ChannelConfig, QueuePolicy};
use finalise::RowKey;
use losses::Losses;
use mac::{Mac, MacContext, MacDecision, Sensing};
use outages::Outages;
use phy::{Arrival, Attempt};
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
    /// Rows with their place in the canonical order: (tick, class, row), see [`RowKey`].
    records: Vec<(RowKey, PacketRecord)>,
    /// The first tick not yet ingested.
    ingested_until: u64,
    /// End of the mission, s: a transmission that would start at or after it never happens.
    end_s: f64,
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
            losses: Losses::new(seed),
            prop: Propagation::new(nodes, cfg.sound_speed(), cfg.max_range_m, tick_s),
            modems: vec![Modem::default(); n],
            arrivals: vec![VecDeque::new(); n],
            pending: Vec::new(),
            next_seq: vec![0; n],
            dead: vec![false; n],
            records: Vec::new(),
            ingested_until: 0,
            end_s: f64::INFINITY,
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
    /// The mission ends at tick `end_tick`: packets whose transmission would start at or after
    /// it are not transmitted (sender drop `in_flight`).
    pub fn set_end_tick(&mut self, end_tick: u64) {
        self.end_s = shoal_base::tick_time_s(end_tick, self.tick_s);
    }

    /// Rows recorded since the last call, in the canonical order, whatever the windows: by
    /// tick, the attempts due at it (by receiver, arrival, sender, seq), then the packets
    /// dropped at their sender when handed at it (in handing order); `in_flight` rows last.
    pub fn drain_records(&mut self) -> Vec<PacketRecord> {
        let mut rows = Vec::new();
        self.drain_records_into(&mut rows);
        rows
    }

    /// [`LinkModel::drain_records`] appended to `out`; both buffers keep their capacity.
    pub fn drain_records_into(&mut self, out: &mut Vec<PacketRecord>) {
        self.records.sort_by_key(|(k, _)| *k);
        out.extend(self.records.drain(..).map(|(_, r)| r));
    }

    /// The node's process died before tick `_tick`: from now on nothing reaches it.
    pub fn mark_dead(&mut self, node: usize) {
        self.dead[node] = true;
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
        assert_eq!(
            window_start, self.ingested_until,
            "windows are ingested in order"
        );
        for k in 0..ticks as usize {
            let tick = window_start + k as u64;
            let t = shoal_base::tick_time_s(tick, self.tick_s);
            // The positions at the end of tick k first: the sound of a packet handed at its
            // start then travels along the true track of the tick (at tick 0 too, where the
            // initial sample alone would take every node for stationary).
            for (i, up) in reports.iter().enumerate() {
                self.prop.record(i, up.and_then(|u| u.get(k)));
            }
            self.ingested_until = tick;
            for (i, up) in reports.iter().enumerate() {
                if let Some(tr) = up.and_then(|u| u.get(k)) {
                    for p in &tr.packets {
                        self.hand_to_modem(i, t, p);
                    }
                }
            }
        }
        self.ingested_until = window_start + ticks as u64;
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
            // Not on the air before the mission ends: it never is.
            MacDecision::Start(start) if start >= self.end_s => {
                self.drop_at_sender(src, seq, t, len, DropReason::InFlight)
            }
            // A node in outage is mute for the whole transmission: not sent, no interference.
            MacDecision::Start(start) if self.outages.mutes(src as u32, start, start + airtime) => {
                self.drop_at_sender(src, seq, t, len, DropReason::Outage)
            }
            MacDecision::Start(start) => self.transmit(src, seq, t, start, airtime, bytes),
            MacDecision::Drop(reason) => self.drop_at_sender(src, seq, t, len, reason),
        }
    }

    /// Put a packet on the air at `start`: its sound reaches every node (interference), and
    /// every linked node gets a reception attempt with its chances drawn now.
    fn transmit(&mut self, src: usize, seq: u32, t: f64, start: f64, airtime: f64, bytes: &[u8]) {
        let len = bytes.len();
        let end = start + airtime;
        self.modems[src].push(
            end,
            queue::Queued {
                start,
                seq,
                t_handed: t,
                bytes: len,
            },
        );
        self.stats.as_sender[src].transmitted += 1;
        // Counted at each receiver as `decode_error`.
        let malformed = len == 0 || len > MAX_PACKET_BYTES;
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
            let delivery_tick = tick_at_or_after(t_rx, self.tick_s);
            self.pending.push(Attempt {
                src: src as u32,
                dst: dst as u32,
                seq,
                t_handed: t,
                t_tx: start,
                arrival_start: arrive,
                heard_end: (arrive + airtime)
                    .min(shoal_base::tick_time_s(delivery_tick, self.tick_s)),
                t_rx,
                delivery_tick,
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
        while let Some(q) = self.modems[src].pop_waiting(t) {
            self.stats.as_sender[src].transmitted -= 1;
            self.stats.as_sender[src]
                .sender_drops
                .add(DropReason::Superseded);
            let s32 = src as u32;
            self.pending
                .retain(|a| !(a.src == s32 && a.t_tx == q.start));
            for arrivals in &mut self.arrivals {
                arrivals.retain(|x| !(x.src == s32 && x.t_tx == q.start));
            }
            // Recorded from the modem's own account of the packet, whether or not any linked
            // node was to hear it; the row stands where the drop was decided (when the newer
            // packet came).
            let key = RowKey::handed(self.ingested_until);
            self.records.push((
                key,
                PacketRecord {
                    t_handed: q.t_handed,
                    t_tx: None,
                    src: s32,
                    dst: None,
                    seq: q.seq,
                    bytes: q.bytes as u32,
                    t_rx: None,
                    reason: Some(DropReason::Superseded),
                },
            ));
        }
    }

    fn drop_at_sender(&mut self, src: usize, seq: u32, t: f64, len: usize, reason: DropReason) {
        self.stats.as_sender[src].sender_drops.add(reason);
        let key = RowKey::handed(self.ingested_until);
        self.records.push((
            key,
            PacketRecord {
                t_handed: t,
                t_tx: None,
                src: src as u32,
                dst: None,
                seq,
                bytes: len as u32,
                t_rx: None,
                reason: Some(reason),
            },
        ));
    }
}

#[cfg(test)]
mod audit_tests;
#[cfg(test)]
mod tests;
