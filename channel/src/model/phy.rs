//! Reception (ns-3's Phy with its SINR error model): the judgement of one reception attempt at
//! its receiver: a dead node, outages, range, half-duplex, then collisions and bit errors
//! against the noise of the band and the interference of overlapping arrivals, then losses.

use super::outages::Outages;
use super::queue::Modem;
use super::stats::DropReason;
use crate::config::{ChannelConfig, Modulation};
use std::collections::VecDeque;
use std::rc::Rc;

/// A physical arrival of sound at a receiver (for interference), seconds.
#[derive(Debug, Clone, Copy)]
pub(super) struct Arrival {
    pub(super) start: f64,
    pub(super) end: f64,
    /// Received level, dB re µPa (interference in the SINR).
    pub(super) level_db: f64,
    /// Sender: one modem's packets are sequential and never interfere with each other.
    pub(super) src: u32,
    /// Start of the transmission at the sender, s (identifies it with `src`).
    pub(super) t_tx: f64,
}

/// A reception attempt on a link, its chances drawn at transmission, judged when due.
#[derive(Debug, Clone)]
pub(super) struct Attempt {
    pub(super) src: u32,
    pub(super) dst: u32,
    pub(super) seq: u32,
    pub(super) t_handed: f64,
    pub(super) t_tx: f64,
    pub(super) arrival_start: f64,
    /// End of the sound as judged: the arrival's end, but never after the start of the delivery
    /// tick (they differ only when `t_rx` rounds down onto a whole tick), so that a reception
    /// due at tick d can always be judged at d (see [`super::LinkModel::first_blocked_delivery`]).
    pub(super) heard_end: f64,
    pub(super) t_rx: f64,
    pub(super) delivery_tick: u64,
    pub(super) in_range: bool,
    pub(super) lost: bool,
    pub(super) burst_lost: bool,
    pub(super) malformed: bool,
    pub(super) level_db: f64,
    pub(super) u_bit: f64,
    pub(super) bytes: Rc<[u8]>,
}

/// What the judgement of an attempt reads of the model.
pub(super) struct Reception<'a> {
    pub(super) cfg: &'a ChannelConfig,
    /// Noise in the band, dB re µPa.
    pub(super) noise_db: f64,
    pub(super) dead: &'a [bool],
    pub(super) outages: &'a Outages,
    pub(super) modems: &'a [Modem],
    /// Per receiver: physical arrivals of in-range transmissions.
    pub(super) arrivals: &'a [VecDeque<Arrival>],
}

impl Reception<'_> {
    /// The attempt's fate: None when delivered, else the first reason in the order below.
    pub(super) fn judge(&self, a: &Attempt) -> Option<DropReason> {
        let dst = a.dst as usize;
        // Exact overlap with the sound [arrival_start, heard_end): strict, so intervals that
        // merely touch do not overlap. One sender's own packets never interfere (by `src`).
        let overlaps = |s: f64, e: f64| s < a.heard_end && e > a.arrival_start;
        if self.dead[dst] {
            Some(DropReason::NodeDead)
        } else if self
            .outages
            .cuts(a.src, a.dst, a.arrival_start, a.heard_end)
        {
            Some(DropReason::Outage)
        } else if !a.in_range {
            Some(DropReason::Range)
        } else if self.modems[dst]
            .transmissions()
            .any(|(s, e)| overlaps(s, e))
        {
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
        if self.cfg.modulation == Modulation::None {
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
}
