//! Fuzzing of the external protocol's decoders (issue 24): whatever bytes an external process
//! sends, Shoal's side answers with a `ProtocolError` or a value, never a panic. Random bytes,
//! and valid frames cut, extended and with bytes flipped (the cases a buggy client makes).
//! The cases run from a fixed seed (CI is reproducible); `PROPTEST_CASES` runs more. A failure
//! is kept by proptest under `proptest-regressions/` and replayed first: commit that file.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use shoal_external::protocol::*;

fn config() -> Config {
    Config {
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|c| c.parse().ok())
            .unwrap_or(512),
        rng_seed: RngSeed::Fixed(0x50a1_f022),
        ..Config::default()
    }
}

fn valid_bodies() -> Vec<Vec<u8>> {
    let mut reply = Reply::new(
        7,
        Command::HeadingSpeed {
            heading_rad: 0.3,
            speed_mps: 0.5,
        },
    );
    reply.messages.push(Message::State {
        stamp_s: 0.7,
        x_m: 1.0,
        y_m: 2.0,
        heading_rad: 0.1,
        speed_mps: 0.5,
    });
    let tick = Tick {
        tick: 7,
        t_s: 0.7,
        measurement: Measurement {
            position_m: [1.0, 2.0],
            water_velocity_mps: [0.5, 0.0],
            heading_rad: 0.1,
            surge_mps: 0.5,
            sway_mps: 0.0,
            yaw_rate_rad_s: 0.0,
        },
        inbox: vec![Inbound {
            src: 1,
            seq: 3,
            t_tx: 0.1,
            t_rx: 0.6,
            message: reply.messages[0],
        }],
    };
    vec![
        encode_reply(&reply),
        encode_tick(&tick),
        encode_hello(NodeKind::Controller),
    ]
}

/// Every decoder on `body`: an error or a value, never a panic.
fn decode_all(body: &[u8]) {
    let _ = decode_hello(body);
    let _ = decode_welcome(body);
    let _ = decode_tick(body);
    let _ = decode_reply(body);
    let _ = decode_error_text(body);
    if let Ok((header, rest)) = parse_frame(body) {
        let _ = check_version(header.version, "the external node");
        let _ = decode_reply(rest);
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        decode_all(&bytes);
    }

    #[test]
    fn damaged_valid_frames_never_panic(
        which in 0usize..3,
        cut in any::<prop::sample::Index>(),
        flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..6),
        tail in proptest::collection::vec(any::<u8>(), 0..24),
    ) {
        let body = valid_bodies().swap_remove(which);
        let mut framed = frame(FrameKind::Reply, 1, &body);
        for (at, b) in &flips {
            let i = at.index(framed.len());
            framed[i] ^= b;
        }
        framed.truncate(cut.index(framed.len() + 1));
        framed.extend_from_slice(&tail);
        decode_all(&framed);
        let mut damaged = body.clone();
        for (at, b) in &flips {
            if !damaged.is_empty() {
                let i = at.index(damaged.len());
                damaged[i] ^= b;
            }
        }
        damaged.truncate(cut.index(damaged.len() + 1));
        decode_all(&damaged);
    }
}

#[test]
fn the_valid_frames_decode() {
    let bodies = valid_bodies();
    assert!(decode_reply(&bodies[0]).is_ok());
    assert!(decode_tick(&bodies[1]).is_ok());
    assert!(decode_hello(&bodies[2]).is_ok());
    let framed = frame(FrameKind::Reply, 1, &bodies[0]);
    let (h, rest) = parse_frame(&framed).unwrap();
    assert_eq!((h.node, rest), (1, &bodies[0][..]));
}
