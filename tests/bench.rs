//! `shoal bench --quick`: the shape of its table and JSON (every target with its threshold and
//! the figure measured beside it). A smoke run: the figures themselves are machine-dependent.

mod common;
use common::SHOAL;
use std::process::Command;

fn bench(extra: &[&str]) -> String {
    let o = Command::new(SHOAL)
        .args(["bench", "--quick", "--nodes", "4", "--no-ns3"])
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

const TARGETS: usize = 9;

#[test]
fn bench_json_has_every_target_with_its_figure() {
    let v: serde_json::Value = serde_json::from_str(&bench(&["--json"])).unwrap();
    let fleets = v["fleets"].as_array().unwrap();
    assert_eq!(fleets.len(), 1);
    let f = &fleets[0];
    assert_eq!(f["nodes"], 4);
    assert!(f["multi_process"]["wall_s"].as_f64().unwrap() > 0.0);
    assert!(f["in_process"]["real_time_factor"].as_f64().unwrap() > 0.0);
    assert!(f["multi_process"]["sync_windows"].as_u64().unwrap() > 0);
    assert!(f["multi_process"]["emulator_cpu_s"].as_f64().unwrap() > 0.0);
    assert!(f["emulator_us_per_node_window"].as_f64().unwrap() > 0.0);
    let thesis = &v["thesis_fig6_05"];
    for k in [
        "multi_process_real_time_factor",
        "in_process_real_time_factor",
    ] {
        assert!(thesis[k].as_f64().unwrap() > 1.0, "{k}: {thesis}");
    }
    assert!(v["ns3"].is_null() && v["scale"].is_null(), "{v}");
    // The lockstep floor: 8,000 one-tick windows of 4 near-idle processes against 800.
    let floor = &v["lockstep_floor"];
    assert_eq!(floor["nodes"], 4, "{floor}");
    // Null only when the full run was not slower than its tenth (noise): then no figure.
    for k in ["multi_process_us_per_window", "in_process_us_per_window"] {
        let v = &floor[k];
        assert!(v.is_null() || v.as_f64().unwrap() > 0.0, "{k}: {floor}");
    }
    assert!(floor["windows"].as_f64().unwrap() == 8000.0, "{floor}");
    let targets = v["targets"].as_array().unwrap();
    assert_eq!(targets.len(), TARGETS);
    for t in targets {
        for k in ["target", "threshold", "unit", "note"] {
            assert!(t[k].is_string(), "{k}: {t}");
        }
        // Measured exactly when it has a verdict; otherwise the note says why not.
        assert_eq!(t["measured"].is_number(), t["pass"].is_boolean(), "{t}");
        if t["measured"].is_null() {
            assert!(!t["note"].as_str().unwrap().is_empty(), "{t}");
        }
    }
    let by_name = |s: &str| {
        targets
            .iter()
            .find(|t| t["target"].as_str().unwrap().contains(s))
            .unwrap_or_else(|| panic!("no target {s}"))
    };
    // With 4 nodes, no --scale, no ns-3: what can be measured is, the rest says why not.
    assert!(by_name("emulator CPU")["measured"].is_number());
    // (The per-tick ratio of a 60 s mission may drown in noise: then its note says so.)
    let per_tick = by_name("per tick");
    assert!(
        per_tick["measured"].is_number() || per_tick["note"].as_str().unwrap().contains("noise"),
        "{per_tick}"
    );
    assert!(by_name("Fig. 6.5) in-process")["measured"].is_number());
    assert!(by_name("128 vehicle")["note"]
        .as_str()
        .unwrap()
        .contains("--scale"));
    assert!(by_name("64 nodes")["measured"].is_null());
    assert!(by_name("ns-3 Simulator::Run, static workload, 32")["measured"].is_null());
}

#[test]
fn bench_prints_a_table_of_targets() {
    let out = bench(&[]);
    let at = out.find("issue 14's targets").expect(&out);
    let table: Vec<&str> = out[at..].lines().skip(1).collect();
    assert!(
        table[0].contains("target")
            && table[0].contains("threshold")
            && table[0].contains("measured")
            && table[0].contains("status"),
        "{out}"
    );
    assert_eq!(table.len(), TARGETS + 1, "{out}");
    for l in &table[1..] {
        assert!(
            l.contains(" pass ") || l.contains(" FAIL ") || l.contains(" -  "),
            "{l}"
        );
    }
    assert!(out.contains("thesis mission (Fig. 6.5"), "{out}");
    assert!(out.contains("lockstep floor (4 near-idle"), "{out}");
    assert!(
        out.lines().any(|l| l.trim_start().starts_with("4 ")),
        "{out}"
    );
}
