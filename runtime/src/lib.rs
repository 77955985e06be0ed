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

#[cfg(test)]
mod tests {
    /// The world's extent is written twice, in two crates that do not know each other (the
    /// scenario's validation, the external protocol's bounds): one value.
    #[test]
    fn the_world_is_one_size_for_scenarios_and_external_nodes() {
        assert_eq!(
            shoal_agents::config::WORLD_HALF_EXTENT_M,
            shoal_external::protocol::WORLD_HALF_EXTENT_M
        );
    }
}
