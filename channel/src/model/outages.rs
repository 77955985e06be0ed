//! Scheduled outages: a node deaf and mute, or a link (both directions) silent, for a while.

use crate::config::ChannelConfig;

#[derive(Debug, Clone, Copy, PartialEq)]
enum OutageScope {
    Node(u32),
    Link(u32, u32),
}

/// The configured outages with node names resolved to indices, each with its [from, to), s.
#[derive(Debug, Clone, Default)]
pub(super) struct Outages(Vec<(OutageScope, f64, f64)>);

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

    /// Whether a packet from `a` sent at `t_send` reaching `b` at `t_arrive` is cut: the
    /// sender is out when it sends, the receiver when the sound arrives, the link on arrival.
    pub(super) fn covers(&self, a: u32, b: u32, t_send: f64, t_arrive: f64) -> bool {
        self.0.iter().any(|&(scope, from, to)| match scope {
            OutageScope::Node(x) => {
                (x == a && t_send >= from && t_send < to)
                    || (x == b && t_arrive >= from && t_arrive < to)
            }
            OutageScope::Link(x, y) => {
                ((x == a && y == b) || (x == b && y == a)) && t_arrive >= from && t_arrive < to
            }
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
        assert!(o.covers(0, 1, 5.0, 11.0), "sender out when sending");
        assert!(o.covers(1, 0, 1.0, 9.0), "receiver out on arrival");
        assert!(!o.covers(1, 0, 9.0, 10.0), "[from, to)");
        assert!(o.covers(2, 1, 19.5, 20.0) && o.covers(1, 2, 25.0, 26.0));
        assert!(!o.covers(1, 2, 25.0, 30.0) && !o.covers(0, 2, 25.0, 26.0));
    }
}
