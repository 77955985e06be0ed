//! `vehicle.model`: which motion model a vehicle integrates, each variant with only its own
//! parameters (`model = { type = "medusa", heading_loop = "thesis" }`,
//! `model = { type = "unicycle", max_speed_mps = 1.5 }`). Absent: a MEDUSA with defaults.

use super::{range, range_all};
use serde::{Deserialize, Serialize};
use shoal_base::FieldError;

/// The motion model, tagged by `type`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum ModelConfig {
    /// The MEDUSA 3-DOF dynamics (2.13)–(2.15) with its LQR heading loop and speed law.
    Medusa(MedusaConfig),
    /// Unicycle kinematics (5.1) with speed and yaw-rate limits (the "simplified model").
    Unicycle(UnicycleConfig),
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig::Medusa(MedusaConfig::default())
    }
}

impl ModelConfig {
    pub fn is_unicycle(&self) -> bool {
        matches!(self, ModelConfig::Unicycle(_))
    }

    /// Range checks of the variant's fields; `p` is the table's path (`vehicle.0.model`).
    pub fn validate(&self, e: &mut Vec<FieldError>, p: &str) {
        match self {
            ModelConfig::Medusa(m) => m.validate(e, p),
            ModelConfig::Unicycle(u) => u.validate(e, p),
        }
    }
}

/// Normalisation presets of the heading LQR (3.7)–(3.9); both with tau_max = 5 N·m.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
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

/// `model = { type = "medusa", ... }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct MedusaConfig {
    /// Heading-loop normalisation preset; the four fields after it override its values.
    #[serde(default)]
    pub heading_loop: HeadingLoop,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 180.0)))]
    pub psi_max_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 1000.0)))]
    pub r_max_rad_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 1000.0)))]
    pub v_max_mps: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 1000.0)))]
    pub tau_max_nm: Option<f64>,
    /// Surge speed about which (3.4) is linearised, m/s (the thesis: 1 m/s).
    #[serde(default = "default_lin_speed")]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 3.0)))]
    pub linearization_surge_mps: f64,
    /// Thruster limits: common mode (surge force, N) and differential mode (yaw moment, N·m).
    /// 40 N holds about 1.25 m/s by (3.14); 5 N·m is the tau_max of both presets.
    #[serde(default = "default_max_force")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 1000.0)))]
    pub max_surge_force_n: f64,
    #[serde(default = "default_max_moment")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 1000.0)))]
    pub max_yaw_moment_nm: f64,
}

impl Default for MedusaConfig {
    fn default() -> Self {
        Self {
            heading_loop: HeadingLoop::default(),
            psi_max_deg: None,
            r_max_rad_s: None,
            v_max_mps: None,
            tau_max_nm: None,
            linearization_surge_mps: default_lin_speed(),
            max_surge_force_n: default_max_force(),
            max_yaw_moment_nm: default_max_moment(),
        }
    }
}

impl MedusaConfig {
    /// The heading loop's normalisation (the preset's, overridden field by field):
    /// (psi_max_deg, r_max_rad_s, v_max_mps, tau_max_nm).
    pub fn limits(&self) -> (f64, f64, f64, f64) {
        let (psi, r, v, tau) = self.heading_loop.limits();
        (
            self.psi_max_deg.unwrap_or(psi),
            self.r_max_rad_s.unwrap_or(r),
            self.v_max_mps.unwrap_or(v),
            self.tau_max_nm.unwrap_or(tau),
        )
    }

    pub fn validate(&self, e: &mut Vec<FieldError>, p: &str) {
        if let Some(v) = self.psi_max_deg {
            range(e, format!("{p}.psi_max_deg"), v, 0.0, 180.0, true);
        }
        for (k, v) in [
            ("r_max_rad_s", self.r_max_rad_s),
            ("v_max_mps", self.v_max_mps),
            ("tau_max_nm", self.tau_max_nm),
        ] {
            if let Some(v) = v {
                range(e, format!("{p}.{k}"), v, 0.0, 1000.0, true);
            }
        }
        range_all(
            e,
            p,
            &[
                (
                    "linearization_surge_mps",
                    self.linearization_surge_mps,
                    0.0,
                    3.0,
                    false,
                ),
                (
                    "max_surge_force_n",
                    self.max_surge_force_n,
                    0.0,
                    1000.0,
                    true,
                ),
                (
                    "max_yaw_moment_nm",
                    self.max_yaw_moment_nm,
                    0.0,
                    1000.0,
                    true,
                ),
            ],
        );
    }
}

/// `model = { type = "unicycle", ... }`: its limits, m/s and rad/s, and its heading-error
/// gain, 1/s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct UnicycleConfig {
    #[serde(default = "default_max_speed")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 20.0)))]
    pub max_speed_mps: f64,
    #[serde(default = "default_max_yaw_rate")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 10.0)))]
    pub max_yaw_rate_rad_s: f64,
    #[serde(default = "default_heading_gain")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 100.0)))]
    pub heading_gain_per_s: f64,
}

impl Default for UnicycleConfig {
    fn default() -> Self {
        Self {
            max_speed_mps: default_max_speed(),
            max_yaw_rate_rad_s: default_max_yaw_rate(),
            heading_gain_per_s: default_heading_gain(),
        }
    }
}

impl UnicycleConfig {
    pub fn validate(&self, e: &mut Vec<FieldError>, p: &str) {
        range_all(
            e,
            p,
            &[
                ("max_speed_mps", self.max_speed_mps, 0.0, 20.0, true),
                (
                    "max_yaw_rate_rad_s",
                    self.max_yaw_rate_rad_s,
                    0.0,
                    10.0,
                    true,
                ),
                (
                    "heading_gain_per_s",
                    self.heading_gain_per_s,
                    0.0,
                    100.0,
                    true,
                ),
            ],
        );
    }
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
fn default_lin_speed() -> f64 {
    1.0
}
fn default_max_force() -> f64 {
    40.0
}
fn default_max_moment() -> f64 {
    5.0
}
