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
    let mut core = EmulatorCore::new(
        &s.channel,
        &node_specs(s),
        s.sim.tick_s,
        s.total_ticks(),
        s.sim.max_sync_window_ticks,
        s.seed,
    );
    if let Some(t) = s.tracking.as_ref().filter(|t| t.ideal) {
        if let Some(k) = s.node_names().iter().position(|n| *n == t.target) {
            core.set_oracle_sources(vec![k as u32]);
        }
    }
    core
}

/// Vehicles that coordinate their path parameters: the trackers when tracking, else all.
pub fn coordinated(s: &Scenario, vehicle: usize) -> bool {
    s.coordination.is_some() && (s.tracking.is_none() || s.is_tracker(vehicle))
}

/// A tracker's setup: the target, the mission plan's frame, its fellow trackers.
fn tracking_setup(s: &Scenario, index: usize) -> Option<shoal_agents::tracker::TrackingSetup> {
    let t = s.tracking.as_ref()?;
    if index >= s.vehicles.len() || !s.is_tracker(index) {
        return None;
    }
    let names = s.node_names();
    let target_node = names.iter().position(|n| *n == t.target)? as u32;
    let (frame_rate_rad_s, frame_heading0_rad) = s
        .targets
        .iter()
        .find(|x| x.name == t.target)
        .map_or((0.0, 0.0), |x| {
            (x.frame_rate_rad_s, x.frame_heading_deg.to_radians())
        });
    let trackers: Vec<(u32, [f64; 2])> = (0..s.vehicles.len())
        .filter(|&i| s.is_tracker(i))
        .map(|i| (i as u32, s.vehicles[i].position_m))
        .collect();
    let leader = t
        .leader
        .as_ref()
        .and_then(|l| names.iter().position(|n| n == l))
        .map_or(trackers[0].0, |k| k as u32);
    let adj = vehicle_graph(s);
    Some(shoal_agents::tracker::TrackingSetup {
        config: t.clone(),
        target_node,
        frame_rate_rad_s,
        frame_heading0_rad,
        neighbours: trackers
            .iter()
            .map(|(j, _)| *j)
            .filter(|&j| adj[index][j as usize])
            .collect(),
        trackers,
        me: index as u32,
        leader,
        tick_s: s.sim.tick_s,
    })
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
        .filter(|_| index < s.vehicles.len() && coordinated(s, index))
        .map(|c| {
            let adj = vehicle_graph(s);
            let members: Vec<usize> = (0..s.vehicles.len())
                .filter(|&j| coordinated(s, j))
                .collect();
            let n = members.len();
            let rank = members.iter().position(|&j| j == index).unwrap_or(0);
            shoal_agents::vehicle::CoordinationSetup {
                config: c.clone(),
                neighbours: members
                    .iter()
                    .filter(|&&j| adj[index][j])
                    .map(|&j| j as u32)
                    .collect(),
                phase_s: ((rank as f64 * c.period_s / n as f64) / s.sim.tick_s).round()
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
                        tracking: tracking_setup(s, index),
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
