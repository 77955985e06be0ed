//! Shoal's agents, pure: vehicles and targets as state machines driven one tick at a time
//! ([`node::NodeLogic`]), the messages they say to each other ([`message`]) and what they
//! report of themselves ([`record`]). No IPC, no clock, no I/O: the runtime crate wires them
//! to iceoryx2.
//!
//! A [`vehicle`] is composed of parts behind traits: a model of [`dynamics`]
//! ([`dynamics::medusa`] (2.13)–(2.15), [`dynamics::unicycle`] (5.1)), a law of
//! [`guidance`] (LOS (3.15), P. Maurya (3.22), integral LOS), a [`coordination`]
//! coordinator (ch. 4) and a [`tracker`] (ch. 5, 6). The other models and laws are plain
//! functions and structs: [`lqr`] (3.7)–(3.13), [`estimator`] (3.25), [`path`], [`tracking`]
//! (moving-path following, ch. 6), [`encircle`] (target encircling, ch. 5).

pub mod config;
pub mod coordination;
pub mod dynamics;
pub mod encircle;
pub mod estimator;
pub mod guidance;
pub mod lqr;
pub mod message;
pub mod node;
pub mod path;
pub mod record;
pub mod target;
pub mod tracker;
pub mod tracking;
pub mod vehicle;

pub use config::{FaultConfig, TargetConfig, VehicleConfig, WorldConfig};
pub use message::Message;
pub use node::{NodeLogic, OracleState, Received, Truth};
pub use record::{Mission, Record};
