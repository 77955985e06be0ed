//! Shoal's node logic: the vehicles and the target as pure state machines driven one tick at a
//! time ([`node::NodeLogic`]), the window runner shared by the multi-process and in-process
//! modes ([`node::NodeRunner`]), and the iceoryx2 shell of a node process ([`process`]).
//!
//! Models and control laws are plain functions and structs: [`unicycle`] (thesis (5.1)),
//! [`guidance`] (LOS, (3.15)), [`tracking`] (moving-path following, ch. 6), [`encircle`]
//! (trajectory-tracking target encircling, ch. 5).

pub mod config;
pub mod coordination;
pub mod encircle;
pub mod estimator;
pub mod guidance;
pub mod lqr;
pub mod medusa;
pub mod node;
pub mod path;
pub mod process;
pub mod target;
pub mod tracker;
pub mod tracking;
pub mod unicycle;
pub mod vehicle;

pub use config::{FaultConfig, TargetConfig, VehicleConfig, WorldConfig};
pub use node::{NodeLogic, NodeRunner, NodeSummary, Received};
