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

/// Run `shoal` with `args` and reap it with `wait4`: its exit status and its peak RSS (KiB;
/// the kernel's maximum over the process and every descendant it waited for).
fn run_measured(args: &[&std::ffi::OsStr]) -> (std::process::ExitStatus, i64) {
    use std::os::unix::process::ExitStatusExt;
    let child = Command::new(SHOAL)
        .args(args)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let pid = child.id() as libc::pid_t;
    let mut status = 0;
    // SAFETY: wait4 writes into the zeroed struct we pass; the child is ours and not yet reaped.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    let r = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
    assert_eq!(r, pid, "wait4: {}", std::io::Error::last_os_error());
    std::mem::forget(child);
    (std::process::ExitStatus::from_raw(status), usage.ru_maxrss)
}

/// Issue 24, item 10: `summary.json` and the run's memory grew with the square of the fleet (a
/// `links[]` entry and a news entry per node pair, a dense N x N table of link counters and
/// of news ages): 1000 vehicles for 10 s in one process wrote a 412 MB summary and peaked at
/// 12.2 GB. Now the pairs are rows of `links.csv`, and the fleet (999 vehicles and a target on
/// the complete graph, every pair heard, figures and replay drawn) stays under 2 GB. A memory
/// bound, not a timing: about 20 s on 2 cores.
#[test]
fn a_fleet_of_1000_nodes_runs_in_process_within_2_gb_and_its_pairs_are_a_table() {
    let d = test_dir("scale-1000");
    let f = d.join("s.toml");
    // A fast modem (1 ms of airtime per packet), so that most pairs hear each other and
    // every receiver keeps news of hundreds of senders (at 500 bit/s everything collides).
    let scenario = fleet(999, 5.0).replace("[channel]\n", "[channel]\nbitrate_bps = 500000.0\n");
    std::fs::write(&f, scenario).unwrap();
    let out = d.join("out");
    let (status, peak_kib) = run_measured(&[
        "run".as_ref(),
        f.as_os_str(),
        "--in-process".as_ref(),
        "-q".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(status.success(), "{status:?}");
    let peak_mib = peak_kib / 1024;
    assert!(peak_mib < 2048, "peak RSS {peak_mib} MiB");
    let s = read_summary(&out);
    assert_eq!(s["completed"], true);
    let summary_bytes = std::fs::metadata(out.join("summary.json")).unwrap().len();
    // O(N): a node's entry, with its broadcast instants (was 412 MB).
    assert!(
        summary_bytes < 4_000_000,
        "summary.json: {summary_bytes} bytes"
    );
    assert!(s.get("links").is_some_and(|l| l.get("pairs").is_some()));
    // Every vehicle broadcast once at least, so every directed pair had an attempt: one row
    // each, and the summary counts them.
    let table = std::fs::read_to_string(out.join("links.csv")).unwrap();
    let rows: Vec<&str> = table.lines().skip(1).collect();
    assert_eq!(rows.len(), 1000 * 999);
    assert_eq!(s["links"]["pairs"], rows.len());
    let delivered = rows
        .iter()
        .filter(|r| r.split(',').nth(3) != Some("0"))
        .count();
    assert_eq!(s["links"]["pairs_with_deliveries"], delivered);
    assert_eq!(
        s["links"]["lowest_delivered_ratio"]
            .as_array()
            .unwrap()
            .len(),
        5
    );
    // A node's news are two numbers (they were an entry per node of the fleet).
    let n = s["nodes"]["v500"]["news"].as_object().unwrap();
    assert_eq!(n.len(), 2, "{n:?}");
    assert!(n["senders_heard"].as_u64().unwrap() > 100, "{n:?}");
    assert!(delivered > 100_000, "{delivered} pairs delivered");
    eprintln!(
        "peak RSS {peak_mib} MiB, summary.json {summary_bytes} bytes, {delivered} pairs delivered"
    );
    assert!(out.join("fig-trajectories.svg").exists() && out.join("replay.html").exists());
}

/// Issue 24, item 11: the runner held every trace row of a mission (in one process, or read
/// back whole by the launcher), so memory grew with the mission's length (`two-lines`, 24 h:
/// 596 MB in one process, 644 MB in the launcher). Now a run holds every row only of the
/// columns the summary reads (none here) and decimates the rest past a fixed budget: a
/// mission four times as long costs about the same memory, in both modes.
#[test]
fn a_long_missions_memory_does_not_grow_with_its_length() {
    let d = test_dir("long-mission");
    let scenario =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/two-lines.toml");
    let peak = |hours: u32, mode: &[&str]| {
        let out = d.join(format!("out-{hours}-{}", mode.len()));
        let set = format!("sim.duration_s={}", hours * 3600);
        let mut args: Vec<&std::ffi::OsStr> = vec![
            "run".as_ref(),
            scenario.as_os_str(),
            "-q".as_ref(),
            "--set".as_ref(),
            set.as_ref(),
            "--out".as_ref(),
            out.as_os_str(),
        ];
        args.extend(mode.iter().map(|m| std::ffi::OsStr::new(*m)));
        let (status, kib) = run_measured(&args);
        assert!(status.success(), "{hours} h {mode:?}: {status:?}");
        assert!(out.join("fig-trajectories.svg").exists());
        let _ = std::fs::remove_dir_all(&out);
        kib / 1024
    };
    for mode in [&["--in-process"][..], &[]] {
        // Both past the budget (6 h: 12 M trace values).
        let (short, long) = (peak(6, mode), peak(24, mode));
        eprintln!("{mode:?}: 6 h {short} MiB, 24 h {long} MiB");
        // Held whole, 18 h more were about 450 MB more; the packet rows and broadcast
        // instants still held (and summary.json's broadcast instants) grow by about 40 MB a day.
        assert!(
            long < short + 60,
            "{mode:?}: 6 h {short} MiB, 24 h {long} MiB"
        );
    }
}
