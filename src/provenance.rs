//! Where a run's numbers come from: the Shoal that made them and the exact scenario it read.
//! `summary.json` carries the version and the scenario's hash (both the same in either
//! execution mode and on any machine, so summaries stay comparable); `processes.json` carries
//! the git commit and the command line as well.

use serde_json::{json, Value};

/// Shoal's version (the workspace's).
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// The git commit Shoal was built from ("+modified" if the checkout had changes; "unknown"
/// outside a checkout).
pub const GIT_COMMIT: &str = env!("SHOAL_GIT_COMMIT");

/// A stable 64-bit FNV-1a hash of `bytes`, as 16 hex digits (identifies a resolved scenario;
/// not a security hash).
pub fn fnv1a64(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// `summary.json` → `provenance`, from the run folder's `scenario.resolved.toml`.
pub fn for_summary(resolved_toml: &[u8]) -> Value {
    json!({
        "shoal_version": VERSION,
        "scenario_resolved_fnv1a64": fnv1a64(resolved_toml),
    })
}

/// `processes.json` → `provenance`.
pub fn for_processes(resolved_toml: &[u8]) -> Value {
    json!({
        "shoal_version": VERSION,
        "git_commit": GIT_COMMIT,
        "command_line": std::env::args().collect::<Vec<_>>(),
        "scenario_resolved_fnv1a64": fnv1a64(resolved_toml),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_hash_is_fnv1a() {
        // Published FNV-1a 64 test vectors.
        assert_eq!(fnv1a64(b""), "cbf29ce484222325");
        assert_eq!(fnv1a64(b"a"), "af63dc4c8601ec8c");
        assert_eq!(fnv1a64(b"foobar"), "85944171f73967e8");
    }
}
