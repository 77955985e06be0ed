//! Cooperative path following (thesis chapter 4) over the emulated channel, on the shipped
//! scenarios. Fleets run as real processes unless a test says otherwise.

mod common;

use common::SHOAL;
use serde_json::Value;
use std::process::Command;

fn run(scenario: &str, extra: &[&str]) -> Value {
    let out = common::run_thesis(scenario, extra);
    let s = common::read_summary(&out);
    let _ = std::fs::remove_dir_all(&out);
    s
}

fn total_broadcasts(s: &Value) -> u64 {
    s["nodes"]
        .as_object()
        .unwrap()
        .values()
        .map(|n| n["broadcasts"].as_u64().unwrap())
        .sum()
}

#[test]
fn two_vehicles_on_parallel_lines_reach_formation() {
    let s = run("fig4-05-parallel-lines", &[]);
    let c = &s["coordination"];
    assert_eq!(c["graph_connected"], true);
    assert!(c["time_to_formation_s"].as_f64().unwrap() < 60.0, "{c}");
    assert!(c["zeta_bound_final_window"].as_f64().unwrap() < 0.01, "{c}");
    // Side by side, both at v_r.
    for n in ["v1", "v2"] {
        assert!(
            (s["nodes"][n]["mission"]["final_surge_mps"]
                .as_f64()
                .unwrap()
                - 0.5)
                .abs()
                < 0.02
        );
    }
}

#[test]
fn concentric_circles_align_radially_with_speeds_in_the_ratio_of_the_radii() {
    let s = run("fig4-06-concentric-circles", &[]);
    let c = &s["coordination"];
    assert!(
        c["time_to_formation_s"].as_f64().is_some()
            && c["zeta_bound_final_window"].as_f64().unwrap() < 0.05,
        "{c}"
    );
    let u1 = s["nodes"]["v1"]["mission"]["final_surge_mps"]
        .as_f64()
        .unwrap();
    let u2 = s["nodes"]["v2"]["mission"]["final_surge_mps"]
        .as_f64()
        .unwrap();
    assert!((u2 / u1 - 1.5).abs() < 0.05, "(4.9): speeds {u1}, {u2}");
}

#[test]
fn the_malfunction_of_fig_4_7_is_absorbed() {
    let s = run("fig4-07-circles-malfunction", &[]);
    let c = &s["coordination"];
    let t = c["time_to_formation_s"]
        .as_f64()
        .expect("formation is regained");
    assert!(
        t > 70.0,
        "the malfunction broke formation until after it ended: {t}"
    );
    assert!(c["zeta_bound_final_window"].as_f64().unwrap() < 0.05, "{c}");
}

#[test]
fn ring_mission_reaches_consensus_over_the_acoustic_channel_and_broadcasts_fall_as_k_c_rises() {
    let runs: Vec<Value> = ["0.05", "0.3", "1.0"]
        .iter()
        .map(|k| {
            run(
                "fig4-ring-5-lines",
                &[
                    "--set",
                    &format!("coordination.policy.k_c={k}"),
                    "--in-process",
                ],
            )
        })
        .collect();
    let b: Vec<u64> = runs.iter().map(total_broadcasts).collect();
    assert!(b[0] > b[1] && b[1] > b[2], "broadcasts {b:?}");
    // k_c = 0.05 and 0.3 reach formation. Over the exact channel (issue 11: one-tick windows
    // gave this before too) k_c = 1.0 broadcasts too seldom to hold the ring within the 0.5
    // threshold by the end (zeta bound about 1.1), so it only shows the cost: a larger error.
    for s in &runs[..2] {
        assert!(
            s["coordination"]["time_to_formation_s"].as_f64().is_some(),
            "{}",
            s["coordination"]
        );
    }
    let rms = |s: &Value| s["coordination"]["zeta_rms_final_window"].as_f64().unwrap();
    assert!(
        rms(&runs[2]) > rms(&runs[1]),
        "fewer broadcasts, larger error"
    );
    // The multi-process fleet gives the same as in-process.
    let mp = run(
        "fig4-ring-5-lines",
        &["--set", "coordination.policy.k_c=0.3"],
    );
    assert_eq!(total_broadcasts(&mp), b[1]);
    assert_eq!(mp["coordination"], runs[1]["coordination"]);
}

#[test]
fn with_every_packet_lost_nothing_is_delivered_and_the_vehicles_still_follow_their_paths() {
    let s = run("fig4-ring-5-lines", &["--loss", "1", "--in-process"]);
    assert_eq!(s["totals"]["delivered"], 0);
    assert!(s["totals"]["reception_attempts"].as_u64().unwrap() > 0);
    for n in s["nodes"].as_object().unwrap().values() {
        let band = &n["mission"]["cross_track_error_m"];
        assert!(
            band["max"].as_f64().unwrap().abs() < 0.05
                && band["min"].as_f64().unwrap().abs() < 0.05
        );
        assert_eq!(n["received"], 0);
    }
    // Without news the vehicles never coordinate.
    assert!(s["coordination"]["time_to_formation_s"].is_null());
}

#[test]
fn a_sweep_tabulates_the_grid_names_a_threshold_and_repeats_exactly() {
    let file = common::thesis_scenario("fig4-06-concentric-circles");
    let sweep = |tag: &str| -> (String, String) {
        let out = std::env::temp_dir().join(format!("shoal-sweep-{}-{tag}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let o = Command::new(SHOAL)
            .arg("sweep")
            .arg(&file)
            .args([
                "--kc",
                "0.05:0.2:0.05",
                "--loss",
                "0,0.3",
                "--vary",
                "channel.bitrate_bps=500",
                "--vary",
                "coordination.policy.type=event",
            ])
            .args([
                "--seeds",
                "2",
                "--jobs",
                "2",
                "--max-coord-error",
                "0.12",
                "--out",
            ])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(out.join("broadcasts-vs-error.svg").exists());
        let r = (
            std::fs::read_to_string(out.join("sweep.csv")).unwrap(),
            std::fs::read_to_string(out.join("sweep.md")).unwrap(),
        );
        let _ = std::fs::remove_dir_all(&out);
        r
    };
    let (csv, md) = sweep("a");
    assert_eq!(
        csv.lines().count(),
        1 + 4 * 2,
        "header and one row per grid point"
    );
    assert!(
        md.contains("channel.loss=0,") && md.contains("k_c = "),
        "{md}"
    );
    // Broadcasts fall as k_c rises at every loss level.
    for loss in ["0", "0.3"] {
        let b: Vec<f64> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<_>>())
            .filter(|c| c[1] == loss)
            .map(|c| c[6].parse().unwrap())
            .collect();
        assert!(b.windows(2).all(|w| w[0] > w[1]), "loss {loss}: {b:?}");
    }
    assert_eq!(sweep("b"), (csv, md), "the same sweep gives the same table");
}

#[test]
fn sweep_rejects_bad_values_before_running_anything() {
    let file = common::thesis_scenario("fig4-ring-5-lines");
    let o = Command::new(SHOAL)
        .arg("sweep")
        .arg(&file)
        .args(["--loss", "0,1.5"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("channel.loss: 1.5 is out of range"));
    // --kc sets the event policy's k_c: a continuous policy has none.
    let o = Command::new(SHOAL)
        .arg("sweep")
        .arg(common::thesis_scenario("fig4-06-concentric-circles"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("the scenario needs policy = { type = \"event\" }"),
        "{err}"
    );
}
