//! Shoal's acoustic channel: the pure link model ([`model`]), its configuration ([`config`]),
//! the wire types every process shares ([`wire`]), and the iceoryx2 shell of the emulator
//! process ([`transport`], [`emulator`]).

pub mod acoustics;
pub mod config;
pub mod emulator;
pub mod model;
pub mod modems;
pub mod records;
pub mod transport;
pub mod wire;

pub use config::{ChannelConfig, FieldError};
pub use model::{DropReason, LinkModel, NodeSpec, PacketRecord};
