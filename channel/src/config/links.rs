//! Who hears whom: the decoding graph (`graph`, `edges`), bursty loss (`[channel.burst]`)
//! and scheduled outages (`[[channel.outage]]`), with their checks.

use serde::{Deserialize, Serialize};
use shoal_base::{check_range, FieldError};

/// Who may decode whom. Sound ignores this graph: any transmission in range can collide.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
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
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct BurstConfig {
    /// Probability of going from the good to the bad state at a packet, in [0, 1].
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 1.0)))]
    pub p_good_to_bad: f64,
    /// Probability of leaving the bad state at a packet, in (0, 1]; mean burst = 1/p packets.
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 1.0)))]
    pub p_bad_to_good: f64,
    /// Loss probability in the good state, in [0, 1].
    #[serde(default)]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 1.0)))]
    pub loss_good: f64,
    /// Loss probability in the bad state, in [0, 1].
    #[serde(default = "one")]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 1.0)))]
    pub loss_bad: f64,
}

fn one() -> f64 {
    1.0
}

/// A scheduled outage: a whole node (deaf and mute) or one undirected link, over [from_s, to_s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct OutageConfig {
    /// Node name: the node's modem neither delivers nor receives.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub node: Option<String>,
    /// Pair of node names: the link between them is cut both ways.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<[String; 2]>,
    /// Start of the outage, s of simulated time.
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0)))]
    pub from_s: f64,
    /// End of the outage (exclusive), s.
    pub to_s: f64,
}

/// "unknown node" unless `n` is one of `names`.
fn known(e: &mut Vec<FieldError>, path: String, n: &String, names: &[String]) {
    if !names.contains(n) {
        e.push(FieldError::new(
            path,
            format!("unknown node {n:?}; nodes are {names:?}"),
        ));
    }
}

impl GraphKind {
    /// The graph against its `edges`: names known, pairs distinct, edges iff `graph = "edges"`.
    pub fn validate(self, e: &mut Vec<FieldError>, edges: &[[String; 2]], names: &[String]) {
        for (k, [a, b]) in edges.iter().enumerate() {
            for (w, n) in [a, b].into_iter().enumerate() {
                known(e, format!("channel.edges.{k}.{w}"), n, names);
            }
            if a == b {
                e.push(FieldError::new(
                    format!("channel.edges.{k}"),
                    "an edge needs two distinct nodes",
                ));
            }
        }
        if self == GraphKind::Edges && edges.is_empty() {
            e.push(FieldError::new(
                "channel.graph",
                "graph = \"edges\" needs a non-empty `edges` list",
            ));
        }
        if self != GraphKind::Edges && !edges.is_empty() {
            e.push(FieldError::new(
                "channel.edges",
                "`edges` is only read when graph = \"edges\"",
            ));
        }
    }
}

impl BurstConfig {
    pub fn validate(&self, e: &mut Vec<FieldError>) {
        for (k, v, open) in [
            ("p_good_to_bad", self.p_good_to_bad, false),
            ("p_bad_to_good", self.p_bad_to_good, true),
            ("loss_good", self.loss_good, false),
            ("loss_bad", self.loss_bad, false),
        ] {
            check_range(e, &format!("channel.burst.{k}"), v, 0.0, 1.0, open);
        }
    }
}

impl OutageConfig {
    /// Outage `k`: exactly one known node or link, over a non-empty interval.
    pub fn validate(&self, e: &mut Vec<FieldError>, k: usize, names: &[String]) {
        let p = format!("channel.outage.{k}");
        match (&self.node, &self.link) {
            (Some(n), None) => known(e, format!("{p}.node"), n, names),
            (None, Some([a, b])) => {
                for n in [a, b] {
                    known(e, format!("{p}.link"), n, names);
                }
            }
            (Some(_), Some(_)) | (None, None) => e.push(FieldError::new(
                p.clone(),
                "an outage names exactly one of `node` or `link`",
            )),
        }
        check_range(
            e,
            &format!("{p}.from_s"),
            self.from_s,
            0.0,
            f64::INFINITY,
            false,
        );
        if self.to_s.partial_cmp(&self.from_s) != Some(std::cmp::Ordering::Greater) {
            e.push(FieldError::new(
                format!("{p}.to_s"),
                format!("must be greater than from_s = {}", self.from_s),
            ));
        }
    }
}
