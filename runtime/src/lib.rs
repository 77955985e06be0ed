//! Shoal's runtime: everything that is not a model. The frames between processes
//! ([`frames`]), the node runner that drives a [`shoal_agents::NodeLogic`] through a window
//! ([`node_runner`]), the emulator core that owns simulated time and the link model
//! ([`emulator`]), the iceoryx2 transport and process shells ([`transport`],
//! [`node_process`]), and the text forms of what a run produced ([`records`], [`trace`]).

pub mod emulator;
pub mod emulator_process;
pub mod exit;
pub mod external;
pub mod frames;
pub mod futex_event;
pub mod liveness;
pub mod node_process;
pub mod node_runner;
pub mod pacing;
pub mod parts;
pub mod records;
pub mod trace;
pub mod transport;

pub use node_runner::{NodeRunner, NodeSummary};
