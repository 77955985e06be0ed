//! `external = { ... }` of a `[[vehicle]]` or `[[target]]`: the node is a process of the
//! user's own, speaking docs/protocol.md. Plain data and its validation; the runtime and the
//! launcher do the rest.

use serde::{Deserialize, Serialize};
use shoal_base::FieldError;

/// Which part the external process plays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum ExternalKind {
    /// Shoal simulates the body (the vehicle's `model`, noise, current); the process commands it.
    Controller,
    /// The process owns its body and reports its true position and velocity each tick.
    Full,
}

/// An external node: started by Shoal (`command`) or waited for (`attach`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ExternalConfig {
    pub kind: ExternalKind,
    /// The program and its arguments Shoal starts, with the run's iceoryx2 prefix and root in
    /// its environment (SHOAL_IOX2_PREFIX, SHOAL_IOX2_ROOT, SHOAL_NODE_INDEX, SHOAL_NODE_NAME),
    /// in the directory `shoal run` was started from.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub command: Vec<String>,
    /// Wait for a process started by hand instead (Shoal prints what it needs).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub attach: bool,
    /// How long to wait for the process's hello, and for each of its replies, s.
    #[serde(default = "default_timeout")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 3600.0)))]
    pub timeout_s: f64,
}

fn default_timeout() -> f64 {
    30.0
}

impl ExternalConfig {
    /// `p` is the table's path (`vehicle.2.external`); `target` for a `[[target]]`.
    pub fn validate(&self, p: &str, target: bool) -> Vec<FieldError> {
        let mut e = Vec::new();
        if self.command.is_empty() != self.attach {
            e.push(FieldError::new(
                format!("{p}.command"),
                "give either a command to start or attach = true (not both)",
            ));
        }
        if self.command.first().is_some_and(|c| c.is_empty()) {
            e.push(FieldError::new(
                format!("{p}.command"),
                "the program name is empty",
            ));
        }
        shoal_base::check_range(
            &mut e,
            &format!("{p}.timeout_s"),
            self.timeout_s,
            0.0,
            3600.0,
            true,
        );
        if target && self.kind == ExternalKind::Controller {
            e.push(FieldError::new(
                format!("{p}.kind"),
                "a target has no body Shoal simulates: kind = \"full\"",
            ));
        }
        e
    }
}
