//! From a scenario to the nodes of a fleet: the same construction for both execution modes.

use crate::scenario::Scenario;
use shoal_agents::target::Target;
use shoal_agents::vehicle::Vehicle;
use shoal_agents::NodeRunner;
use shoal_channel::emulator::EmulatorCore;
use shoal_channel::NodeSpec;

/// The channel's view of the nodes, in index order.
pub fn node_specs(s: &Scenario) -> Vec<NodeSpec> {
    s.vehicles
        .iter()
        .map(|v| NodeSpec {
            name: v.name.clone(),
            initial_position_m: v.position_m,
        })
        .chain(s.targets.iter().map(|t| NodeSpec {
            name: t.name.clone(),
            initial_position_m: t.position_m,
        }))
        .collect()
}

pub fn emulator_core(s: &Scenario) -> EmulatorCore {
    EmulatorCore::new(
        &s.channel,
        &node_specs(s),
        s.sim.tick_s,
        s.total_ticks(),
        s.sim.max_sync_window_ticks,
        s.seed,
    )
}

/// Node `index`'s runner.
pub fn node_runner(s: &Scenario, index: usize) -> NodeRunner {
    let names = s.node_names();
    let faults: Vec<shoal_agents::FaultConfig> = s
        .faults
        .iter()
        .filter(|f| f.node == names[index])
        .cloned()
        .collect();
    let final_from = (s.sim.duration_s - s.sim.final_window_s).max(0.0);
    let coordination = s
        .coordination
        .as_ref()
        .filter(|_| index < s.vehicles.len())
        .map(|c| {
            let adj = vehicle_graph(s);
            let n = s.vehicles.len();
            shoal_agents::vehicle::CoordinationSetup {
                config: c.clone(),
                neighbours: (0..n)
                    .filter(|&j| adj[index][j])
                    .map(|j| j as u32)
                    .collect(),
                phase_s: ((index as f64 * c.period_s / n as f64) / s.sim.tick_s).round()
                    * s.sim.tick_s,
            }
        });
    let (kind, logic): (&'static str, Box<dyn shoal_agents::NodeLogic>) =
        if index < s.vehicles.len() {
            (
                "vehicle",
                Box::new(Vehicle::new(
                    &s.vehicles[index],
                    &s.world,
                    faults.clone(),
                    shoal_agents::vehicle::RunSetup {
                        index,
                        seed: s.seed,
                        tick_s: s.sim.tick_s,
                        substeps: s.sim.physics_substeps,
                        final_window_from_s: final_from,
                        coordination,
                    },
                )),
            )
        } else {
            (
                "target",
                Box::new(Target::new(
                    &s.targets[index - s.vehicles.len()],
                    s.sim.tick_s,
                )),
            )
        };
    NodeRunner::new(index, names, kind, logic, s.sim.tick_s, s.seed, faults)
}

/// The communication graph among the vehicles (who may decode whom), `adj[i][j]`.
pub fn vehicle_graph(s: &Scenario) -> Vec<Vec<bool>> {
    let adj = s.channel.adjacency(&s.node_names());
    let n = s.vehicles.len();
    adj.into_iter()
        .take(n)
        .map(|row| row.into_iter().take(n).collect())
        .collect()
}

/// File names inside a run's output folder.
pub fn trace_file(name: &str) -> String {
    format!("trace-{name}.csv")
}
pub fn node_part_file(name: &str) -> String {
    format!("node-{name}.json")
}
