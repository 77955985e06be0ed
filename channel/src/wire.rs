//! Wire types, defined once for every process.
//!
//! Two layers travel over iceoryx2:
//! * the **frame** between a node and the emulator (one per node per synchronisation window,
//!   each way): a small `#[repr(C)]` [`FrameHeader`] as iceoryx2 user header, and a bincode
//!   body ([`Uplink`] or [`Downlink`]);
//! * the **acoustic packet** a node hands its modem: an encoded [`Message`]. Its encoded size is
//!   what the channel charges airtime for, so there is exactly one encoding
//!   ([`WIRE_CONFIG`]) and every size is measured on it.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// The one bincode configuration of Shoal: little endian, variable-length integers.
/// Changing it changes every packet size and therefore every airtime.
pub const WIRE_CONFIG: bincode::config::Configuration = bincode::config::standard();

/// Upper bound on one acoustic packet, in bytes. A modem refuses anything longer.
pub const MAX_PACKET_BYTES: usize = 1024;

/// Encode a wire value with [`WIRE_CONFIG`].
pub fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    // Encoding into a Vec cannot fail for our plain-data types.
    bincode::serde::encode_to_vec(value, WIRE_CONFIG).expect("bincode encoding into a Vec")
}

/// Decode a wire value; any malformation (truncation, bad tag, trailing bytes) is an error.
pub fn decode<T: for<'de> Deserialize<'de>>(bytes: &[u8]) -> Result<T, DecodeError> {
    match bincode::serde::decode_from_slice::<T, _>(bytes, WIRE_CONFIG) {
        Ok((value, used)) if used == bytes.len() => Ok(value),
        Ok((_, used)) => Err(DecodeError(format!(
            "{} trailing bytes after a {}-byte message",
            bytes.len() - used,
            used
        ))),
        Err(e) => Err(DecodeError(e.to_string())),
    }
}

/// A packet or frame that does not decode.
#[derive(Debug, Clone, PartialEq)]
pub struct DecodeError(pub String);

impl std::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "malformed message: {}", self.0)
    }
}
impl std::error::Error for DecodeError {}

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

/// Encoded size of [`Message::State`] (fixed: a tag byte and five f64), bytes.
pub const STATE_MESSAGE_BYTES: usize = 41;
/// Encoded size of [`Message::Coordination`] (a tag byte and three f64), bytes.
pub const COORDINATION_MESSAGE_BYTES: usize = 25;

/// Encoded size of [`Message::Exosystem`], [`Message::CrossTrack`] and
/// [`Message::FormationError`] (a tag byte and two f64), bytes.
pub const SHORT_MESSAGE_BYTES: usize = 17;

/// Which frame an iceoryx2 sample carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
pub enum FrameKind {
    /// emulator → node: deliveries for a window and the grant to run it.
    #[default]
    Grant = 1,
    /// emulator → node: the run is over; finish and exit.
    Stop = 2,
    /// node → emulator: the window's packets and true positions, then the end-of-window marker.
    Report = 3,
    /// node → emulator: the node's ports exist (startup handshake).
    Hello = 4,
}

/// Routing header of every frame (iceoryx2 user header): enough to route without decoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("shoal::FrameHeader")]
pub struct FrameHeader {
    pub kind: FrameKind,
    /// Index of the node the frame is from or for.
    pub node: u32,
    /// First tick of the window.
    pub window_start: u64,
    /// Number of ticks in the window.
    pub window_len: u32,
}

/// Odometry for viewing and recording, published by every node after each window over its own
/// iceoryx2 service, outside the acoustic channel (never read by controllers).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("shoal::Odometry")]
pub struct Odometry {
    pub t_s: f64,
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
    pub speed_mps: f64,
    pub broadcasts: u64,
    /// How old the newest news from any neighbour is, s (negative: nothing heard yet).
    pub news_age_s: f64,
}

/// Fleet-wide counters the emulator publishes for the viewer after each window.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("shoal::ViewStatus")]
pub struct ViewStatus {
    pub t_s: f64,
    pub delivered: u64,
    /// Reception and sender drops, in the order of `DropReason::ALL`.
    pub drops: [u64; 16],
    pub realtime_factor: f64,
}

/// One packet delivered to a node at a given tick.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Delivery {
    /// Tick at whose start the node sees the packet (first tick with t >= t_rx).
    pub tick: u64,
    /// Sender's node index.
    pub src: u32,
    /// Sender's packet sequence number (counts every packet the sender handed its modem).
    pub seq: u32,
    /// Start of the transmission, s.
    pub t_tx: f64,
    /// Arrival of the last bit, s.
    pub t_rx: f64,
    /// The encoded [`Message`].
    pub bytes: Vec<u8>,
}

/// emulator → node, once per window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Downlink {
    pub window_start: u64,
    pub window_len: u32,
    /// Sorted by tick, then arrival time, then sender.
    pub deliveries: Vec<Delivery>,
    /// The `ideal` option only (thesis reproduction): the true state of the nodes the
    /// scenario names, at the window's start. Outside the acoustic channel, and explicit.
    pub oracle: Vec<OracleState>,
}

/// A node's true state, handed to trackers by the `ideal` option.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct OracleState {
    pub node: u32,
    pub position_m: [f64; 2],
    pub velocity_mps: [f64; 2],
}

/// What a node did during one tick of a window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct TickReport {
    /// Packets handed to the modem at the start of the tick, in order.
    pub packets: Vec<Vec<u8>>,
    /// True position at the end of the tick, m (ground truth for the channel, never forwarded).
    pub position_m: [f64; 2],
    /// True velocity over ground at the end of the tick, m/s (to extrapolate within a window).
    pub velocity_mps: [f64; 2],
}

/// node → emulator, once per window: the end-of-window marker with its contents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Uplink {
    pub window_start: u64,
    pub ticks: Vec<TickReport>,
    /// The node's promise: it will hand no packet to its modem before this tick unless it
    /// receives one first (`u64::MAX`: never). Lets the emulator grant longer windows.
    pub quiet_until: u64,
    /// The node's promise: no packet it hands its modem is shorter than this, bytes. A longer
    /// packet takes longer on the air, so it is due later: longer windows again.
    pub min_packet_bytes: u32,
}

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
    }
}
