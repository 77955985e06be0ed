//! The in-process driver hands frames over as values instead of through their bytes: that is
//! exact only because the byte encoding is lossless. This checks it on awkward values.

use shoal_base::codec;
use shoal_runtime::frames::{Delivery, Downlink, OracleState, TickReport, Uplink};

const AWKWARD: [f64; 6] = [0.1, -0.0, 1e-300, f64::MAX, 22.700000000000003, 5e-324];

#[test]
fn frames_survive_their_byte_encoding_unchanged() {
    let down = Downlink {
        window_start: u64::MAX - 7,
        window_len: 64,
        deliveries: AWKWARD
            .iter()
            .enumerate()
            .map(|(i, &t)| Delivery {
                tick: i as u64,
                src: u32::MAX - i as u32,
                seq: i as u32 * 1000,
                t_tx: t,
                t_rx: -t,
                bytes: vec![i as u8; i * 100],
            })
            .collect(),
        oracle: vec![OracleState {
            node: 3,
            position_m: [AWKWARD[0], AWKWARD[2]],
            velocity_mps: [AWKWARD[4], AWKWARD[1]],
        }],
    };
    let back: Downlink = codec::decode(&codec::encode(&down)).unwrap();
    assert_eq!(back, down);
    // -0.0 == 0.0 for PartialEq: compare the bits too.
    for (a, b) in back.deliveries.iter().zip(&down.deliveries) {
        assert_eq!(a.t_tx.to_bits(), b.t_tx.to_bits());
        assert_eq!(a.t_rx.to_bits(), b.t_rx.to_bits());
    }
    let up = Uplink {
        window_start: 9,
        ticks: AWKWARD
            .iter()
            .map(|&x| TickReport {
                packets: vec![vec![0xFF; 3], vec![]],
                position_m: [x, -x],
                velocity_mps: [x / 3.0, x * 0.5],
            })
            .collect(),
        quiet_until: u64::MAX,
        quiet_despite_receptions: true,
        min_packet_bytes: 41,
    };
    let back: Uplink = codec::decode(&codec::encode(&up)).unwrap();
    assert_eq!(back, up);
    for (a, b) in back.ticks.iter().zip(&up.ticks) {
        assert_eq!(
            a.position_m.map(f64::to_bits),
            b.position_m.map(f64::to_bits)
        );
    }
}
