//! What the model takes from the nodes and gives back, and the timing rules that let the
//! emulator run windows of several ticks between synchronisations.

use crate::config::ChannelConfig;
use serde::{Deserialize, Serialize};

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
/// ceil((airtime + extra delay + processing) / tick), at least 1 (distance and jitter only add).
pub fn latency_ticks(cfg: &ChannelConfig, tick_s: f64, min_bytes: usize) -> u64 {
    // One definition of the earliest delivery: airtime, extra delay and processing.
    let ratio = cfg.min_latency_for_s(min_bytes) / tick_s;
    ((ratio - 1e-9).ceil().max(1.0)) as u64
}

/// The longest window (in ticks) the nodes may run between synchronisations without a packet
/// sent in it becoming due in it: ceil(min_latency / tick), at least 1, at most `cap`.
pub fn safe_window_ticks(cfg: &ChannelConfig, tick_s: f64, cap: u32) -> u32 {
    let ratio = cfg.min_latency_s() / tick_s;
    let w = (ratio - 1e-9).ceil();
    (w.max(1.0) as u32).min(cap.max(1))
}
