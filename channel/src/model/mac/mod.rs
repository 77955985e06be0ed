//! Medium access control (ns-3's Mac): when a packet at the head of its modem's queue goes on
//! the air, or why it is dropped at its sender.
//!
//! Each MAC is one file: [`aloha`], [`tdma`], [`csma`]. [`from_config`] builds the one a
//! scenario asks for.

pub mod aloha;
pub mod csma;
pub mod tdma;

use super::phy::Arrival;
use super::queue::Modem;
use super::stats::DropReason;
use crate::config::{ChannelConfig, Mac as MacKind};
use std::collections::VecDeque;

/// A medium access protocol, one instance for the whole fleet, consulted once per packet that
/// reaches a modem (in the model's deterministic order: tick, node, the node's own order).
///
/// The MAC owns its state (per-node schedules, counters) and its randomness: a MAC that draws
/// builds its generator from the scenario's seed on [`MAC_RNG_STREAM`], so that it never
/// shifts the channel's loss pattern.
///
/// To add a MAC (say an RTS/CTS handshake): add a variant to [`crate::config::Mac`] (its
/// TOML name, and a struct of its own fields with their checks), write `mac/<name>.rs` with a struct that
/// implements this trait, and build it in [`from_config`]. From [`MacContext`] it learns who
/// sends, when the modem is free, how long the packet is on the air and what the sender can
/// sense ([`Sensing`]: arrivals of sound at the sender and its own transmissions); it answers
/// with a start time at or after `free`, or a [`DropReason`]. A handshake would, for instance,
/// delay the start by the RTS and CTS exchange and back off while it hears others; the model
/// then puts the data packet on the air and judges its receptions as for any MAC.
pub trait Mac {
    /// When the packet described by `ctx` starts, or why it is dropped at its sender.
    fn decide(&mut self, ctx: &MacContext<'_>) -> MacDecision;
}

/// Seed stream of the MAC's random draws (the channel's losses use stream 1).
pub const MAC_RNG_STREAM: u64 = 2;

/// What a MAC knows when it decides about one packet.
pub struct MacContext<'a> {
    /// Sender's node index.
    pub src: usize,
    /// When the packet was handed to the modem, s.
    pub t_handed: f64,
    /// When the modem is idle from: every earlier packet of the sender is sent, s.
    pub free: f64,
    /// Time the packet is on the air, s.
    pub airtime: f64,
    /// What the sender can sense.
    pub sensing: Sensing<'a>,
}

/// What a sender senses of the channel, as known when its packet is processed: the sound of
/// in-range transmissions arriving at it and its own transmissions, [start, end) in s.
pub struct Sensing<'a> {
    arrivals: &'a VecDeque<Arrival>,
    modem: &'a Modem,
}

impl<'a> Sensing<'a> {
    pub(super) fn new(arrivals: &'a VecDeque<Arrival>, modem: &'a Modem) -> Self {
        Self { arrivals, modem }
    }
    /// Arrivals of sound at the sender, [start, end), oldest transmission first.
    pub fn heard(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.arrivals.iter().map(|x| (x.start, x.end))
    }
    /// The sender's own transmissions, [start, end), oldest first (later ones may be queued).
    pub fn own_transmissions(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.modem.transmissions()
    }
    /// Carrier sense: some arrival covers the instant `t`.
    pub fn busy_at(&self, t: f64) -> bool {
        self.arrivals.iter().any(|x| x.start <= t && x.end > t)
    }
}

/// A MAC's answer for one packet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MacDecision {
    /// The packet goes on the air at this time, s (never before `free`).
    Start(f64),
    /// The packet is dropped at its sender.
    Drop(DropReason),
}

/// The MAC the configuration asks for. `names` are the fleet's nodes in index order; `seed` is
/// the scenario's.
pub fn from_config(cfg: &ChannelConfig, names: &[String], seed: u64) -> Box<dyn Mac> {
    match &cfg.mac {
        MacKind::Aloha(_) => Box::new(aloha::Aloha),
        MacKind::Tdma(t) => Box::new(tdma::Tdma::new(t, names)),
        MacKind::Csma(c) => Box::new(csma::Csma::new(c, seed)),
    }
}

/// A context for the MACs' unit tests: the packet is handed when the modem is free.
#[cfg(test)]
pub(super) fn test_context<'a>(
    src: usize,
    free: f64,
    airtime: f64,
    arrivals: &'a VecDeque<Arrival>,
    modem: &'a Modem,
) -> MacContext<'a> {
    MacContext {
        src,
        t_handed: free,
        free,
        airtime,
        sensing: Sensing::new(arrivals, modem),
    }
}
