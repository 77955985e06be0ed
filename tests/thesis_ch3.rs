//! The findings of thesis chapter 3, asserted on the shipped scenarios of `scenarios/thesis/`
//! (run in-process: the same node code as a fleet, without process start-up).

use serde_json::Value;
mod common;

struct Run {
    summary: Value,
    /// (t, cross-track error) per tick.
    e: Vec<(f64, f64)>,
    trace: Vec<Vec<String>>,
    header: Vec<String>,
}

fn run(scenario: &str, extra: &[&str]) -> Run {
    let mut args = vec!["--in-process"];
    args.extend_from_slice(extra);
    let out = common::run_thesis(scenario, &args);
    let summary = common::read_summary(&out);
    let text = std::fs::read_to_string(out.join("trace-medusa.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let trace: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    let ie = header
        .iter()
        .position(|h| h == "cross_track_error_m")
        .unwrap();
    let e = trace
        .iter()
        .filter_map(|r| Some((r[0].parse().ok()?, r[ie].parse().ok()?)))
        .collect();
    let _ = std::fs::remove_dir_all(&out);
    Run {
        summary,
        e,
        trace,
        header,
    }
}

impl Run {
    fn band(&self) -> (f64, f64) {
        let c = &self.summary["nodes"]["medusa"]["mission"]["cross_track_error_m"];
        (c["min"].as_f64().unwrap(), c["max"].as_f64().unwrap())
    }
    fn max_abs_between(&self, a: f64, b: f64) -> f64 {
        self.e
            .iter()
            .filter(|(t, _)| *t >= a && *t < b)
            .map(|(_, e)| e.abs())
            .fold(0.0, f64::max)
    }
    /// How far the vehicle passes to the other side of the path after its first approach.
    fn overshoot(&self) -> f64 {
        let s = self.e[0].1.signum();
        self.e.iter().map(|(_, e)| -s * e).fold(0.0, f64::max)
    }
    fn column(&self, name: &str) -> Vec<f64> {
        let i = self.header.iter().position(|h| h == name).unwrap();
        self.trace.iter().map(|r| r[i].parse().unwrap()).collect()
    }
}

#[test]
fn los_and_maurya_converge_on_a_line_without_current() {
    for s in ["fig3-05-los-d3", "fig3-06-los-d8", "fig3-08-maurya-wn008"] {
        let (lo, hi) = run(s, &[]).band();
        assert!(lo.abs() < 0.02 && hi.abs() < 0.02, "{s}: band [{lo}, {hi}]");
    }
    // omega_n = 0.12 oscillates markedly (Fig. 3.7) but its envelope decays.
    let r = run("fig3-07-maurya-wn012", &[]);
    let (a, b, c) = (
        r.max_abs_between(100.0, 150.0),
        r.max_abs_between(200.0, 250.0),
        r.max_abs_between(250.0, 300.0),
    );
    assert!(a > b && b > c, "envelope {a} {b} {c}");
    let slow = run("fig3-08-maurya-wn008", &[]);
    assert!(
        slow.max_abs_between(100.0, 300.0) < 0.5 * r.max_abs_between(100.0, 300.0),
        "a lower omega_n oscillates less"
    );
}

#[test]
fn a_larger_look_ahead_oscillates_less() {
    let (d3, d8) = (run("fig3-05-los-d3", &[]), run("fig3-06-los-d8", &[]));
    assert!(
        d8.overshoot() < 0.5 * d3.overshoot(),
        "overshoot d=8 {} vs d=3 {}",
        d8.overshoot(),
        d3.overshoot()
    );
}

#[test]
fn a_cross_current_leaves_los_a_standing_offset_that_compensation_or_maurya_remove() {
    let los = run("fig3-10-los-cross-current", &[]);
    let (lo, hi) = los.band();
    // Steady state of LOS across a current v_c: u·sin(atan(−e/d)) + v_c = 0, so
    // e = d·tan(asin(v_c/u)) = 8·tan(asin(0.2)) = 1.633 m.
    let expected = 8.0 * (0.1f64 / 0.5).asin().tan();
    assert!(
        (lo - expected).abs() < 0.01 && (hi - expected).abs() < 0.01,
        "band [{lo}, {hi}] vs {expected}"
    );
    let (lo, hi) = run("fig3-12-los-current-compensation", &[]).band();
    assert!(
        lo.abs() < 0.01 && hi.abs() < 0.01,
        "compensated band [{lo}, {hi}]"
    );
    let (lo, hi) = run(
        "fig3-10-los-cross-current",
        &[
            "--set",
            "vehicle.0.guidance={law=\"maurya\"}",
            "--duration",
            "600",
        ],
    )
    .band();
    assert!(
        lo.abs() < 0.02 && hi.abs() < 0.02,
        "Maurya's integral: band [{lo}, {hi}]"
    );
}

#[test]
fn on_a_circle_los_is_biased_and_maurya_is_centred() {
    let (lo, hi) = run("fig3-13-circle-los", &[]).band();
    assert!(
        hi < -0.5 && hi - lo < 0.05,
        "LOS: a steady bias, band [{lo}, {hi}]"
    );
    let (mlo, mhi) = run("fig3-14-circle-maurya", &[]).band();
    assert!(
        mlo.abs() < 0.05 && mhi.abs() < 0.05,
        "Maurya centred: [{mlo}, {mhi}]"
    );
}

#[test]
fn the_filter_estimate_converges_to_the_true_current() {
    let r = run("fig3-09-current-filter", &[]);
    let est = &r.summary["nodes"]["medusa"]["mission"]["current_estimate_mps"];
    assert!(
        (est[0].as_f64().unwrap() - 0.1).abs() < 1e-3
            && (est[1].as_f64().unwrap() + 0.08).abs() < 1e-3,
        "{est}"
    );
    // With navigation noise it still converges, to within the noise.
    let r = run(
        "fig3-09-current-filter",
        &[
            "--set",
            "vehicle.0.position_noise_m=0.3",
            "--set",
            "vehicle.0.velocity_noise_mps=0.02",
        ],
    );
    let est = &r.summary["nodes"]["medusa"]["mission"]["current_estimate_mps"];
    assert!(
        (est[0].as_f64().unwrap() - 0.1).abs() < 0.03
            && (est[1].as_f64().unwrap() + 0.08).abs() < 0.03,
        "{est}"
    );
}

#[test]
fn heading_and_speed_loops_track_their_references() {
    let r = run("fig3-02-heading-step", &[]);
    let (t, psi) = (r.column("t_s"), r.column("heading_rad"));
    let target = 45f64.to_radians();
    let settled = t
        .iter()
        .zip(&psi)
        .filter(|(t, _)| **t >= 40.0)
        .all(|(_, p)| (p - target).abs() < 1f64.to_radians());
    assert!(settled, "heading within 1 degree of 45 from 40 s on");
    let peak = psi.iter().cloned().fold(f64::MIN, f64::max);
    assert!(
        peak < target * 1.2,
        "overshoot below 20 %: peak {} deg",
        peak.to_degrees()
    );
    let r = run("fig3-03-speed-steps", &[]);
    let (t, u) = (r.column("t_s"), r.column("surge_mps"));
    for (at, want) in [(39.9, 0.3), (79.9, 0.6), (119.9, 1.0), (159.9, 0.5)] {
        let i = t.iter().position(|x| (*x - at).abs() < 1e-6).unwrap();
        assert!(
            (u[i] - want).abs() < 0.01 * want,
            "u({at}) = {} vs {want}",
            u[i]
        );
    }
}

#[test]
fn malfunctions_act_only_in_their_window() {
    let extra = [
        "--set", "fault=[{kind=\"forced_speed\", node=\"medusa\", from_s=50.0, to_s=80.0, speed_mps=0.2}, {kind=\"heading_offset\", node=\"medusa\", from_s=100.0, to_s=130.0, offset_deg=20.0}]",
    ];
    let r = run("fig3-06-los-d8", &extra);
    let (t, uref) = (r.column("t_s"), r.column("speed_ref_mps"));
    for (ti, u) in t.iter().zip(&uref) {
        let want = if (50.0..80.0).contains(ti) { 0.2 } else { 0.5 };
        assert!((u - want).abs() < 1e-12, "speed reference {u} at {ti}");
    }
    // The heading offset drives the vehicle off the path, and it recovers afterwards.
    let clean = run("fig3-06-los-d8", &[]);
    assert!(r.max_abs_between(110.0, 130.0) > clean.max_abs_between(110.0, 130.0) + 1.0);
    let (lo, hi) = r.band();
    assert!(
        lo.abs() < 0.05 && hi.abs() < 0.05,
        "recovered: [{lo}, {hi}]"
    );
}

#[test]
fn set_reaches_a_guidance_parameter_inside_its_table() {
    // Fig. 3.7 differs from Fig. 3.8 by omega_n alone: set it, and the runs are the same.
    let set = run(
        "fig3-07-maurya-wn012",
        &["--set", "vehicle.0.guidance.omega_n_rad_s=0.08"],
    );
    let wn008 = run("fig3-08-maurya-wn008", &[]);
    assert_eq!(set.trace, wn008.trace);
}

#[test]
fn a_key_that_does_not_apply_to_the_law_stops_the_run_with_its_location() {
    let o = std::process::Command::new(common::SHOAL)
        .arg("check")
        .arg(common::thesis_scenario("fig3-07-maurya-wn012"))
        .args(["--set", "vehicle.0.guidance.lookahead_m=3"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("command line --set vehicle.0.guidance.lookahead_m=3: unknown field `lookahead_m`, expected `omega_n_rad_s` or `zeta`"),
        "{err}"
    );
}
