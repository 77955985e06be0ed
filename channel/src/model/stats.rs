//! What the model counts and records: why a packet failed ([`DropReason`]), counts per reason
//! ([`DropCounts`]), per-node and per-link [`Counters`], and the rows of `packets.csv`
//! ([`PacketRecord`]).

/// Declares [`DropReason`] with its name in the outputs, and derives [`DropReason::ALL`] and
/// [`DropReason::COUNT`] from the same list, so no second list can fall out of step.
macro_rules! drop_reasons {
    ($($(#[$doc:meta])* $variant:ident => $name:literal,)*) => {
        /// Why a packet or a reception attempt did not make it. The list is open for later
        /// issues: add a variant here and it is counted, recorded and shown everywhere.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum DropReason {
            $($(#[$doc])* $variant,)*
        }

        impl DropReason {
            /// How many reasons there are.
            pub const COUNT: usize = [$($name),*].len();
            /// Every reason, in declaration order: `ALL[r as usize] == r`.
            pub const ALL: [DropReason; Self::COUNT] = [$(DropReason::$variant),*];
            /// The reason's name in `packets.csv`, `summary.json` and the live view.
            pub fn as_str(self) -> &'static str {
                match self {
                    $(DropReason::$variant => $name,)*
                }
            }
        }
    };
}

drop_reasons! {
    /// Sender: the modem's queue was full.
    QueueFull => "queue_full",
    /// Receiver: independent random loss.
    Loss => "loss",
    /// Receiver: the link's Gilbert–Elliott state lost it.
    Burst => "burst",
    /// Receiver: another arrival overlapped it.
    Collision => "collision",
    /// Receiver: it was transmitting itself while the packet arrived.
    HalfDuplex => "half_duplex",
    /// Receiver: farther than `max_range_m` when the sound arrived.
    Range => "range",
    /// Receiver: a scheduled node or link outage overlapped the sound of the packet. Sender:
    /// the sender's outage overlapped its transmission, which is then not made (mute).
    Outage => "outage",
    /// Receiver: the frame is malformed (empty, or longer than the 1024 bytes of a packet).
    /// What is inside a well-framed packet is the receiving node's to judge.
    DecodeError => "decode_error",
    /// Receiver: the receiving node's process had died.
    NodeDead => "node_dead",
    /// Receiver: still in the water when the mission ended. Sender: its transmission would
    /// have started at or after the end (still queued at the end).
    InFlight => "in_flight",
    /// Sender: longer than the modem's `max_payload_bytes` (or than a TDMA slot).
    TooLong => "too_long",
    /// Receiver: bit errors at the received SNR (`modulation` not "none").
    BitError => "bit_error",
    /// Sender: CSMA found the channel busy through every back-off.
    BackoffExhausted => "backoff_exhausted",
    /// Sender: replaced in the queue by a newer packet (`queue_policy = "newest"`).
    Superseded => "superseded",
}

/// A count per [`DropReason`], indexed by the reason.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DropCounts([u64; DropReason::COUNT]);

impl Default for DropCounts {
    fn default() -> Self {
        Self([0; DropReason::COUNT])
    }
}

impl DropCounts {
    pub fn add(&mut self, reason: DropReason) {
        self.0[reason as usize] += 1;
    }
    pub fn get(&self, reason: DropReason) -> u64 {
        self.0[reason as usize]
    }
    /// The same counts with `reason`'s set to 0.
    pub fn without(mut self, reason: DropReason) -> Self {
        self.0[reason as usize] = 0;
        self
    }
    /// All drops, whatever the reason.
    pub fn total(&self) -> u64 {
        self.0.iter().sum()
    }
    pub fn is_empty(&self) -> bool {
        self.0.iter().all(|&c| c == 0)
    }
    /// The counts in the order of [`DropReason::ALL`].
    pub fn as_array(&self) -> &[u64; DropReason::COUNT] {
        &self.0
    }
    /// (name, count) of the reasons counted at least once, sorted by name: the form of
    /// `summary.json`, which lists only the reasons that happened.
    pub fn nonzero_by_name(&self) -> impl Iterator<Item = (&'static str, u64)> {
        let mut v: Vec<(&'static str, u64)> = DropReason::ALL
            .iter()
            .filter(|&&r| self.get(r) > 0)
            .map(|&r| (r.as_str(), self.get(r)))
            .collect();
        v.sort_unstable_by_key(|&(name, _)| name);
        v.into_iter()
    }
}

impl std::ops::AddAssign<&DropCounts> for DropCounts {
    fn add_assign(&mut self, other: &DropCounts) {
        for (a, b) in self.0.iter_mut().zip(other.0) {
            *a += b;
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

/// Counters of one node or one link. `sent = transmitted + dropped at sender`;
/// `attempts = delivered + sum(dropped)`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Counters {
    pub handed: u64,
    pub transmitted: u64,
    pub sender_drops: DropCounts,
    pub attempts: u64,
    pub delivered: u64,
    pub drops: DropCounts,
    pub latency_sum_s: f64,
    pub latency_min_s: f64,
    pub latency_max_s: f64,
}

impl Counters {
    pub(super) fn count_attempt(&mut self, reason: Option<DropReason>, latency: f64) {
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
            Some(r) => self.drops.add(r),
        }
    }
    pub fn dropped(&self) -> u64 {
        self.drops.total()
    }
}

/// Receiver-side counters of one directed link: [`Counters`] without the sender's fields,
/// half the size (a fleet of 1000 nodes on a complete graph has 10^6 links).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LinkCounters {
    pub attempts: u64,
    pub delivered: u64,
    pub drops: DropCounts,
    pub latency_sum_s: f64,
    pub latency_min_s: f64,
    pub latency_max_s: f64,
}

impl LinkCounters {
    pub(super) fn count_attempt(&mut self, reason: Option<DropReason>, latency: f64) {
        let mut c = Counters {
            attempts: self.attempts,
            delivered: self.delivered,
            drops: self.drops,
            latency_sum_s: self.latency_sum_s,
            latency_min_s: self.latency_min_s,
            latency_max_s: self.latency_max_s,
            ..Counters::default()
        };
        c.count_attempt(reason, latency);
        *self = Self {
            attempts: c.attempts,
            delivered: c.delivered,
            drops: c.drops,
            latency_sum_s: c.latency_sum_s,
            latency_min_s: c.latency_min_s,
            latency_max_s: c.latency_max_s,
        };
    }
    pub fn dropped(&self) -> u64 {
        self.drops.total()
    }
}

/// Everything the model counted.
#[derive(Debug, Clone, Default)]
pub struct ChannelStats {
    /// Per node: as sender (handed, transmitted, sender drops) and as receiver (attempts...).
    pub as_sender: Vec<Counters>,
    pub as_receiver: Vec<Counters>,
    /// Per directed link (src, dst) with at least one reception attempt, receiver-side
    /// counters, in (src, dst) order. Sparse: a dense table was N² counters (328 MB at 1000
    /// nodes) where most pairs of a large fleet never hear each other.
    pub links: std::collections::BTreeMap<(u32, u32), LinkCounters>,
}

impl ChannelStats {
    /// The counters of the link src → dst (zero if it never had an attempt).
    pub fn link(&self, src: usize, dst: usize) -> LinkCounters {
        self.links
            .get(&(src as u32, dst as u32))
            .cloned()
            .unwrap_or_default()
    }
}

impl ChannelStats {
    pub(super) fn new(n: usize) -> Self {
        Self {
            as_sender: vec![Counters::default(); n],
            as_receiver: vec![Counters::default(); n],
            links: Default::default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_is_in_declaration_order_and_names_are_unique() {
        for (i, r) in DropReason::ALL.iter().enumerate() {
            assert_eq!(*r as usize, i);
        }
        let mut names: Vec<&str> = DropReason::ALL.iter().map(|r| r.as_str()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), DropReason::COUNT);
    }

    #[test]
    fn nonzero_counts_come_sorted_by_name() {
        let mut c = DropCounts::default();
        c.add(DropReason::Superseded);
        c.add(DropReason::Collision);
        c.add(DropReason::Collision);
        c.add(DropReason::BitError);
        let v: Vec<_> = c.nonzero_by_name().collect();
        assert_eq!(
            v,
            vec![("bit_error", 1), ("collision", 2), ("superseded", 1)]
        );
        assert_eq!(c.total(), 4);
        let mut sum = DropCounts::default();
        sum += &c;
        sum += &c;
        assert_eq!(sum.get(DropReason::Collision), 4);
    }
}
