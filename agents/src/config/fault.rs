//! `[[fault]]`: a malfunction of one node over [from_s, to_s), tagged by `kind`, each kind with
//! its own fields (`kind = "forced_speed"` needs `speed_mps`, `kind = "heading_offset"` needs
//! `offset_deg`, `kind = "garbage_packets"` takes `period_s`), and its checks.

use super::range;
use serde::{Deserialize, Serialize};
use shoal_base::FieldError;

/// What a `[[fault]]` does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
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

impl FaultKind {
    /// Whether only a vehicle can have it (a target has no speed or heading reference).
    pub fn vehicle_only(self) -> bool {
        !matches!(self, FaultKind::GarbagePackets)
    }
}

/// One `[[fault]]` as the scenario file writes it: tagged by `kind`, each kind with only its
/// own fields besides the common `node`, `from_s` and `to_s`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FaultSpec {
    GarbagePackets {
        node: String,
        #[cfg_attr(feature = "schema", schemars(range(min = 0.0)))]
        from_s: f64,
        to_s: f64,
        /// Period of the random packets, s.
        #[serde(default = "default_fault_period")]
        #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 86_400.0)))]
        period_s: f64,
    },
    ForcedSpeed {
        node: String,
        #[cfg_attr(feature = "schema", schemars(range(min = 0.0)))]
        from_s: f64,
        to_s: f64,
        /// Forced speed, m/s.
        #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 100.0)))]
        speed_mps: f64,
    },
    HeadingOffset {
        node: String,
        #[cfg_attr(feature = "schema", schemars(range(min = 0.0)))]
        from_s: f64,
        to_s: f64,
        /// Heading offset, degrees.
        #[cfg_attr(feature = "schema", schemars(range(min = -360.0, max = 360.0)))]
        offset_deg: f64,
    },
}

/// One `[[fault]]`, active over [from_s, to_s), as the nodes read it: `speed_mps` is set
/// exactly for `forced_speed`, `offset_deg` for `heading_offset`. (`period_s` is that of
/// `garbage_packets`, 1 s for the other kinds, which send nothing.)
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(from = "FaultSpec", into = "FaultSpec")]
pub struct FaultConfig {
    pub kind: FaultKind,
    /// Node the fault affects.
    pub node: String,
    /// Start, s.
    pub from_s: f64,
    /// End (exclusive), s.
    pub to_s: f64,
    /// Period of the faulty action, s (garbage_packets).
    pub period_s: f64,
    /// Forced speed, m/s (forced_speed).
    pub speed_mps: Option<f64>,
    /// Heading offset, degrees (heading_offset).
    pub offset_deg: Option<f64>,
}

impl From<FaultSpec> for FaultConfig {
    fn from(s: FaultSpec) -> Self {
        let (kind, node, from_s, to_s, period_s, speed_mps, offset_deg) = match s {
            FaultSpec::GarbagePackets {
                node,
                from_s,
                to_s,
                period_s,
            } => (
                FaultKind::GarbagePackets,
                node,
                from_s,
                to_s,
                period_s,
                None,
                None,
            ),
            FaultSpec::ForcedSpeed {
                node,
                from_s,
                to_s,
                speed_mps,
            } => (
                FaultKind::ForcedSpeed,
                node,
                from_s,
                to_s,
                1.0,
                Some(speed_mps),
                None,
            ),
            FaultSpec::HeadingOffset {
                node,
                from_s,
                to_s,
                offset_deg,
            } => (
                FaultKind::HeadingOffset,
                node,
                from_s,
                to_s,
                1.0,
                None,
                Some(offset_deg),
            ),
        };
        Self {
            kind,
            node,
            from_s,
            to_s,
            period_s,
            speed_mps,
            offset_deg,
        }
    }
}

impl From<FaultConfig> for FaultSpec {
    fn from(f: FaultConfig) -> Self {
        let (node, from_s, to_s) = (f.node, f.from_s, f.to_s);
        match f.kind {
            FaultKind::GarbagePackets => FaultSpec::GarbagePackets {
                node,
                from_s,
                to_s,
                period_s: f.period_s,
            },
            FaultKind::ForcedSpeed => FaultSpec::ForcedSpeed {
                node,
                from_s,
                to_s,
                speed_mps: f.speed_mps.unwrap_or_default(),
            },
            FaultKind::HeadingOffset => FaultSpec::HeadingOffset {
                node,
                from_s,
                to_s,
                offset_deg: f.offset_deg.unwrap_or_default(),
            },
        }
    }
}

fn default_fault_period() -> f64 {
    1.0
}

impl FaultConfig {
    pub fn active(&self, t_s: f64) -> bool {
        t_s >= self.from_s && t_s < self.to_s
    }

    /// Every error of the fault at `p` (`fault.0`); `names` are the nodes, the first
    /// `vehicles` of them vehicles.
    pub fn validate(
        &self,
        p: &str,
        names: &[String],
        vehicles: usize,
        tick_s: f64,
    ) -> Vec<FieldError> {
        let mut e = Vec::new();
        match names.iter().position(|n| *n == self.node) {
            None => e.push(FieldError::new(
                format!("{p}.node"),
                format!("unknown node {:?}; nodes are {names:?}", self.node),
            )),
            Some(i) if i >= vehicles && self.kind.vehicle_only() => e.push(FieldError::new(
                format!("{p}.node"),
                format!(
                    "{:?} is a target: a {} fault needs a vehicle",
                    self.node,
                    kind_name(self.kind)
                ),
            )),
            Some(_) => {}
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
        match self.kind {
            FaultKind::GarbagePackets => {
                let path = format!("{p}.period_s");
                range(&mut e, path.clone(), self.period_s, 0.0, 86_400.0, true);
                shoal_base::check_tick(&mut e, &path, self.period_s, tick_s);
            }
            FaultKind::ForcedSpeed => {
                let v = self.speed_mps.unwrap_or_default();
                range(&mut e, format!("{p}.speed_mps"), v, 0.0, 100.0, false);
            }
            FaultKind::HeadingOffset => {
                let v = self.offset_deg.unwrap_or_default();
                range(&mut e, format!("{p}.offset_deg"), v, -360.0, 360.0, false);
            }
        }
        e
    }
}

fn kind_name(k: FaultKind) -> &'static str {
    match k {
        FaultKind::GarbagePackets => "garbage_packets",
        FaultKind::ForcedSpeed => "forced_speed",
        FaultKind::HeadingOffset => "heading_offset",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fault(text: &str) -> Result<FaultConfig, toml::de::Error> {
        toml::from_str(&format!("node = \"v\"\nfrom_s = 1.0\nto_s = 2.0\n{text}"))
    }

    #[test]
    fn each_kind_needs_its_own_fields_and_no_other() {
        let f = fault("kind = \"forced_speed\"\nspeed_mps = 0.7").unwrap();
        assert_eq!(
            (f.kind, f.speed_mps, f.offset_deg),
            (FaultKind::ForcedSpeed, Some(0.7), None)
        );
        let f = fault("kind = \"garbage_packets\"").unwrap();
        assert_eq!(f.period_s, 1.0);
        for (text, wanted) in [
            ("kind = \"forced_speed\"", "missing field `speed_mps`"),
            ("kind = \"heading_offset\"", "missing field `offset_deg`"),
            (
                "kind = \"heading_offset\"\noffset_deg = 3.0\nspeed_mps = 1.0",
                "unknown field `speed_mps`",
            ),
            (
                "kind = \"forced_speed\"\nspeed_mps = 1.0\nperiod_s = 2.0",
                "unknown field `period_s`",
            ),
        ] {
            let err = fault(text).unwrap_err().to_string();
            assert!(err.contains(wanted), "{text}: {err}");
        }
    }

    #[test]
    fn vehicle_faults_on_a_target_and_periods_below_a_tick_are_errors() {
        let names = ["v".to_string(), "t".to_string()];
        let f = fault("kind = \"heading_offset\"\noffset_deg = 3.0").unwrap();
        assert!(f.validate("fault.0", &names, 1, 0.1).is_empty());
        let on_target = FaultConfig {
            node: "t".into(),
            ..f
        };
        let e = on_target.validate("fault.0", &names, 1, 0.1);
        assert_eq!(e[0].path, "fault.0.node");
        assert!(e[0].message.contains("is a target"), "{e:?}");
        let garbage = FaultConfig {
            node: "t".into(),
            ..fault("kind = \"garbage_packets\"\nperiod_s = 0.05").unwrap()
        };
        let e = garbage.validate("fault.0", &names, 1, 0.1);
        assert_eq!(e.len(), 1, "a target may send garbage: {e:?}");
        assert!(e[0].message.contains("shorter than one tick of 0.1 s"));
    }
}
