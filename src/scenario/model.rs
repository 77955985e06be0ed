//! The scenario's types: the `[sim]` table and the whole file, with what every process asks
//! of them (node names and kinds, ticks) and the resolution of what the file leaves open.

use serde::{Deserialize, Serialize};
use shoal_agents::{FaultConfig, TargetConfig, VehicleConfig, WorldConfig};
use shoal_channel::ChannelConfig;

/// The `[sim]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Mission length, s.
    #[schemars(extend("exclusiveMinimum" = 0.0), range(max = 2_592_000.0))]
    pub duration_s: f64,
    /// Control period: one lockstep tick, s. A run has at most 1e9 ticks (duration_s / tick_s).
    #[schemars(extend("exclusiveMinimum" = 0.0), range(max = 10.0))]
    pub tick_s: f64,
    /// Physics integration steps per tick (fixed-step RK4).
    #[schemars(range(min = 1, max = 1000))]
    pub physics_substeps: u32,
    /// Upper bound on the synchronisation window, ticks. The emulator uses the largest window
    /// the channel and the nodes' promises allow, up to this (1 = synchronise every tick). An
    /// execution setting: it changes only how often the processes synchronise, never an
    /// outcome (see ARCHITECTURE.md).
    #[schemars(range(min = 1, max = 10_000))]
    pub max_sync_window_ticks: u32,
    /// Final part of the mission over which steady-state figures are taken, s.
    #[schemars(extend("exclusiveMinimum" = 0.0))]
    pub final_window_s: f64,
    /// Stall watchdog, s of wall time: a node that does not report a granted window, or an
    /// emulator that shows no progress, for this long is killed as stalled (0: off; absent:
    /// [`DEFAULT_STALL_TIMEOUT_S`]). An execution setting: it never changes an outcome of a
    /// run that does not stall, and is left out of the resolved scenario unless set.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0.0, max = 86_400.0), extend("default" = DEFAULT_STALL_TIMEOUT_S))]
    pub stall_timeout_s: Option<f64>,
    /// How long a process of a multi-process run polls for its wake-up before it sleeps, µs
    /// of wall time (0: sleep at once; a paced run, `--realtime` or `--view`, never polls).
    /// The emulator and every node go idle once per synchronisation window, and an idle CPU of
    /// a virtual machine is slow to wake: polling keeps it awake for the wake-up that usually
    /// follows within microseconds, yielding the CPU to any other process between polls. An
    /// execution setting: it never changes an outcome, and is left out of the resolved
    /// scenario unless set.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[schemars(range(min = 0, max = 100_000), extend("default" = DEFAULT_WAIT_SPIN_US))]
    pub wait_spin_us: Option<u32>,
}

/// The stall watchdog's timeout when `sim.stall_timeout_s` is absent, s of wall time.
pub const DEFAULT_STALL_TIMEOUT_S: f64 = 30.0;

/// How long a wait polls when `sim.wait_spin_us` is absent, µs. Measured on a 2-core virtual
/// machine, medians of 5-7 interleaved runs: four near-idle node processes in one-tick windows
/// cost 52 µs per window without polling and 22 µs with 50-500 µs; the thesis mission
/// (Fig. 6.5) runs its fleet in 0.65 s without, 0.35-0.37 s with 200-500 µs; 64 nodes for
/// 600 s take 7.4 s without, 6.4 s with 200 µs and 5.8 s with 500 µs.
pub const DEFAULT_WAIT_SPIN_US: u32 = 500;

impl SimConfig {
    /// The stall watchdog's timeout (None: off).
    pub fn stall_timeout(&self) -> Option<std::time::Duration> {
        let s = self.stall_timeout_s.unwrap_or(DEFAULT_STALL_TIMEOUT_S);
        (s > 0.0).then(|| std::time::Duration::from_secs_f64(s))
    }
    /// How long a wait polls before it sleeps.
    pub fn wait_spin(&self) -> std::time::Duration {
        std::time::Duration::from_micros(self.wait_spin_us.unwrap_or(DEFAULT_WAIT_SPIN_US).into())
    }
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            duration_s: 600.0,
            tick_s: 0.1,
            physics_substeps: 5,
            max_sync_window_ticks: 64,
            final_window_s: 100.0,
            stall_timeout_s: None,
            wait_spin_us: None,
        }
    }
}

/// A whole scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name, used for the default output folder: one plain path component, 1 to 64 of
    /// [A-Za-z0-9_.-], not starting with '.' or '-'.
    #[schemars(regex(pattern = r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$"))]
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Seed of every random source of the run: any u64. TOML integers stop at 2^63 − 1, so a
    /// larger seed is written as a quoted decimal string (`seed = "18446744073709551615"`).
    #[serde(default = "default_seed", with = "seed_u64")]
    #[schemars(schema_with = "seed_u64::schema")]
    pub seed: u64,
    #[serde(default)]
    pub sim: SimConfig,
    #[serde(default)]
    pub world: WorldConfig,
    /// Present: the vehicles coordinate their path parameters (thesis ch. 4).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coordination: Option<shoal_agents::coordination::CoordinationConfig>,
    /// Present: target tracking (thesis ch. 5 and 6) by the vehicles whose guidance is
    /// "cmpf" or "encircle".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking: Option<shoal_agents::tracking::TrackingConfig>,
    #[serde(default)]
    pub channel: ChannelConfig,
    #[serde(default, rename = "vehicle")]
    pub vehicles: Vec<VehicleConfig>,
    #[serde(default, rename = "target")]
    pub targets: Vec<TargetConfig>,
    #[serde(default, rename = "fault", skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<FaultConfig>,
}

/// A node of the fleet: its `[[vehicle]]` or `[[target]]` table ([`Scenario::node`]).
#[derive(Debug, Clone, Copy)]
pub enum NodeRef<'a> {
    Vehicle(&'a VehicleConfig),
    Target(&'a TargetConfig),
}

impl<'a> NodeRef<'a> {
    /// "vehicle" or "target".
    pub fn kind(self) -> &'static str {
        match self {
            NodeRef::Vehicle(_) => "vehicle",
            NodeRef::Target(_) => "target",
        }
    }
    /// Its messages are padded to at least this size, bytes.
    pub fn min_payload_bytes(self) -> usize {
        (match self {
            NodeRef::Vehicle(v) => v.min_payload_bytes,
            NodeRef::Target(t) => t.min_payload_bytes,
        }) as usize
    }
    pub fn external(self) -> Option<&'a shoal_agents::config::ExternalConfig> {
        match self {
            NodeRef::Vehicle(v) => v.external.as_ref(),
            NodeRef::Target(t) => t.external.as_ref(),
        }
    }
}

fn default_seed() -> u64 {
    1
}

/// A seed over the whole u64 range in TOML, whose integers are i64: an integer up to 2^63 − 1,
/// or a decimal string for any value (how a larger one is written back when resolved).
mod seed_u64 {
    use serde::de::{self, Visitor};
    use serde::{Deserializer, Serializer};

    pub fn serialize<S: Serializer>(seed: &u64, s: S) -> Result<S::Ok, S::Error> {
        match i64::try_from(*seed) {
            Ok(v) => s.serialize_i64(v),
            Err(_) => s.serialize_str(&seed.to_string()),
        }
    }

    /// An integer in 0..=2^63 − 1, or a decimal string for any u64.
    pub fn schema(_: &mut schemars::SchemaGenerator) -> schemars::Schema {
        schemars::json_schema!({
            "anyOf": [
                { "type": "integer", "minimum": 0 },
                { "type": "string", "pattern": "^\\s*[0-9]{1,20}\\s*$" }
            ],
            "default": super::default_seed()
        })
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
        struct Seed;
        impl Visitor<'_> for Seed {
            type Value = u64;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a seed in 0..=18446744073709551615 (an integer, or a decimal string)")
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<u64, E> {
                Ok(v)
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<u64, E> {
                u64::try_from(v).map_err(|_| E::invalid_value(de::Unexpected::Signed(v), &self))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<u64, E> {
                v.trim()
                    .parse()
                    .map_err(|_| E::invalid_value(de::Unexpected::Str(v), &self))
            }
        }
        d.deserialize_any(Seed)
    }
}

impl Scenario {
    /// The stall watchdog's timeout for this fleet (None: off): `sim.stall_timeout_s`, but at
    /// least 5 s longer than the longest `external.timeout_s`, since a node waits that long for
    /// its external process's hello or reply (and gives up by itself after it).
    pub fn stall_timeout(&self) -> Option<std::time::Duration> {
        let external = self
            .vehicles
            .iter()
            .filter_map(|v| v.external.as_ref())
            .chain(self.targets.iter().filter_map(|t| t.external.as_ref()))
            .map(|e| e.timeout_s + 5.0)
            .fold(0.0, f64::max);
        self.sim
            .stall_timeout()
            .map(|t| t.max(std::time::Duration::from_secs_f64(external)))
    }

    /// Start of the final window over which the summaries' "final" figures are taken, s:
    /// `duration_s − final_window_s`, at least 0 (a window longer than the run is all of it).
    pub fn final_window_from_s(&self) -> f64 {
        (self.sim.duration_s - self.sim.final_window_s).max(0.0)
    }

    /// Node names in index order: vehicles, then targets.
    pub fn node_names(&self) -> Vec<String> {
        self.vehicles
            .iter()
            .map(|v| v.name.clone())
            .chain(self.targets.iter().map(|t| t.name.clone()))
            .collect()
    }
    /// Node `k` in node order (vehicles first, then targets), if there is one: the one place
    /// that maps a node index to its table.
    pub fn node(&self, k: usize) -> Option<NodeRef<'_>> {
        match k.checked_sub(self.vehicles.len()) {
            None => Some(NodeRef::Vehicle(&self.vehicles[k])),
            Some(t) => self.targets.get(t).map(NodeRef::Target),
        }
    }
    pub fn node_count(&self) -> usize {
        self.vehicles.len() + self.targets.len()
    }
    pub fn total_ticks(&self) -> u64 {
        (self.sim.duration_s / self.sim.tick_s).round() as u64
    }

    /// Vehicles that track the target (guidance "cmpf" or "encircle").
    pub fn is_tracker(&self, vehicle: usize) -> bool {
        self.vehicles[vehicle].guidance.is_tracker()
    }

    /// Whether the vehicle named `name` tracks the target.
    pub fn is_tracker_name(&self, name: &str) -> bool {
        self.tracking.is_some()
            && self
                .vehicles
                .iter()
                .position(|v| v.name == name)
                .is_some_and(|i| self.is_tracker(i))
    }

    /// Fill in what the file may leave to the launcher: the broadcast phases (node i of N at
    /// i·period/N, rounded to a tick, so that periodic broadcasts do not all start at once).
    pub(super) fn resolve(&mut self) {
        // The ideal option hands over the target's true state at every tick: from the
        // emulator's own model of it when its motion is known in advance (any window is
        // exact), else from its reports, exact only with one-tick windows.
        if let Some(t) = self.tracking.as_ref().filter(|t| t.ideal) {
            let k = self.node_names().iter().position(|n| *n == t.target);
            if !k.is_some_and(|k| crate::fleet::oracle_predictable(self, k)) {
                self.sim.max_sync_window_ticks = 1;
            }
        }
        let n = self.node_count();
        let tick = self.sim.tick_s;
        let phase = |i: usize, period: f64| shoal_agents::node::spread_phase_s(i, n, period, tick);
        // A coordinating vehicle's State is off unless the file asks for it.
        let coordinates: Vec<bool> = (0..self.vehicles.len())
            .map(|i| crate::fleet::coordinated(self, i))
            .collect();
        for (i, v) in self.vehicles.iter_mut().enumerate() {
            v.resolve_state_period(coordinates[i]);
            v.broadcast_phase_s
                .get_or_insert(phase(i, v.state_period_s()));
        }
        let nv = self.vehicles.len();
        for (i, t) in self.targets.iter_mut().enumerate() {
            t.broadcast_phase_s
                .get_or_insert(phase(nv + i, t.broadcast_period_s));
        }
    }
}
