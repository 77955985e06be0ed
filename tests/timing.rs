//! Seeded timing jitter against phase-locked heartbeats and periodic broadcasts, and the default
//! State period of a coordination mission (issue 12).

mod common;
use common::{read_summary, unique_out, SHOAL};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Removes its folder when dropped, so that a failing test leaves nothing behind either.
struct Dir(PathBuf);
impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Two vehicles whose only coordination broadcasts are 30 s heartbeats (k_c too large to
/// trigger), started together: on time, they talk at the same instants forever.
const LOCKED: &str = r#"
name = "lock"
seed = 3
[sim]
duration_s = 600.0
[coordination]
v_r = 0.5
first_broadcast_spread_s = 0.0
policy = { type = "event", k_c = 1e6, max_silence_s = 30.0 }
[[vehicle]]
name = "a"
position_m = [0.0, 0.0]
path = { type = "line", start_m = [0.0, 0.0], end_m = [1000.0, 0.0] }
[[vehicle]]
name = "b"
position_m = [0.0, 40.0]
path = { type = "line", start_m = [0.0, 40.0], end_m = [1000.0, 40.0] }
"#;

fn run(dir: &Path, tag: &str, args: &[&str]) -> (PathBuf, serde_json::Value) {
    let file = dir.join("s.toml");
    std::fs::write(&file, LOCKED).unwrap();
    let out = dir.join(tag);
    let o = Command::new(SHOAL)
        .arg("run")
        .arg(&file)
        .args(["-q", "--no-plots", "--out"])
        .arg(&out)
        .args(args)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = read_summary(&out);
    (out, s)
}

fn broadcast_times(s: &serde_json::Value, node: &str) -> Vec<f64> {
    s["nodes"][node]["broadcast_times_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_f64().unwrap())
        .collect()
}

#[test]
fn heartbeat_jitter_breaks_the_phase_lock_and_is_seeded() {
    let dir = Dir(unique_out("timing"));
    std::fs::create_dir_all(&dir.0).unwrap();
    // On time: every heartbeat of one meets the other's, and half-duplex loses them all.
    let (_, locked) = run(&dir.0, "locked", &["--in-process"]);
    assert_eq!(broadcast_times(&locked, "a"), broadcast_times(&locked, "b"));
    assert_eq!(locked["totals"]["delivered"], 0, "{}", locked["totals"]);
    assert!(locked["totals"]["dropped"]["half_duplex"].as_u64().unwrap() >= 38);

    // Up to 10 s late each: the instants differ and most heartbeats get through.
    let jitter = ["--set", "coordination.timing_jitter_s=10"];
    let (a, free) = run(&dir.0, "jitter", &jitter);
    let (ta, tb) = (broadcast_times(&free, "a"), broadcast_times(&free, "b"));
    let shared = ta.iter().filter(|t| tb.contains(t)).count();
    assert!(shared <= 3, "{shared} common instants: {ta:?} {tb:?}");
    let t = &free["totals"];
    let ratio = t["delivered_ratio"].as_f64().unwrap();
    assert!(ratio > 0.5, "{t}");
    // Each silence lies in [30, 40] s, the jitter's range.
    for w in ta.windows(2) {
        let gap = w[1] - w[0];
        assert!((30.0 - 1e-6..=40.0 + 1e-6).contains(&gap), "gap {gap}");
    }
    // Seeded: the same in both execution modes and on a rerun; another seed, another pattern.
    let (b, _) = run(
        &dir.0,
        "jitter-in-process",
        &[jitter[0], jitter[1], "--in-process"],
    );
    for f in ["summary.json", "packets.csv", "trace-a.csv"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
    let (_, other) = run(&dir.0, "seed", &[jitter[0], jitter[1], "--seed", "4"]);
    assert_ne!(broadcast_times(&other, "a"), ta);
}

#[test]
fn state_jitter_delays_each_broadcast_within_its_bound() {
    let dir = Dir(unique_out("timing-state"));
    std::fs::create_dir_all(&dir.0).unwrap();
    let (_, s) = run(
        &dir.0,
        "state",
        &[
            "--set",
            "vehicle.0.broadcast_period_s=5",
            "--set",
            "vehicle.0.broadcast_jitter_s=2",
            "--in-process",
        ],
    );
    let t = broadcast_times(&s, "a");
    let state = s["nodes"]["a"]["broadcasts_by_kind"]["state"]
        .as_u64()
        .unwrap();
    assert_eq!(state, 120, "one per period");
    // Every broadcast (state, and the heartbeats on multiples of 30 s) lies 0..=2 s after a
    // multiple of the period; most state broadcasts are late (21 equally likely ticks).
    let lateness: Vec<f64> = t
        .iter()
        .map(|x| x - 5.0 * (x / 5.0 + 1e-9).floor())
        .collect();
    assert!(lateness.iter().all(|&l| l <= 2.0 + 1e-6), "{t:?}");
    let late = lateness.iter().filter(|&&l| l > 0.05).count();
    assert!(late >= 90, "{late} of {} late", t.len());
    // Jitter not shorter than the period is refused, located.
    let file = dir.0.join("s.toml");
    let o = Command::new(SHOAL)
        .args(["check"])
        .arg(&file)
        .args(["--set", "vehicle.0.broadcast_period_s=5"])
        .args(["--set", "vehicle.0.broadcast_jitter_s=5"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("--set vehicle.0.broadcast_jitter_s=5: vehicle[0].broadcast_jitter_s: 5 is out of range"),
        "{e}"
    );
}

#[test]
fn a_coordinating_vehicle_sends_no_state_unless_asked() {
    let dir = Dir(unique_out("timing-default"));
    std::fs::create_dir_all(&dir.0).unwrap();
    let (out, s) = run(&dir.0, "default", &["--in-process", "--duration", "60"]);
    let resolved = std::fs::read_to_string(out.join("scenario.resolved.toml")).unwrap();
    assert_eq!(
        resolved.matches("broadcast_period_s = 0.0").count(),
        2,
        "{resolved}"
    );
    for v in ["a", "b"] {
        let kinds = s["nodes"][v]["broadcasts_by_kind"].as_object().unwrap();
        assert!(!kinds.contains_key("state"), "{kinds:?}");
    }
    // Asked for: sent.
    let (_, s) = run(
        &dir.0,
        "asked",
        &[
            "--in-process",
            "--duration",
            "60",
            "--set",
            "vehicle.1.broadcast_period_s=10",
        ],
    );
    assert_eq!(s["nodes"]["b"]["broadcasts_by_kind"]["state"], 6);
}
