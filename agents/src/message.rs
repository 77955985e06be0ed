//! The messages vehicles and targets say to each other through the water, and their encoding.
//!
//! The channel never looks inside a packet: it charges airtime for its encoded size (Shoal's
//! one codec, [`shoal_base::codec`]) and delivers its bytes. A receiving node decodes them;
//! bytes that do not decode are counted as its `decode_errors`.
//!
//! A node may pad its messages (`min_payload_bytes` of a `[[vehicle]]` or `[[target]]`): the
//! encoding is followed by zero bytes up to that size ([`encode_padded`]), so that a peer's
//! workload (say, 64-byte packets) can be expressed; airtime is charged for the padded size.
//! The receiver decodes the message and accepts only zeros after it ([`decode_packet`]).

use serde::{Deserialize, Serialize};
pub use shoal_base::codec::{decode, encode, DecodeError};

/// What a node says to another node through the water.
///
/// Later issues add variants (coordination state, target reports); the channel never looks
/// inside beyond checking that a packet decodes (the modem's CRC, in effect).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Message {
    /// A node's navigation state as the node itself believes it (position in m, heading in rad,
    /// speed in m/s), stamped with the sender's time of measurement in s.
    State {
        stamp_s: f64,
        x_m: f64,
        y_m: f64,
        heading_rad: f64,
        speed_mps: f64,
    },
    /// A vehicle's coordination state (thesis ch. 4): its path parameter gamma and the rate
    /// gamma' = v_r + v_c it is applying, stamped with the sender's time, s.
    Coordination {
        stamp_s: f64,
        gamma: f64,
        gamma_rate: f64,
    },
    /// The heading phi of a tracker's virtual vehicle, the exosystem (5.3)–(5.4), or of the
    /// vehicle itself in the heading-feedback variant (section 5.5), rad.
    Exosystem { stamp_s: f64, phi_rad: f64 },
    /// A tracker's cross-track error to the moving path, m, for the formation error (6.13).
    CrossTrack { stamp_s: f64, error_m: f64 },
    /// The formation cross-track error (6.13), m, relayed by the leading tracker to the target
    /// (Algorithm 1).
    FormationError { stamp_s: f64, error_m: f64 },
}

impl Message {
    /// What the message is for, as `summary.json` counts a node's broadcasts by kind:
    /// `state` (navigation state), `coordination` (the path parameter of ch. 4: what an
    /// event-triggered policy and its threshold k_c decide), `exosystem` (ch. 5) and
    /// `tracking` (Algorithm 1's cross-track and formation-error reports, ch. 6).
    pub fn kind(&self) -> &'static str {
        match self {
            Message::State { .. } => "state",
            Message::Coordination { .. } => "coordination",
            Message::Exosystem { .. } => "exosystem",
            Message::CrossTrack { .. } | Message::FormationError { .. } => "tracking",
        }
    }
}

/// `m` encoded, followed by zero bytes up to `min_payload_bytes` (no padding when the
/// encoding is already that long, or for 0): what the node hands its modem.
pub fn encode_padded(m: &Message, min_payload_bytes: usize) -> Vec<u8> {
    let mut bytes = encode(m);
    if bytes.len() < min_payload_bytes {
        bytes.resize(min_payload_bytes, 0);
    }
    bytes
}

/// Decode a received packet: a message, then nothing but zero padding ([`encode_padded`]).
/// Truncation, a bad tag or any non-zero byte after the message is an error.
pub fn decode_packet(bytes: &[u8]) -> Result<Message, DecodeError> {
    let (m, used) = shoal_base::codec::decode_prefix::<Message>(bytes)?;
    if bytes[used..].iter().all(|&b| b == 0) {
        Ok(m)
    } else {
        Err(DecodeError(format!(
            "non-zero bytes in the {} bytes after a {used}-byte message",
            bytes.len() - used
        )))
    }
}

/// Encoded size of [`Message::State`] (fixed: a tag byte and five f64), bytes.
pub const STATE_MESSAGE_BYTES: usize = 41;
/// Encoded size of [`Message::Coordination`] (a tag byte and three f64), bytes.
pub const COORDINATION_MESSAGE_BYTES: usize = 25;

/// Encoded size of [`Message::Exosystem`], [`Message::CrossTrack`] and
/// [`Message::FormationError`] (a tag byte and two f64), bytes.
pub const SHORT_MESSAGE_BYTES: usize = 17;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn message_round_trips_and_size_is_stable() {
        let m = Message::State {
            stamp_s: 1.5,
            x_m: 10.0,
            y_m: -3.0,
            heading_rad: 0.25,
            speed_mps: 0.5,
        };
        let bytes = encode(&m);
        // 1-byte variant tag + 5 fixed 8-byte floats: the size the channel charges airtime for.
        assert_eq!(bytes.len(), STATE_MESSAGE_BYTES);
        assert_eq!(decode::<Message>(&bytes).unwrap(), m);
        let c = Message::Coordination {
            stamp_s: 1.0,
            gamma: 2.0,
            gamma_rate: 0.5,
        };
        assert_eq!(encode(&c).len(), COORDINATION_MESSAGE_BYTES);
        for m in [
            Message::Exosystem {
                stamp_s: 1.0,
                phi_rad: -2.0,
            },
            Message::CrossTrack {
                stamp_s: 1.0,
                error_m: 0.3,
            },
            Message::FormationError {
                stamp_s: 1.0,
                error_m: 1.3,
            },
        ] {
            assert_eq!(encode(&m).len(), SHORT_MESSAGE_BYTES);
        }
    }

    #[test]
    fn malformed_bytes_are_errors_not_panics() {
        assert!(decode::<Message>(&[]).is_err());
        assert!(decode::<Message>(&[7, 1, 2]).is_err());
        let mut bytes = encode(&Message::State {
            stamp_s: 0.0,
            x_m: 0.0,
            y_m: 0.0,
            heading_rad: 0.0,
            speed_mps: 0.0,
        });
        bytes.push(0);
        assert!(
            decode::<Message>(&bytes).is_err(),
            "trailing bytes are rejected"
        );
        bytes.truncate(10);
        assert!(decode::<Message>(&bytes).is_err(), "truncation is rejected");
        assert!(decode_packet(&bytes).is_err(), "truncation is rejected");
    }

    #[test]
    fn padded_packets_decode_to_the_same_message() {
        let m = Message::Coordination {
            stamp_s: 3.0,
            gamma: -1.0,
            gamma_rate: 0.25,
        };
        assert_eq!(encode_padded(&m, 0), encode(&m));
        assert_eq!(encode_padded(&m, 10), encode(&m), "never shortened");
        let p = encode_padded(&m, 64);
        assert_eq!(p.len(), 64);
        assert_eq!(&p[..COORDINATION_MESSAGE_BYTES], &encode(&m)[..]);
        assert!(p[COORDINATION_MESSAGE_BYTES..].iter().all(|&b| b == 0));
        assert_eq!(decode_packet(&p).unwrap(), m);
        assert_eq!(decode_packet(&encode(&m)).unwrap(), m);
        // Anything but zeros after the message is not padding.
        let mut q = p.clone();
        q[40] = 1;
        assert!(decode_packet(&q).is_err());
        // A garbage packet of the stack faults (0xFF first) never decodes, padded or not.
        let mut g = vec![0u8; 64];
        g[0] = 0xFF;
        assert!(decode_packet(&g).is_err());
    }
}
