//! The audit of issue 11, case by case: one-tick windows, hand-computed rows of `packets.csv`
//! (the model's records). Defaults unless a test says otherwise: 500 bit/s, 64 header bits,
//! 1500 m/s, ticks of 0.1 s; a 41-byte packet is on the air (8·41 + 64)/500 = 0.784 s.

use super::*;
use crate::config::{GraphKind, Mac as MacKind, OutageConfig, TdmaConfig};

const DT: f64 = 0.1;
const AIR_41: f64 = 0.784;

fn packet() -> Vec<u8> {
    vec![7u8; 41]
}

fn names(n: usize) -> Vec<NodeSpec> {
    (0..n)
        .map(|i| NodeSpec {
            name: format!("n{i}"),
            initial_position_m: [0.0; 2],
        })
        .collect()
}

/// One-tick windows for `ticks` ticks. `track(i, k)` is node i's (position, velocity) at the
/// end of tick k (and `track(i, -1)` at t = 0); `sends(k)` the (node, packet) handed at tick k.
/// The mission ends at `ticks`. Returns the model and every record.
type Track<'a> = &'a dyn Fn(usize, i64) -> ([f64; 2], [f64; 2]);
fn run(
    cfg: &ChannelConfig,
    n: usize,
    ticks: u64,
    track: Track<'_>,
    sends: &dyn Fn(u64) -> Vec<(usize, Vec<u8>)>,
) -> (LinkModel, Vec<PacketRecord>) {
    let mut specs = names(n);
    for (i, s) in specs.iter_mut().enumerate() {
        s.initial_position_m = track(i, -1).0;
    }
    let mut m = LinkModel::new(cfg, &specs, DT, 7);
    m.set_end_tick(ticks);
    let mut rows = Vec::new();
    for k in 0..ticks {
        m.finalise_until(k + 1);
        let mut ups: Vec<Vec<TickReport>> = (0..n)
            .map(|i| {
                let (position_m, velocity_mps) = track(i, k as i64);
                vec![TickReport {
                    packets: Vec::new(),
                    position_m,
                    velocity_mps,
                }]
            })
            .collect();
        for (i, p) in sends(k) {
            ups[i][0].packets.push(p);
        }
        let reports: Vec<Option<&[TickReport]>> = ups.iter().map(|u| Some(u.as_slice())).collect();
        m.ingest_window(k, 1, &reports);
        rows.extend(m.drain_records());
    }
    m.finish(ticks);
    rows.extend(m.drain_records());
    (m, rows)
}

fn at_rest(p: &[[f64; 2]]) -> impl Fn(usize, i64) -> ([f64; 2], [f64; 2]) + '_ {
    move |i, _| (p[i], [0.0; 2])
}

fn at_tick(tick: u64, who: &[usize]) -> impl Fn(u64) -> Vec<(usize, Vec<u8>)> + '_ {
    move |k| {
        if k == tick {
            who.iter().map(|&i| (i, packet())).collect()
        } else {
            vec![]
        }
    }
}

/// (src, dst, t_tx, t_rx, reason) of every row, to compare with hand-computed ones.
type Row = (
    u32,
    Option<u32>,
    Option<f64>,
    Option<f64>,
    Option<DropReason>,
);
fn rows(recs: &[PacketRecord]) -> Vec<Row> {
    recs.iter()
        .map(|r| (r.src, r.dst, r.t_tx, r.t_rx, r.reason))
        .collect()
}

fn close(a: Option<f64>, b: f64) -> bool {
    a.is_some_and(|a| (a - b).abs() < 1e-9)
}

#[test]
fn tdma_partial_order_gives_every_node_its_own_slot() {
    // Order ["n0"] for n0, n1, n2: slots 0, 1, 2 of a 3 × 2 s frame (it used to be n1 at
    // slot 2 and n2 at 3 of a 3-slot frame, i.e. n0's slot of the next frame, 6 s).
    // All hand at 0: t_tx 0, 2, 4. Line 300 m apart: n1 hears n0 from 0.2 to 0.984 and n2
    // from 4.2 to 4.984; nothing overlaps, so all six attempts are delivered.
    let tdma = |order: &[&str]| {
        MacKind::Tdma(TdmaConfig {
            slot_s: 2.0,
            guard_s: 1.0,
            order: order.iter().map(|n| n.to_string()).collect(),
        })
    };
    let cfg = ChannelConfig {
        mac: tdma(&["n0"]),
        ..ChannelConfig::default()
    };
    let pos = [[0.0, 0.0], [300.0, 0.0], [600.0, 0.0]];
    let (_, recs) = run(&cfg, 3, 60, &at_rest(&pos), &at_tick(0, &[0, 1, 2]));
    for (src, t_tx) in [(0u32, 0.0), (1, 2.0), (2, 4.0)] {
        let mine: Vec<_> = recs.iter().filter(|r| r.src == src).collect();
        assert_eq!(mine.len(), 2);
        assert!(mine
            .iter()
            .all(|r| close(r.t_tx, t_tx) && r.reason.is_none()));
    }
    let at1: Vec<_> = rows(&recs).into_iter().filter(|r| r.1 == Some(1)).collect();
    assert_eq!(at1.len(), 2);
    assert!(close(at1[0].3, 0.2 + AIR_41) && close(at1[1].3, 4.2 + AIR_41));
    // A node listed twice would need two slots: validation says where.
    let twice = ChannelConfig {
        mac: tdma(&["n0", "n1", "n0"]),
        ..cfg
    };
    let all: Vec<String> = (0..3).map(|i| format!("n{i}")).collect();
    let e = twice.validate(&all);
    assert_eq!(e.len(), 1);
    assert_eq!(e[0].path, "channel.mac.order.2");
}

#[test]
fn a_node_in_outage_is_mute_and_does_not_interfere() {
    // n0 and n2 talk at 0, 1000 m either side of n1, out of range of each other (1500 m).
    // n2 is out over [0, 10): its packet is not sent (sender drop `outage`), so n0's reaches
    // n1 alone: sound [2/3, 2/3 + 0.784), delivered at t_rx = 1000/1500 + 0.784. Before, n2's
    // sound collided with it. n0's attempt at n2 (2000 m, sound [4/3, 2.117)): n2 is deaf
    // then, `outage` (judged before range).
    let cfg = ChannelConfig {
        max_range_m: 1500.0,
        outages: vec![OutageConfig {
            node: Some("n2".into()),
            link: None,
            from_s: 0.0,
            to_s: 10.0,
        }],
        ..ChannelConfig::default()
    };
    let pos = [[0.0, 0.0], [1000.0, 0.0], [2000.0, 0.0]];
    let (m, recs) = run(&cfg, 3, 40, &at_rest(&pos), &at_tick(0, &[0, 2]));
    let r = rows(&recs);
    assert_eq!(r.len(), 3);
    // By tick: n2's sender drop at its handing (tick 0), then the attempts by delivery tick:
    // at n1 tick 15 (t_rx 1.4507), at n2 tick 22 (t_rx 2000/1500 + 0.784 = 2.117).
    assert_eq!(
        (r[0].0, r[0].1, r[0].2, r[0].4),
        (2, None, None, Some(DropReason::Outage)),
    );
    assert_eq!(r[1].1, Some(1));
    assert!(r[1].4.is_none() && close(r[1].3, 1000.0 / 1500.0 + AIR_41));
    assert_eq!((r[2].1, r[2].4), (Some(2), Some(DropReason::Outage)));
    assert!(close(r[2].3, 2000.0 / 1500.0 + AIR_41));
    let s = &m.stats().as_sender[2];
    assert_eq!((s.handed, s.transmitted), (1, 0));
}

#[test]
fn outages_are_judged_over_the_whole_sound_and_the_whole_transmission() {
    // n0 → n1 at 1500 m, handed at 0: on the air [0, 0.784), sound at n1 [1, 1.784).
    let pos = [[0.0, 0.0], [1500.0, 0.0]];
    let outage = |node: &str, from_s: f64, to_s: f64| ChannelConfig {
        outages: vec![OutageConfig {
            node: Some(node.into()),
            link: None,
            from_s,
            to_s,
        }],
        ..ChannelConfig::default()
    };
    let fate = |cfg: &ChannelConfig| {
        let (_, recs) = run(cfg, 2, 30, &at_rest(&pos), &at_tick(0, &[0]));
        assert_eq!(recs.len(), 1);
        (recs[0].dst, recs[0].reason)
    };
    // n1 deaf from 1.17 s: (1.784 − 1.17)/0.784 = 78 % of the sound; it used to be delivered
    // (judged at the first sound, 1 s).
    assert_eq!(
        fate(&outage("n1", 1.17, 10.0)),
        (Some(1), Some(DropReason::Outage))
    );
    // Deaf over [0.5, 1): ends as the sound begins (touching): delivered.
    assert_eq!(fate(&outage("n1", 0.5, 1.0)), (Some(1), None));
    // n0 mute over [0.5, 0.6), inside its transmission [0, 0.784) (it used to be judged at
    // t_tx = 0 only): not sent.
    assert_eq!(
        fate(&outage("n0", 0.5, 0.6)),
        (None, Some(DropReason::Outage))
    );
    // A link outage cuts a reception whose sound overlaps it: [1.7, 2) overlaps [1, 1.784).
    let link = ChannelConfig {
        outages: vec![OutageConfig {
            node: None,
            link: Some(["n1".into(), "n0".into()]),
            from_s: 1.7,
            to_s: 2.0,
        }],
        ..ChannelConfig::default()
    };
    assert_eq!(fate(&link), (Some(1), Some(DropReason::Outage)));
}

#[test]
fn any_overlap_counts_even_below_a_millisecond() {
    // 1 Mbit/s: a 41-byte packet is on the air (328 + 64)/1e6 = 0.392 ms. n0 and n2 at 150 m
    // either side of n1 (300 m apart: out of range, 200 m) talk at 0: both sounds are
    // [0.1, 0.100392) at n1, fully overlapping: two collisions (the 1 ms tolerance delivered
    // both).
    let cfg = ChannelConfig {
        bitrate_bps: 1e6,
        max_range_m: 200.0,
        ..ChannelConfig::default()
    };
    let pos = [[-150.0, 0.0], [0.0, 0.0], [150.0, 0.0]];
    let (_, recs) = run(&cfg, 3, 10, &at_rest(&pos), &at_tick(0, &[0, 2]));
    let at1: Vec<_> = rows(&recs).into_iter().filter(|r| r.1 == Some(1)).collect();
    assert_eq!(at1.len(), 2);
    for r in &at1 {
        assert_eq!(r.4, Some(DropReason::Collision));
        assert!(close(r.3, 0.1 + 0.000392));
    }
}

#[test]
fn an_unlinked_interferer_is_remembered_until_nothing_can_overlap_it() {
    // 1 Mbit/s (0.392 ms packets); only the edge n0–n1. n2, 240 m from n1, talks at tick 0:
    // its sound at n1 is [0.16, 0.160392), with no attempt to hold it. n0, 90 m from n1, talks
    // at tick 1 (0.1 s): sound [0.1 + 0.06, ...) = the same interval: a collision. The old
    // horizon (window end − a 1024-byte airtime, 0.2 − 0.008 s) forgot n2's sound first.
    let cfg = ChannelConfig {
        bitrate_bps: 1e6,
        graph: GraphKind::Edges,
        edges: vec![["n0".into(), "n1".into()]],
        ..ChannelConfig::default()
    };
    let pos = [[90.0, 0.0], [0.0, 0.0], [-240.0, 0.0]];
    let sends = |k: u64| match k {
        0 => vec![(2, packet())],
        1 => vec![(0, packet())],
        _ => vec![],
    };
    let (_, recs) = run(&cfg, 3, 10, &at_rest(&pos), &sends);
    let r = rows(&recs);
    assert_eq!(r.len(), 1, "n2 is linked to nobody; n0 to n1 only");
    assert_eq!(
        (r[0].0, r[0].1, r[0].4),
        (0, Some(1), Some(DropReason::Collision))
    );
    assert!(close(r[0].2, 0.1) && close(r[0].3, 0.16 + 0.000392));
}

#[test]
fn nothing_starts_on_the_air_after_the_mission_ends() {
    // 30 ticks (3 s). n0 hands 5 packets at 2 s: back to back they would start at 2, 2.784,
    // 3.568, 4.352, 5.136; the last three start after the end: sender drops `in_flight`, not
    // transmitted. n1 at 150 m: the first arrives 2.1 + 0.784 = 2.884 (tick 29, delivered),
    // the second at 2.784 + 0.884 = 3.668, after the end: `in_flight` in the water.
    let pos = [[0.0, 0.0], [150.0, 0.0]];
    let sends = |k: u64| {
        if k == 20 {
            (0..5).map(|_| (0, packet())).collect()
        } else {
            vec![]
        }
    };
    let (m, recs) = run(&ChannelConfig::default(), 2, 30, &at_rest(&pos), &sends);
    let s = &m.stats().as_sender[0];
    assert_eq!((s.handed, s.transmitted), (5, 2));
    assert_eq!(s.sender_drops.get(DropReason::InFlight), 3);
    let r = rows(&recs);
    assert_eq!(r.len(), 5);
    // At tick 20 the three sender drops; at tick 29 the first delivery; at the end the second.
    assert!(r[..3]
        .iter()
        .all(|x| x.1.is_none() && x.2.is_none() && x.4 == Some(DropReason::InFlight)));
    assert!(r[3].4.is_none() && close(r[3].3, 2.884));
    assert!(r[4].4 == Some(DropReason::InFlight) && close(r[4].3, 3.668));
}

#[test]
fn the_receiver_moves_during_the_first_tick_too() {
    // n1 starts 1500 m from n0 and moves away at 10 m/s from t = 0: the sound of a packet
    // handed at tick 0 meets it at t = (1500 + 10 t)/1500, t = 1500/1490 s (it used to be
    // taken for stationary at tick 0: 1 s). t_rx = 1500/1490 + 0.784.
    let track = |i: usize, k: i64| {
        if i == 0 {
            ([0.0, 0.0], [0.0; 2])
        } else {
            let t = (k + 1) as f64 * DT;
            ([1500.0 + 10.0 * t, 0.0], [10.0, 0.0])
        }
    };
    let (_, recs) = run(&ChannelConfig::default(), 2, 30, &track, &at_tick(0, &[0]));
    assert_eq!(recs.len(), 1);
    assert!(recs[0].reason.is_none());
    let t_rx = recs[0].t_rx.unwrap();
    assert!((t_rx - (1500.0 / 1490.0 + AIR_41)).abs() < 1e-8, "{t_rx}");
}

#[test]
fn a_reception_waits_until_no_unknown_transmission_can_overlap_it() {
    // n0 → n1 at 1500 m, handed at 0: sound [1, 1.784), t_rx 1.784, delivery tick 18. While a
    // node may still hand a packet at tick 17 (1.7 s < 1.784) it cannot be judged; once no node
    // can before tick 18 (1.8 s) it can.
    let pos = [[0.0, 0.0], [1500.0, 0.0]];
    let mut specs = names(2);
    specs[1].initial_position_m = pos[1];
    let mut m = LinkModel::new(&ChannelConfig::default(), &specs, DT, 7);
    let up0 = [TickReport {
        packets: vec![packet()],
        position_m: pos[0],
        velocity_mps: [0.0; 2],
    }];
    let up1 = [TickReport {
        position_m: pos[1],
        ..TickReport::default()
    }];
    m.ingest_window(0, 1, &[Some(&up0[..]), Some(&up1[..])]);
    // n1 may send from tick 17: its own transmission could overlap (half-duplex).
    assert_eq!(m.first_blocked_delivery(&[u64::MAX, 17]), Some(18));
    assert_eq!(m.first_blocked_delivery(&[u64::MAX, 1]), Some(18));
    assert_eq!(m.first_blocked_delivery(&[u64::MAX, 18]), None);
    // The sender's own later packets never interfere with it: n0 sending soon blocks nothing.
    assert_eq!(m.first_blocked_delivery(&[1, u64::MAX]), None);
    assert_eq!(m.first_blocked_delivery(&[u64::MAX, u64::MAX]), None);
}

#[test]
fn a_third_node_can_interfere_and_an_out_of_range_reception_never_waits() {
    // n0 → n1 at 1500 m (sound [1, 1.784), tick 18) and n0 → n2 at 6000 m: out of range
    // (5000 m), decided before any overlap. n2 may send from tick 5: it could interfere at n1.
    let mut specs = names(3);
    specs[1].initial_position_m = [1500.0, 0.0];
    specs[2].initial_position_m = [6000.0, 0.0];
    let mut m = LinkModel::new(&ChannelConfig::default(), &specs, DT, 7);
    let ups: Vec<Vec<TickReport>> = (0..3)
        .map(|i| {
            vec![TickReport {
                packets: if i == 0 { vec![packet()] } else { vec![] },
                position_m: specs[i].initial_position_m,
                velocity_mps: [0.0; 2],
            }]
        })
        .collect();
    let reports: Vec<Option<&[TickReport]>> = ups.iter().map(|u| Some(u.as_slice())).collect();
    m.ingest_window(0, 1, &reports);
    assert_eq!(m.first_blocked_delivery(&[1, u64::MAX, 5]), Some(18));
    assert_eq!(m.first_blocked_delivery(&[1, u64::MAX, 18]), None);
}

#[test]
fn a_sealed_collision_does_not_wait_but_a_possible_half_duplex_does() {
    // n0 and n2 talk at tick 0, 1000 m either side of n1, out of range of each other
    // (1500 m): both sounds at n1 are [2/3, 2/3 + 0.784), t_rx 1.4507, delivery tick 15; the
    // attempts n0 → n2 and n2 → n0 (2000 m) are out of range.
    let cfg = ChannelConfig {
        max_range_m: 1500.0,
        ..ChannelConfig::default()
    };
    let mut specs = names(3);
    specs[1].initial_position_m = [1000.0, 0.0];
    specs[2].initial_position_m = [2000.0, 0.0];
    let mut m = LinkModel::new(&cfg, &specs, DT, 7);
    let ups: Vec<Vec<TickReport>> = (0..3)
        .map(|i| {
            vec![TickReport {
                packets: if i == 1 { vec![] } else { vec![packet()] },
                position_m: specs[i].initial_position_m,
                velocity_mps: [0.0; 2],
            }]
        })
        .collect();
    let reports: Vec<Option<&[TickReport]>> = ups.iter().map(|u| Some(u.as_slice())).collect();
    m.ingest_window(0, 1, &reports);
    // Both already collide; n1 never sends: nothing later can change that.
    assert_eq!(m.first_blocked_delivery(&[1, u64::MAX, 1]), None);
    // n1 may send at tick 5 (0.5 s, inside the sounds): they could become half-duplex.
    assert_eq!(m.first_blocked_delivery(&[1, 5, 1]), Some(15));
    // From tick 15 (1.5 s) on its own sends come too late to overlap.
    assert_eq!(m.first_blocked_delivery(&[1, 15, 1]), None);
}

#[test]
fn a_waiting_packet_that_may_be_superseded_seals_nothing() {
    // n1 hands two packets at tick 0: on the air [0, 0.784), then waiting for [0.784, 1.568).
    // n0, 1500 m away, talks at 0: its sound at n1 is [1, 1.784), t_rx 1.784, tick 18,
    // overlapping n1's waiting packet: half-duplex as things stand. With FIFO queues that is
    // sealed; with `queue_policy = "newest"` a packet n1 hands before 0.784 s (it may from
    // tick 5) would take the waiting one back, so the reception must wait.
    let run_with = |queue_policy| {
        let cfg = ChannelConfig {
            queue_policy,
            ..ChannelConfig::default()
        };
        let mut specs = names(2);
        specs[1].initial_position_m = [1500.0, 0.0];
        let mut m = LinkModel::new(&cfg, &specs, DT, 7);
        let ups: Vec<Vec<TickReport>> = (0..2)
            .map(|i| {
                vec![TickReport {
                    packets: vec![packet(); 1 + i],
                    position_m: specs[i].initial_position_m,
                    velocity_mps: [0.0; 2],
                }]
            })
            .collect();
        let reports: Vec<Option<&[TickReport]>> = ups.iter().map(|u| Some(u.as_slice())).collect();
        m.ingest_window(0, 1, &reports);
        m.first_blocked_delivery(&[u64::MAX, 5])
    };
    assert_eq!(run_with(crate::config::QueuePolicy::Fifo), None);
    assert_eq!(run_with(crate::config::QueuePolicy::Newest), Some(18));
}
