//! `channel.mac`: the medium access protocol, a table tagged by `type`, each protocol with only
//! its own parameters: `mac = { type = "aloha" }`, `{ type = "tdma", slot_s, guard_s, order }`,
//! `{ type = "csma", backoff_s, max_backoffs }`. Absent: ALOHA.

use serde::{Deserialize, Serialize};
use shoal_base::{check_range, FieldError};

/// The MAC, tagged by `type`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "type", rename_all = "lowercase")]
pub enum Mac {
    /// Transmit as soon as the modem is free.
    Aloha(AlohaConfig),
    /// Each node in its own slot of a frame.
    Tdma(TdmaConfig),
    /// Sense the carrier, back off while it is busy.
    Csma(CsmaConfig),
}

impl Default for Mac {
    fn default() -> Self {
        Mac::Aloha(AlohaConfig {})
    }
}

impl Mac {
    /// Range checks of the protocol's fields; `names` are the scenario's nodes in order.
    pub fn validate(&self, e: &mut Vec<FieldError>, names: &[String]) {
        let p = "channel.mac";
        match self {
            Mac::Aloha(_) => {}
            Mac::Tdma(t) => t.validate(e, p, names),
            Mac::Csma(c) => c.validate(e, p),
        }
    }
}

/// `{ type = "aloha" }`: no parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct AlohaConfig {}

/// `{ type = "tdma", slot_s, guard_s, order }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct TdmaConfig {
    /// Slot length, s.
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 3600.0)))]
    pub slot_s: f64,
    /// Guard at the end of each slot (absorbs propagation), s.
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0)))]
    pub guard_s: f64,
    /// Slot order by node name, each once; nodes not listed take the following slots in
    /// scenario order (empty: scenario order). A frame has one slot per node.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub order: Vec<String>,
}

impl Default for TdmaConfig {
    fn default() -> Self {
        Self {
            slot_s: 5.0,
            guard_s: 0.3,
            order: Vec::new(),
        }
    }
}

impl TdmaConfig {
    fn validate(&self, e: &mut Vec<FieldError>, p: &str, names: &[String]) {
        check_range(e, &format!("{p}.slot_s"), self.slot_s, 0.0, 3600.0, true);
        let slot = self.slot_s.max(0.0);
        check_range(e, &format!("{p}.guard_s"), self.guard_s, 0.0, slot, false);
        for (k, n) in self.order.iter().enumerate() {
            if !names.contains(n) {
                e.push(FieldError::new(
                    format!("{p}.order.{k}"),
                    format!("unknown node {n:?}; nodes are {names:?}"),
                ));
            } else if self.order[..k].contains(n) {
                e.push(FieldError::new(
                    format!("{p}.order.{k}"),
                    format!("{n:?} is listed twice; a node has one slot"),
                ));
            }
        }
    }
}

/// `{ type = "csma", backoff_s, max_backoffs }`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct CsmaConfig {
    /// Longest random back-off, s.
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 3600.0)))]
    pub backoff_s: f64,
    /// Back-offs before giving up (`backoff_exhausted`).
    #[cfg_attr(feature = "schema", schemars(range(min = 0, max = 1000)))]
    pub max_backoffs: u32,
}

impl Default for CsmaConfig {
    fn default() -> Self {
        Self {
            backoff_s: 1.0,
            max_backoffs: 4,
        }
    }
}

impl CsmaConfig {
    fn validate(&self, e: &mut Vec<FieldError>, p: &str) {
        check_range(
            e,
            &format!("{p}.backoff_s"),
            self.backoff_s,
            0.0,
            3600.0,
            false,
        );
        if self.max_backoffs > 1000 {
            e.push(FieldError::new(
                format!("{p}.max_backoffs"),
                "allowed [0, 1000]",
            ));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize)]
    struct Channel {
        #[serde(default)]
        mac: Mac,
    }

    fn mac(text: &str) -> Result<Mac, String> {
        toml::from_str::<Channel>(text)
            .map(|c| c.mac)
            .map_err(|e| e.message().to_string())
    }

    #[test]
    fn each_mac_takes_only_its_own_keys_with_defaults() {
        assert_eq!(mac("").unwrap(), Mac::Aloha(AlohaConfig {}));
        let t = mac("mac = { type = \"tdma\", slot_s = 2.0, order = [\"b\", \"a\"] }").unwrap();
        let want = TdmaConfig {
            slot_s: 2.0,
            guard_s: 0.3,
            order: vec!["b".into(), "a".into()],
        };
        assert_eq!(t, Mac::Tdma(want));
        assert_eq!(
            mac("mac = { type = \"csma\" }").unwrap(),
            Mac::Csma(CsmaConfig::default())
        );
        let e = mac("mac = { type = \"csma\", slot_s = 2.0 }").unwrap_err();
        assert_eq!(
            e,
            "unknown field `slot_s`, expected `backoff_s` or `max_backoffs`"
        );
        let e = mac("mac = { type = \"aloha\", backoff_s = 2.0 }").unwrap_err();
        assert!(e.starts_with("unknown field `backoff_s`"), "{e}");
        let e = mac("mac = { type = \"maca\" }").unwrap_err();
        assert!(e.starts_with("unknown variant `maca`"), "{e}");
    }

    #[test]
    fn ranges_and_slot_order_are_checked_beside_their_types() {
        let names = ["a".to_string(), "b".to_string()];
        let mut e = Vec::new();
        let t = TdmaConfig {
            slot_s: 1.0,
            guard_s: 2.0,
            order: vec!["a".into(), "z".into()],
        };
        Mac::Tdma(t).validate(&mut e, &names);
        let c = CsmaConfig {
            backoff_s: -1.0,
            max_backoffs: 2000,
        };
        Mac::Csma(c).validate(&mut e, &names);
        let paths: Vec<&str> = e.iter().map(|x| x.path.as_str()).collect();
        assert_eq!(
            paths,
            [
                "channel.mac.guard_s",
                "channel.mac.order.1",
                "channel.mac.backoff_s",
                "channel.mac.max_backoffs"
            ]
        );
    }
}
