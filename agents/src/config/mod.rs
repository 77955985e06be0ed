//! Scenario-facing configuration of the nodes (`[[vehicle]]`, `[[target]]`, `[[fault]]`).
//! Units are in every field's name: SI and radians unless the name says `_deg`.

mod external;
mod fault;
mod guidance;
mod model;
mod path;
mod validate;

pub use external::{ExternalConfig, ExternalKind};
pub use fault::{FaultConfig, FaultKind, FaultSpec};
pub use guidance::{
    CmpfConfig, EncircleConfig, GuidanceConfig, IlosConfig, LocalLaw, LosConfig, MauryaConfig,
    ReferenceConfig,
};
pub use model::{HeadingLoop, MedusaConfig, ModelConfig, UnicycleConfig};
pub use path::{CirclePath, EllipsePath, LawnmowerPath, LinePath, PathConfig, WaypointsPath};

use serde::{Deserialize, Serialize};
use shoal_base::FieldError;

/// Push an error unless `lo <(=) v <= hi`.
fn range(e: &mut Vec<FieldError>, path: String, v: f64, lo: f64, hi: f64, lo_open: bool) {
    shoal_base::check_range(e, &path, v, lo, hi, lo_open);
}

/// [`range`] for each (field, value, low, high, low open) of the table at `p`.
fn range_all(e: &mut Vec<FieldError>, p: &str, fields: &[(&str, f64, f64, f64, bool)]) {
    for &(k, v, lo, hi, open) in fields {
        range(e, format!("{p}.{k}"), v, lo, hi, open);
    }
}

fn finite2(e: &mut Vec<FieldError>, path: String, v: [f64; 2]) {
    shoal_base::check_finite2(e, &path, v);
}

/// How far from the origin any position of a scenario may lie, m, in each coordinate: the
/// world (scenarios/README.md). Far beyond any acoustic range (a packet is lost past
/// tens of km); it keeps positions, distances and travel times exact to well under a
/// millimetre and a microsecond in f64, where 1e300 m made a packet's travel time infinite
/// (reported as packets forever in flight). External nodes' positions are held to the same
/// world (`shoal_external::protocol::WORLD_HALF_EXTENT_M`).
pub const WORLD_HALF_EXTENT_M: f64 = 1e6;

/// A position: two finite numbers within the world (|x|, |y| <= [`WORLD_HALF_EXTENT_M`]).
fn position2(e: &mut Vec<FieldError>, path: String, v: [f64; 2]) {
    if !v.iter().all(|x| x.is_finite()) {
        e.push(FieldError::new(path, "must be two finite numbers"));
    } else if let Some(x) = v.iter().find(|x| x.abs() > WORLD_HALF_EXTENT_M) {
        e.push(FieldError::new(
            path,
            format!(
                "{} m is outside the world: allowed [-{W}, {W}] m for each coordinate",
                shoal_base::short_number(*x),
                W = WORLD_HALF_EXTENT_M
            ),
        ));
    }
}

/// One `[[vehicle]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct VehicleConfig {
    /// Unique node name.
    pub name: String,
    /// The motion model and its parameters (absent: a MEDUSA with defaults).
    #[serde(default)]
    pub model: ModelConfig,
    /// Initial position, m (|x|, |y| <= 1e6: the world).
    pub position_m: [f64; 2],
    /// Initial heading, degrees from the x axis, counter-clockwise.
    #[serde(default)]
    #[cfg_attr(feature = "schema", schemars(range(min = -360.0, max = 360.0)))]
    pub heading_deg: f64,
    /// Initial surge speed, m/s.
    #[serde(default)]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 5.0)))]
    pub initial_speed_mps: f64,
    /// Desired surge speed where the path sets none, m/s.
    #[serde(default = "default_speed")]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 3.0)))]
    pub speed_mps: f64,
    /// The guidance law and its parameters (absent: LOS with an 8 m look-ahead).
    #[serde(default)]
    pub guidance: GuidanceConfig,
    /// Path to follow: required by every law but "reference" and "encircle", which take none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<PathConfig>,
    /// Steer so that the total velocity (with the estimated current) follows the guidance
    /// course: the compensation derived from (3.26)–(3.29).
    #[serde(default)]
    pub current_compensation: bool,
    /// Gains k3 (1/s) and k4 (1/s²) of the complementary filter (3.25).
    #[serde(default = "default_k3")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 100.0)))]
    pub filter_k3: f64,
    #[serde(default = "default_k4")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 100.0)))]
    pub filter_k4: f64,
    /// Standard deviations of the navigation noise: position (GPS-like), m, and water-relative
    /// velocity (DVL-like), m/s. Seeded from the scenario.
    #[serde(default)]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 100.0)))]
    pub position_noise_m: f64,
    #[serde(default)]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 10.0)))]
    pub velocity_noise_mps: f64,
    /// Period of the state broadcast, s (0 = never broadcast). When absent: 1 s, or 0 for a
    /// vehicle that coordinates (its coordination messages carry what its neighbours need, and
    /// State would take the channel from them and blur the broadcast counts k_c is tuned by);
    /// the launcher records the value ([`VehicleConfig::resolve_state_period`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 86_400.0)))]
    pub broadcast_period_s: Option<f64>,
    /// Time of the first broadcast within the period, s. When absent, the launcher spreads the
    /// nodes evenly over the period (node i of N at i·period/N) and records the value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0)))]
    pub broadcast_phase_s: Option<f64>,
    /// Each state broadcast is delayed by a random whole number of ticks up to this, s
    /// (uniform, seeded: ChaCha8 stream 3000 + node index); 0 = on the period exactly. Keeps
    /// periodic senders from phase-locking; less than the period.
    #[serde(default, skip_serializing_if = "is_zero")]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 86_400.0)))]
    pub broadcast_jitter_s: f64,
    /// Coordination: metres of path per unit of gamma (4.5)–(4.6). Absent: the radius for
    /// circles (gamma = S/R, rad), the mean semi-axis for ellipses, 1 for lines (gamma = S, m).
    /// For non-aligned lines (4.3) use 2·cos(alpha) on the second vehicle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 1e9)))]
    pub gamma_scale: Option<f64>,
    /// Formation offset added to gamma (end of section 4.2), gamma units.
    #[serde(default)]
    #[cfg_attr(feature = "schema", schemars(range(min = -1e9, max = 1e9)))]
    pub gamma_offset: f64,
    /// Present: the vehicle is an external process (docs/protocol.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub external: Option<ExternalConfig>,
    /// Every message the node sends is padded with zero bytes to at least this size, bytes
    /// (0, the default: its encoded size, 17 to 41 bytes). Airtime is charged for the padded
    /// size, so that a peer's workload (e.g. ns-3's 64-byte packets) can be expressed.
    /// 0 to 1024 (the longest packet a modem takes).
    #[serde(default, skip_serializing_if = "is_zero_u32")]
    #[cfg_attr(feature = "schema", schemars(range(min = 0, max = 1024)))]
    pub min_payload_bytes: u32,
}

impl VehicleConfig {
    /// Metres of path per unit of gamma.
    pub fn gamma_scale_m(&self) -> f64 {
        self.gamma_scale
            .unwrap_or(self.path.as_ref().map_or(1.0, PathConfig::gamma_scale_m))
    }
}

fn default_speed() -> f64 {
    0.5
}
fn default_k3() -> f64 {
    2.0
}
fn default_k4() -> f64 {
    0.2
}
fn default_broadcast_period() -> f64 {
    1.0
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}
fn is_zero_u32(v: &u32) -> bool {
    *v == 0
}

/// Push an error unless a `min_payload_bytes` fits in a modem's packet.
fn check_payload(e: &mut Vec<FieldError>, p: &str, bytes: u32) {
    let max = shoal_base::codec::MAX_PACKET_BYTES;
    if bytes as usize > max {
        e.push(FieldError::new(
            format!("{p}.min_payload_bytes"),
            format!("{bytes} is out of range: allowed 0 to {max} bytes (a modem's longest packet)"),
        ));
    }
}

impl VehicleConfig {
    /// The state broadcast period, s, once resolved (absent: the default of a vehicle that
    /// does not coordinate).
    pub fn state_period_s(&self) -> f64 {
        self.broadcast_period_s
            .unwrap_or_else(default_broadcast_period)
    }
    /// Fill in an absent state broadcast period: 0 for a vehicle that coordinates, else 1 s.
    pub fn resolve_state_period(&mut self, coordinates: bool) {
        self.broadcast_period_s.get_or_insert(if coordinates {
            0.0
        } else {
            default_broadcast_period()
        });
    }
}

/// The `[world]` table: the ocean current of (3.23), optionally varying slowly:
/// v_c(t) = current_mps + current_amplitude_mps·sin(2π t / current_period_s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct WorldConfig {
    /// Mean current, m/s.
    pub current_mps: [f64; 2],
    /// Amplitude of its slow variation, m/s.
    pub current_amplitude_mps: [f64; 2],
    /// Period of the variation, s.
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 1e9)))]
    pub current_period_s: f64,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            current_mps: [0.0; 2],
            current_amplitude_mps: [0.0; 2],
            current_period_s: 600.0,
        }
    }
}

impl WorldConfig {
    pub fn current_at(&self, t_s: f64) -> [f64; 2] {
        let k = (2.0 * std::f64::consts::PI * t_s / self.current_period_s).sin();
        [
            self.current_mps[0] + self.current_amplitude_mps[0] * k,
            self.current_mps[1] + self.current_amplitude_mps[1] * k,
        ]
    }
}

/// One `[[target]]`: moves at constant velocity and broadcasts its state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct TargetConfig {
    pub name: String,
    /// Initial position, m (|x|, |y| <= 1e6: the world).
    pub position_m: [f64; 2],
    /// Constant velocity over ground, m/s (the thesis' v_P = [0.05, 0.05]).
    #[serde(default = "default_target_velocity")]
    pub velocity_mps: [f64; 2],
    /// Period of the state broadcast, s (0 = never broadcast).
    #[serde(default = "default_target_period")]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 86_400.0)))]
    pub broadcast_period_s: f64,
    /// See [`VehicleConfig::broadcast_phase_s`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0)))]
    pub broadcast_phase_s: Option<f64>,
    /// See [`VehicleConfig::broadcast_jitter_s`] (stream 3000 + node index).
    #[serde(default, skip_serializing_if = "is_zero")]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 86_400.0)))]
    pub broadcast_jitter_s: f64,
    /// Present: the target moves along this path (line, waypoints, lawn-mower, ...) at
    /// `speed_mps` instead of at `velocity_mps`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<PathConfig>,
    /// Speed along `path`, m/s (absent: |velocity_mps|).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 20.0)))]
    pub speed_mps: Option<f64>,
    /// Rotation omega_P of the path frame {P} attached to the target (section 6.3), rad/s,
    /// and its initial orientation, degrees. Part of the mission plan every tracker knows.
    #[serde(default)]
    #[cfg_attr(feature = "schema", schemars(range(min = -10.0, max = 10.0)))]
    pub frame_rate_rad_s: f64,
    #[serde(default)]
    #[cfg_attr(feature = "schema", schemars(range(min = -360.0, max = 360.0)))]
    pub frame_heading_deg: f64,
    /// Algorithm 1 (section 6.6.5): lower the speed on the formation error reports.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_adjust: Option<crate::tracking::SpeedAdjustConfig>,
    /// Present: the target is an external process (docs/protocol.md; kind "full").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub external: Option<ExternalConfig>,
    /// Pad every message this node sends with zeros to at least this many bytes (0, the
    /// default: its encoded size). Airtime is charged for the padded size. 0 to 1024.
    #[serde(default, skip_serializing_if = "is_zero_u32")]
    #[cfg_attr(feature = "schema", schemars(range(min = 0, max = 1024)))]
    pub min_payload_bytes: u32,
}

impl TargetConfig {
    /// The nominal speed, m/s.
    pub fn nominal_speed_mps(&self) -> f64 {
        let v = self.velocity_mps[0].hypot(self.velocity_mps[1]);
        match self.path {
            Some(_) => self.speed_mps.unwrap_or(v),
            None => v,
        }
    }
}

fn default_target_velocity() -> [f64; 2] {
    [0.05, 0.05]
}
fn default_target_period() -> f64 {
    2.0
}
