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
    // The vehicle 60° behind closes 60° (1.05 rad to the nearest lap), not 300°: formation
    // in about 42 s (about 115 s unwrapped).
    let t = c["time_to_formation_s"].as_f64().unwrap();
    assert!(t < 60.0, "formation after {t} s");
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
    // Every k_c reaches formation: with the received gammas propagated over their age (the
    // default), the estimates of vehicles moving at v_r are exact once formed, whatever the
    // channel's delay, so the ring settles within a decimetre (about 4 cm at k_c = 0.05,
    // whose many broadcasts collide more; 1e-7 m at 0.3 and 1.0).
    for s in &runs {
        let c = &s["coordination"];
        assert!(c["time_to_formation_s"].as_f64().is_some(), "{c}");
        assert!(c["zeta_bound_final_window"].as_f64().unwrap() < 0.1, "{c}");
    }
    // Taken as current, the estimates lag by the delivery age: at k_c = 1.0 the ring stays
    // about 1.1 m apart (issue 13), beyond its 0.5 m threshold.
    let stale = run(
        "fig4-ring-5-lines",
        &[
            "--set",
            "coordination.policy.k_c=1.0",
            "--set",
            "coordination.timestamps=false",
            "--in-process",
        ],
    );
    let bound = stale["coordination"]["zeta_bound_final_window"]
        .as_f64()
        .unwrap();
    assert!(bound > 0.5, "{}", stale["coordination"]);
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

/// Received gammas are propagated over their age by default: on Fig. 6.5, event-triggered at
/// k_c = 0.15, 3 s of extra delay changes the number of coordination broadcasts by less than
/// 10 %. Taken as current (`timestamps = false`) the estimates lag and the trigger keeps
/// firing: the artefact the default removes.
#[test]
fn aged_estimates_keep_the_broadcasts_of_fig_6_5_under_delay_as_without_it() {
    let event = "coordination.policy={type=\"event\",k_c=0.15}";
    let broadcasts = |extra: &[&str]| {
        let mut args = vec!["--in-process", "--set", event];
        args.extend(extra);
        total_broadcasts(&run("fig6-05-cmpf-medusa", &args)) as f64
    };
    let at_0 = broadcasts(&["--delay", "0"]);
    let at_3 = broadcasts(&["--delay", "3"]);
    assert!(at_0 > 10.0, "{at_0} broadcasts");
    assert!(
        (at_3 - at_0).abs() <= 0.10 * at_0,
        "{at_3} broadcasts at 3 s of delay against {at_0} at 0 s"
    );
    let stale = broadcasts(&["--delay", "3", "--set", "coordination.timestamps=false"]);
    assert!(stale > 1.5 * at_0, "{stale} without time stamps, {at_0}");
}

/// The summary's coordination error is the true one (from the true projections), not the
/// one the vehicles' noisy navigation sees: with 0.3 m of position noise the navigation
/// gammas disagree by several times the true bound.
#[test]
fn the_summarys_zeta_comes_from_the_true_projection_not_the_noisy_navigation() {
    let mut args = vec!["--in-process".to_string()];
    for i in 0..3 {
        args.extend(["--set".into(), format!("vehicle.{i}.position_noise_m=0.3")]);
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = common::run_thesis("fig6-05-cmpf-medusa", &args);
    let s = common::read_summary(&out);
    let c = &s["coordination"];
    let from = c["final_window_from_s"].as_f64().unwrap();
    let truth = c["zeta_bound_final_window"].as_f64().unwrap();
    // The navigation gammas' zeta over the same window, to the nearest lap (gamma = S/R).
    let gammas: Vec<Vec<(f64, f64)>> = ["v1", "v2", "v3"]
        .iter()
        .map(|n| {
            let text = std::fs::read_to_string(out.join(format!("trace-{n}.csv"))).unwrap();
            let mut lines = text.lines();
            let head: Vec<&str> = lines.next().unwrap().split(',').collect();
            let (kt, kg) = (
                head.iter().position(|c| *c == "t_s").unwrap(),
                head.iter().position(|c| *c == "gamma").unwrap(),
            );
            lines
                .map(|l| {
                    let f: Vec<&str> = l.split(',').collect();
                    (f[kt].parse().unwrap(), f[kg].parse().unwrap())
                })
                .collect()
        })
        .collect();
    let _ = std::fs::remove_dir_all(&out);
    let lap = 2.0 * std::f64::consts::PI;
    let wrap = |d: f64| d - lap * (d / lap).round();
    let mut navigation: f64 = 0.0;
    let ticks = gammas.iter().map(Vec::len).min().unwrap();
    for k in (0..ticks).filter(|&k| gammas[0][k].0 >= from) {
        let at: Vec<f64> = gammas.iter().map(|g| g[k].1).collect();
        for (a, own) in at.iter().enumerate() {
            let z = at
                .iter()
                .enumerate()
                .filter(|(b, _)| *b != a)
                .map(|(_, g)| wrap(own - g))
                .sum::<f64>()
                / 2.0;
            navigation = navigation.max(z.abs());
        }
    }
    assert!(truth < 0.15, "true bound {truth}");
    assert!(
        navigation > 2.0 * truth,
        "navigation bound {navigation}, true {truth}"
    );
}
