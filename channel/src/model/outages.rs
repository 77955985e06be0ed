//! Scheduled outages: a node deaf and mute, or a link (both directions) silent, for a while.
//!
//! Each is judged over whole intervals, never at one instant: a node is mute for any
//! transmission that overlaps its outage (the packet is not sent at all, so it cannot
//! interfere), and deaf for any reception whose sound overlaps it; a link outage cuts a
//! reception whose sound overlaps it. Intervals are [from, to) and overlap strictly: touching
//! ones do not overlap.

use crate::config::ChannelConfig;

#[derive(Debug, Clone, Copy, PartialEq)]
enum OutageScope {
    Node(u32),
    Link(u32, u32),
}

/// The configured outages with node names resolved to indices, each with its [from, to), s.
#[derive(Debug, Clone, Default)]
pub(super) struct Outages(Vec<(OutageScope, f64, f64)>);

/// [s, e) and [from, to) share some time.
fn overlap(s: f64, e: f64, from: f64, to: f64) -> bool {
    s < to && e > from
}

impl Outages {
    /// Outages naming a node that is not in the fleet are ignored (validation reports them).
    pub(super) fn from_config(cfg: &ChannelConfig, names: &[String]) -> Self {
        let idx = |s: &String| names.iter().position(|m| m == s).map(|i| i as u32);
        Self(
            cfg.outages
                .iter()
                .filter_map(|o| {
                    let scope = match (&o.node, &o.link) {
                        (Some(a), _) => OutageScope::Node(idx(a)?),
                        (None, Some([a, b])) => OutageScope::Link(idx(a)?, idx(b)?),
                        _ => return None,
                    };
                    Some((scope, o.from_s, o.to_s))
                })
                .collect(),
        )
    }

    /// Whether `node` is out at some time of [s, e): it may not transmit then.
    pub(super) fn mutes(&self, node: u32, s: f64, e: f64) -> bool {
        self.0
            .iter()
            .any(|&(scope, from, to)| scope == OutageScope::Node(node) && overlap(s, e, from, to))
    }

    /// Whether a reception from `a` at `b` whose sound is in [s, e) is cut: the receiver is out
    /// at some time of it, or the link a–b is.
    pub(super) fn cuts(&self, a: u32, b: u32, s: f64, e: f64) -> bool {
        self.0.iter().any(|&(scope, from, to)| {
            let hit = match scope {
                OutageScope::Node(x) => x == b,
                OutageScope::Link(x, y) => (x == a && y == b) || (x == b && y == a),
            };
            hit && overlap(s, e, from, to)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::OutageConfig;

    #[test]
    fn node_outages_cut_both_ends_and_link_outages_both_directions() {
        let cfg = ChannelConfig {
            outages: vec![
                OutageConfig {
                    node: Some("a".into()),
                    link: None,
                    from_s: 0.0,
                    to_s: 10.0,
                },
                OutageConfig {
                    node: None,
                    link: Some(["b".into(), "c".into()]),
                    from_s: 20.0,
                    to_s: 30.0,
                },
                OutageConfig {
                    node: Some("nobody".into()),
                    link: None,
                    from_s: 0.0,
                    to_s: 100.0,
                },
            ],
            ..ChannelConfig::default()
        };
        let names: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        let o = Outages::from_config(&cfg, &names);
        assert_eq!(o.0.len(), 2);
        assert!(
            o.mutes(0, 9.9, 10.5),
            "a transmission that ends inside is muted"
        );
        assert!(
            !o.mutes(0, 10.0, 10.5) && !o.mutes(1, 5.0, 6.0),
            "[from, to)"
        );
        assert!(
            o.cuts(1, 0, 9.5, 10.2),
            "receiver out during part of the sound"
        );
        assert!(!o.cuts(1, 0, 10.0, 11.0), "touching is not overlapping");
        assert!(
            !o.cuts(0, 1, 5.0, 6.0),
            "a node outage cuts its receptions only"
        );
        assert!(o.cuts(2, 1, 19.5, 20.1) && o.cuts(1, 2, 29.9, 31.0));
        assert!(!o.cuts(1, 2, 30.0, 31.0) && !o.cuts(0, 2, 25.0, 26.0));
    }
}
