//! The stall watchdog (issue 12): a stopped node or emulator ends the run within the stall
//! timeout, reported and killed, with exit code 5, the others' outputs kept and nothing left
//! behind; pacing to the wall clock never trips it. And `dead_nodes` after SIGINT.

mod common;

use common::{test_dir, SHOAL};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Two vehicles and a target; `stall` is `sim.stall_timeout_s`, `period` every broadcast's.
fn scenario(duration: f64, stall: f64, period: f64) -> String {
    let mut s = format!(
        "name = \"stall\"\nseed = 1\n[sim]\nduration_s = {duration:?}\ntick_s = 0.1\nstall_timeout_s = {stall:?}\n[channel]\ncollisions = false\n"
    );
    for i in 0..2 {
        let y = 40.0 * i as f64;
        s += &format!("[[vehicle]]\nname = \"v{i}\"\nposition_m = [0.0, {:?}]\nspeed_mps = 0.5\npath = {{ type = \"line\", start_m = [0.0, {y:?}], end_m = [100.0, {y:?}] }}\nbroadcast_period_s = {period:?}\n", y + 2.0);
    }
    s += &format!("[[target]]\nname = \"target\"\nposition_m = [300.0, 50.0]\nvelocity_mps = [0.05, 0.05]\nbroadcast_period_s = {period:?}\n");
    s
}

fn write(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("s.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn spawn(file: &Path, out: &Path, args: &[&str]) -> Child {
    Command::new(SHOAL)
        .arg("run")
        .arg(file)
        .arg("--out")
        .arg(out)
        .arg("-q")
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn children(pid: u32) -> Vec<u32> {
    let t0 = Instant::now();
    loop {
        let c: Vec<u32> = std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children"))
            .unwrap_or_default()
            .split_whitespace()
            .filter_map(|x| x.parse().ok())
            .collect();
        if c.len() >= 4 || t0.elapsed() > Duration::from_secs(10) {
            return c;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn child_with(kids: &[u32], arg: &str) -> u32 {
    *kids
        .iter()
        .find(|p| {
            std::fs::read_to_string(format!("/proc/{p}/cmdline"))
                .unwrap_or_default()
                .replace('\0', " ")
                .contains(arg)
        })
        .unwrap_or_else(|| panic!("no child with {arg:?}"))
}

fn signal(pid: u32, sig: i32) {
    // SAFETY: signalling a process of this test's own run.
    unsafe { libc::kill(pid as i32, sig) };
}

/// Wait for the run to end (at most `limit`); its exit code, stderr and how long it took.
fn finish(child: &mut Child, limit: Duration) -> (Option<i32>, String, Duration) {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if let Some(s) = child.try_wait().unwrap() {
            let mut err = String::new();
            std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
            return (s.code(), err, t0.elapsed());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    panic!("the run did not end within {limit:?}");
}

fn json(out: &Path, file: &str) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join(file)).unwrap()).unwrap()
}

/// No process of the run is left, and nothing of it in /dev/shm or its iceoryx2 root.
fn assert_nothing_left(out: &Path, kids: &[u32]) {
    for k in kids {
        let stat = std::fs::read_to_string(format!("/proc/{k}/stat")).unwrap_or_default();
        assert!(stat.is_empty(), "child {k} outlived the run: {stat}");
    }
    let p = json(out, "processes.json");
    let prefix = p["iceoryx2_prefix"].as_str().unwrap();
    let left: Vec<String> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with(prefix))
        .collect();
    assert!(left.is_empty(), "left in /dev/shm: {left:?}");
    assert!(!Path::new(p["iceoryx2_root"].as_str().unwrap()).exists());
}

fn trace_rows(out: &Path, node: &str) -> usize {
    std::fs::read_to_string(out.join(format!("trace-{node}.csv")))
        .unwrap()
        .lines()
        .count()
        - 1
}

const STALL_S: f64 = 2.0;

#[test]
fn a_stopped_node_is_killed_as_stalled_and_the_others_finish_the_mission() {
    let d = test_dir("stall-node");
    // 60 s at 10x: 6 s of wall time.
    let f = write(&d, &scenario(60.0, STALL_S, 4.0));
    let out = d.join("out");
    let mut child = spawn(&f, &out, &["--realtime=10"]);
    let kids = children(child.id());
    std::thread::sleep(Duration::from_millis(1500));
    let victim = child_with(&kids, "--index 1 ");
    signal(victim, libc::SIGSTOP);
    let (code, err, took) = finish(&mut child, Duration::from_secs(40));
    assert_eq!(code, Some(5), "{err}");
    assert!(err.contains("node v1") && err.contains("stalled"), "{err}");
    // The rest of the mission (at most 4.5 s of wall time) plus the timeout, with a margin.
    assert!(
        took < Duration::from_secs_f64(4.5 + STALL_S + 4.0),
        "ended {took:?} after the stop"
    );
    let s = json(&out, "summary.json");
    let dead = s["dead_nodes"].as_array().unwrap();
    assert_eq!(dead.len(), 1, "{dead:?}");
    assert_eq!(dead[0]["name"], "v1");
    assert_eq!(dead[0]["how"], "stalled");
    let t = dead[0]["detected_at_s"].as_f64().unwrap();
    assert!(t > 5.0 && t < 60.0, "stalled mid-run at {t}");
    assert_eq!(s["completed"], true);
    assert_eq!(s["nodes"]["v1"]["process"], "died");
    for n in ["v0", "target"] {
        assert_eq!(s["nodes"][n]["process"], "finished");
        assert_eq!(s["nodes"][n]["ticks"], 600, "{n} ran the whole mission");
        assert_eq!(trace_rows(&out, n), 600, "{n}'s trace is complete");
    }
    let p = json(&out, "processes.json");
    let v1 = p["processes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "v1")
        .unwrap();
    assert_eq!(v1["signal"], 9, "the stalled node was killed");
    assert_nothing_left(&out, &kids);
}

#[test]
fn a_stopped_emulator_is_killed_as_stalled_and_nothing_is_left_behind() {
    let d = test_dir("stall-emulator");
    let f = write(&d, &scenario(600.0, STALL_S, 4.0));
    let out = d.join("out");
    let mut child = spawn(&f, &out, &["--realtime=10"]);
    let kids = children(child.id());
    std::thread::sleep(Duration::from_millis(1500));
    // Stopped once its packets have reached the file (pushed every second): a busy machine
    // may start the fleet late.
    let t0 = Instant::now();
    while std::fs::read_to_string(out.join("packets.csv")).map_or(0, |p| p.lines().count()) < 3
        && t0.elapsed() < Duration::from_secs(20)
    {
        std::thread::sleep(Duration::from_millis(50));
    }
    signal(child_with(&kids, "__emulator"), libc::SIGSTOP);
    let (code, err, took) = finish(&mut child, Duration::from_secs(30));
    assert_eq!(code, Some(5), "{err}");
    assert!(err.contains("emulator") && err.contains("stalled"), "{err}");
    // The timeout, the nodes' noticing (0.2 s) and the launcher's write-up, with a margin.
    assert!(
        took < Duration::from_secs_f64(STALL_S + 4.0),
        "ended {took:?} after the stop"
    );
    let s = json(&out, "summary.json");
    assert_eq!(s["completed"], false);
    let dead = s["dead_nodes"].as_array().unwrap();
    assert_eq!(dead.len(), 1, "{dead:?}");
    assert_eq!(dead[0]["name"], "emulator");
    assert_eq!(dead[0]["how"], "stalled");
    // Every node wrote what it ran before the emulator stopped.
    for n in ["v0", "v1", "target"] {
        assert_eq!(s["nodes"][n]["process"], "finished");
        assert!(trace_rows(&out, n) > 50, "{n}'s trace kept");
    }
    // And the emulator, killed, kept the packets of all but its last second (issue 24: the
    // buffered rows were lost, a 0-byte packets.csv).
    let packets = std::fs::read_to_string(out.join("packets.csv")).unwrap();
    assert!(packets.lines().count() > 2, "packets.csv kept: {packets:?}");
    assert_nothing_left(&out, &kids);
}

#[test]
fn pacing_longer_than_the_stall_timeout_is_not_a_stall() {
    let d = test_dir("stall-paced");
    // No broadcasts: windows of up to 64 ticks, 6.4 s of simulated time, 1.6 s of wall time at
    // 4x, each longer than the 0.5 s timeout.
    let f = write(&d, &scenario(25.6, 0.5, 0.0));
    let out = d.join("out");
    let mut child = spawn(&f, &out, &["--realtime=4"]);
    let (code, err, took) = finish(&mut child, Duration::from_secs(30));
    assert_eq!(code, Some(0), "{err}");
    // Paced: the last window starts at 19.2 s of simulated time or later, 4.8 s at 4x.
    assert!(took >= Duration::from_secs_f64(4.5), "paced: {took:?}");
    let s = json(&out, "summary.json");
    assert_eq!(s["completed"], true);
    assert_eq!(s["dead_nodes"], serde_json::json!([]));
    let windows = s["sync_windows"].as_u64().unwrap() as f64;
    assert!(
        25.6 / 4.0 / windows > 0.5,
        "{windows} windows: on average each paced longer than the timeout"
    );
}

#[test]
fn after_sigint_no_node_stopped_by_the_run_is_listed_dead() {
    // To the launcher only (it forwards SIGTERM), and to the whole process group (Ctrl-C).
    for group in [false, true] {
        let d = test_dir(&format!("stall-sigint-{group}"));
        let f = write(&d, &scenario(600.0, 30.0, 4.0));
        let out = d.join("out");
        let mut cmd = Command::new(SHOAL);
        cmd.arg("run")
            .arg(&f)
            .arg("--out")
            .arg(&out)
            .args(["-q", "--realtime=10"])
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
        let mut child = cmd.spawn().unwrap();
        let kids = children(child.id());
        std::thread::sleep(Duration::from_millis(1500));
        let target = if group {
            -(child.id() as i32)
        } else {
            child.id() as i32
        };
        // SAFETY: signalling this test's own run (or its process group).
        unsafe { libc::kill(target, libc::SIGINT) };
        let (code, err, _) = finish(&mut child, Duration::from_secs(10));
        assert_eq!(code, Some(130), "{err}");
        let s = json(&out, "summary.json");
        assert_eq!(s["completed"], false);
        assert_eq!(
            s["dead_nodes"],
            serde_json::json!([]),
            "group {group}: the run's end is no death"
        );
        for n in ["v0", "v1", "target"] {
            assert_eq!(s["nodes"][n]["process"], "finished", "group {group}");
        }
        assert_nothing_left(&out, &kids);
    }
}

#[test]
fn a_stall_timeout_out_of_range_is_refused_with_its_place() {
    let d = test_dir("stall-range");
    let f = write(&d, &scenario(10.0, 0.1, 4.0));
    let o = Command::new(SHOAL).arg("check").arg(&f).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("s.toml:")
            && err.contains("sim.stall_timeout_s")
            && err.contains("[0.5, 86400]"),
        "{err}"
    );
    let f = write(&d, &scenario(10.0, 30.0, 4.0));
    let o = Command::new(SHOAL)
        .arg("check")
        .arg(&f)
        .args(["--stall-timeout", "-1"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("command line --stall-timeout -1"), "{err}");
    // 0 turns the watchdog off, and is accepted.
    let o = Command::new(SHOAL)
        .arg("check")
        .arg(&f)
        .args(["--stall-timeout", "0"])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}
