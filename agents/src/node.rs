//! The boundary of a node: what a vehicle or a target is to the rest of Shoal.
//!
//! A [`NodeLogic`] is a pure state machine: at each tick it reads the messages delivered to
//! it, decides what to say, returns a typed [`Record`] of the tick, and integrates its physics
//! to the next tick. The runtime's node runner drives it one synchronisation window at a time
//! and does the encoding, the faults of the stack and the bookkeeping.

use crate::message::Message;
use crate::record::Record;
use serde::{Deserialize, Serialize};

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

/// A node's true state, handed to trackers by the `ideal` option (thesis reproduction only).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct OracleState {
    pub node: u32,
    pub position_m: [f64; 2],
    pub velocity_mps: [f64; 2],
}

/// A vehicle or a target: pure, deterministic, driven one tick at a time.
pub trait NodeLogic {
    /// One tick starting at `t_s`: read `inbox`, decide (guidance, control), push the messages
    /// for the modem onto `outbox`, then integrate the physics to `t_s + tick_s`. Returns the
    /// record of the state and commands at `t_s`.
    fn step(
        &mut self,
        tick: u64,
        t_s: f64,
        inbox: &[Received],
        outbox: &mut Vec<Message>,
    ) -> Record;
    /// True position and velocity now.
    fn truth(&self) -> Truth;
    /// Column names of this node's trace: those of the records `step` returns.
    fn trace_columns(&self) -> &'static [&'static str];
    /// Mission figures for `summary.json`.
    fn mission_summary(&self) -> crate::record::Mission;
    /// The earliest tick at or after `next_tick` at which the node may hand a packet to its
    /// modem, provided it receives nothing before then (`u64::MAX`: never). The default makes
    /// no promise. A promise must hold: the emulator relies on it to grant longer windows.
    fn quiet_until(&self, next_tick: u64) -> u64 {
        next_tick
    }
    /// Whether `quiet_until` holds even if the node receives packets before then: no reception
    /// ever makes it send sooner than it promised (its sends follow its own schedules or
    /// state). The default, false, is the safe one; a true answer lets the emulator ignore
    /// the node's pending deliveries when bounding windows (far fewer windows in busy fleets).
    fn quiet_despite_receptions(&self) -> bool {
        false
    }
    /// The `ideal` option: the true states the emulator hands over at a window's start
    /// (thesis reproduction only; default: ignored).
    fn oracle(&mut self, _states: &[OracleState]) {}
    /// The shortest packet the node may ever hand its modem, bytes (default 1: no promise).
    fn min_packet_bytes(&self) -> usize {
        1
    }
}

/// The phase of member `rank` of `n` that share a period: rank·period/n, rounded to a tick, so
/// that periodic senders that start together do not all talk at once (and collide) forever.
pub fn spread_phase_s(rank: usize, n: usize, period_s: f64, tick_s: f64) -> f64 {
    ((rank as f64 * period_s / n.max(1) as f64) / tick_s).round() * tick_s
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

#[cfg(test)]
mod tests {
    use super::*;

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
