use super::*;
use crate::config::{BurstConfig, OutageConfig};

const DT: f64 = 0.1;

/// A 41-byte packet (the size of a vehicle's State message); the channel sees only its size.
fn state_packet(x: f64) -> Vec<u8> {
    let mut p = vec![0u8; 41];
    p[1..9].copy_from_slice(&x.to_le_bytes());
    p
}

fn specs(positions: &[[f64; 2]]) -> Vec<NodeSpec> {
    positions
        .iter()
        .enumerate()
        .map(|(i, p)| NodeSpec {
            name: format!("n{i}"),
            initial_position_m: *p,
        })
        .collect()
}

/// Nodes at rest; `sends[k]` lists (node, packet) handed at tick k. Runs `ticks` ticks one tick
/// per window and returns every record.
fn run_static(
    cfg: &ChannelConfig,
    positions: &[[f64; 2]],
    ticks: u64,
    sends: &dyn Fn(u64) -> Vec<(usize, Vec<u8>)>,
) -> (LinkModel, Vec<PacketRecord>) {
    let mut m = LinkModel::new(cfg, &specs(positions), DT, 7);
    m.set_end_tick(ticks);
    let mut records = Vec::new();
    let w = safe_window_ticks(cfg, DT, 64) as u64;
    let mut k0 = 0;
    while k0 < ticks {
        let len = w.min(ticks - k0);
        let due = m.finalise_until(k0 + len);
        for (i, d) in due.iter().enumerate() {
            for x in d {
                assert!(
                    x.tick >= k0 && x.tick < k0 + len,
                    "delivery outside its window"
                );
                assert_eq!(x.bytes.len(), x.bytes.len());
                let _ = i;
            }
        }
        let mut ups: Vec<Vec<TickReport>> =
            vec![vec![TickReport::default(); len as usize]; positions.len()];
        for k in 0..len {
            for (i, up) in ups.iter_mut().enumerate() {
                up[k as usize].position_m = positions[i];
            }
            for (i, p) in sends(k0 + k) {
                ups[i][k as usize].packets.push(p);
            }
        }
        let reports: Vec<Option<&[TickReport]>> = ups.iter().map(|u| Some(u.as_slice())).collect();
        m.ingest_window(k0, len as u32, &reports);
        records.extend(m.drain_records());
        k0 += len;
    }
    m.finish(ticks);
    records.extend(m.drain_records());
    (m, records)
}

fn reasons(records: &[PacketRecord], dst: u32) -> Vec<Option<DropReason>> {
    records
        .iter()
        .filter(|r| r.dst == Some(dst))
        .map(|r| r.reason)
        .collect()
}

#[test]
fn delay_and_airtime_are_exactly_the_formulas() {
    let cfg = ChannelConfig::default();
    let p = state_packet(1.0);
    let (_, recs) = run_static(&cfg, &[[0.0, 0.0], [1500.0, 0.0]], 50, &|k| {
        if k == 0 {
            vec![(0, state_packet(1.0))]
        } else {
            vec![]
        }
    });
    let r = recs.iter().find(|r| r.dst == Some(1)).unwrap();
    let airtime = (p.len() as f64 * 8.0 + 64.0) / 500.0;
    assert_eq!(r.reason, None);
    assert_eq!(r.t_tx, Some(0.0));
    assert!((r.t_rx.unwrap() - (1500.0 / 1500.0 + airtime)).abs() < 1e-12);
    assert_eq!(cfg.airtime_s(41), (41.0 * 8.0 + 64.0) / 500.0);
}

#[test]
fn extra_delay_shifts_latency_by_exactly_that() {
    let base = ChannelConfig::default();
    let delayed = ChannelConfig {
        extra_delay_s: 1.0,
        ..ChannelConfig::default()
    };
    let sends = |k: u64| {
        if k.is_multiple_of(10) {
            vec![(0, state_packet(k as f64))]
        } else {
            vec![]
        }
    };
    let pos = [[0.0, 0.0], [700.0, 300.0]];
    let (_, a) = run_static(&base, &pos, 200, &sends);
    let (_, b) = run_static(&delayed, &pos, 200, &sends);
    let lat = |r: &PacketRecord| r.t_rx.unwrap() - r.t_tx.unwrap();
    let delivered = |v: &[PacketRecord]| -> Vec<(u32, f64)> {
        v.iter()
            .filter(|r| r.reason.is_none())
            .map(|r| (r.seq, lat(r)))
            .collect()
    };
    let (a, b) = (delivered(&a), delivered(&b));
    assert!(a.len() >= 15);
    // The delayed run loses its last packet to the end of the mission (in flight).
    assert_eq!(a.len(), b.len() + 1);
    for ((sa, la), (sb, lb)) in a.iter().zip(&b) {
        assert_eq!(sa, sb);
        assert!((lb - la - 1.0).abs() < 1e-9);
    }
}

#[test]
fn loss_rate_is_within_binomial_bounds() {
    let cfg = ChannelConfig {
        loss: 0.3,
        ..ChannelConfig::default()
    };
    // One packet every 1 s for 10,000 s: airtime 0.784 s, so the modem never queues.
    let n = 10_000u64;
    let (_, recs) = run_static(&cfg, &[[0.0, 0.0], [100.0, 0.0]], n * 10, &|k| {
        if k.is_multiple_of(10) {
            vec![(0, state_packet(0.0))]
        } else {
            vec![]
        }
    });
    let r = reasons(&recs, 1);
    let attempts = r
        .iter()
        .filter(|x| **x != Some(DropReason::InFlight))
        .count() as f64;
    let lost = r.iter().filter(|x| **x == Some(DropReason::Loss)).count() as f64;
    let sigma = (attempts * 0.3 * 0.7).sqrt();
    assert!(
        (lost - 0.3 * attempts).abs() < 4.0 * sigma,
        "lost {lost} of {attempts}"
    );
}

#[test]
fn gilbert_elliott_mean_burst_length_is_one_over_p_bad_to_good() {
    let cfg = ChannelConfig {
        burst: Some(BurstConfig {
            p_good_to_bad: 0.05,
            p_bad_to_good: 0.25,
            loss_good: 0.0,
            loss_bad: 1.0,
        }),
        ..ChannelConfig::default()
    };
    let (_, recs) = run_static(&cfg, &[[0.0, 0.0], [100.0, 0.0]], 200_000, &|k| {
        if k.is_multiple_of(10) {
            vec![(0, state_packet(0.0))]
        } else {
            vec![]
        }
    });
    let r = reasons(&recs, 1);
    let mut bursts = Vec::new();
    let mut run = 0;
    for x in &r {
        if *x == Some(DropReason::Burst) {
            run += 1;
        } else if run > 0 {
            bursts.push(run);
            run = 0;
        }
    }
    let mean = bursts.iter().sum::<usize>() as f64 / bursts.len() as f64;
    assert!(bursts.len() > 500);
    assert!((mean - 4.0).abs() < 0.3, "mean burst {mean}");
    // Stationary share of the bad state: p_gb / (p_gb + p_bg) = 1/6.
    let share = r.iter().filter(|x| **x == Some(DropReason::Burst)).count() as f64 / r.len() as f64;
    assert!((share - 1.0 / 6.0).abs() < 0.02, "bad share {share}");
}

#[test]
fn a_transmitting_receiver_is_deaf() {
    let cfg = ChannelConfig::default();
    // Both talk at t = 0, 150 m apart: each arrives at the other while it is still on the air.
    let (_, recs) = run_static(&cfg, &[[0.0, 0.0], [150.0, 0.0]], 30, &|k| {
        if k == 0 {
            vec![(0, state_packet(0.0)), (1, state_packet(1.0))]
        } else {
            vec![]
        }
    });
    assert_eq!(reasons(&recs, 0), vec![Some(DropReason::HalfDuplex)]);
    assert_eq!(reasons(&recs, 1), vec![Some(DropReason::HalfDuplex)]);
}

#[test]
fn overlapping_arrivals_collide_unless_switched_off() {
    // Nodes 0 and 2 talk at once, equidistant from the silent node 1; they are out of range of
    // each other, so half-duplex plays no part.
    let pos = [[0.0, 0.0], [1000.0, 0.0], [2000.0, 0.0]];
    let cfg = ChannelConfig {
        max_range_m: 1500.0,
        ..ChannelConfig::default()
    };
    let sends = |k: u64| {
        if k == 0 {
            vec![(0, state_packet(0.0)), (2, state_packet(2.0))]
        } else {
            vec![]
        }
    };
    let (_, recs) = run_static(&cfg, &pos, 40, &sends);
    assert_eq!(reasons(&recs, 1), vec![Some(DropReason::Collision); 2]);
    let (_, recs) = run_static(
        &ChannelConfig {
            collisions: false,
            ..cfg.clone()
        },
        &pos,
        40,
        &sends,
    );
    assert_eq!(reasons(&recs, 1), vec![None, None]);
    // Sound ignores the graph: a transmitter node 1 may not decode still jams it.
    let cfg = ChannelConfig {
        graph: crate::config::GraphKind::Edges,
        edges: vec![["n0".into(), "n1".into()]],
        ..cfg
    };
    let (_, recs) = run_static(&cfg, &pos, 40, &sends);
    assert_eq!(reasons(&recs, 1), vec![Some(DropReason::Collision)]);
}

#[test]
fn full_queue_drops_at_the_sender() {
    let cfg = ChannelConfig {
        queue_capacity: 2,
        ..ChannelConfig::default()
    };
    let (m, recs) = run_static(&cfg, &[[0.0, 0.0], [10.0, 0.0]], 100, &|k| {
        if k == 0 {
            (0..5).map(|i| (0, state_packet(i as f64))).collect()
        } else {
            vec![]
        }
    });
    let s = &m.stats().as_sender[0];
    assert_eq!((s.handed, s.transmitted), (5, 3));
    assert_eq!(s.sender_drops.get(DropReason::QueueFull), 2);
    // The queued ones go out back to back.
    let tx: Vec<f64> = recs
        .iter()
        .filter(|r| r.dst == Some(1))
        .map(|r| r.t_tx.unwrap())
        .collect();
    let a = cfg.airtime_s(state_packet(0.0).len());
    assert_eq!(tx.len(), 3);
    assert!((tx[1] - a).abs() < 1e-12 && (tx[2] - 2.0 * a).abs() < 1e-12);
    assert_eq!(reasons(&recs, 1), vec![None; 3]);
}

#[test]
fn range_and_outage_and_malformed_are_reasons() {
    let cfg = ChannelConfig {
        max_range_m: 500.0,
        outages: vec![OutageConfig {
            node: None,
            link: Some(["n0".into(), "n1".into()]),
            from_s: 5.0,
            to_s: 10.0,
        }],
        ..ChannelConfig::default()
    };
    let (_, recs) = run_static(
        &cfg,
        &[[0.0, 0.0], [100.0, 0.0], [900.0, 0.0]],
        200,
        &|k| match k {
            0 => vec![(0, state_packet(0.0))],
            60 => vec![(0, state_packet(0.0))],
            120 => vec![(0, Vec::new())],
            _ => vec![],
        },
    );
    assert_eq!(
        reasons(&recs, 1),
        vec![
            None,
            Some(DropReason::Outage),
            Some(DropReason::DecodeError)
        ]
    );
    assert_eq!(reasons(&recs, 2), vec![Some(DropReason::Range); 3]);
}

#[test]
fn every_packet_is_accounted_for() {
    let cfg = ChannelConfig {
        loss: 0.2,
        jitter_s: 0.3,
        queue_capacity: 1,
        burst: Some(BurstConfig {
            p_good_to_bad: 0.1,
            p_bad_to_good: 0.5,
            loss_good: 0.0,
            loss_bad: 0.8,
        }),
        max_range_m: 1200.0,
        ..ChannelConfig::default()
    };
    let pos = [[0.0, 0.0], [300.0, 0.0], [0.0, 900.0], [1100.0, 400.0]];
    let (m, recs) = run_static(&cfg, &pos, 3000, &|k| {
        (0..4)
            .filter(|i| (k + 3 * *i as u64).is_multiple_of(7))
            .map(|i| (i, state_packet(k as f64)))
            .collect()
    });
    let st = m.stats();
    for i in 0..4 {
        let s = &st.as_sender[i];
        assert_eq!(s.handed, s.transmitted + s.sender_drops.total());
        // Complete graph: every transmission gives 3 attempts.
        let sent_attempts: u64 = (0..4).map(|j| st.link(i, j).attempts).sum();
        assert_eq!(sent_attempts, 3 * s.transmitted);
        let r = &st.as_receiver[i];
        assert_eq!(r.attempts, r.delivered + r.dropped());
        for j in 0..4 {
            let l = &st.link(i, j);
            assert_eq!(l.attempts, l.delivered + l.dropped());
        }
    }
    let rows = recs.len() as u64;
    let total: u64 = (0..4)
        .map(|i| st.as_receiver[i].attempts + st.as_sender[i].sender_drops.total())
        .sum();
    assert_eq!(rows, total);
    assert!(
        st.as_sender.iter().any(|s| !s.sender_drops.is_empty()),
        "the queue was exercised"
    );
}

#[test]
fn safe_window_covers_the_minimum_latency() {
    let cfg = ChannelConfig::default();
    // 72 bits at 500 bit/s = 0.144 s: two ticks of 0.1 s.
    assert_eq!(safe_window_ticks(&cfg, 0.1, 64), 2);
    let cfg = ChannelConfig {
        extra_delay_s: 1.0,
        ..cfg
    };
    assert_eq!(safe_window_ticks(&cfg, 0.1, 64), 12);
    assert_eq!(safe_window_ticks(&cfg, 0.1, 5), 5);
    let fast = ChannelConfig {
        bitrate_bps: 1e6,
        ..ChannelConfig::default()
    };
    assert_eq!(safe_window_ticks(&fast, 0.1, 64), 1);
    assert_eq!(tick_at_or_after(0.30000000000000004, 0.1), 3);
    assert_eq!(tick_at_or_after(0.31, 0.1), 4);
}

#[test]
fn too_long_packets_are_refused_at_the_sender() {
    let cfg = ChannelConfig {
        max_payload_bytes: 32,
        ..ChannelConfig::default()
    };
    let (m, recs) = run_static(&cfg, &[[0.0, 0.0], [100.0, 0.0]], 30, &|k| {
        if k == 0 {
            vec![(0, state_packet(0.0))]
        } else {
            vec![]
        }
    });
    assert_eq!(
        m.stats().as_sender[0].sender_drops.get(DropReason::TooLong),
        1
    );
    assert_eq!(recs.len(), 1);
}

fn busy_fleet(mac: crate::config::Mac) -> ChannelStats {
    // Six nodes 300 m apart in a line, each handing a packet every 2 s at random-ish phases.
    // TDMA: 2 s slots whose last 1.2 s are guard: a 0.784 s packet plus up to 1 s of
    // propagation over the 1.5 km fleet ends inside its own slot everywhere.
    let cfg = ChannelConfig {
        mac,
        queue_capacity: 50,
        ..ChannelConfig::default()
    };
    let pos: Vec<[f64; 2]> = (0..6).map(|i| [300.0 * i as f64, 0.0]).collect();
    let (m, _) = run_static(&cfg, &pos, 6000, &|k| {
        (0..6usize)
            .filter(|i| (k + 7 * *i as u64 * *i as u64).is_multiple_of(20))
            .map(|i| (i, state_packet(k as f64)))
            .collect()
    });
    m.stats().clone()
}

fn drops(st: &ChannelStats, reason: DropReason) -> u64 {
    st.as_receiver.iter().map(|c| c.drops.get(reason)).sum()
}

#[test]
fn tdma_never_collides_and_csma_collides_less_than_aloha() {
    use crate::config::{Mac, TdmaConfig};
    let slots = TdmaConfig {
        slot_s: 2.0,
        guard_s: 1.2,
        order: vec![],
    };
    let (aloha, csma, tdma) = (
        busy_fleet(Mac::default()),
        busy_fleet(Mac::Csma(Default::default())),
        busy_fleet(Mac::Tdma(slots)),
    );
    let bad = |s: &ChannelStats| drops(s, DropReason::Collision) + drops(s, DropReason::HalfDuplex);
    assert!(
        bad(&aloha) > 100,
        "the load collides under ALOHA: {}",
        bad(&aloha)
    );
    assert_eq!(
        bad(&tdma),
        0,
        "TDMA: slots of 2 s with a 1.2 s guard over at most 1.5 km"
    );
    assert!(
        bad(&csma) < bad(&aloha),
        "CSMA {} vs ALOHA {}",
        bad(&csma),
        bad(&aloha)
    );
    let delivered = |s: &ChannelStats| s.as_receiver.iter().map(|c| c.delivered).sum::<u64>();
    assert!(delivered(&tdma) > delivered(&aloha));
}

#[test]
fn bit_errors_rise_with_range_and_fall_with_source_level() {
    use crate::config::Modulation;
    let cfg = |sl: f64| ChannelConfig {
        modulation: Modulation::Fsk,
        source_level_db: sl,
        max_range_m: 1e5,
        ..ChannelConfig::default()
    };
    let per_at = |c: &ChannelConfig, d: f64| c.per(c.received_level_db(d) - c.band_noise_db(), 25);
    let c = cfg(150.0);
    let pers: Vec<f64> = [100.0, 500.0, 1000.0, 2000.0, 4000.0]
        .iter()
        .map(|d| per_at(&c, *d))
        .collect();
    assert!(
        pers.windows(2).all(|w| w[1] >= w[0]) && pers[0] < 0.01 && pers[4] > 0.5,
        "{pers:?}"
    );
    // Where the weak source is losing packets, a 20 dB louder one loses fewer.
    let d = (1..200)
        .map(|k| k as f64 * 50.0)
        .find(|d| per_at(&c, *d) > 0.05)
        .unwrap();
    assert!(per_at(&cfg(170.0), d) < per_at(&c, d), "at {d} m");
    // And in the model: a far receiver loses packets as bit_error, a near one does not.
    let (_, recs) = run_static(&c, &[[0.0, 0.0], [200.0, 0.0], [4000.0, 0.0]], 4000, &|k| {
        if k % 10 == 0 {
            vec![(0, state_packet(0.0))]
        } else {
            vec![]
        }
    });
    let bit = |d: u32| {
        recs.iter()
            .filter(|r| r.dst == Some(d) && r.reason == Some(DropReason::BitError))
            .count()
    };
    assert_eq!(bit(1), 0);
    assert!(bit(2) > 300, "{}", bit(2));
}

#[test]
fn newest_queue_policy_supersedes_waiting_packets() {
    let cfg = ChannelConfig {
        queue_policy: crate::config::QueuePolicy::Newest,
        ..ChannelConfig::default()
    };
    // Five packets at once: the first goes on the air, each later one replaces the waiting one.
    let (m, recs) = run_static(&cfg, &[[0.0, 0.0], [10.0, 0.0]], 100, &|k| {
        if k == 0 {
            (0..5).map(|i| (0, state_packet(i as f64))).collect()
        } else {
            vec![]
        }
    });
    let s = &m.stats().as_sender[0];
    assert_eq!((s.handed, s.transmitted), (5, 2));
    assert_eq!(s.sender_drops.get(DropReason::Superseded), 3);
    let delivered: Vec<u32> = recs
        .iter()
        .filter(|r| r.dst == Some(1) && r.reason.is_none())
        .map(|r| r.seq)
        .collect();
    assert_eq!(delivered, vec![0, 4], "the first and the newest");
    assert_eq!(recs.len(), 2 + 3);
}

#[test]
fn superseded_packets_are_recorded_even_when_nobody_was_to_hear_them() {
    // Node 0 is linked to nobody (an empty edge list): five packets at tick 0, the first on the
    // air at 0 (0.784 s), each later one replacing the one waiting. Nothing is received, but
    // the three superseded packets (seq 1, 2, 3) are rows of packets.csv all the same.
    let cfg = ChannelConfig {
        queue_policy: crate::config::QueuePolicy::Newest,
        graph: crate::config::GraphKind::Edges,
        edges: vec![],
        ..ChannelConfig::default()
    };
    let (m, recs) = run_static(&cfg, &[[0.0, 0.0], [10.0, 0.0]], 100, &|k| {
        if k == 0 {
            (0..5).map(|i| (0, state_packet(i as f64))).collect()
        } else {
            vec![]
        }
    });
    let s = &m.stats().as_sender[0];
    assert_eq!(s.sender_drops.get(DropReason::Superseded), 3);
    let superseded: Vec<(u32, f64, u32)> = recs
        .iter()
        .filter(|r| r.reason == Some(DropReason::Superseded))
        .map(|r| (r.seq, r.t_handed, r.bytes))
        .collect();
    assert_eq!(superseded, vec![(1, 0.0, 41), (2, 0.0, 41), (3, 0.0, 41)]);
    assert_eq!(
        recs.len(),
        3,
        "no reception attempts: node 0 is linked to nobody"
    );
}
