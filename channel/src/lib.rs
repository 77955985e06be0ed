//! Shoal's acoustic channel, pure: the link model ([`model`]), its configuration ([`config`]),
//! the physics of sound in water ([`acoustics`]) and modem presets ([`modems`]). No IPC, no
//! clock, no I/O: the runtime crate's emulator drives it. Packets are opaque bytes with a size.

pub mod acoustics;
pub mod config;
pub mod model;
pub mod modems;

pub use config::ChannelConfig;
pub use model::{Delivery, DropCounts, DropReason, LinkModel, NodeSpec, PacketRecord, TickReport};
pub use shoal_base::FieldError;
