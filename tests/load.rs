//! The channel-load check: `shoal check` and `shoal run` warn before a saturated mission.

mod common;

use common::{unique_out, SHOAL};
use std::path::Path;
use std::process::Command;

fn two_lines() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/two-lines.toml")
}

#[test]
fn the_readme_bitrate_80_example_is_warned_about() {
    // (41·8 + 64 bits) / 80 bit/s = 4.9 s on the air, every 4 s.
    let o = Command::new(SHOAL)
        .arg("check")
        .arg(two_lines())
        .args(["--bitrate", "80"])
        .output()
        .unwrap();
    assert!(o.status.success(), "a warning is no error");
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("v1: modem busy 123 %"), "{text}");
    assert!(
        text.contains("warning: v1: a state message (41 bytes) is on the air 4.90 s, longer than its 4 s period"),
        "{text}"
    );
    let out = unique_out("load-run");
    let o = Command::new(SHOAL)
        .arg("run")
        .arg(two_lines())
        .args([
            "--bitrate",
            "80",
            "--duration",
            "20",
            "--in-process",
            "--no-plots",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("its modem cannot keep up"));
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn the_shipped_mission_is_not_warned_about() {
    let o = Command::new(SHOAL)
        .arg("check")
        .arg(two_lines())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    // Three modems, each 0.784 s on the air every 4 s.
    assert!(text.contains("medium: offered load G = 0.588"), "{text}");
    assert!(!text.contains("warning"), "{text}");
}

#[test]
fn negative_values_are_values_not_flags() {
    let o = Command::new(SHOAL)
        .arg("check")
        .arg(two_lines())
        .args(["--loss", "-0.1"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(
            "command line --loss -0.1: channel.loss: -0.1 is out of range: allowed [0, 1]"
        ),
        "{err}"
    );
}

#[test]
fn a_mission_shorter_than_one_tick_is_refused() {
    let o = Command::new(SHOAL)
        .arg("check")
        .arg(two_lines())
        .args(["--duration", "1e-9"])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(2),
        "it used to run 0 ticks and exit 0"
    );
    assert!(String::from_utf8_lossy(&o.stderr)
        .contains("command line --duration 1e-9: sim.duration_s: 0.000000001 s is shorter than one tick of 0.1 s"));
}
