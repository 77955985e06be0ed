//! Scenario-facing configuration of the acoustic channel (the `[channel]` table).
//! Every field says its unit in its name or its doc.

use serde::{Deserialize, Serialize};

/// Who may decode whom. Sound ignores this graph: any transmission in range can collide.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum GraphKind {
    /// Every node hears every other node.
    #[default]
    Complete,
    /// Node i hears i-1 and i+1 (modulo N), in scenario order.
    Ring,
    /// Node i hears i-1 and i+1, without closing the ring.
    Line,
    /// Only the undirected pairs listed in `edges`.
    Edges,
}

/// Two-state Gilbert–Elliott bursty loss, per directed link, stepped once per packet on the link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BurstConfig {
    /// Probability of going from the good to the bad state at a packet, in [0, 1].
    pub p_good_to_bad: f64,
    /// Probability of leaving the bad state at a packet, in (0, 1]; mean burst = 1/p packets.
    pub p_bad_to_good: f64,
    /// Loss probability in the good state, in [0, 1].
    #[serde(default)]
    pub loss_good: f64,
    /// Loss probability in the bad state, in [0, 1].
    #[serde(default = "one")]
    pub loss_bad: f64,
}

fn one() -> f64 {
    1.0
}

/// A scheduled outage: a whole node (deaf and mute) or one undirected link, over [from_s, to_s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutageConfig {
    /// Node name: the node's modem neither delivers nor receives.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub node: Option<String>,
    /// Pair of node names: the link between them is cut both ways.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<[String; 2]>,
    /// Start of the outage, s of simulated time.
    pub from_s: f64,
    /// End of the outage (exclusive), s.
    pub to_s: f64,
}

/// The `[channel]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChannelConfig {
    /// Speed of sound in water, m/s (the nominal 1500; 1450–1550 in the sea).
    pub sound_speed_mps: f64,
    /// Modem bit rate, bit/s.
    pub bitrate_bps: f64,
    /// Bits every transmission carries besides the payload (preamble, addresses, CRC), bits.
    pub header_bits: u32,
    /// Independent loss probability per reception attempt, in [0, 1].
    pub loss: f64,
    /// Extra delay added to every reception (modem processing, stack), s.
    pub extra_delay_s: f64,
    /// Seeded jitter added to every reception, uniform in [0, jitter_s], s.
    pub jitter_s: f64,
    /// Farthest distance at which a transmission is heard at all, m.
    pub max_range_m: f64,
    /// Packets a modem holds while it is transmitting another, packets.
    pub queue_capacity: u32,
    /// Whether overlapping receptions at a node destroy each other.
    pub collisions: bool,
    /// Who may decode whom.
    pub graph: GraphKind,
    /// Undirected node-name pairs, used when `graph = "edges"`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub edges: Vec<[String; 2]>,
    /// Optional bursty loss on every link.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub burst: Option<BurstConfig>,
    /// Scheduled outages.
    #[serde(rename = "outage", skip_serializing_if = "Vec::is_empty")]
    pub outages: Vec<OutageConfig>,
}

/// Default bit rate: 500 bit/s, between the WHOI Micro-Modem's FSK (80 bit/s) and the
/// effective rates of the Nanomodem and UnetStack (about 440–460 bit/s) and PSK modes.
pub const DEFAULT_BITRATE_BPS: f64 = 500.0;
/// Default header: 64 bits (8 bytes: source, destination, type, length, CRC), UnetStack's figure.
pub const DEFAULT_HEADER_BITS: u32 = 64;

impl Default for ChannelConfig {
    fn default() -> Self {
        Self {
            sound_speed_mps: 1500.0,
            bitrate_bps: DEFAULT_BITRATE_BPS,
            header_bits: DEFAULT_HEADER_BITS,
            loss: 0.0,
            extra_delay_s: 0.0,
            jitter_s: 0.0,
            max_range_m: 5000.0,
            queue_capacity: 8,
            collisions: true,
            graph: GraphKind::Complete,
            edges: Vec::new(),
            burst: None,
            outages: Vec::new(),
        }
    }
}

/// A value out of its allowed range, located by its dotted key path (e.g. `channel.loss`).
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    pub path: String,
    pub message: String,
}

impl FieldError {
    pub fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            message: message.into(),
        }
    }
}

pub(crate) fn check_range(
    errors: &mut Vec<FieldError>,
    path: &str,
    value: f64,
    lo: f64,
    hi: f64,
    lo_open: bool,
) {
    let ok = value.is_finite() || (hi.is_infinite() && value == f64::INFINITY);
    let ok = ok && if lo_open { value > lo } else { value >= lo } && value <= hi;
    if !ok {
        let lb = if lo_open { "(" } else { "[" };
        errors.push(FieldError::new(
            path,
            format!("{value} is out of range: allowed {lb}{lo}, {hi}]"),
        ));
    }
}

impl ChannelConfig {
    /// Check every value and every node name; `names` are the scenario's nodes in order.
    pub fn validate(&self, names: &[String]) -> Vec<FieldError> {
        let mut e = Vec::new();
        check_range(
            &mut e,
            "channel.sound_speed_mps",
            self.sound_speed_mps,
            1400.0,
            1600.0,
            false,
        );
        check_range(
            &mut e,
            "channel.bitrate_bps",
            self.bitrate_bps,
            1.0,
            1e6,
            false,
        );
        if self.header_bits > 100_000 {
            e.push(FieldError::new(
                "channel.header_bits",
                "allowed [0, 100000] bits",
            ));
        }
        check_range(&mut e, "channel.loss", self.loss, 0.0, 1.0, false);
        check_range(
            &mut e,
            "channel.extra_delay_s",
            self.extra_delay_s,
            0.0,
            3600.0,
            false,
        );
        check_range(
            &mut e,
            "channel.jitter_s",
            self.jitter_s,
            0.0,
            3600.0,
            false,
        );
        check_range(
            &mut e,
            "channel.max_range_m",
            self.max_range_m,
            0.0,
            f64::INFINITY,
            true,
        );
        if self.queue_capacity > 10_000 {
            e.push(FieldError::new(
                "channel.queue_capacity",
                "allowed [0, 10000] packets",
            ));
        }
        let known = |n: &String| names.iter().any(|m| m == n);
        for (k, [a, b]) in self.edges.iter().enumerate() {
            for (w, n) in [a, b].into_iter().enumerate() {
                if !known(n) {
                    e.push(FieldError::new(
                        format!("channel.edges.{k}.{w}"),
                        format!("unknown node {n:?}; nodes are {names:?}"),
                    ));
                }
            }
            if a == b {
                e.push(FieldError::new(
                    format!("channel.edges.{k}"),
                    "an edge needs two distinct nodes",
                ));
            }
        }
        if self.graph == GraphKind::Edges && self.edges.is_empty() {
            e.push(FieldError::new(
                "channel.graph",
                "graph = \"edges\" needs a non-empty `edges` list",
            ));
        }
        if self.graph != GraphKind::Edges && !self.edges.is_empty() {
            e.push(FieldError::new(
                "channel.edges",
                "`edges` is only read when graph = \"edges\"",
            ));
        }
        if let Some(b) = &self.burst {
            check_range(
                &mut e,
                "channel.burst.p_good_to_bad",
                b.p_good_to_bad,
                0.0,
                1.0,
                false,
            );
            check_range(
                &mut e,
                "channel.burst.p_bad_to_good",
                b.p_bad_to_good,
                0.0,
                1.0,
                true,
            );
            check_range(
                &mut e,
                "channel.burst.loss_good",
                b.loss_good,
                0.0,
                1.0,
                false,
            );
            check_range(
                &mut e,
                "channel.burst.loss_bad",
                b.loss_bad,
                0.0,
                1.0,
                false,
            );
        }
        for (k, o) in self.outages.iter().enumerate() {
            let p = format!("channel.outage.{k}");
            match (&o.node, &o.link) {
                (Some(n), None) if !known(n) => e.push(FieldError::new(
                    format!("{p}.node"),
                    format!("unknown node {n:?}; nodes are {names:?}"),
                )),
                (None, Some([a, b])) => {
                    for n in [a, b] {
                        if !known(n) {
                            e.push(FieldError::new(
                                format!("{p}.link"),
                                format!("unknown node {n:?}; nodes are {names:?}"),
                            ));
                        }
                    }
                }
                (Some(_), Some(_)) | (None, None) => e.push(FieldError::new(
                    p.clone(),
                    "an outage names exactly one of `node` or `link`",
                )),
                _ => {}
            }
            check_range(
                &mut e,
                &format!("{p}.from_s"),
                o.from_s,
                0.0,
                f64::INFINITY,
                false,
            );
            if o.to_s.partial_cmp(&o.from_s) != Some(std::cmp::Ordering::Greater) {
                e.push(FieldError::new(
                    format!("{p}.to_s"),
                    format!("must be greater than from_s = {}", o.from_s),
                ));
            }
        }
        e
    }

    /// Airtime of a packet of `payload_bytes`, s: (payload bits + header bits) / bitrate.
    pub fn airtime_s(&self, payload_bytes: usize) -> f64 {
        (payload_bytes as f64 * 8.0 + self.header_bits as f64) / self.bitrate_bps
    }

    /// Adjacency (who may decode whom) for nodes `names`, in order; `adj[src][dst]`.
    pub fn adjacency(&self, names: &[String]) -> Vec<Vec<bool>> {
        let n = names.len();
        let mut adj = vec![vec![false; n]; n];
        let mut link = |a: usize, b: usize| {
            if a != b {
                adj[a][b] = true;
                adj[b][a] = true;
            }
        };
        match self.graph {
            GraphKind::Complete => (0..n).for_each(|a| (0..n).for_each(|b| link(a, b))),
            GraphKind::Ring if n > 1 => (0..n).for_each(|a| link(a, (a + 1) % n)),
            GraphKind::Line | GraphKind::Ring => (1..n).for_each(|a| link(a - 1, a)),
            GraphKind::Edges => {
                let idx = |s: &String| names.iter().position(|m| m == s);
                for [a, b] in &self.edges {
                    if let (Some(a), Some(b)) = (idx(a), idx(b)) {
                        link(a, b);
                    }
                }
            }
        }
        adj
    }

    /// The shortest possible time from handing a packet to its delivery, s: a one-byte payload's
    /// airtime plus the extra delay (distance and jitter only add). The emulator may let nodes
    /// run this long without synchronising, since nothing they send can arrive sooner.
    pub fn min_latency_s(&self) -> f64 {
        self.airtime_s(1) + self.extra_delay_s
    }
}
