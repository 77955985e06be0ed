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
    /// The `ideal` option: the true states the emulator hands over at the start of each tick,
    /// before its step (thesis reproduction only; default: ignored).
    fn oracle(&mut self, _states: &[OracleState]) {}
    /// The shortest packet the node may ever hand its modem, bytes (default 1: no promise).
    fn min_packet_bytes(&self) -> usize {
        1
    }
}

/// The phase of member `rank` of `n` that share a period: rank·period/n, rounded to a tick, so
/// that periodic senders that start together do not all talk at once (and collide) forever.
pub fn spread_phase_s(rank: usize, n: usize, period_s: f64, tick_s: f64) -> f64 {
    let ticks = ((rank as f64 * period_s / n.max(1) as f64) / tick_s).round();
    shoal_base::tick_time_s(ticks as u64, tick_s)
}

/// Seed stream of node i's state-broadcast jitter (3000 + i).
pub fn state_jitter_stream(index: usize) -> u64 {
    3000 + index as u64
}

/// Seed stream of vehicle i's coordination timing jitter (4000 + i).
pub fn coordination_jitter_stream(index: usize) -> u64 {
    4000 + index as u64
}

/// Seeded timing jitter: the k-th event of a schedule is late by a whole number of ticks drawn
/// uniformly from 0..=`max_ticks`. Counter-based (ChaCha8 at word position 16·k of its
/// stream), so the k-th draw is the same whatever was asked before: a schedule can say when it
/// fires next without keeping state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Jitter {
    pub max_ticks: u64,
    pub seed: u64,
    pub stream: u64,
}

impl Jitter {
    /// Up to `max_s`, rounded down to whole ticks.
    pub fn from_seconds(max_s: f64, tick_s: f64, seed: u64, stream: u64) -> Self {
        Self {
            max_ticks: (max_s / tick_s + 1e-9).floor().max(0.0) as u64,
            seed,
            stream,
        }
    }
    /// How late the k-th event is, ticks.
    pub fn delay_ticks(&self, k: u64) -> u64 {
        use rand::{Rng, SeedableRng};
        if self.max_ticks == 0 {
            return 0;
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(self.stream);
        rng.set_word_pos(16 * u128::from(k));
        rng.random_range(0..=self.max_ticks)
    }
}

/// Fires at ticks `phase, phase + period, ...` (both in ticks), each late by its [`Jitter`]
/// (none by default); period 0 never fires.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Periodic {
    pub period_ticks: u64,
    pub phase_ticks: u64,
    jitter: Jitter,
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
            jitter: Jitter::default(),
        }
    }
    /// The same schedule with each firing late by `jitter` (less than a period, so that the
    /// firings stay in order: longer jitter is cut to period − 1 ticks).
    pub fn with_jitter(mut self, jitter: Jitter) -> Self {
        self.jitter = Jitter {
            max_ticks: jitter.max_ticks.min(self.period_ticks.saturating_sub(1)),
            ..jitter
        };
        self
    }
    /// The tick of the k-th firing.
    fn firing(&self, k: u64) -> u64 {
        self.phase_ticks + k * self.period_ticks + self.jitter.delay_ticks(k)
    }
    /// The first tick at or after `tick` at which it fires (`u64::MAX`: never).
    pub fn next_fire(&self, tick: u64) -> u64 {
        if self.period_ticks == 0 {
            return u64::MAX;
        }
        if tick <= self.phase_ticks {
            return self.firing(0);
        }
        // Firing k lies in [phase + k·period, phase + (k+1)·period): it is k = the last one
        // started by `tick` if not yet past, else the next.
        let k = (tick - self.phase_ticks) / self.period_ticks;
        let at = self.firing(k);
        if at >= tick {
            at
        } else {
            self.firing(k + 1)
        }
    }
    pub fn fires(&self, tick: u64) -> bool {
        self.period_ticks > 0 && self.next_fire(tick) == tick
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

    #[test]
    fn jittered_periodic_fires_once_a_period_late_by_its_seeded_draw() {
        let j = Jitter::from_seconds(0.45, 0.1, 7, 3001);
        assert_eq!(j.max_ticks, 4);
        let p = Periodic::from_seconds(1.0, 0.3, 0.1).with_jitter(j);
        let fired: Vec<u64> = (0..1000).filter(|k| p.fires(*k)).collect();
        // One firing per period, each 0..=4 ticks after its slot, in order.
        assert_eq!(fired.len(), 100);
        for (k, &t) in fired.iter().enumerate() {
            let slot = 3 + 10 * k as u64;
            assert!((slot..=slot + 4).contains(&t), "firing {k} at {t}");
            assert_eq!(t, slot + j.delay_ticks(k as u64));
        }
        // Every lateness occurs, about as often as each other (uniform): 100 draws of 5 values.
        for d in 0..=4 {
            let n = fired
                .iter()
                .enumerate()
                .filter(|(k, &t)| t == 3 + 10 * *k as u64 + d)
                .count();
            assert!((8..=35).contains(&n), "lateness {d}: {n} of 100");
        }
        for from in 0..400 {
            let next = p.next_fire(from);
            assert!(
                p.fires(next) && (from..next).all(|k| !p.fires(k)),
                "from {from}: {next}"
            );
        }
        // Another seed or stream: another pattern; the same: the same.
        let q = Periodic::from_seconds(1.0, 0.3, 0.1).with_jitter(Jitter { stream: 3002, ..j });
        assert_ne!(fired, (0..1000).filter(|k| q.fires(*k)).collect::<Vec<_>>());
        assert_eq!(p, Periodic::from_seconds(1.0, 0.3, 0.1).with_jitter(j));
        // Jitter longer than the period is cut to keep the order.
        let long =
            Periodic::from_seconds(0.5, 0.0, 0.1).with_jitter(Jitter::from_seconds(9.0, 0.1, 1, 1));
        let f: Vec<u64> = (0..500).filter(|k| long.fires(*k)).collect();
        assert_eq!(f.len(), 100);
    }
}
