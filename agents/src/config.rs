//! Scenario-facing configuration of the nodes (`[[vehicle]]`, `[[target]]`, `[[fault]]`).
//! Units are in every field's name: SI and radians unless the name says `_deg`.

use serde::{Deserialize, Serialize};
use shoal_channel::config::FieldError;

/// Which motion model a vehicle integrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum VehicleModel {
    /// Unicycle kinematics (5.1) with speed and yaw-rate limits.
    #[default]
    Unicycle,
}

/// A straight-line path (the vehicles issue adds arcs, circles and ellipses).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PathConfig {
    /// First waypoint, m.
    pub start_m: [f64; 2],
    /// Second waypoint (sets the direction; the line goes on beyond it), m.
    pub end_m: [f64; 2],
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
    /// Desired surge speed, m/s.
    #[serde(default = "default_speed")]
    pub speed_mps: f64,
    /// Speed limit of the model, m/s.
    #[serde(default = "default_max_speed")]
    pub max_speed_mps: f64,
    /// Yaw-rate limit of the model, rad/s.
    #[serde(default = "default_max_yaw_rate")]
    pub max_yaw_rate_rad_s: f64,
    /// Heading-error gain of the yaw-rate command, 1/s.
    #[serde(default = "default_heading_gain")]
    pub heading_gain_per_s: f64,
    /// LOS look-ahead distance d_LOS of (3.15c), m.
    #[serde(default = "default_lookahead")]
    pub lookahead_m: f64,
    /// Path to follow.
    pub path: PathConfig,
    /// Period of the state broadcast, s (0 = never broadcast).
    #[serde(default = "default_broadcast_period")]
    pub broadcast_period_s: f64,
    /// Time of the first broadcast within the period, s. When absent, the launcher spreads the
    /// nodes evenly over the period (node i of N at i·period/N) and records the value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub broadcast_phase_s: Option<f64>,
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
fn default_lookahead() -> f64 {
    8.0
}
fn default_broadcast_period() -> f64 {
    1.0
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
    /// Period of the faulty action, s.
    #[serde(default = "default_fault_period")]
    pub period_s: f64,
}

fn default_fault_period() -> f64 {
    1.0
}

fn range(e: &mut Vec<FieldError>, path: String, v: f64, lo: f64, hi: f64, lo_open: bool) {
    let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
    if !ok {
        let lb = if lo_open { "(" } else { "[" };
        e.push(FieldError::new(
            path,
            format!("{v} is out of range: allowed {lb}{lo}, {hi}]"),
        ));
    }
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
            format!("{p}.max_speed_mps"),
            self.max_speed_mps,
            0.0,
            20.0,
            true,
        );
        range(
            &mut e,
            format!("{p}.speed_mps"),
            self.speed_mps,
            0.0,
            self.max_speed_mps.max(0.0),
            false,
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
            format!("{p}.lookahead_m"),
            self.lookahead_m,
            0.0,
            10_000.0,
            true,
        );
        finite2(&mut e, format!("{p}.path.start_m"), self.path.start_m);
        finite2(&mut e, format!("{p}.path.end_m"), self.path.end_m);
        if self.path.start_m == self.path.end_m {
            e.push(FieldError::new(
                format!("{p}.path.end_m"),
                "must differ from start_m",
            ));
        }
        period_and_phase(
            &mut e,
            p,
            self.broadcast_period_s,
            self.broadcast_phase_s,
            tick_s,
        );
        e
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
