//! One node's modem: a FIFO queue in front of a half-duplex transmitter.
//!
//! The modem keeps its transmissions [start, end), oldest first. Those not started at `t` are
//! the packets waiting in the queue; those started are kept for half-duplex and carrier sense
//! until no unfinished attempt can overlap them.

use std::collections::VecDeque;

#[derive(Debug, Clone, Default)]
pub(super) struct Modem {
    tx: VecDeque<(f64, f64)>,
    /// Per transmission in `tx`: the packet's sequence number, when it was handed and its
    /// size, so that one taken back from the queue can be recorded whoever heard it.
    packets: VecDeque<Queued>,
}

/// What the modem knows of a packet it holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Queued {
    pub start: f64,
    pub seq: u32,
    pub t_handed: f64,
    pub bytes: usize,
}

impl Modem {
    /// The queue refuses a packet handed at `t`: `capacity` packets already wait and the
    /// transmitter is busy (an idle modem always takes the packet straight to the air).
    pub(super) fn is_full(&self, t: f64, capacity: usize) -> bool {
        let waiting = self.tx.iter().rev().take_while(|&&(s, _)| s > t).count();
        waiting >= capacity && self.tx.back().is_some_and(|&(_, e)| e > t)
    }

    /// When a packet handed at `t` reaches the transmitter: once everything before it is sent.
    pub(super) fn free_at(&self, t: f64) -> f64 {
        self.tx.back().map_or(t, |&(_, e)| e.max(t))
    }

    pub(super) fn push(&mut self, end: f64, packet: Queued) {
        self.tx.push_back((packet.start, end));
        self.packets.push_back(packet);
    }

    /// Take back the newest transmission still waiting at `t` (not started), if any.
    pub(super) fn pop_waiting(&mut self, t: f64) -> Option<Queued> {
        let &(start, _) = self.tx.back()?;
        if start <= t {
            return None;
        }
        self.tx.pop_back();
        self.packets.pop_back()
    }

    /// The transmissions [start, end) still remembered, oldest first.
    pub(super) fn transmissions(&self) -> impl Iterator<Item = (f64, f64)> + '_ {
        self.tx.iter().copied()
    }

    /// Forget transmissions that ended before `horizon`, keeping the last one (it tells when
    /// the modem is free).
    pub(super) fn prune(&mut self, horizon: f64) {
        while self.tx.len() > 1 && self.tx.front().is_some_and(|&(_, e)| e < horizon) {
            self.tx.pop_front();
            self.packets.pop_front();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fifo_with_capacity_and_newest_first_take_back() {
        let mut m = Modem::default();
        let q = |start: f64, seq: u32| Queued {
            start,
            seq,
            t_handed: 0.0,
            bytes: 41,
        };
        assert_eq!(m.free_at(1.0), 1.0);
        assert!(!m.is_full(0.0, 0), "an idle modem sends at once");
        m.push(1.0, q(0.0, 0));
        m.push(2.0, q(1.0, 1));
        m.push(3.0, q(2.0, 2));
        assert_eq!(m.free_at(0.5), 3.0);
        assert!(m.is_full(0.5, 2) && !m.is_full(0.5, 3));
        assert!(!m.is_full(1.5, 2), "one left waiting");
        assert_eq!(m.pop_waiting(0.5), Some(q(2.0, 2)));
        assert_eq!(m.pop_waiting(0.5), Some(q(1.0, 1)));
        assert_eq!(m.pop_waiting(0.5), None, "the first is on the air");
        m.push(2.0, q(1.0, 3));
        m.prune(10.0);
        assert_eq!(m.transmissions().collect::<Vec<_>>(), vec![(1.0, 2.0)]);
    }
}
