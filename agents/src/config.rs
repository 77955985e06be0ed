//! Scenario-facing configuration of the nodes (`[[vehicle]]`, `[[target]]`, `[[fault]]`).
//! Units are in every field's name: SI and radians unless the name says `_deg`.

use serde::{Deserialize, Serialize};
use shoal_base::FieldError;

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
    pub fn validate(&self) -> Vec<FieldError> {
        let mut e = Vec::new();
        finite2(&mut e, "world.current_mps".into(), self.current_mps);
        finite2(
            &mut e,
            "world.current_amplitude_mps".into(),
            self.current_amplitude_mps,
        );
        if self
            .current_mps
            .iter()
            .chain(&self.current_amplitude_mps)
            .any(|v| v.abs() > 5.0)
        {
            e.push(FieldError::new(
                "world.current_mps",
                "allowed [-5, 5] m/s per component",
            ));
        }
        range(
            &mut e,
            "world.current_period_s".into(),
            self.current_period_s,
            0.0,
            1e9,
            true,
        );
        e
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
    /// the channel counts every reception of them as `decode_error`.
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

fn range(e: &mut Vec<FieldError>, path: String, v: f64, lo: f64, hi: f64, lo_open: bool) {
    shoal_base::check_range(e, &path, v, lo, hi, lo_open);
}

fn finite2(e: &mut Vec<FieldError>, path: String, v: [f64; 2]) {
    if !v.iter().all(|x| x.is_finite()) {
        e.push(FieldError::new(path, "must be two finite numbers"));
    }
}

fn period_and_phase(
    e: &mut Vec<FieldError>,
    p: &str,
    period: f64,
    phase: Option<f64>,
    tick_s: f64,
) {
    range(
        e,
        format!("{p}.broadcast_period_s"),
        period,
        0.0,
        86_400.0,
        false,
    );
    if period > 0.0 && period < tick_s {
        e.push(FieldError::new(
            format!("{p}.broadcast_period_s"),
            format!(
                "{period} is shorter than the tick ({tick_s} s): allowed 0 or [{tick_s}, 86400]"
            ),
        ));
    }
    if let Some(ph) = phase {
        range(
            e,
            format!("{p}.broadcast_phase_s"),
            ph,
            0.0,
            period.max(0.0),
            false,
        );
    }
}

impl VehicleConfig {
    pub fn validate(&self, p: &str, tick_s: f64) -> Vec<FieldError> {
        let mut e = Vec::new();
        finite2(&mut e, format!("{p}.position_m"), self.position_m);
        range(
            &mut e,
            format!("{p}.heading_deg"),
            self.heading_deg,
            -360.0,
            360.0,
            false,
        );
        range(
            &mut e,
            format!("{p}.initial_speed_mps"),
            self.initial_speed_mps,
            0.0,
            5.0,
            false,
        );
        range(
            &mut e,
            format!("{p}.speed_mps"),
            self.speed_mps,
            0.0,
            3.0,
            false,
        );
        range(
            &mut e,
            format!("{p}.lookahead_m"),
            self.lookahead_m,
            0.0,
            10_000.0,
            true,
        );
        range(
            &mut e,
            format!("{p}.maurya_omega_n_rad_s"),
            self.maurya_omega_n_rad_s,
            0.0,
            10.0,
            true,
        );
        range(
            &mut e,
            format!("{p}.maurya_zeta"),
            self.maurya_zeta,
            0.0,
            10.0,
            true,
        );
        if let Some(v) = self.ilos_sigma {
            range(&mut e, format!("{p}.ilos_sigma"), v, 0.0, 10.0, true);
        }
        range(
            &mut e,
            format!("{p}.filter_k3"),
            self.filter_k3,
            0.0,
            100.0,
            true,
        );
        range(
            &mut e,
            format!("{p}.filter_k4"),
            self.filter_k4,
            0.0,
            100.0,
            true,
        );
        if let Some(v) = self.psi_max_deg {
            range(&mut e, format!("{p}.psi_max_deg"), v, 0.0, 180.0, true);
        }
        for (k, v) in [
            ("r_max_rad_s", self.r_max_rad_s),
            ("v_max_mps", self.v_max_mps),
            ("tau_max_nm", self.tau_max_nm),
        ] {
            if let Some(v) = v {
                range(&mut e, format!("{p}.{k}"), v, 0.0, 1000.0, true);
            }
        }
        range(
            &mut e,
            format!("{p}.linearization_surge_mps"),
            self.linearization_surge_mps,
            0.0,
            3.0,
            false,
        );
        range(
            &mut e,
            format!("{p}.max_surge_force_n"),
            self.max_surge_force_n,
            0.0,
            1000.0,
            true,
        );
        range(
            &mut e,
            format!("{p}.max_yaw_moment_nm"),
            self.max_yaw_moment_nm,
            0.0,
            1000.0,
            true,
        );
        range(
            &mut e,
            format!("{p}.max_speed_mps"),
            self.max_speed_mps,
            0.0,
            20.0,
            true,
        );
        range(
            &mut e,
            format!("{p}.max_yaw_rate_rad_s"),
            self.max_yaw_rate_rad_s,
            0.0,
            10.0,
            true,
        );
        range(
            &mut e,
            format!("{p}.heading_gain_per_s"),
            self.heading_gain_per_s,
            0.0,
            100.0,
            true,
        );
        range(
            &mut e,
            format!("{p}.position_noise_m"),
            self.position_noise_m,
            0.0,
            100.0,
            false,
        );
        range(
            &mut e,
            format!("{p}.velocity_noise_mps"),
            self.velocity_noise_mps,
            0.0,
            10.0,
            false,
        );
        for (k, sched) in [
            ("heading_schedule_deg", &self.heading_schedule_deg),
            ("speed_schedule_mps", &self.speed_schedule_mps),
        ] {
            for (i, [t, v]) in sched.iter().enumerate() {
                if !(t.is_finite() && v.is_finite() && *t >= 0.0) || (i > 0 && *t < sched[i - 1][0])
                {
                    e.push(FieldError::new(
                        format!("{p}.{k}.{i}"),
                        "entries are [time s >= 0, value], in time order",
                    ));
                }
            }
        }
        if self.guidance == GuidanceKind::Encircle && self.model != VehicleModel::Unicycle {
            e.push(FieldError::new(
                format!("{p}.guidance"),
                "\"encircle\" commands surge and yaw rate (5.8): it needs model = \"unicycle\"",
            ));
        }
        if self.guidance == GuidanceKind::Encircle {
        } else if self.guidance == GuidanceKind::Reference {
            if self.heading_schedule_deg.is_empty() && self.speed_schedule_mps.is_empty() {
                e.push(FieldError::new(
                    format!("{p}.guidance"),
                    "\"reference\" needs heading_schedule_deg or speed_schedule_mps",
                ));
            }
        } else {
            e.extend(self.path.validate(&format!("{p}.path")));
        }
        period_and_phase(
            &mut e,
            p,
            self.broadcast_period_s,
            self.broadcast_phase_s,
            tick_s,
        );
        if let Some(g) = self.gamma_scale {
            range(&mut e, format!("{p}.gamma_scale"), g, 0.0, 1e9, true);
        }
        range(
            &mut e,
            format!("{p}.gamma_offset"),
            self.gamma_offset,
            -1e9,
            1e9,
            false,
        );
        e
    }
}

impl PathConfig {
    pub fn validate(&self, p: &str) -> Vec<FieldError> {
        let mut e = Vec::new();
        let mut need = |name: &str, present: bool| {
            if !present {
                e.push(FieldError::new(
                    format!("{p}.{name}"),
                    format!("required for a path of type {:?}", self.kind),
                ));
            }
        };
        match self.kind {
            PathKind::Line => {
                need("start_m", self.start_m.is_some());
                need("end_m", self.end_m.is_some());
            }
            PathKind::Waypoints => need(
                "points_m",
                self.points_m.as_ref().is_some_and(|v| v.len() >= 2),
            ),
            PathKind::Lawnmower => {
                need("origin_m", self.origin_m.is_some());
                need("leg_length_m", self.leg_length_m.is_some());
                need("spacing_m", self.spacing_m.is_some());
                need("legs", self.legs.is_some());
            }
            PathKind::Circle => {
                need("center_m", self.center_m.is_some());
                need("radius_m", self.radius_m.is_some());
            }
            PathKind::Ellipse => {
                need("center_m", self.center_m.is_some());
                need("semi_axes_m", self.semi_axes_m.is_some());
            }
        }
        for (k, v) in [
            ("start_m", self.start_m),
            ("end_m", self.end_m),
            ("origin_m", self.origin_m),
            ("center_m", self.center_m),
        ] {
            if let Some(v) = v {
                finite2(&mut e, format!("{p}.{k}"), v);
            }
        }
        if let (Some(a), Some(b)) = (self.start_m, self.end_m) {
            if a == b {
                e.push(FieldError::new(
                    format!("{p}.end_m"),
                    "must differ from start_m",
                ));
            }
        }
        if let Some(pts) = &self.points_m {
            for (i, w) in pts.windows(2).enumerate() {
                if w[0] == w[1] || !w.iter().flatten().all(|x| x.is_finite()) {
                    e.push(FieldError::new(
                        format!("{p}.points_m.{}", i + 1),
                        "consecutive points must be finite and distinct",
                    ));
                }
            }
        }
        for (k, v) in [
            ("leg_length_m", self.leg_length_m),
            ("spacing_m", self.spacing_m),
            ("radius_m", self.radius_m),
        ] {
            if let Some(v) = v {
                range(&mut e, format!("{p}.{k}"), v, 0.0, 1e6, true);
            }
        }
        if let Some(l) = self.legs {
            if !(1..=1000).contains(&l) {
                e.push(FieldError::new(
                    format!("{p}.legs"),
                    format!("{l} is out of range: allowed [1, 1000]"),
                ));
            }
        }
        if let Some([a, b]) = self.semi_axes_m {
            range(&mut e, format!("{p}.semi_axes_m"), a.min(b), 0.0, 1e6, true);
        }
        if let Some(s) = &self.speeds_mps {
            for (i, v) in s.iter().enumerate() {
                range(&mut e, format!("{p}.speeds_mps.{i}"), *v, 0.0, 3.0, false);
            }
        }
        e
    }

    /// Build the path; `default_speed_mps` fills the speed profile where none is given.
    pub fn build(&self, default_speed_mps: f64) -> crate::path::Path {
        use crate::path::Path;
        let speeds = self
            .speeds_mps
            .clone()
            .unwrap_or_else(|| vec![default_speed_mps]);
        let first = speeds[0];
        match self.kind {
            PathKind::Line => Path::waypoints(
                &[
                    self.start_m.unwrap_or([0.0; 2]),
                    self.end_m.unwrap_or([1.0, 0.0]),
                ],
                &speeds,
            ),
            PathKind::Waypoints => Path::waypoints(
                self.points_m
                    .as_deref()
                    .unwrap_or(&[[0.0, 0.0], [1.0, 0.0]]),
                &speeds,
            ),
            PathKind::Lawnmower => {
                let lm = Path::lawnmower(
                    self.origin_m.unwrap_or([0.0; 2]),
                    self.heading_deg.unwrap_or(0.0).to_radians(),
                    self.leg_length_m.unwrap_or(1.0),
                    self.spacing_m.unwrap_or(1.0),
                    self.legs.unwrap_or(1) as usize,
                    self.turn_left.unwrap_or(true),
                    first,
                );
                match lm {
                    Path::Segments(mut segs) => {
                        for (i, s) in segs.iter_mut().enumerate() {
                            let v = *speeds.get(i).or(speeds.last()).unwrap_or(&first);
                            match s {
                                crate::path::Segment::Line { speed_mps, .. }
                                | crate::path::Segment::Arc { speed_mps, .. } => *speed_mps = v,
                            }
                        }
                        Path::Segments(segs)
                    }
                    other => other,
                }
            }
            PathKind::Circle => Path::Circle {
                center_m: self.center_m.unwrap_or([0.0; 2]),
                radius_m: self.radius_m.unwrap_or(1.0),
                clockwise: self.clockwise.unwrap_or(false),
                speed_mps: first,
            },
            PathKind::Ellipse => Path::Ellipse {
                center_m: self.center_m.unwrap_or([0.0; 2]),
                semi_axes_m: self.semi_axes_m.unwrap_or([1.0, 1.0]),
                rotation_rad: self.rotation_deg.unwrap_or(0.0).to_radians(),
                clockwise: self.clockwise.unwrap_or(false),
                speed_mps: first,
            },
        }
    }
}

impl TargetConfig {
    pub fn validate(&self, p: &str, tick_s: f64) -> Vec<FieldError> {
        let mut e = Vec::new();
        finite2(&mut e, format!("{p}.position_m"), self.position_m);
        finite2(&mut e, format!("{p}.velocity_mps"), self.velocity_mps);
        if self.velocity_mps.iter().any(|v| v.abs() > 20.0) {
            e.push(FieldError::new(
                format!("{p}.velocity_mps"),
                "allowed [-20, 20] m/s per component",
            ));
        }
        period_and_phase(
            &mut e,
            p,
            self.broadcast_period_s,
            self.broadcast_phase_s,
            tick_s,
        );
        if let Some(path) = &self.path {
            e.extend(path.validate(&format!("{p}.path")));
        }
        if let Some(v) = self.speed_mps {
            range(&mut e, format!("{p}.speed_mps"), v, 0.0, 20.0, false);
            if self.path.is_none() {
                e.push(FieldError::new(
                    format!("{p}.speed_mps"),
                    "is the speed along `path`: give a path, or set velocity_mps alone",
                ));
            }
        }
        range(
            &mut e,
            format!("{p}.frame_rate_rad_s"),
            self.frame_rate_rad_s,
            -10.0,
            10.0,
            false,
        );
        range(
            &mut e,
            format!("{p}.frame_heading_deg"),
            self.frame_heading_deg,
            -360.0,
            360.0,
            false,
        );
        if let Some(a) = &self.speed_adjust {
            e.extend(a.validate(&format!("{p}.speed_adjust")));
        }
        e
    }
}

impl FaultConfig {
    pub fn validate(&self, p: &str, names: &[String], tick_s: f64) -> Vec<FieldError> {
        let mut e = Vec::new();
        if !names.contains(&self.node) {
            e.push(FieldError::new(
                format!("{p}.node"),
                format!("unknown node {:?}; nodes are {names:?}", self.node),
            ));
        }
        range(
            &mut e,
            format!("{p}.from_s"),
            self.from_s,
            0.0,
            f64::MAX,
            false,
        );
        if self.to_s.partial_cmp(&self.from_s) != Some(std::cmp::Ordering::Greater) {
            e.push(FieldError::new(
                format!("{p}.to_s"),
                format!("must be greater than from_s = {}", self.from_s),
            ));
        }
        range(
            &mut e,
            format!("{p}.period_s"),
            self.period_s,
            tick_s,
            86_400.0,
            false,
        );
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ilos_sigma_defaults_to_0_1_and_is_range_checked() {
        let base = "name = \"v\"\nposition_m = [0.0, -5.0]\nguidance = \"ilos\"\npath = { type = \"line\", start_m = [0.0, 0.0], end_m = [10.0, 0.0] }\n";
        let v: VehicleConfig = toml::from_str(base).unwrap();
        assert_eq!(v.guidance, GuidanceKind::Ilos);
        assert_eq!(v.ilos_sigma(), 0.1);
        assert!(v.validate("vehicle.0", 0.1).is_empty());
        for (sigma, ok) in [
            (0.2, true),
            (10.0, true),
            (0.0, false),
            (-0.1, false),
            (11.0, false),
        ] {
            let v: VehicleConfig = toml::from_str(&format!("{base}ilos_sigma = {sigma}")).unwrap();
            let errors = v.validate("vehicle.0", 0.1);
            assert_eq!(errors.is_empty(), ok, "sigma {sigma}: {errors:?}");
        }
    }
}
