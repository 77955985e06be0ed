//! The one wire encoding of Shoal: bincode 2 in its standard configuration (little endian,
//! variable-length integers). Acoustic packets and the frames between processes both use it;
//! an acoustic packet's encoded size is what the channel charges airtime for, so changing the
//! configuration changes every airtime.

use serde::{Deserialize, Serialize};

/// The one bincode configuration of Shoal.
pub const WIRE_CONFIG: bincode::config::Configuration = bincode::config::standard();

/// Upper bound on one acoustic packet, in bytes. A modem refuses anything longer.
pub const MAX_PACKET_BYTES: usize = 1024;

/// Encode a value with [`WIRE_CONFIG`].
pub fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    // Encoding into a Vec cannot fail for our plain-data types.
    bincode::serde::encode_to_vec(value, WIRE_CONFIG).expect("bincode encoding into a Vec")
}

/// Decode a value; any malformation (truncation, bad tag, trailing bytes) is an error.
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

/// Decode a value from the start of `bytes`; also returns how many bytes it used (the rest is
/// the caller's: e.g. a packet's padding).
pub fn decode_prefix<T: for<'de> Deserialize<'de>>(
    bytes: &[u8],
) -> Result<(T, usize), DecodeError> {
    bincode::serde::decode_from_slice::<T, _>(bytes, WIRE_CONFIG)
        .map_err(|e| DecodeError(e.to_string()))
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
