//! Fleets past the old 64-node limit (issue 14): the scenario alone sets the fleet's size.

mod common;

use common::{read_summary, test_dir, SHOAL};
use std::process::Command;

/// `vehicles` vehicles on parallel lines and one target, broadcasting every 4 s.
fn fleet(vehicles: usize, duration: f64) -> String {
    let mut s = format!("name = \"scale\"\nseed = 1\n[sim]\nduration_s = {duration:?}\ntick_s = 0.1\n[channel]\nmax_range_m = 5000.0\n");
    for i in 0..vehicles {
        let y = 10.0 * i as f64;
        s += &format!("[[vehicle]]\nname = \"v{i}\"\nposition_m = [0.0, {:?}]\npath = {{ type = \"line\", start_m = [0.0, {y:?}], end_m = [100.0, {y:?}] }}\nbroadcast_period_s = 4.0\n", y + 3.0);
    }
    s + "[[target]]\nname = \"target\"\nposition_m = [20.0, 5.0]\nbroadcast_period_s = 4.0\n"
}

#[test]
fn a_fleet_of_128_vehicle_processes_runs_to_the_end() {
    let d = test_dir("scale-128");
    let f = d.join("s.toml");
    std::fs::write(&f, fleet(128, 3.0)).unwrap();
    let out = d.join("out");
    let o = Command::new(SHOAL)
        .arg("run")
        .arg(&f)
        .arg("--out")
        .arg(&out)
        .args(["-q", "--no-plots"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = read_summary(&out);
    assert_eq!(s["completed"], true);
    assert_eq!(s["dead_nodes"], serde_json::json!([]));
    let nodes = s["nodes"].as_object().unwrap();
    assert_eq!(nodes.len(), 129);
    for (name, n) in nodes {
        assert_eq!(n["process"], "finished", "{name}");
        assert_eq!(n["ticks"], 30, "{name} ran every tick");
    }
    let p: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("processes.json")).unwrap())
            .unwrap();
    assert_eq!(p["processes"].as_array().unwrap().len(), 130);
    let first_tick = p["first_tick_s"].as_f64().unwrap();
    assert!(first_tick > 0.0 && first_tick < p["wall_s"].as_f64().unwrap());
    assert!(
        !out.join("parts").exists(),
        "parts/ (and the children's scenario) removed"
    );
}

#[test]
fn a_scenario_of_300_nodes_validates() {
    let d = test_dir("scale-300");
    let f = d.join("s.toml");
    std::fs::write(&f, fleet(299, 10.0)).unwrap();
    let o = Command::new(SHOAL).arg("check").arg(&f).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("299 vehicles, 1 targets"));
}
