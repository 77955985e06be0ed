//! Fuzzing of the frames between Shoal's own processes and of acoustic packets (issue 24):
//! any bytes decode to an error or a value, never a panic, and never an allocation the size
//! of a forged length (a `Vec` length of 2^60 in a frame must fail, not abort the process).
//! Random bytes and valid frames damaged; a fixed seed (`PROPTEST_CASES` runs more); a
//! failure is kept by proptest under `proptest-regressions/`: commit that file.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use shoal_agents::message::{decode_packet, encode_padded, Message};
use shoal_base::codec;
use shoal_runtime::frames::{Delivery, Downlink, Hello, TickReport, Uplink};

fn config() -> Config {
    Config {
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|c| c.parse().ok())
            .unwrap_or(512),
        rng_seed: RngSeed::Fixed(0x50a1_f023),
        ..Config::default()
    }
}

fn valid_frames() -> Vec<Vec<u8>> {
    let m = Message::Coordination {
        stamp_s: 1.5,
        gamma: 0.25,
        gamma_rate: 0.01,
    };
    let down = Downlink {
        window_start: 40,
        window_len: 3,
        deliveries: vec![Delivery {
            tick: 41,
            src: 2,
            seq: 9,
            t_tx: 3.9,
            t_rx: 4.05,
            bytes: encode_padded(&m, 32),
        }],
        oracle: vec![],
    };
    let up = Uplink {
        window_start: 40,
        ticks: vec![TickReport {
            packets: vec![encode_padded(&m, 0)],
            position_m: [1.0, 2.0],
            velocity_mps: [0.5, 0.0],
        }],
        quiet_until: 45,
        quiet_despite_receptions: true,
        min_packet_bytes: 12,
    };
    vec![
        codec::encode(&down),
        codec::encode(&up),
        codec::encode(&Hello { pid: 4242 }),
        encode_padded(&m, 32),
    ]
}

fn decode_all(bytes: &[u8]) {
    let _ = codec::decode::<Downlink>(bytes);
    let _ = codec::decode::<Uplink>(bytes);
    let _ = codec::decode::<Hello>(bytes);
    let _ = decode_packet(bytes);
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        decode_all(&bytes);
    }

    #[test]
    fn damaged_valid_frames_never_panic(
        which in 0usize..4,
        cut in any::<prop::sample::Index>(),
        flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..6),
        tail in proptest::collection::vec(any::<u8>(), 0..24),
    ) {
        let mut bytes = valid_frames().swap_remove(which);
        for (at, b) in &flips {
            let i = at.index(bytes.len());
            bytes[i] ^= b;
        }
        bytes.truncate(cut.index(bytes.len() + 1));
        bytes.extend_from_slice(&tail);
        decode_all(&bytes);
    }
}

#[test]
fn a_forged_length_is_an_error_not_an_allocation() {
    // window_start 0, window_len 1, then a deliveries length of u64::MAX (varint 0xFF + 8).
    let mut forged = vec![0u8, 1u8, 0xFF];
    forged.extend_from_slice(&u64::MAX.to_le_bytes());
    assert!(codec::decode::<Downlink>(&forged).is_err());
    let mut forged = vec![0u8, 0xFF];
    forged.extend_from_slice(&(1u64 << 60).to_le_bytes());
    assert!(codec::decode::<Uplink>(&forged).is_err());
}

#[test]
fn the_valid_frames_decode() {
    let f = valid_frames();
    assert!(codec::decode::<Downlink>(&f[0]).is_ok());
    assert!(codec::decode::<Uplink>(&f[1]).is_ok());
    assert!(codec::decode::<Hello>(&f[2]).is_ok());
    assert!(decode_packet(&f[3]).is_ok());
}
