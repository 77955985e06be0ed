//! `vehicle.guidance`: how a vehicle chooses its heading, tagged by `law`, each law with only
//! its own parameters (`guidance = { law = "los", lookahead_m = 8.0 }`). Absent: LOS, 8 m.

use super::{range, range_all};
use serde::{Deserialize, Serialize};
use shoal_base::FieldError;

/// The guidance law, tagged by `law`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "law", rename_all = "lowercase")]
pub enum GuidanceConfig {
    /// Line of sight (3.15) on the tangent line at the projection.
    Los(LosConfig),
    /// Integral LOS (Børhaug, Pavlov and Pettersen, CDC 2008): LOS with an integral of the
    /// cross-track error that removes the steady offset a constant current leaves to LOS.
    Ilos(IlosConfig),
    /// P. Maurya's law (3.22) with its integral term.
    Maurya(MauryaConfig),
    /// No path: follow the heading and speed schedules (Figs. 3.2, 3.3).
    Reference(ReferenceConfig),
    /// Cooperative moving-path following (ch. 6): `path` is drawn in the target's frame {P}
    /// and followed in the virtual frame {VP} with the `local` law; needs `[tracking]`.
    Cmpf(CmpfConfig),
    /// Target encircling by trajectory tracking (ch. 5, unicycle only); needs `[tracking]`.
    Encircle(EncircleConfig),
}

impl Default for GuidanceConfig {
    fn default() -> Self {
        GuidanceConfig::Los(LosConfig::default())
    }
}

impl GuidanceConfig {
    /// The law's name, as written after `law =`.
    pub fn name(&self) -> &'static str {
        match self {
            GuidanceConfig::Los(_) => "los",
            GuidanceConfig::Ilos(_) => "ilos",
            GuidanceConfig::Maurya(_) => "maurya",
            GuidanceConfig::Reference(_) => "reference",
            GuidanceConfig::Cmpf(_) => "cmpf",
            GuidanceConfig::Encircle(_) => "encircle",
        }
    }
    pub fn is_cmpf(&self) -> bool {
        matches!(self, GuidanceConfig::Cmpf(_))
    }
    pub fn is_encircle(&self) -> bool {
        matches!(self, GuidanceConfig::Encircle(_))
    }
    pub fn is_reference(&self) -> bool {
        matches!(self, GuidanceConfig::Reference(_))
    }
    /// A tracker of the target (ch. 5, 6): "cmpf" or "encircle".
    pub fn is_tracker(&self) -> bool {
        self.is_cmpf() || self.is_encircle()
    }
    /// Whether the law follows the vehicle's `path` (all but "reference" and "encircle").
    pub fn follows_path(&self) -> bool {
        !(self.is_reference() || self.is_encircle())
    }

    /// Range checks of the law's fields; `p` is the table's path (`vehicle.0.guidance`).
    pub fn validate(&self, e: &mut Vec<FieldError>, p: &str) {
        match self {
            GuidanceConfig::Los(l) => l.validate(e, p),
            GuidanceConfig::Ilos(l) => l.validate(e, p),
            GuidanceConfig::Maurya(l) => l.validate(e, p),
            GuidanceConfig::Reference(r) => r.validate(e, p),
            GuidanceConfig::Cmpf(c) => c.local.validate(e, &format!("{p}.local")),
            GuidanceConfig::Encircle(_) => {}
        }
    }
}

/// `{ law = "los", lookahead_m }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct LosConfig {
    /// LOS look-ahead distance d_LOS of (3.15c), m.
    #[serde(default = "default_lookahead")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 10_000.0)))]
    pub lookahead_m: f64,
}

impl Default for LosConfig {
    fn default() -> Self {
        Self {
            lookahead_m: default_lookahead(),
        }
    }
}

impl LosConfig {
    pub fn validate(&self, e: &mut Vec<FieldError>, p: &str) {
        range(
            e,
            format!("{p}.lookahead_m"),
            self.lookahead_m,
            0.0,
            10_000.0,
            true,
        );
    }
}

/// `{ law = "ilos", lookahead_m, sigma }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct IlosConfig {
    /// Look-ahead distance, m.
    #[serde(default = "default_lookahead")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 10_000.0)))]
    pub lookahead_m: f64,
    /// Integral gain sigma, in (0, 10]. The integral moves the look-ahead point by
    /// sigma·y_int (y_int in s, so sigma is in fact m/s); keep it well below the surge speed.
    /// See `guidance/ilos.rs`.
    #[serde(default = "default_ilos_sigma")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 10.0)))]
    pub sigma: f64,
}

impl IlosConfig {
    pub fn validate(&self, e: &mut Vec<FieldError>, p: &str) {
        range(
            e,
            format!("{p}.lookahead_m"),
            self.lookahead_m,
            0.0,
            10_000.0,
            true,
        );
        range(e, format!("{p}.sigma"), self.sigma, 0.0, 10.0, true);
    }
}

/// `{ law = "maurya", omega_n_rad_s, zeta }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct MauryaConfig {
    /// Natural frequency of P. Maurya's law (3.21), rad/s (thesis: 0.08, 0.12, for ch. 3
    /// only). Default 0.09: a calibration for the chapter-6 MEDUSA scenarios, the only value
    /// measured by `shoal reproduce` (with u = v_d, section 6.6) that keeps Tables 6.1
    /// (R = 4..10 m) and 6.2 within 0.10 m (the window is about 0.0875–0.0925).
    #[serde(default = "default_omega_n")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 10.0)))]
    pub omega_n_rad_s: f64,
    /// Damping factor of P. Maurya's law (3.21).
    #[serde(default = "default_zeta")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 10.0)))]
    pub zeta: f64,
}

impl Default for MauryaConfig {
    fn default() -> Self {
        Self {
            omega_n_rad_s: default_omega_n(),
            zeta: default_zeta(),
        }
    }
}

impl MauryaConfig {
    pub fn validate(&self, e: &mut Vec<FieldError>, p: &str) {
        range_all(
            e,
            p,
            &[
                ("omega_n_rad_s", self.omega_n_rad_s, 0.0, 10.0, true),
                ("zeta", self.zeta, 0.0, 10.0, true),
            ],
        );
    }
}

/// `{ law = "reference", heading_schedule_deg, speed_schedule_mps }`: [time s, heading deg]
/// and [time s, speed m/s] steps; at least one of them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ReferenceConfig {
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub heading_schedule_deg: Vec<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub speed_schedule_mps: Vec<[f64; 2]>,
}

impl ReferenceConfig {
    pub fn validate(&self, e: &mut Vec<FieldError>, p: &str) {
        if self.heading_schedule_deg.is_empty() && self.speed_schedule_mps.is_empty() {
            e.push(FieldError::new(
                format!("{p}.law"),
                "\"reference\" needs heading_schedule_deg or speed_schedule_mps",
            ));
        }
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
    }
}

/// `{ law = "cmpf", local = { law = "maurya", ... } }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct CmpfConfig {
    /// The path-following law in the virtual frame {VP} (and on the approach line).
    #[serde(default)]
    pub local: LocalLaw,
}

/// A tracker's local law, tagged by `law`: P. Maurya's (the thesis', the default) or LOS.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "law", rename_all = "lowercase")]
pub enum LocalLaw {
    Maurya(MauryaConfig),
    Los(LosConfig),
}

impl Default for LocalLaw {
    fn default() -> Self {
        LocalLaw::Maurya(MauryaConfig::default())
    }
}

impl LocalLaw {
    pub fn validate(&self, e: &mut Vec<FieldError>, p: &str) {
        match self {
            LocalLaw::Maurya(m) => m.validate(e, p),
            LocalLaw::Los(l) => l.validate(e, p),
        }
    }
}

/// `{ law = "encircle" }`: its parameters are the scenario's `[tracking.encircle]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct EncircleConfig {}

fn default_lookahead() -> f64 {
    8.0
}
fn default_ilos_sigma() -> f64 {
    0.1
}
fn default_omega_n() -> f64 {
    0.09
}
fn default_zeta() -> f64 {
    0.7
}
