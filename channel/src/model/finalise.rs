//! Finalising reception attempts: when one can be judged exactly, judging and counting it,
//! and forgetting the intervals no attempt can overlap any more.

use super::phy::{Attempt, Reception};
use super::{Delivery, DropReason, LinkModel, PacketRecord};
use crate::config::QueuePolicy;

/// Where a row of `packets.csv` goes in the canonical order: by tick, the attempts due at it
/// (class 0), then the sender drops of packets handed at it (class 1); `in_flight` rows of
/// the end last. One-tick windows record rows in this order; longer windows sort into it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(super) struct RowKey(u64, u8);

impl RowKey {
    pub(super) fn due(tick: u64) -> Self {
        Self(tick, 0)
    }
    pub(super) fn handed(tick: u64) -> Self {
        Self(tick, 1)
    }
    fn end() -> Self {
        Self(u64::MAX, 2)
    }
}

impl LinkModel {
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

    /// The earliest delivery tick among the attempts that cannot be judged yet, when node i
    /// hands no packet before tick `send_from[i]` (`u64::MAX`: never); None when every pending
    /// attempt can be judged now.
    ///
    /// A transmission not yet known from node i is handed at a tick j >= `send_from[i]`, so it
    /// starts, and its sound reaches any node, no sooner than j·dt. Overlaps are strict, so it
    /// cannot touch a reception whose sound ends by then: not as interference (a sender's own
    /// packets never interfere, so the reception's sender does not count), nor as the
    /// receiver's own transmission (half-duplex). A reception whose sound ends by
    /// min over i ≠ src of `send_from[i]`·dt, or whose fate comes before any overlap (range,
    /// outage, a dead receiver), is exact now; any other one must wait. A window that starts
    /// at an attempt's delivery tick d can always judge it: everything handed before d is
    /// known, and its sound is judged up to at most d·dt (`heard_end`).
    pub fn first_blocked_delivery(&self, send_from: &[u64]) -> Option<u64> {
        assert_eq!(send_from.len(), self.n);
        // The two earliest senders: the floor for an attempt is the earliest one but its own.
        let mut first = (u64::MAX, usize::MAX);
        let mut second = u64::MAX;
        for (i, &s) in send_from.iter().enumerate() {
            if s < first.0 {
                second = first.0;
                first = (s, i);
            } else if s < second {
                second = s;
            }
        }
        let known_until = |tick: u64| {
            if tick == u64::MAX {
                f64::INFINITY
            } else {
                shoal_base::tick_time_s(tick, self.tick_s)
            }
        };
        let (t_first, t_second) = (known_until(first.0), known_until(second));
        self.pending
            .iter()
            .filter(|a| {
                let floor = if a.src as usize == first.1 {
                    t_second
                } else {
                    t_first
                };
                a.heard_end > floor && !self.decided(a, known_until(send_from[a.dst as usize]))
            })
            .map(|a| a.delivery_tick)
            .min()
    }

    /// The attempt's fate is already sealed, whatever is handed later (its receiver hands
    /// nothing before `own_from`, s): it fails for a reason judged before any overlap (a dead
    /// receiver, range, an outage), or for half-duplex, or it already collides and its
    /// receiver cannot make it half-duplex instead. More interference only adds to a
    /// collision (any overlap, or a lower SINR: a failure the SNR alone would not cause).
    /// With `queue_policy = "newest"` a known transmission that has not started may still be
    /// taken back (superseded), so only the first three reasons seal a fate there.
    fn decided(&self, a: &Attempt, own_from: f64) -> bool {
        if self.dead[a.dst as usize]
            || !a.in_range
            || self
                .outages
                .cuts(a.src, a.dst, a.arrival_start, a.heard_end)
        {
            return true;
        }
        if self.cfg.queue_policy == QueuePolicy::Newest {
            return false;
        }
        match self.reception().judge(a) {
            Some(DropReason::HalfDuplex) => true,
            Some(DropReason::Collision) => a.heard_end <= own_from,
            _ => false,
        }
    }

    /// Finalise every attempt due before tick `until_tick` and return the deliveries per node,
    /// sorted by (tick, t_rx, src, seq). Call with the end of the window about to run, once
    /// [`LinkModel::first_blocked_delivery`] allows it (every due attempt can be judged).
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
            self.account(&a, reason, RowKey::due(a.delivery_tick));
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
        self.prune();
        out
    }

    fn account(&mut self, a: &Attempt, reason: Option<DropReason>, key: RowKey) {
        let latency = a.t_rx - a.t_tx;
        self.stats.as_receiver[a.dst as usize].count_attempt(reason, latency);
        (self.stats.links.entry((a.src, a.dst)).or_default()).count_attempt(reason, latency);
        let row = PacketRecord {
            t_handed: a.t_handed,
            t_tx: Some(a.t_tx),
            src: a.src,
            dst: Some(a.dst),
            seq: a.seq,
            bytes: a.bytes.len() as u32,
            t_rx: Some(a.t_rx),
            reason,
        };
        self.records.push((key, row));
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

    /// Forget intervals that nothing can overlap any more: an unfinished attempt's sound starts
    /// no earlier than the earliest pending `arrival_start`, and a packet still to be ingested
    /// starts (and is sensed, and is heard) no earlier than the first tick not yet ingested.
    fn prune(&mut self) {
        let horizon = self.pending.iter().map(|a| a.arrival_start).fold(
            shoal_base::tick_time_s(self.ingested_until, self.tick_s),
            f64::min,
        );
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
            self.account(&a, Some(DropReason::InFlight), RowKey::end());
        }
    }
}
