//! The load a scenario offers its acoustic channel, from message sizes, rates and airtime:
//! `shoal check` prints it and `shoal run` warns before a fleet starts, so that a saturated
//! channel is known before its results are read. Two limits matter: one modem sends one packet
//! at a time (a modem busy more than all the time only fills its queue and drops), and the
//! fleet shares one medium (pure ALOHA carries at most 1/(2e) ≈ 18 % of the time, at an offered
//! load G = 0.5; far past that, most receptions collide or meet a transmitting receiver).
//!
//! Periodic traffic is counted exactly: State broadcasts, periodic or continuous coordination,
//! heartbeats (the floor of event-triggered coordination), tracking reports and exosystem
//! exchanges. Event-triggered broadcasts above their heartbeat depend on the mission and are
//! not counted: the load printed is then a lower bound, and says so.

use crate::scenario::Scenario;
use shoal_agents::coordination::PolicyConfig;
use shoal_agents::message::{COORDINATION_MESSAGE_BYTES, SHORT_MESSAGE_BYTES, STATE_MESSAGE_BYTES};

/// A periodic source of packets of one node.
#[derive(Debug, Clone, PartialEq)]
pub struct Source {
    pub kind: &'static str,
    pub bytes: usize,
    pub period_s: f64,
    /// Airtime of one packet, s.
    pub airtime_s: f64,
}

/// The load one node offers its modem.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeLoad {
    pub name: String,
    pub sources: Vec<Source>,
    /// Fraction of the time its modem is on the air (1 = always).
    pub busy: f64,
    /// It also sends event-triggered broadcasts, not counted.
    pub event_triggered: bool,
}

/// The scenario's offered load: per node, and the medium's G (every node's busy fraction).
#[derive(Debug, Clone, PartialEq)]
pub struct Load {
    pub nodes: Vec<NodeLoad>,
    pub medium: f64,
}

/// Offered load above which the shared medium is far past what ALOHA carries.
pub const MEDIUM_WARN: f64 = 1.0;

/// The periodic sources of node `i`.
fn sources(s: &Scenario, i: usize) -> (Vec<(&'static str, usize, f64)>, bool) {
    let nv = s.vehicles.len();
    let mut v = Vec::new();
    let mut event = false;
    let state_period = if i < nv {
        s.vehicles[i].state_period_s()
    } else {
        s.targets[i - nv].broadcast_period_s
    };
    v.push(("state", STATE_MESSAGE_BYTES, state_period));
    if i < nv && crate::fleet::coordinated(s, i) {
        let c = s
            .coordination
            .as_ref()
            .expect("coordinated means [coordination]");
        let b = COORDINATION_MESSAGE_BYTES;
        match &c.policy {
            PolicyConfig::Continuous(_) => v.push(("coordination", b, s.sim.tick_s)),
            PolicyConfig::Periodic(p) => v.push(("coordination", b, p.period_s)),
            PolicyConfig::Event(_) | PolicyConfig::Decaying(_) => {
                event = true;
                v.push(("coordination heartbeat", b, c.policy.max_silence_s()));
            }
        }
    }
    if let Some(t) = s.tracking.as_ref().filter(|_| i < nv && s.is_tracker(i)) {
        if encircles(s, i) {
            use shoal_agents::encircle::ReferenceKind;
            if t.encircle.reference == ReferenceKind::Exosystem {
                v.push((
                    "exosystem",
                    SHORT_MESSAGE_BYTES,
                    t.encircle.exchange_period_s,
                ));
            }
        } else {
            v.push(("tracking", SHORT_MESSAGE_BYTES, t.report_interval_s));
        }
    }
    (v.into_iter().filter(|x| x.2 > 0.0).collect(), event)
}

fn encircles(s: &Scenario, i: usize) -> bool {
    s.vehicles[i].guidance.is_encircle()
}

/// What the scenario offers its channel.
pub fn offered_load(s: &Scenario) -> Load {
    let nodes: Vec<NodeLoad> = s
        .node_names()
        .into_iter()
        .enumerate()
        .map(|(i, name)| {
            let (src, event_triggered) = sources(s, i);
            let sources: Vec<Source> = src
                .into_iter()
                .map(|(kind, bytes, period_s)| {
                    // Padded to the node's min_payload_bytes, as its runner hands them.
                    let bytes = bytes.max(crate::fleet::min_payload_bytes(s, i));
                    Source {
                        kind,
                        bytes,
                        period_s,
                        airtime_s: s.channel.airtime_s(bytes),
                    }
                })
                .collect();
            let busy = sources.iter().map(|x| x.airtime_s / x.period_s).sum();
            NodeLoad {
                name,
                sources,
                busy,
                event_triggered,
            }
        })
        .collect();
    let medium = nodes.iter().map(|n| n.busy).sum();
    Load { nodes, medium }
}

/// Warnings a user should read before trusting the run's channel figures.
pub fn warnings(load: &Load, s: &Scenario) -> Vec<String> {
    use shoal_channel::config::Mac;
    let mut w = Vec::new();
    let max_payload = s.channel.max_payload_bytes as usize;
    for n in &load.nodes {
        for x in n.sources.iter().filter(|x| x.bytes > max_payload) {
            w.push(format!(
                "{}: every {} message ({} bytes) is longer than the modem takes (channel.max_payload_bytes = {max_payload}): all are dropped at the sender (too_long)",
                n.name, x.kind, x.bytes
            ));
        }
    }
    if let Mac::Tdma(t) = &s.channel.mac {
        w.extend(tdma_warnings(load, t));
        // Slots keep the modems apart: the ALOHA bounds below do not apply.
        return w;
    }
    for n in &load.nodes {
        for x in n.sources.iter().filter(|x| x.airtime_s >= x.period_s) {
            w.push(format!(
                "{}: a {} message ({} bytes) is on the air {:.2} s, longer than its {} s period: its modem cannot keep up (queue_full drops)",
                n.name, x.kind, x.bytes, x.airtime_s, x.period_s
            ));
        }
        if n.busy >= 1.0 && n.sources.iter().all(|x| x.airtime_s < x.period_s) {
            w.push(format!(
                "{}: its modem would be on the air {:.0} % of the time: it cannot keep up (queue_full drops)",
                n.name,
                100.0 * n.busy
            ));
        }
    }
    if load.medium >= MEDIUM_WARN {
        w.push(format!(
            "the shared medium is offered G = {:.2} (the modems together on the air {:.2} times over; pure ALOHA carries at most 18 % of the time, at G = 0.5): most receptions will collide or meet a transmitting receiver. Lengthen broadcast periods (e.g. vehicle broadcast_period_s = 0 for coordination missions), raise channel.bitrate_bps, or use TDMA",
            load.medium, load.medium
        ));
    }
    w
}

/// Under TDMA a node sends only in its own slot of a frame of one slot per node: a message
/// longer than the slot's usable part never goes (too_long), and a node offered more packets
/// per frame than fit its slot fills its queue.
fn tdma_warnings(load: &Load, t: &shoal_channel::config::TdmaConfig) -> Vec<String> {
    let mut w = Vec::new();
    let usable = t.slot_s - t.guard_s;
    let frame = t.slot_s * load.nodes.len() as f64;
    for n in &load.nodes {
        for x in n.sources.iter().filter(|x| x.airtime_s > usable) {
            w.push(format!(
                "{}: a {} message is on the air {:.2} s, longer than a TDMA slot's usable {:.2} s (slot_s − guard_s): all are dropped at the sender (too_long)",
                n.name, x.kind, x.airtime_s, usable
            ));
        }
        let fits: Vec<&Source> = n.sources.iter().filter(|x| x.airtime_s <= usable).collect();
        let per_frame: f64 = fits.iter().map(|x| frame / x.period_s).sum();
        let longest = fits.iter().map(|x| x.airtime_s).fold(0.0, f64::max);
        if longest > 0.0 && per_frame > (usable / longest).floor() {
            w.push(format!(
                "{}: {per_frame:.1} packets per TDMA frame of {frame} s, but its slot holds {}: its modem cannot keep up (queue_full drops)",
                n.name,
                (usable / longest).floor()
            ));
        }
    }
    w
}

/// The load, as `shoal check` prints it.
pub fn describe(load: &Load) -> String {
    let mut out = String::new();
    for n in &load.nodes {
        let parts: Vec<String> = n
            .sources
            .iter()
            .map(|x| {
                format!(
                    "{} {} B every {} s ({:.2} s on the air)",
                    x.kind, x.bytes, x.period_s, x.airtime_s
                )
            })
            .collect();
        out.push_str(&format!(
            "  {}: modem busy {:.0} %{}{}\n",
            n.name,
            100.0 * n.busy,
            if parts.is_empty() {
                String::new()
            } else {
                format!(": {}", parts.join("; "))
            },
            if n.event_triggered {
                " (+ event-triggered broadcasts)"
            } else {
                ""
            }
        ));
    }
    let lower = load.nodes.iter().any(|n| n.event_triggered);
    out.push_str(&format!(
        "  medium: offered load G = {:.3}{}\n",
        load.medium,
        if lower {
            " (at least: event-triggered broadcasts not counted)"
        } else {
            ""
        }
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(text: &str) -> Scenario {
        crate::scenario::load_str("t.toml", text, &[])
            .unwrap()
            .scenario
    }

    const THREE: &str = r#"
name = "t"
[[vehicle]]
name = "a"
position_m = [0.0, 0.0]
path = { type = "line", start_m = [0.0, 0.0], end_m = [10.0, 0.0] }
[[vehicle]]
name = "b"
position_m = [0.0, 5.0]
path = { type = "line", start_m = [0.0, 5.0], end_m = [10.0, 5.0] }
[[vehicle]]
name = "c"
position_m = [0.0, 9.0]
path = { type = "line", start_m = [0.0, 9.0], end_m = [10.0, 9.0] }
"#;

    #[test]
    fn the_default_state_broadcast_saturates_three_vehicles() {
        // 41 bytes + 64 header bits at 500 bit/s: 0.784 s every 1 s, three modems.
        let l = offered_load(&scenario(THREE));
        assert!((l.nodes[0].busy - 0.784).abs() < 1e-12);
        assert!((l.medium - 3.0 * 0.784).abs() < 1e-12);
        let w = warnings(&l, &scenario(THREE));
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0].contains("G = 2.35"), "{}", w[0]);
    }

    #[test]
    fn a_message_longer_than_its_period_is_named() {
        let s = scenario(
            &(THREE.replace(
                "name = \"t\"",
                "name = \"t\"\n[channel]\nbitrate_bps = 80.0",
            )),
        );
        // (41·8 + 64) / 80 = 4.9 s on the air every 1 s.
        let w = warnings(&offered_load(&s), &s);
        assert!(
            w.iter()
                .any(|x| x.starts_with("a: a state message (41 bytes) is on the air 4.90 s")),
            "{w:?}"
        );
    }

    #[test]
    fn a_quiet_fleet_gets_no_warning() {
        let s = scenario(&THREE.replace(
            "end_m = [10.0, 0.0] }",
            "end_m = [10.0, 0.0] }\nbroadcast_period_s = 0.0",
        ));
        let l = offered_load(&s);
        assert_eq!(l.nodes[0].sources, vec![]);
        let quiet = scenario(&THREE.replace("path = {", "broadcast_period_s = 10.0\npath = {"));
        assert!(warnings(&offered_load(&quiet), &quiet).is_empty());
    }

    #[test]
    fn payload_limits_and_tdma_slots_are_checked() {
        // whoi_fsk takes at most 32 bytes: a 41-byte State message never goes.
        let quiet = THREE.replace("path = {", "broadcast_period_s = 10.0\npath = {");
        let fsk = scenario(&quiet.replace(
            "name = \"t\"",
            "name = \"t\"\n[channel]\nmax_payload_bytes = 32",
        ));
        let w = warnings(&offered_load(&fsk), &fsk);
        assert!(
            w[0].starts_with("a: every state message (41 bytes) is longer than the modem takes"),
            "{w:?}"
        );
        // TDMA, 1 s slots with 0.3 s guard: 0.7 s usable < 0.784 s on the air.
        let short = scenario(&quiet.replace(
            "name = \"t\"",
            "name = \"t\"\n[channel]\nmac = { type = \"tdma\", slot_s = 1.0, guard_s = 0.3 }",
        ));
        let w = warnings(&offered_load(&short), &short);
        assert_eq!(w.len(), 3, "{w:?}");
        assert!(
            w[0].contains("longer than a TDMA slot's usable 0.70 s"),
            "{w:?}"
        );
        // 2 s slots: one packet per 6 s frame fits, but State every 1 s offers 6.
        let busy = scenario(&THREE.replace(
            "name = \"t\"",
            "name = \"t\"\n[channel]\nmac = { type = \"tdma\", slot_s = 2.0, guard_s = 0.3 }",
        ));
        let w = warnings(&offered_load(&busy), &busy);
        assert!(
            w[0].starts_with("a: 6.0 packets per TDMA frame of 6 s, but its slot holds 2"),
            "{w:?}"
        );
        assert!(
            !w.iter().any(|x| x.contains("ALOHA")),
            "no ALOHA bound under TDMA: {w:?}"
        );
    }
}
