//! From a scenario to the nodes of a fleet: the same construction for both execution modes.

use crate::scenario::{NodeRef, Scenario};
use shoal_agents::target::Target;
use shoal_agents::vehicle::Vehicle;
use shoal_channel::NodeSpec;
use shoal_runtime::emulator::EmulatorCore;
use shoal_runtime::NodeRunner;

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
            core.set_oracle(vec![(k as u32, oracle_model(s, k))]);
        }
    }
    core
}

/// The `ideal` oracle's own model of node `k`, built as its node is, when its motion depends
/// on nothing it may receive: a Shoal target (not external) without Algorithm 1's speed
/// adjustment. With one, the emulator knows the target's truth at every tick of a window,
/// and windows need not be one tick (`Scenario::resolve`).
pub fn oracle_model(s: &Scenario, k: usize) -> Option<Box<dyn shoal_agents::NodeLogic>> {
    predictable_target(s, k).map(|t| {
        Box::new(Target::new(t, s.sim.tick_s, s.seed, k)) as Box<dyn shoal_agents::NodeLogic>
    })
}

/// Whether [`oracle_model`] has a model of node `k`.
pub fn oracle_predictable(s: &Scenario, k: usize) -> bool {
    predictable_target(s, k).is_some()
}

fn predictable_target(s: &Scenario, k: usize) -> Option<&shoal_agents::TargetConfig> {
    match s.node(k)? {
        NodeRef::Target(t) if t.external.is_none() && t.speed_adjust.is_none() => Some(t),
        _ => None,
    }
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
        encircles: s.vehicles[index].guidance.is_encircle(),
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
    let final_from = s.final_window_from_s();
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
                phase_s: shoal_agents::node::spread_phase_s(
                    rank,
                    n,
                    c.first_broadcast_spread_s(),
                    s.sim.tick_s,
                ),
                jitter_seed: s.seed,
                jitter_stream: shoal_agents::node::coordination_jitter_stream(index),
            }
        });
    let node = s.node(index).expect("a node index of the scenario");
    let logic: Box<dyn shoal_agents::NodeLogic> = match node {
        NodeRef::Vehicle(v) => Box::new(Vehicle::new(
            v,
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
        NodeRef::Target(t) => Box::new(Target::new(t, s.sim.tick_s, s.seed, index)),
    };
    NodeRunner::new(
        index,
        names,
        node.kind(),
        logic,
        s.sim.tick_s,
        s.seed,
        faults,
    )
    .with_min_payload_bytes(node.min_payload_bytes())
}

/// Node `index`'s `min_payload_bytes`: its messages are padded to at least this size, bytes.
pub fn min_payload_bytes(s: &Scenario, index: usize) -> usize {
    s.node(index).map_or(0, |n| n.min_payload_bytes())
}

/// What node `index` is: "vehicle" (vehicles come first in node order) or "target".
pub fn node_kind(s: &Scenario, index: usize) -> &'static str {
    s.node(index).map_or("node", |n| n.kind())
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

/// The graph the coordination runs on: among the coordinated vehicles only (trackers, when
/// the mission tracks a target), `adj[a][b]` by their rank among them.
pub fn coordination_graph(s: &Scenario) -> Vec<Vec<bool>> {
    let adj = vehicle_graph(s);
    let members: Vec<usize> = (0..s.vehicles.len())
        .filter(|&i| coordinated(s, i))
        .collect();
    members
        .iter()
        .map(|&a| members.iter().map(|&b| adj[a][b]).collect())
        .collect()
}

/// File names inside a run's output folder.
pub fn trace_file(name: &str) -> String {
    format!("trace-{name}.csv")
}
pub fn node_part_file(name: &str) -> String {
    format!("node-{name}.json")
}
/// A node's trace in binary form, in `parts/` (`shoal_runtime::trace::BinaryTraceWriter`).
pub fn binary_trace_file(name: &str) -> String {
    format!("trace-{name}.f64")
}

/// A vehicle's path as the figures, the replay and the live view draw it: fixed where it is,
/// or, for a tracker, carried by its target's frame {P} (points in {P}; anchored on the target
/// node with the frame's orientation heading0 + rate·t).
#[derive(Debug, Clone)]
pub struct DrawnPath {
    pub points_m: Vec<[f64; 2]>,
    /// Node index of the target that carries the path.
    pub anchor: Option<usize>,
    pub frame_heading0_rad: f64,
    pub frame_rate_rad_s: f64,
}

impl DrawnPath {
    /// The path in {U} with its anchor at `anchor_m` at time `t_s`.
    pub fn placed(&self, anchor_m: [f64; 2], t_s: f64) -> Vec<[f64; 2]> {
        let f = shoal_agents::tracking::Frame {
            origin_m: anchor_m,
            heading_rad: self.frame_heading0_rad + self.frame_rate_rad_s * t_s,
            ..Default::default()
        };
        self.points_m.iter().map(|&q| f.to_inertial(q)).collect()
    }
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "pts": self.points_m, "anchor": self.anchor,
            "h0": self.frame_heading0_rad, "w": self.frame_rate_rad_s,
        })
    }
}

/// Every vehicle's drawn path (none for `guidance.law = "reference"`), with the vehicle's name.
pub fn drawn_paths(s: &Scenario) -> Vec<(String, DrawnPath)> {
    use shoal_agents::config::PathConfig;
    let names = s.node_names();
    s.vehicles
        .iter()
        .filter(|v| !v.guidance.is_reference())
        .map(|v| {
            let anchor = s
                .tracking
                .as_ref()
                .filter(|_| s.is_tracker_name(&v.name))
                .and_then(|t| names.iter().position(|n| *n == t.target));
            let (frame_heading0_rad, frame_rate_rad_s) = anchor
                .and_then(|k| k.checked_sub(s.vehicles.len()))
                .map_or((0.0, 0.0), |k| {
                    let t = &s.targets[k];
                    (t.frame_heading_deg.to_radians(), t.frame_rate_rad_s)
                });
            let points_m = if let Some(path) = v.path.as_ref().filter(|_| !v.guidance.is_encircle())
            {
                let p = path.build(v.speed_mps);
                let mut pts = p.sample(64);
                if matches!(path, PathConfig::Line(_)) && pts.len() >= 2 {
                    // Lines extend beyond their two points, as the vehicles follow them.
                    let (a, b) = (pts[0], pts[1]);
                    let len = (b[0] - a[0]).hypot(b[1] - a[1]);
                    let reach = (s.sim.duration_s * v.speed_mps.max(0.1) * 1.1).max(len);
                    pts[1] = [
                        a[0] + (b[0] - a[0]) / len * reach,
                        a[1] + (b[1] - a[1]) / len * reach,
                    ];
                }
                pts
            } else {
                let r = s.tracking.as_ref().map_or(1.0, |t| t.encircle.radius_m);
                (0..=96)
                    .map(|k| {
                        let a = std::f64::consts::TAU * k as f64 / 96.0;
                        [r * a.cos(), r * a.sin()]
                    })
                    .collect()
            };
            (
                v.name.clone(),
                DrawnPath {
                    points_m,
                    anchor,
                    frame_heading0_rad,
                    frame_rate_rad_s,
                },
            )
        })
        .collect()
}
