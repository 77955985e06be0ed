//! Target tracking (thesis chapters 5 and 6) on the shipped scenarios, as real fleets of
//! processes unless a test says otherwise, and `shoal reproduce`.

mod common;

use common::SHOAL;
use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn run(scenario: &str, extra: &[&str]) -> (Value, common::TestDir) {
    let out = common::run_thesis(scenario, extra);
    (common::read_summary(&out), out)
}

/// The fleet's cross-track band over the final window: (lowest min, highest max).
fn band(s: &Value) -> (f64, f64) {
    let mut b = (f64::INFINITY, f64::NEG_INFINITY);
    for n in s["nodes"].as_object().unwrap().values() {
        let e = &n["mission"]["cross_track_error_m"];
        if let (Some(lo), Some(hi)) = (e["min"].as_f64(), e["max"].as_f64()) {
            b = (b.0.min(lo), b.1.max(hi));
        }
    }
    b
}

/// `--set KEY=VALUE` for every tracker v1..v3.
fn on_trackers(key: &str, value: &str) -> Vec<String> {
    (0..3)
        .flat_map(|i| ["--set".to_string(), format!("vehicle.{i}.{key}={value}")])
        .collect()
}

fn column(out: &Path, node: &str, col: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(out.join(format!("trace-{node}.csv"))).unwrap();
    let mut lines = text.lines();
    let k = lines
        .next()
        .unwrap()
        .split(',')
        .position(|c| c == col)
        .unwrap();
    lines
        .map(|l| l.split(',').nth(k).unwrap().parse().unwrap_or(f64::NAN))
        .collect()
}

#[test]
fn unicycle_moving_path_following_has_a_cross_track_error_below_a_centimetre() {
    let (s, out) = run("fig6-04-cmpf-unicycle", &[]);
    let (lo, hi) = band(&s);
    assert!(lo > -0.01 && hi < 0.01, "[{lo}, {hi}]");
    // Coordinated: the three agents a third of the circle apart.
    assert!(
        s["coordination"]["zeta_bound_final_window"]
            .as_f64()
            .unwrap()
            < 0.01
    );
    assert!(
        s["tracking"]["spread_error_final_window_rad"]
            .as_f64()
            .unwrap()
            < 0.01
    );
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn medusa_band_at_r5_is_table_6_1s_row_and_a_rotating_path_does_not_widen_it() {
    let (s, out) = run("fig6-05-cmpf-medusa", &[]);
    let (lo, hi) = band(&s);
    assert!(
        (lo + 0.40).abs() <= 0.10 && (hi - 0.40).abs() <= 0.10,
        "[{lo}, {hi}] vs the thesis' [-0.40, 0.40]"
    );
    let _ = std::fs::remove_dir_all(out);
    let (r, out) = run("fig6-08-cmpf-rotating", &[]);
    let (rlo, rhi) = band(&r);
    assert!(
        rhi - rlo <= (hi - lo) + 0.05,
        "rotating [{rlo}, {rhi}] vs [{lo}, {hi}]"
    );
    let _ = std::fs::remove_dir_all(out);
    // Fig. 6.7: on a path rotating at omega_P the unicycle agents move faster by
    // R omega_P = 0.1 m/s.
    let mean = |out: &Path| {
        let u = column(out, "v1", "surge_mps");
        let tail = &u[u.len() / 2..];
        tail.iter().sum::<f64>() / tail.len() as f64
    };
    let (_, still) = run("fig6-04-cmpf-unicycle", &[]);
    let (_, spun) = run(
        "fig6-04-cmpf-unicycle",
        &["--set", "target.0.frame_rate_rad_s=0.02"],
    );
    let faster = mean(&spun) - mean(&still);
    assert!((faster - 0.1).abs() < 0.01, "speed up {faster} m/s");
    let _ = std::fs::remove_dir_all(still);
    let _ = std::fs::remove_dir_all(spun);
}

#[test]
fn the_filters_compensation_recovers_the_no_current_band() {
    let (still, o1) = run("fig6-05-cmpf-medusa", &[]);
    let (b0lo, b0hi) = band(&still);
    // A current along the target's motion: compensated, the trackers do no worse than in
    // still water.
    let mut along = vec!["--set".to_string(), "world.current_mps=[0.05,0.05]".into()];
    along.extend(on_trackers("current_compensation", "true"));
    let along: Vec<&str> = along.iter().map(String::as_str).collect();
    let (a, o2) = run("fig6-05-cmpf-medusa", &along);
    let (alo, ahi) = band(&a);
    assert!(
        ahi - alo <= b0hi - b0lo + 0.02,
        "[{alo}, {ahi}] vs [{b0lo}, {b0hi}]"
    );
    // A current 45 degrees off the target's motion (Fig. 6.13): the band comes back with
    // compensation and is much wider without it.
    let (c, o3) = run("fig6-13-current-compensated", &[]);
    let (clo, chi) = band(&c);
    assert!(
        (clo - b0lo).abs() < 0.05 && (chi - b0hi).abs() < 0.05,
        "compensated [{clo}, {chi}] vs still water [{b0lo}, {b0hi}]"
    );
    let off = on_trackers("current_compensation", "false");
    let off: Vec<&str> = off.iter().map(String::as_str).collect();
    let (u, o4) = run("fig6-13-current-compensated", &off);
    let (ulo, uhi) = band(&u);
    // Since P. Maurya's law divides by the ordered local speed v_d (section 6.6), its
    // integral absorbs more of the uncompensated current: [−0.70, +0.38] m against
    // [−0.46, +0.40] compensated (it was [−0.91, +0.66]; the thesis shows [−1.8, 1.3]).
    assert!(
        uhi - ulo > 1.15 * (chi - clo) && ulo < clo - 0.15,
        "uncompensated [{ulo}, {uhi}], compensated [{clo}, {chi}]"
    );
    for o in [o1, o2, o3, o4] {
        let _ = std::fs::remove_dir_all(o);
    }
}

#[test]
fn algorithm_1_slows_the_target_during_the_fault_and_restores_it_below_the_reset() {
    let (s, out) = run("fig6-15-algorithm1", &[]);
    let t = column(&out, "target", "t_s");
    let speed = column(&out, "target", "speed_mps");
    let err = column(&out, "target", "formation_error_m");
    let nominal = speed[0];
    assert!((nominal - 0.05f64.hypot(0.05)).abs() < 1e-12);
    let slowed: Vec<f64> = (0..t.len())
        .filter(|&k| speed[k] < nominal - 1e-9)
        .map(|k| t[k])
        .collect();
    assert!(
        slowed.iter().any(|&x| (200.0..360.0).contains(&x)),
        "slowed during the fault"
    );
    // Every return to the nominal speed follows a report below the reset threshold.
    for k in 1..t.len() {
        if speed[k] > speed[k - 1] + 1e-12 {
            assert!(
                err[k] < 0.65,
                "restored at {} s with error {}",
                t[k],
                err[k]
            );
        }
        assert!(speed[k] >= 0.05 - 1e-12, "never below Threshold3");
    }
    assert!(
        (speed[t.len() - 1] - nominal).abs() < 1e-12,
        "restored by the end"
    );
    let a1 = &s["nodes"]["target"]["mission"]["algorithm1"];
    assert!(
        a1["formation_error_reports"].as_u64().unwrap() >= 50,
        "{a1}"
    );
    // The same fault without Algorithm 1 leaves the target at its nominal speed.
    let _ = std::fs::remove_dir_all(&out);
    let (_, out) = run("fig6-14-heading-fault", &[]);
    let speed = column(&out, "target", "speed_mps");
    assert!(speed.iter().all(|&v| (v - nominal).abs() < 1e-12));
    let _ = std::fs::remove_dir_all(out);
}

/// First time from which every tracker stays within 1 m of the circle about the true target.
fn settled_s(out: &Path) -> Option<f64> {
    let t = column(out, "target", "t_s");
    let (tx, ty) = (column(out, "target", "x_m"), column(out, "target", "y_m"));
    let v: Vec<(Vec<f64>, Vec<f64>)> = ["v1", "v2", "v3"]
        .iter()
        .map(|n| (column(out, n, "x_m"), column(out, n, "y_m")))
        .collect();
    let mut since = None;
    for k in 0..t.len() {
        let ok = v
            .iter()
            .all(|(x, y)| ((x[k] - tx[k]).hypot(y[k] - ty[k]) - 5.0).abs() < 1.0);
        since = match (ok, since) {
            (true, None) => Some(t[k]),
            (true, s) => s,
            (false, _) => None,
        };
    }
    since
}

#[test]
fn the_approach_strategy_reaches_the_target_sooner_than_starting_the_virtual_frame_at_once() {
    let (_, approach) = run("fig6-12-approach", &[]);
    let (_, classic) = run(
        "fig6-12-approach",
        &["--set", "tracking.approach_threshold_m=0"],
    );
    let a = settled_s(&approach).expect("the approach settles");
    let c = settled_s(&classic).expect("the classic start settles");
    assert!(a < 0.5 * c, "approach {a} s, classic {c} s");
    let _ = std::fs::remove_dir_all(approach);
    let _ = std::fs::remove_dir_all(classic);
}

#[test]
fn trackers_that_know_the_target_only_through_a_lossy_channel_still_converge_and_see_the_cost() {
    // Chapter 7's mission: a manoeuvring AUV heard every 5 s through a 500 bit/s channel.
    let (s, out) = run("ch7-mission", &[]);
    assert_eq!(s["completed"], true);
    let t = &s["tracking"];
    assert_eq!(t["ideal"], false);
    assert!(
        t["spread_error_final_window_rad"].as_f64().unwrap() < 0.5,
        "{t}"
    );
    for (name, v) in t["trackers"].as_object().unwrap() {
        let d = &v["distance_minus_radius_final_window_m"];
        assert!(
            d[0].as_f64().unwrap() > -1.0 && d[1].as_f64().unwrap() < 1.0,
            "{name}: {d}"
        );
        // The cost: a belief of the target that is off and old (over the exact channel, as
        // one-tick windows gave before issue 11, the largest error is 0.07 to 0.21 m).
        let belief = &v["target_belief_error_m"];
        assert!(
            belief["mean"].as_f64().unwrap() > 0.0 && belief["max"].as_f64().unwrap() > 0.05,
            "{name}: {belief}"
        );
        let age = common::link(&out, "auv", name)["news_age_mean_s"].clone();
        assert!(age.parse::<f64>().unwrap() > 2.5, "{name}: {age}");
    }
    let drops = &s["totals"];
    assert!(drops.to_string().contains("collision"), "{drops}");
    // The true coordination error (its series aligned tick by tick although each tracker's
    // approach, without a projection, lasts its own time) reaches the 0.3 rad threshold.
    let c = &s["coordination"];
    assert!(c["time_to_formation_s"].as_f64().is_some(), "{c}");
    assert!(c["zeta_bound_final_window"].as_f64().unwrap() < 0.3, "{c}");
    // With the thesis' ideal knowledge the belief is exact.
    let _ = std::fs::remove_dir_all(&out);
    let (s, out) = run("ch7-mission", &["--set", "tracking.ideal=true"]);
    for v in s["tracking"]["trackers"].as_object().unwrap().values() {
        assert_eq!(v["target_belief_error_m"]["max"].as_f64(), Some(0.0));
    }
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn event_triggered_tracking_halves_the_broadcasts_when_k_c_doubles() {
    let count = |name: &str| {
        let (s, out) = run(name, &[]);
        let _ = std::fs::remove_dir_all(out);
        let n: u64 = ["v1", "v2", "v3"]
            .iter()
            .map(|v| s["nodes"][v]["broadcasts"].as_u64().unwrap())
            .sum();
        (
            n,
            s["coordination"]["zeta_bound_final_window"]
                .as_f64()
                .unwrap(),
        )
    };
    let (n15, z15) = count("fig6-16-event-triggered-kc015");
    let (n30, z30) = count("fig6-16-event-triggered-kc030");
    assert!(n15 > 0 && (n30 as f64) < 0.7 * n15 as f64, "{n15} vs {n30}");
    assert!(z15 < 0.3 && z30 < 0.3, "{z15} {z30}");
}

#[test]
fn chapter_5_trackers_encircle_the_target_spread_uniformly() {
    for (name, max_band) in [
        // (5.10): within delta + |c'| / lambda_min(K) of R, and a margin for the transient.
        ("fig5-02-encircle-k2", 0.2 + 0.0707 / 2.0),
        ("fig5-03-encircle-k8", 0.2 + 0.0707 / 8.0),
        ("fig5-06-encircle-trigonometric", 0.2 + 0.0707 / 8.0),
        ("fig5-08-encircle-heading-feedback", 0.2 + 0.0707 / 8.0),
    ] {
        let (s, out) = run(name, &[]);
        let t = &s["tracking"];
        assert!(
            t["spread_error_final_window_rad"].as_f64().unwrap() < 0.1,
            "{name}: {t}"
        );
        for v in t["trackers"].as_object().unwrap().values() {
            let d = &v["distance_minus_radius_final_window_m"];
            assert!(
                d[0].as_f64().unwrap().abs() < max_band && d[1].as_f64().unwrap().abs() < max_band,
                "{name}: {d}"
            );
        }
        // Exosystem headings travel through the channel; the trigonometric references need none.
        let sent: u64 = ["v1", "v2", "v3"]
            .iter()
            .map(|v| s["nodes"][v]["broadcasts"].as_u64().unwrap())
            .sum();
        assert_eq!(sent == 0, name.contains("trigonometric"), "{name}: {sent}");
        let _ = std::fs::remove_dir_all(out);
    }
}

/// A `shoal reproduce --json` row's larger deviation from the thesis, of its two bounds, m.
fn worst_deviation_m(row: &Value) -> f64 {
    let d = &row["difference_m"];
    d[0].as_f64()
        .unwrap()
        .abs()
        .max(d[1].as_f64().unwrap().abs())
}

#[test]
fn reproduce_prints_tables_6_1_and_6_2_within_a_decimetre() {
    let o = Command::new(SHOAL)
        .args(["reproduce", "--table", "6.1", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = doc["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 9);
    let check = |rows: &[Value]| {
        for r in rows {
            let expected = r["tolerance_expected"].as_bool().unwrap();
            let worst = worst_deviation_m(r);
            if expected {
                assert!(worst <= 0.10, "{r}");
            }
            assert_eq!(r["within_tolerance"].as_bool().unwrap(), worst <= 0.10);
        }
    };
    check(rows);
    // The parameters it used are those of the scenario (the chapter-6 calibration)...
    for v in doc["parameters"]["vehicles"].as_array().unwrap() {
        assert_eq!(v["local"]["omega_n_rad_s"].as_f64(), Some(0.09), "{v}");
    }
    let w = &doc["worst_per_table"][0];
    assert_eq!(w["table"], "6.1");
    assert!(w["worst_m"].as_f64().unwrap() <= 0.10, "{w}");
    // ... or those --set gives, and every row of Table 6.2 is within 0.10 m too.
    let mut args = vec!["reproduce", "--table", "6.2", "--json"];
    let sets: Vec<String> = (0..3)
        .map(|i| format!("vehicle.{i}.guidance.local.omega_n_rad_s=0.09"))
        .collect();
    for s in &sets {
        args.extend(["--set", s.as_str()]);
    }
    let o = Command::new(SHOAL).args(&args).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = doc["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 5);
    assert!(rows.iter().all(|r| r["tolerance_expected"] == true));
    check(rows);
    let o = Command::new(SHOAL)
        .args([
            "reproduce",
            "--table",
            "6.2",
            "--set",
            "vehicle.1.guidance.local.omega_n_rad_s=0.07",
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("omega_n = 0.09 rad/s")
            && text.contains("0.07")
            && text.contains("worst deviation"),
        "{text}"
    );
    // A bad table is a usage error.
    let o = Command::new(SHOAL)
        .args(["reproduce", "--table", "9.9"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn reproduce_table_6_3_agrees_on_the_ellipses_that_do_not_rotate() {
    let o = Command::new(SHOAL)
        .args(["reproduce", "--table", "6.3", "--json"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc: Value = serde_json::from_slice(&o.stdout).unwrap();
    let rows = doc["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 7);
    for r in rows {
        let worst = worst_deviation_m(r);
        assert_eq!(r["tolerance_m"].as_f64(), Some(0.25), "{r}");
        assert_eq!(r["within_tolerance"].as_bool().unwrap(), worst <= 0.25);
        // The static ellipse and the translating one (semi-axes 4.5 m along x, 5.5 m along y)
        // agree within 0.25 m; the rotating rows are expected not to (docs/fidelity-ch4-ch6.md).
        let static_frame = r["condition"].as_str().unwrap().contains("omega_P = 0.00");
        assert_eq!(r["tolerance_expected"].as_bool(), Some(static_frame), "{r}");
        if static_frame {
            assert!(worst <= 0.25, "{r}");
        }
    }
    // The worst deviation is over all seven rows.
    let w = &doc["worst_per_table"][0];
    assert_eq!(
        (w["table"].as_str(), w["rows"].as_u64()),
        (Some("6.3"), Some(7))
    );
}

#[test]
fn tracking_scenarios_are_validated_before_anything_starts() {
    let cases = [
        ("--set", "tracking.target=nobody", "tracking.target"),
        (
            "--set",
            "vehicle.0.model={type=\"medusa\"}",
            "vehicle[0].guidance.law",
        ),
        (
            "--set",
            "tracking.encircle.delta_m=0",
            "tracking.encircle.delta_m",
        ),
    ];
    for (flag, set, field) in cases {
        let scenario = if field.contains("encircle") || field.starts_with("vehicle") {
            "fig5-03-encircle-k8"
        } else {
            "fig6-05-cmpf-medusa"
        };
        let o = Command::new(SHOAL)
            .arg("check")
            .arg(common::thesis_scenario(scenario))
            .args([flag, set])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{set}: {err}");
        assert!(err.contains(field), "{set}: {err}");
    }
}

#[test]
fn an_ideal_tracking_run_is_identical_in_process_and_as_processes() {
    let args = ["--duration", "60", "--no-plots"];
    let a = common::run_thesis("fig6-15-algorithm1", &args);
    let mut b_args = args.to_vec();
    b_args.push("--in-process");
    let b = common::run_thesis("fig6-15-algorithm1", &b_args);
    for f in ["trace-v1.csv", "trace-target.csv", "packets.csv"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
    let _ = std::fs::remove_dir_all(a);
    let _ = std::fs::remove_dir_all(b);
}

/// The ideal oracle when the emulator models the target's motion (a Shoal target without
/// Algorithm 1): a chapter-5 mission (no messages) on a target following a circle in a
/// rotating frame runs in windows of many ticks, in both modes, with the outputs of one-tick
/// windows, and the model never differs from the target's own reports.
#[test]
fn an_ideal_oracle_of_a_modelled_target_is_exact_over_long_windows() {
    let run = |extra: &[&str]| {
        let out = common::TestDir(common::unique_out("ideal-model"));
        let o = std::process::Command::new(common::SHOAL)
            .arg("run")
            .arg(common::thesis_scenario("fig5-02-encircle-k2"))
            .args(["-q", "--no-plots", "--duration", "120", "--out"])
            .arg(&out.0)
            .args([
                "--set",
                "target.0.path={ type = \"circle\", center_m = [10.0, 0.0], radius_m = 10.0 }",
                "--set",
                "target.0.frame_rate_rad_s=0.01",
            ])
            .args(extra)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert!(o.status.success(), "{err}");
        assert!(!err.contains("differs from its report"), "{err}");
        out
    };
    let multi = run(&[]);
    let inproc = run(&["--in-process"]);
    let one_tick = run(&["--in-process", "--set", "sim.max_sync_window_ticks=1"]);
    let windows = |d: &std::path::Path| common::read_summary(d)["sync_windows"].as_u64().unwrap();
    let ticks = common::read_summary(&one_tick)["ticks_run"]
        .as_u64()
        .unwrap();
    assert_eq!(windows(&one_tick), ticks);
    assert!(windows(&multi) * 4 < ticks, "{} windows", windows(&multi));
    assert_eq!(windows(&inproc), windows(&multi));
    for d in [&multi, &inproc] {
        let summary = common::read_summary(d);
        assert!(
            summary.get("oracle_mismatched_ticks").is_none(),
            "{summary}"
        );
    }
    for f in [
        "trace-v1.csv",
        "trace-v2.csv",
        "trace-target.csv",
        "packets.csv",
    ] {
        let a = std::fs::read(multi.join(f)).unwrap();
        assert_eq!(a, std::fs::read(inproc.join(f)).unwrap(), "{f}");
        assert_eq!(a, std::fs::read(one_tick.join(f)).unwrap(), "{f}");
    }
}
