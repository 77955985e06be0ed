//! Scenario-facing configuration of the nodes (`[[vehicle]]`, `[[target]]`, `[[fault]]`).
//! Units are in every field's name: SI and radians unless the name says `_deg`.

mod validate;

use serde::{Deserialize, Serialize};

/// Which motion model a vehicle integrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum VehicleModel {
    /// The MEDUSA 3-DOF dynamics (2.13)–(2.15) with its LQR heading loop and speed law.
    #[default]
    Medusa,
    /// Unicycle kinematics (5.1) with speed and yaw-rate limits (the "simplified model").
    Unicycle,
}

/// How a vehicle chooses its heading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum GuidanceKind {
    /// Line of sight (3.15) on the tangent line at the projection.
    #[default]
    Los,
    /// P. Maurya's law (3.22) with its integral term.
    Maurya,
    /// Integral LOS (Børhaug, Pettersen and Fossen, 2008): LOS with `lookahead_m` and an
    /// integral of the cross-track error (gain `ilos_sigma`) that removes the steady offset a
    /// constant current leaves to LOS.
    Ilos,
    /// No path: follow `heading_schedule_deg` and `speed_schedule_mps` (Figs. 3.2, 3.3).
    Reference,
    /// Cooperative moving-path following (ch. 6): `path` is drawn in the target's frame {P}
    /// and followed in the virtual frame {VP} with P. Maurya's law; needs `[tracking]`.
    Cmpf,
    /// Target encircling by trajectory tracking (ch. 5, unicycle only); needs `[tracking]`.
    Encircle,
}

/// Normalisation presets of the heading LQR (3.7)–(3.9); both with tau_max = 5 N·m.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum HeadingLoop {
    /// psi_max = 80°, r_max = 2 rad/s, v_max = 1 m/s: the slow loop (about 0.4 rad/s) that
    /// matches the thesis' tables; K ≈ [1.60, 7.08, −5.02].
    #[default]
    Thesis,
    /// psi_max = 10°, r_max = 0.2 rad/s, v_max = 0.1 m/s: a faster loop; kp ≈ 12.8, kd ≈ 19.7.
    Fast,
}

impl HeadingLoop {
    /// (psi_max_deg, r_max_rad_s, v_max_mps, tau_max_nm)
    pub fn limits(self) -> (f64, f64, f64, f64) {
        match self {
            HeadingLoop::Thesis => (80.0, 2.0, 1.0, 5.0),
            HeadingLoop::Fast => (10.0, 0.2, 0.1, 5.0),
        }
    }
}

/// Shape of a path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum PathKind {
    /// A straight line through `start_m` and `end_m`, extending beyond both.
    #[default]
    Line,
    /// Straight segments through `points_m`.
    Waypoints,
    /// `legs` parallel lines of `leg_length_m`, `spacing_m` apart, joined by half circles.
    Lawnmower,
    /// A full circle of `radius_m` about `center_m`.
    Circle,
    /// A full ellipse with `semi_axes_m` about `center_m`, rotated by `rotation_deg`.
    Ellipse,
}

/// A path (`[vehicle.path]`); which fields apply depends on `type`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct PathConfig {
    #[serde(rename = "type", default)]
    pub kind: PathKind,
    /// line: two points on the line, in the direction of travel, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_m: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end_m: Option<[f64; 2]>,
    /// waypoints: the points, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points_m: Option<Vec<[f64; 2]>>,
    /// Speed profile, m/s: one value per segment (lines and arcs in order), or one for all.
    /// Absent: the vehicle's `speed_mps`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speeds_mps: Option<Vec<f64>>,
    /// lawnmower: first point, leg direction (degrees), leg length (m), spacing (m), number
    /// of legs, and which way the pattern steps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin_m: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub leg_length_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spacing_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub legs: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn_left: Option<bool>,
    /// circle, ellipse: centre (m), radius (m), semi-axes (m), rotation (degrees), sense.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub center_m: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub semi_axes_m: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clockwise: Option<bool>,
}

/// One `[[vehicle]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleConfig {
    /// Unique node name.
    pub name: String,
    #[serde(default)]
    pub model: VehicleModel,
    /// Initial position, m.
    pub position_m: [f64; 2],
    /// Initial heading, degrees from the x axis, counter-clockwise.
    #[serde(default)]
    pub heading_deg: f64,
    /// Initial surge speed, m/s.
    #[serde(default)]
    pub initial_speed_mps: f64,
    /// Desired surge speed where the path sets none, m/s.
    #[serde(default = "default_speed")]
    pub speed_mps: f64,
    #[serde(default)]
    pub guidance: GuidanceKind,
    /// Path to follow (not read with `guidance = "reference"`).
    #[serde(default)]
    pub path: PathConfig,
    /// LOS look-ahead distance d_LOS of (3.15c), m.
    #[serde(default = "default_lookahead")]
    pub lookahead_m: f64,
    /// Natural frequency of P. Maurya's law (3.21), rad/s (thesis: 0.08, 0.12; the tables
    /// are matched with 0.09).
    #[serde(default = "default_omega_n")]
    pub maurya_omega_n_rad_s: f64,
    /// Damping factor of P. Maurya's law (3.21).
    #[serde(default = "default_zeta")]
    pub maurya_zeta: f64,
    /// Integral gain sigma of ILOS (`guidance = "ilos"`), in (0, 10]; absent: 0.1. The
    /// integral moves the look-ahead point by sigma·y_int (y_int in s, so sigma is in fact
    /// m/s); keep it well below the surge speed. See `guidance/ilos.rs`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ilos_sigma: Option<f64>,
    /// Steer so that the total velocity (with the estimated current) follows the guidance
    /// course: the compensation derived from (3.26)–(3.29).
    #[serde(default)]
    pub current_compensation: bool,
    /// Gains k3 (1/s) and k4 (1/s²) of the complementary filter (3.25).
    #[serde(default = "default_k3")]
    pub filter_k3: f64,
    #[serde(default = "default_k4")]
    pub filter_k4: f64,
    /// Heading-loop normalisation preset; the four fields after it override its values.
    #[serde(default)]
    pub heading_loop: HeadingLoop,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub psi_max_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub r_max_rad_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v_max_mps: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tau_max_nm: Option<f64>,
    /// Surge speed about which (3.4) is linearised, m/s (the thesis: 1 m/s).
    #[serde(default = "default_lin_speed")]
    pub linearization_surge_mps: f64,
    /// Thruster limits: common mode (surge force, N) and differential mode (yaw moment, N·m).
    /// 40 N holds about 1.25 m/s by (3.14); 5 N·m is the tau_max of both presets.
    #[serde(default = "default_max_force")]
    pub max_surge_force_n: f64,
    #[serde(default = "default_max_moment")]
    pub max_yaw_moment_nm: f64,
    /// Unicycle limits, m/s and rad/s, and its heading-error gain, 1/s.
    #[serde(default = "default_max_speed")]
    pub max_speed_mps: f64,
    #[serde(default = "default_max_yaw_rate")]
    pub max_yaw_rate_rad_s: f64,
    #[serde(default = "default_heading_gain")]
    pub heading_gain_per_s: f64,
    /// Standard deviations of the navigation noise: position (GPS-like), m, and water-relative
    /// velocity (DVL-like), m/s. Seeded from the scenario.
    #[serde(default)]
    pub position_noise_m: f64,
    #[serde(default)]
    pub velocity_noise_mps: f64,
    /// `guidance = "reference"`: [time s, heading deg] and [time s, speed m/s] steps.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub heading_schedule_deg: Vec<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub speed_schedule_mps: Vec<[f64; 2]>,
    /// Period of the state broadcast, s (0 = never broadcast).
    #[serde(default = "default_broadcast_period")]
    pub broadcast_period_s: f64,
    /// Time of the first broadcast within the period, s. When absent, the launcher spreads the
    /// nodes evenly over the period (node i of N at i·period/N) and records the value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub broadcast_phase_s: Option<f64>,
    /// Coordination: metres of path per unit of gamma (4.5)–(4.6). Absent: the radius for
    /// circles (gamma = S/R, rad), the mean semi-axis for ellipses, 1 for lines (gamma = S, m).
    /// For non-aligned lines (4.3) use 2·cos(alpha) on the second vehicle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gamma_scale: Option<f64>,
    /// Formation offset added to gamma (end of section 4.2), gamma units.
    #[serde(default)]
    pub gamma_offset: f64,
}

impl VehicleConfig {
    /// The ILOS integral gain sigma (default 0.1).
    pub fn ilos_sigma(&self) -> f64 {
        self.ilos_sigma.unwrap_or(DEFAULT_ILOS_SIGMA)
    }

    /// Metres of path per unit of gamma.
    pub fn gamma_scale_m(&self) -> f64 {
        self.gamma_scale.unwrap_or(match self.path.kind {
            PathKind::Circle => self.path.radius_m.unwrap_or(1.0),
            PathKind::Ellipse => self.path.semi_axes_m.map_or(1.0, |[a, b]| (a + b) / 2.0),
            _ => 1.0,
        })
    }
}

fn default_speed() -> f64 {
    0.5
}
fn default_max_speed() -> f64 {
    1.5
}
fn default_max_yaw_rate() -> f64 {
    0.5
}
fn default_heading_gain() -> f64 {
    1.0
}
const DEFAULT_ILOS_SIGMA: f64 = 0.1;
fn default_lookahead() -> f64 {
    8.0
}
fn default_omega_n() -> f64 {
    0.09
}
fn default_zeta() -> f64 {
    0.7
}
fn default_k3() -> f64 {
    2.0
}
fn default_k4() -> f64 {
    0.2
}
fn default_lin_speed() -> f64 {
    1.0
}
fn default_max_force() -> f64 {
    40.0
}
fn default_max_moment() -> f64 {
    5.0
}
fn default_broadcast_period() -> f64 {
    1.0
}

/// The `[world]` table: the ocean current of (3.23), optionally varying slowly:
/// v_c(t) = current_mps + current_amplitude_mps·sin(2π t / current_period_s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldConfig {
    /// Mean current, m/s.
    pub current_mps: [f64; 2],
    /// Amplitude of its slow variation, m/s.
    pub current_amplitude_mps: [f64; 2],
    /// Period of the variation, s.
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
#[serde(deny_unknown_fields)]
pub struct TargetConfig {
    pub name: String,
    /// Initial position, m.
    pub position_m: [f64; 2],
    /// Constant velocity over ground, m/s (the thesis' v_P = [0.05, 0.05]).
    #[serde(default = "default_target_velocity")]
    pub velocity_mps: [f64; 2],
    /// Period of the state broadcast, s (0 = never broadcast).
    #[serde(default = "default_target_period")]
    pub broadcast_period_s: f64,
    /// See [`VehicleConfig::broadcast_phase_s`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub broadcast_phase_s: Option<f64>,
    /// Present: the target moves along this path (line, waypoints, lawn-mower, ...) at
    /// `speed_mps` instead of at `velocity_mps`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub path: Option<PathConfig>,
    /// Speed along `path`, m/s (absent: |velocity_mps|).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_mps: Option<f64>,
    /// Rotation omega_P of the path frame {P} attached to the target (section 6.3), rad/s,
    /// and its initial orientation, degrees. Part of the mission plan every tracker knows.
    #[serde(default)]
    pub frame_rate_rad_s: f64,
    #[serde(default)]
    pub frame_heading_deg: f64,
    /// Algorithm 1 (section 6.6.5): lower the speed on the formation error reports.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_adjust: Option<crate::tracking::SpeedAdjustConfig>,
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

/// What a `[[fault]]` does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// The node hands its modem 1 to 40 random bytes once per `period_s` (a corrupted stack):
    /// the channel delivers them like any packet and each receiver counts a decode error.
    GarbagePackets,
    /// The vehicle's speed reference is forced to `speed_mps` (Fig. 4.7's malfunction).
    ForcedSpeed,
    /// The heading reference is offset by `offset_deg` (a compass fault, Figs. 6.14–6.15).
    HeadingOffset,
}

/// One `[[fault]]`, active over [from_s, to_s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultConfig {
    pub kind: FaultKind,
    /// Node the fault affects.
    pub node: String,
    /// Start, s.
    pub from_s: f64,
    /// End (exclusive), s.
    pub to_s: f64,
    /// Period of the faulty action, s (garbage_packets).
    #[serde(default = "default_fault_period")]
    pub period_s: f64,
    /// Forced speed, m/s (forced_speed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_mps: Option<f64>,
    /// Heading offset, degrees (heading_offset).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub offset_deg: Option<f64>,
}

impl FaultConfig {
    pub fn active(&self, t_s: f64) -> bool {
        t_s >= self.from_s && t_s < self.to_s
    }
}

fn default_fault_period() -> f64 {
    1.0
}
