//! The `[coordination]` table: the law and the communication policy are tables tagged by
//! `type`, each with only its own parameters (`law = { type = "tanh", k_e = 0.2 }`,
//! `policy = { type = "event", k_c = 0.15, max_silence_s = 30.0 }`), and their checks.

use super::{
    CoordinationLaw, DecayingThreshold, EventTriggered, PeriodicPolicy, SaturatedLaw, TanhLaw,
    TriggerPolicy, WithHeartbeat,
};
use serde::{Deserialize, Serialize};
use shoal_base::FieldError;

/// What the estimator (4.26) assumes of a vehicle's rate between messages. (4.26) uses the
/// Laplacian term, which needs neighbours of neighbours; these are what every party can compute,
/// so that the sender's estimate of itself evolves exactly as its neighbours' estimate of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum EstimatorRate {
    /// gamma_hat' = v_r.
    #[default]
    Nominal,
    /// gamma_hat' = the rate the vehicle reported in its last message.
    Reported,
    /// (4.26) as printed: gamma_hat_j' = v_r + v_c(gamma_hat_j − mean of the other estimates
    /// the vehicle holds), the coordination law on the estimates themselves. Each vehicle
    /// knows only its own neighbourhood, so this is (4.26) exactly on a complete graph (every
    /// chapter-6 scenario) and an approximation otherwise; a received gamma is propagated over
    /// its age at v_r.
    Coupled,
}

/// The coordination law, tagged by `type`. Absent: tanh with k_e = 0.2.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum LawConfig {
    /// (4.22): v_c = −k_e·tanh(zeta).
    Tanh(TanhConfig),
    /// (4.10) with saturation: v_c = −sat(k_c_gain·zeta, ±saturation).
    Saturated(SaturatedConfig),
}

/// `{ type = "tanh", k_e }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct TanhConfig {
    /// Bound of the correction, gamma units/s.
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 100.0)))]
    pub k_e: f64,
}

/// `{ type = "saturated", k_c_gain, saturation }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct SaturatedConfig {
    /// Gain, 1/s.
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 100.0)))]
    pub k_c_gain: f64,
    /// Saturation, gamma units/s.
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 100.0)))]
    pub saturation: f64,
}

impl Default for TanhConfig {
    fn default() -> Self {
        Self { k_e: 0.2 }
    }
}
impl Default for SaturatedConfig {
    fn default() -> Self {
        Self {
            k_c_gain: 0.1,
            saturation: 0.3,
        }
    }
}
impl Default for LawConfig {
    fn default() -> Self {
        LawConfig::Tanh(TanhConfig::default())
    }
}

/// When a vehicle broadcasts, tagged by `type`. Absent: event-triggered, k_c = 0.15.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum PolicyConfig {
    /// Every tick.
    Continuous(ContinuousConfig),
    /// Every `period_s`.
    Periodic(PeriodicConfig),
    /// (6.14): when |gamma − gamma_hat| >= k_c, plus an optional heartbeat.
    Event(EventConfig),
    /// When |gamma − gamma_hat| > c0 + c1·e^(−alpha·t), plus an optional heartbeat.
    Decaying(DecayingConfig),
}

/// `{ type = "continuous" }`: no parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ContinuousConfig {}

/// `{ type = "periodic", period_s }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct PeriodicConfig {
    /// Period, s (at least one tick).
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 86_400.0)))]
    pub period_s: f64,
}

/// `{ type = "event", k_c, max_silence_s }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct EventConfig {
    /// Threshold k_c of (6.14), gamma units.
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 1e6)))]
    pub k_c: f64,
    /// Heartbeat: broadcast anyway after this long without a broadcast, s (0 = none).
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 86_400.0)))]
    pub max_silence_s: f64,
}

/// `{ type = "decaying", c0, c1, alpha, max_silence_s }`: DSOR's MEDUSA software's threshold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct DecayingConfig {
    /// c0 + c1·e^(−alpha·t): gamma units, gamma units, 1/s.
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 1e6)))]
    pub c0: f64,
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 1e6)))]
    pub c1: f64,
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 100.0)))]
    pub alpha: f64,
    /// Heartbeat, s (0 = none); see [`EventConfig::max_silence_s`].
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 86_400.0)))]
    pub max_silence_s: f64,
}

impl Default for EventConfig {
    fn default() -> Self {
        Self {
            k_c: 0.15,
            max_silence_s: 0.0,
        }
    }
}
impl Default for DecayingConfig {
    fn default() -> Self {
        Self {
            c0: 0.001,
            c1: 5.0,
            alpha: 1.0,
            max_silence_s: 0.0,
        }
    }
}
impl Default for PolicyConfig {
    fn default() -> Self {
        PolicyConfig::Event(EventConfig::default())
    }
}

impl PolicyConfig {
    /// The heartbeat of an event-triggered or decaying policy, s (0 = none or not applicable).
    pub fn max_silence_s(&self) -> f64 {
        match self {
            PolicyConfig::Event(p) => p.max_silence_s,
            PolicyConfig::Decaying(p) => p.max_silence_s,
            PolicyConfig::Continuous(_) | PolicyConfig::Periodic(_) => 0.0,
        }
    }
}

/// The `[coordination]` table: present means the vehicles coordinate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct CoordinationConfig {
    /// Common rate of the path parameters v_r, gamma units/s (m/s on lines with
    /// gamma_scale_m = 1; rad/s on circles, where gamma = S/R).
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 100.0)))]
    pub v_r: f64,
    pub law: LawConfig,
    pub policy: PolicyConfig,
    /// The first broadcasts are spread over this, s: vehicle i of N starts at
    /// i·first_broadcast_spread_s/N, so that a fleet that starts together does not talk at
    /// once. Absent: the periodic policy's period_s, otherwise 1 s.
    #[serde(skip_serializing_if = "Option::is_none")]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 86_400.0)))]
    pub first_broadcast_spread_s: Option<f64>,
    pub estimator_rate: EstimatorRate,
    /// Propagate a received gamma over its age (t_now − the sender's stamp) at the rate of
    /// (4.26), so that a neighbour's estimate of vehicle j is j's own estimate of itself
    /// (the default). `false` takes it as current, as the thesis may (it assumes negligible
    /// delay): the estimate then lags by the rate times the delivery age, which biases every
    /// zeta_hat and keeps the trigger (6.14) firing (Fig. 6.5, k_c = 0.15, 3 s of extra delay:
    /// 259 broadcasts against 106 at 0 s; 109 with time stamps).
    pub timestamps: bool,
    /// Formation is reached once every |zeta_i| stays below this, gamma units.
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 1e6)))]
    pub formation_threshold: f64,
    /// Each heartbeat (`max_silence_s`) or periodic-policy broadcast is late by a random whole
    /// number of ticks up to this, s (uniform, seeded: ChaCha8 stream 4000 + node index);
    /// 0 = exactly on time. Keeps vehicles with one period from phase-locking.
    #[serde(skip_serializing_if = "is_zero")]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 86_400.0)))]
    pub timing_jitter_s: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for CoordinationConfig {
    fn default() -> Self {
        Self {
            v_r: 0.5,
            law: LawConfig::default(),
            policy: PolicyConfig::default(),
            first_broadcast_spread_s: None,
            estimator_rate: EstimatorRate::Nominal,
            timestamps: true,
            formation_threshold: 0.1,
            timing_jitter_s: 0.0,
        }
    }
}

impl CoordinationConfig {
    pub fn law(&self) -> Box<dyn CoordinationLaw> {
        match &self.law {
            LawConfig::Tanh(l) => Box::new(TanhLaw { k_e: l.k_e }),
            LawConfig::Saturated(l) => Box::new(SaturatedLaw {
                k_c: l.k_c_gain,
                limit: l.saturation,
            }),
        }
    }

    /// The spread of the first broadcasts, s (see `first_broadcast_spread_s`).
    pub fn first_broadcast_spread_s(&self) -> f64 {
        match (&self.first_broadcast_spread_s, &self.policy) {
            (Some(s), _) => *s,
            (None, PolicyConfig::Periodic(p)) => p.period_s,
            (None, _) => 1.0,
        }
    }

    /// Every error of the table; `tick_s` is the simulation's tick.
    pub fn validate(&self, tick_s: f64) -> Vec<FieldError> {
        let mut e = Vec::new();
        range(&mut e, "v_r", self.v_r, 0.0, 100.0, false);
        let threshold = self.formation_threshold;
        range(&mut e, "formation_threshold", threshold, 0.0, 1e6, false);
        if let Some(s) = self.first_broadcast_spread_s {
            range(&mut e, "first_broadcast_spread_s", s, 0.0, 86_400.0, false);
        }
        match &self.law {
            LawConfig::Tanh(l) => range(&mut e, "law.k_e", l.k_e, 0.0, 100.0, false),
            LawConfig::Saturated(l) => {
                range(&mut e, "law.k_c_gain", l.k_c_gain, 0.0, 100.0, false);
                range(&mut e, "law.saturation", l.saturation, 0.0, 100.0, false);
            }
        }
        self.policy.validate(&mut e, tick_s);
        range(
            &mut e,
            "timing_jitter_s",
            self.timing_jitter_s,
            0.0,
            86_400.0,
            false,
        );
        let period = match &self.policy {
            PolicyConfig::Periodic(p) => p.period_s,
            p => p.max_silence_s(),
        };
        if self.timing_jitter_s > 0.0 && period > 0.0 && self.timing_jitter_s >= period {
            e.push(FieldError::new(
                "coordination.timing_jitter_s",
                format!(
                    "{} is out of range: it must be less than the policy's period or max_silence_s ({period} s)",
                    self.timing_jitter_s
                ),
            ));
        }
        e
    }
}

impl PolicyConfig {
    /// Range checks of the policy's fields; its periods at least one tick of `tick_s`.
    fn validate(&self, e: &mut Vec<FieldError>, tick_s: f64) {
        match self {
            PolicyConfig::Continuous(_) => {}
            PolicyConfig::Periodic(p) => {
                range(e, "policy.period_s", p.period_s, 0.0, 86_400.0, true);
                shoal_base::check_tick(e, "coordination.policy.period_s", p.period_s, tick_s);
            }
            PolicyConfig::Event(p) => range(e, "policy.k_c", p.k_c, 0.0, 1e6, false),
            PolicyConfig::Decaying(p) => {
                range(e, "policy.c0", p.c0, 0.0, 1e6, false);
                range(e, "policy.c1", p.c1, 0.0, 1e6, false);
                range(e, "policy.alpha", p.alpha, 0.0, 100.0, false);
            }
        }
        if matches!(self, PolicyConfig::Event(_) | PolicyConfig::Decaying(_)) {
            let heartbeat = self.max_silence_s();
            range(e, "policy.max_silence_s", heartbeat, 0.0, 86_400.0, false);
            shoal_base::check_tick(e, "coordination.policy.max_silence_s", heartbeat, tick_s);
        }
    }
}

/// Push an error unless `coordination.{k}` is in range.
fn range(e: &mut Vec<FieldError>, k: &str, v: f64, lo: f64, hi: f64, lo_open: bool) {
    shoal_base::check_range(e, &format!("coordination.{k}"), v, lo, hi, lo_open);
}

/// The policy a vehicle runs; `phase_s` spreads periodic broadcasts, `jitter` (drawn from
/// `timing_jitter_s`) delays each periodic broadcast or heartbeat.
pub fn make_policy(
    c: &CoordinationConfig,
    phase_s: f64,
    tick_s: f64,
    jitter: crate::node::Jitter,
) -> Box<dyn TriggerPolicy> {
    let inner: Box<dyn TriggerPolicy> = match &c.policy {
        PolicyConfig::Continuous(_) => Box::new(super::Continuous),
        PolicyConfig::Periodic(p) => Box::new(PeriodicPolicy(
            crate::node::Periodic::from_seconds(p.period_s, phase_s, tick_s).with_jitter(jitter),
        )),
        PolicyConfig::Event(p) => Box::new(EventTriggered { k_c: p.k_c }),
        PolicyConfig::Decaying(p) => Box::new(DecayingThreshold {
            c0: p.c0,
            c1: p.c1,
            alpha: p.alpha,
        }),
    };
    let max_silence_s = c.policy.max_silence_s();
    if max_silence_s > 0.0 {
        Box::new(WithHeartbeat::new(inner, max_silence_s, jitter, tick_s))
    } else {
        inner
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<CoordinationConfig, toml::de::Error> {
        toml::from_str(text)
    }

    #[test]
    fn each_law_and_policy_takes_only_its_own_keys() {
        let c = parse("").unwrap();
        assert_eq!(c, CoordinationConfig::default());
        assert_eq!(c.first_broadcast_spread_s(), 1.0);
        let c = parse("policy = { type = \"periodic\", period_s = 4.0 }").unwrap();
        assert_eq!(
            c.first_broadcast_spread_s(),
            4.0,
            "the period spreads by default"
        );
        for (text, wanted) in [
            (
                "policy = { type = \"periodic\", period_s = 1.0, k_c = 0.3 }",
                "unknown field `k_c`",
            ),
            (
                "law = { type = \"tanh\", saturation = 0.3 }",
                "unknown field `saturation`",
            ),
            (
                "policy = { type = \"periodic\" }",
                "missing field `period_s`",
            ),
            (
                "policy = { type = \"continuous\", max_silence_s = 5.0 }",
                "unknown field `max_silence_s`",
            ),
            ("period_s = 5.0", "unknown field `period_s`"),
            ("policy = \"event\"", "invalid type"),
        ] {
            let err = parse(text).unwrap_err().to_string();
            assert!(err.contains(wanted), "{text}: {err}");
        }
    }

    #[test]
    fn periods_below_one_tick_and_out_of_range_values_are_errors() {
        let c = parse("policy = { type = \"periodic\", period_s = 0.05 }").unwrap();
        let e = c.validate(0.1);
        assert_eq!(e[0].path, "coordination.policy.period_s", "{e:?}");
        assert!(e[0].message.contains("shorter than one tick of 0.1 s"));
        let c = parse("policy = { type = \"event\", max_silence_s = 0.01 }").unwrap();
        assert_eq!(c.validate(0.1)[0].path, "coordination.policy.max_silence_s");
        let c = parse("law = { type = \"saturated\", saturation = -1.0 }").unwrap();
        assert_eq!(c.validate(0.1)[0].path, "coordination.law.saturation");
        let c = parse("policy = { type = \"decaying\", max_silence_s = 30.0 }").unwrap();
        assert!(c.validate(0.1).is_empty());
        assert_eq!(c.policy.max_silence_s(), 30.0);
    }
}
