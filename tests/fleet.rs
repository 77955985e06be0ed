//! Integration tests that start real fleets (one process per node plus the emulator).
//! Every run has its own iceoryx2 prefix and root, so these run in parallel.

mod common;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const SHOAL: &str = env!("CARGO_BIN_EXE_shoal");

/// A test's own folder, removed when the test ends (even when it fails).
struct TestDir(PathBuf);

impl std::ops::Deref for TestDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn tmp(name: &str) -> TestDir {
    let d = std::env::temp_dir().join(format!("shoal-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    TestDir(d)
}

/// Three vehicles (at rest when `speed` is 0) and a target, broadcasting every 4 s.
fn scenario(speed: f64, duration: f64) -> String {
    let tv = if speed == 0.0 {
        "[0.0, 0.0]"
    } else {
        "[0.05, 0.05]"
    };
    let mut s = format!("name = \"t\"\nseed = 1\n[sim]\nduration_s = {duration:?}\ntick_s = 0.1\n[channel]\ncollisions = false\n");
    for i in 0..3 {
        let y = 40.0 * i as f64;
        s += &format!("[[vehicle]]\nname = \"v{i}\"\nposition_m = [0.0, {:?}]\nspeed_mps = {speed:?}\npath = {{ type = \"line\", start_m = [0.0, {y:?}], end_m = [100.0, {y:?}] }}\nbroadcast_period_s = 4.0\n", y + 2.0);
    }
    s += &format!("[[target]]\nname = \"target\"\nposition_m = [300.0, 50.0]\nvelocity_mps = {tv}\nbroadcast_period_s = 4.0\n");
    s
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run(file: &Path, out: &Path, args: &[&str]) -> Output {
    Command::new(SHOAL)
        .arg("run")
        .arg(file)
        .arg("--out")
        .arg(out)
        .arg("-q")
        .args(args)
        .output()
        .unwrap()
}

fn summary(out: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

fn processes(out: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("processes.json")).unwrap()).unwrap()
}

/// Nothing of the run is left in /dev/shm or its root directory.
fn assert_clean(out: &Path) {
    let p = processes(out);
    if let Some(prefix) = p["iceoryx2_prefix"].as_str() {
        let left: Vec<String> = std::fs::read_dir("/dev/shm")
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| n.starts_with(prefix))
            .collect();
        assert!(left.is_empty(), "left in /dev/shm: {left:?}");
        assert!(
            !Path::new(p["iceoryx2_root"].as_str().unwrap()).exists(),
            "root directory left behind"
        );
    }
}

fn output_files(out: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(out)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n != "processes.json")
        .collect();
    v.sort();
    v
}

fn assert_same_outputs(a: &Path, b: &Path) {
    let (fa, fb) = (output_files(a), output_files(b));
    assert_eq!(fa, fb);
    assert!(fa.contains(&"packets.csv".to_string()) && fa.contains(&"summary.json".to_string()));
    for f in fa {
        assert!(
            std::fs::read(a.join(&f)).unwrap() == std::fs::read(b.join(&f)).unwrap(),
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

/// One row of packets.csv: (src, dst, seq, outcome, reason, latency).
type Row = (String, String, u32, String, String, Option<f64>);

fn receptions(out: &Path) -> Vec<Row> {
    std::fs::read_to_string(out.join("packets.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            let lat = match (c[1].parse::<f64>(), c[6].parse::<f64>()) {
                (Ok(tx), Ok(rx)) => Some(rx - tx),
                _ => None,
            };
            (
                c[2].into(),
                c[3].into(),
                c[4].parse().unwrap(),
                c[7].into(),
                c[8].into(),
                lat,
            )
        })
        .collect()
}

#[test]
fn runs_are_deterministic_and_in_process_equals_multi_process() {
    let d = tmp("determinism");
    let f = write(&d, "s.toml", &scenario(0.5, 120.0));
    let args = ["--loss", "0.2", "--jitter", "0.3"];
    let (a, b, c) = (d.join("a"), d.join("b"), d.join("c"));
    for (out, extra) in [(&a, None), (&b, None), (&c, Some("--in-process"))] {
        let mut v = args.to_vec();
        v.extend(extra);
        let o = run(&f, out, &v);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_same_outputs(&a, &b);
    assert_same_outputs(&a, &c);
    // One OS process per node plus the emulator, all distinct.
    let p = processes(&a);
    let mut pids: Vec<i64> = p["processes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x["pid"].as_i64().unwrap())
        .collect();
    assert_eq!(pids.len(), 5);
    pids.push(p["launcher_pid"].as_i64().unwrap());
    pids.sort();
    pids.dedup();
    assert_eq!(pids.len(), 6, "every node is its own process");
    assert_clean(&a);
    let s = summary(&a);
    assert_eq!(s["schema_version"], 1);
    assert_eq!(s["completed"], true);
    // The resolved scenario records the overrides.
    let resolved = std::fs::read_to_string(a.join("scenario.resolved.toml")).unwrap();
    assert!(
        resolved.contains("loss = 0.2") && resolved.contains("jitter_s = 0.3"),
        "{resolved}"
    );
}

#[test]
fn loss_gives_a_delivered_ratio_within_binomial_bounds_and_seed_changes_the_pattern() {
    let d = tmp("loss");
    let f = write(&d, "s.toml", &scenario(0.5, 600.0));
    let (a, b) = (d.join("a"), d.join("b"));
    assert!(run(&f, &a, &["--loss", "0.3"]).status.success());
    assert!(run(&f, &b, &["--loss", "0.3", "--seed", "2"])
        .status
        .success());
    let r = receptions(&a);
    let judged: Vec<_> = r
        .iter()
        .filter(|x| x.4 != "in_flight" && x.1 != "-")
        .collect();
    let n = judged.len() as f64;
    let delivered = judged.iter().filter(|x| x.3 == "delivered").count() as f64;
    assert!(
        judged.iter().all(|x| x.3 == "delivered" || x.4 == "loss"),
        "only random loss in this scenario"
    );
    let sigma = (n * 0.3 * 0.7).sqrt();
    assert!(n > 1000.0);
    assert!(
        (delivered - 0.7 * n).abs() < 4.0 * sigma,
        "delivered {delivered} of {n}"
    );
    let lost = |r: &[Row]| -> Vec<(String, String, u32)> {
        r.iter()
            .filter(|x| x.4 == "loss")
            .map(|x| (x.0.clone(), x.1.clone(), x.2))
            .collect()
    };
    assert_ne!(
        lost(&r),
        lost(&receptions(&b)),
        "another seed, another loss pattern"
    );
    let s = summary(&a);
    let t = &s["totals"];
    let dropped: u64 = t["dropped"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(
        t["reception_attempts"].as_u64().unwrap(),
        t["delivered"].as_u64().unwrap() + dropped + t["in_flight_at_end"].as_u64().unwrap()
    );
    assert!(t["dropped"].get("in_flight").is_none());
}

#[test]
fn extra_delay_shifts_every_latency_by_exactly_that() {
    let d = tmp("delay");
    let f = write(&d, "s.toml", &scenario(0.0, 200.0));
    let (a, b) = (d.join("a"), d.join("b"));
    assert!(run(&f, &a, &[]).status.success());
    assert!(run(&f, &b, &["--delay", "1.0"]).status.success());
    let (ra, rb) = (receptions(&a), receptions(&b));
    let mut compared = 0;
    for x in ra.iter().filter(|x| x.3 == "delivered") {
        if let Some(y) = rb
            .iter()
            .find(|y| (&y.0, &y.1, y.2) == (&x.0, &x.1, x.2) && y.3 == "delivered")
        {
            assert!(
                (y.5.unwrap() - x.5.unwrap() - 1.0).abs() < 1e-9,
                "{x:?} vs {y:?}"
            );
            compared += 1;
        }
    }
    assert!(compared > 100, "compared {compared}");
    assert_eq!(
        summary(&b)["latency_bound_ticks"],
        12,
        "a longer minimum latency lets the emulator grant longer windows"
    );
}

fn children(pid: u32) -> Vec<u32> {
    std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children"))
        .unwrap_or_default()
        .split_whitespace()
        .filter_map(|x| x.parse().ok())
        .collect()
}

fn cmdline(pid: u32) -> String {
    std::fs::read_to_string(format!("/proc/{pid}/cmdline"))
        .unwrap_or_default()
        .replace('\0', " ")
}

fn wait_for_children(pid: u32, n: usize) -> Vec<u32> {
    let t0 = Instant::now();
    loop {
        let c = children(pid);
        if c.len() >= n || t0.elapsed() > Duration::from_secs(10) {
            return c;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn wait_exit(child: &mut std::process::Child, limit: Duration) -> Option<std::process::ExitStatus> {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if let Some(s) = child.try_wait().unwrap() {
            return Some(s);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    None
}

fn spawn_paced(f: &Path, out: &Path) -> std::process::Child {
    Command::new(SHOAL)
        .arg("run")
        .arg(f)
        .arg("--out")
        .arg(out)
        .arg("-q")
        .arg("--realtime=50")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

#[test]
fn a_killed_node_is_reported_and_the_others_finish() {
    let d = tmp("kill");
    let f = write(&d, "s.toml", &scenario(0.5, 300.0));
    let out = d.join("out");
    let mut child = spawn_paced(&f, &out);
    let kids = wait_for_children(child.id(), 5);
    std::thread::sleep(Duration::from_millis(1500));
    let victim = kids
        .iter()
        .find(|p| cmdline(**p).contains("--index 1 "))
        .copied()
        .expect("node v1's process");
    unsafe { libc::kill(victim as i32, libc::SIGKILL) };
    let status = wait_exit(&mut child, Duration::from_secs(30)).expect("the run ends");
    assert_eq!(status.code(), Some(3));
    let s = summary(&out);
    let dead = s["dead_nodes"].as_array().unwrap();
    assert_eq!(dead.len(), 1);
    assert_eq!(dead[0]["name"], "v1");
    assert_eq!(dead[0]["how"], "killed by signal 9");
    let t = dead[0]["detected_at_s"].as_f64().unwrap();
    assert!(t > 10.0 && t < 299.0, "died mid-run at {t}");
    assert_eq!(s["nodes"]["v1"]["process"], "died");
    for n in ["v0", "v2", "target"] {
        assert_eq!(s["nodes"][n]["process"], "finished");
        assert_eq!(s["nodes"][n]["ticks"], 3000, "{n} ran the whole mission");
    }
    assert!(s["nodes"]["v0"]["dropped"]["node_dead"].is_null());
    assert!(s["nodes"]["v1"]["dropped"]["node_dead"].as_u64().unwrap() > 0);
    assert_clean(&out);
    // The launcher read the finished nodes' traces from their binary parts and v1's (left
    // unfinished) from its CSV; `shoal plot` parses every CSV: the same figures. And the
    // binary parts went with parts/.
    assert!(!out.join("parts").exists(), "parts/ removed");
    let figs = [
        "fig-trajectories.svg",
        "fig-cross-track.svg",
        "fig-speeds.svg",
    ];
    let read = |n: &&str| std::fs::read_to_string(out.join(n)).unwrap();
    let launcher: Vec<String> = figs.iter().map(read).collect();
    for n in &figs {
        std::fs::remove_file(out.join(n)).unwrap();
    }
    let o = Command::new(SHOAL).arg("plot").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(launcher == figs.iter().map(read).collect::<Vec<_>>());
    for k in kids {
        assert!(
            !Path::new(&format!("/proc/{k}")).exists()
                || std::fs::read_to_string(format!("/proc/{k}/stat"))
                    .unwrap_or_default()
                    .contains(") Z")
        );
    }
}

#[test]
fn sigint_and_sigterm_stop_every_child_promptly() {
    for (sig, code) in [(libc::SIGINT, 130), (libc::SIGTERM, 143)] {
        let d = tmp(&format!("signal{sig}"));
        let f = write(&d, "s.toml", &scenario(0.5, 600.0));
        let out = d.join("out");
        let mut child = spawn_paced(&f, &out);
        let kids = wait_for_children(child.id(), 5);
        assert_eq!(kids.len(), 5);
        std::thread::sleep(Duration::from_millis(800));
        let t0 = Instant::now();
        unsafe { libc::kill(child.id() as i32, sig) };
        let status = wait_exit(&mut child, Duration::from_secs(6)).expect("shoal run ends");
        assert!(
            t0.elapsed() < Duration::from_secs(4),
            "took {:?}",
            t0.elapsed()
        );
        assert_eq!(status.code(), Some(code));
        for k in kids {
            assert!(
                !Path::new(&format!("/proc/{k}")).exists(),
                "child {k} outlived the run"
            );
        }
        let s = summary(&out);
        assert_eq!(s["completed"], false);
        assert!(s["ticks_run"].as_u64().unwrap() > 0);
        assert_clean(&out);
    }
}

#[test]
fn an_interrupted_in_process_run_keeps_its_outputs() {
    for (sig, code) in [(libc::SIGINT, 130), (libc::SIGTERM, 143)] {
        let d = tmp(&format!("inproc-signal{sig}"));
        let f = write(&d, "s.toml", &scenario(0.5, 600.0));
        let out = d.join("out");
        let mut child = Command::new(SHOAL)
            .arg("run")
            .arg(&f)
            .args(["--in-process", "-q", "--realtime=50", "--out"])
            .arg(&out)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(800));
        unsafe { libc::kill(child.id() as i32, sig) };
        let status = wait_exit(&mut child, Duration::from_secs(6)).expect("shoal run ends");
        assert_eq!(status.code(), Some(code));
        let s = summary(&out);
        assert_eq!(s["completed"], false);
        let ticks = s["ticks_run"].as_u64().unwrap();
        assert!(ticks > 0 && ticks < 6000, "{ticks} ticks");
        // The traces hold every tick run, the header first.
        let trace = std::fs::read_to_string(out.join("trace-v0.csv")).unwrap();
        assert_eq!(trace.lines().count() as u64, ticks + 1);
        assert!(std::fs::read_to_string(out.join("packets.csv"))
            .unwrap()
            .starts_with("t_handed_s"));
    }
}

#[test]
fn a_dead_emulator_ends_every_node() {
    let d = tmp("emulator");
    let f = write(&d, "s.toml", &scenario(0.5, 600.0));
    let out = d.join("out");
    let mut child = spawn_paced(&f, &out);
    let kids = wait_for_children(child.id(), 5);
    std::thread::sleep(Duration::from_millis(800));
    let emu = kids
        .iter()
        .find(|p| cmdline(**p).contains("__emulator"))
        .copied()
        .unwrap();
    unsafe { libc::kill(emu as i32, libc::SIGKILL) };
    let status = wait_exit(&mut child, Duration::from_secs(10)).expect("shoal run ends");
    assert_eq!(status.code(), Some(4));
    let mut err = String::new();
    std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut err).unwrap();
    assert!(err.contains("emulator"), "{err}");
    // Nodes are named by name, not index (issue 24); the processes' lines may interleave.
    assert!(
        err.contains("the channel emulator is gone; ending"),
        "{err}"
    );
    assert!(err.contains("target: the channel emulator"), "{err}");
    for i in 0..4 {
        assert!(!err.contains(&format!("shoal node {i}:")), "{err}");
    }
    // summary.json lists the killed emulator among the dead (issue 24).
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let dead = summary["dead_nodes"].as_array().unwrap();
    assert_eq!(dead.len(), 1, "{dead:?}");
    assert_eq!(dead[0]["name"], "emulator");
    assert_eq!(dead[0]["how"], "killed by signal 9");
    for k in kids {
        assert!(!Path::new(&format!("/proc/{k}")).exists());
    }
    assert_clean(&out);
}

#[test]
fn bad_scenarios_exit_2_with_a_located_message_and_start_nothing() {
    let d = tmp("bad");
    let good = scenario(0.5, 60.0);
    let cases: Vec<(&str, String, Vec<&str>, &str)> = vec![
        (
            "unknown-key",
            good.replace("[channel]", "[channel]\nbitrate = 9"),
            vec![],
            "unknown field `bitrate`",
        ),
        (
            "out-of-range",
            good.replace("speed_mps = 0.5", "speed_mps = 9.0"),
            vec![],
            "vehicle[0].speed_mps: 9 is out of range",
        ),
        (
            // Finite but out of the world (issue 24): was run, with packets forever in flight.
            "outside-world",
            good.replace("position_m = [300.0, 50.0]", "position_m = [1e300, 50.0]"),
            vec![],
            "target[0].position_m: 1e300 m is outside the world: allowed [-1000000, 1000000] m for each coordinate",
        ),
        (
            "huge-number",
            good.replace("speed_mps = 0.5", "speed_mps = 1e300"),
            vec![],
            "vehicle[0].speed_mps: 1e300 is out of range",
        ),
        (
            "path-outside-world",
            good.replace("end_m = [100.0, 0.0]", "end_m = [2e6, 0.0]"),
            vec![],
            "vehicle[0].path.end_m: 2000000 m is outside the world",
        ),
        (
            "syntax",
            good.replace("tick_s = 0.1", "tick_s = = 0.1"),
            vec![],
            "TOML syntax error",
        ),
        (
            "unknown-node",
            good.replace(
                "collisions = false",
                "graph = \"edges\"\nedges = [[\"v0\", \"nobody\"]]",
            ),
            vec![],
            "unknown node \"nobody\"",
        ),
        (
            "cli-range",
            good.clone(),
            vec!["--loss", "1.5"],
            "command line --loss 1.5: channel.loss: 1.5 is out of range: allowed [0, 1]",
        ),
        (
            "cli-key",
            good.clone(),
            vec!["--set", "channel.nonsense=1"],
            "unknown field `nonsense`",
        ),
    ];
    for (name, text, args, needle) in cases {
        let f = write(&d, &format!("{name}.toml"), &text);
        let out = d.join(format!("out-{name}"));
        let o = run(&f, &out, &args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(needle), "{name}: {err}");
        if !name.starts_with("cli") {
            assert!(
                err.contains(&format!("{name}.toml:")),
                "{name}: the message names the file and line: {err}"
            );
        }
        assert!(!out.exists(), "{name}: nothing was started");
        let c = Command::new(SHOAL)
            .arg("check")
            .arg(&f)
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(c.status.code(), Some(2));
    }
}

#[test]
fn two_fleets_at_once_do_not_interfere() {
    let d = tmp("parallel");
    let f = write(&d, "s.toml", &scenario(0.5, 300.0));
    let reference = d.join("ref");
    assert!(run(&f, &reference, &["--in-process", "--loss", "0.1"])
        .status
        .success());
    let spawn = |o: &Path| {
        Command::new(SHOAL)
            .arg("run")
            .arg(&f)
            .arg("--out")
            .arg(o)
            .args(["-q", "--loss", "0.1"])
            .spawn()
            .unwrap()
    };
    let (a, b) = (d.join("a"), d.join("b"));
    let (mut x, mut y) = (spawn(&a), spawn(&b));
    assert!(x.wait().unwrap().success() && y.wait().unwrap().success());
    assert_same_outputs(&reference, &a);
    assert_same_outputs(&reference, &b);
    assert_clean(&a);
    assert_clean(&b);
}

#[test]
fn garbage_packets_are_counted_as_decode_errors() {
    let d = tmp("garbage");
    let text = scenario(0.5, 120.0) + "[[fault]]\nkind = \"garbage_packets\"\nnode = \"v0\"\nfrom_s = 10.0\nto_s = 50.0\nperiod_s = 2.0\n";
    let f = write(&d, "s.toml", &text);
    let out = d.join("out");
    let o = run(&f, &out, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&out);
    // 20 garbage packets reach 3 receivers each. The channel sees well-framed bytes and
    // delivers those that survive the half-duplex modems; the receivers cannot decode them
    // and count each as a decode error (the channel never looks inside a packet).
    let csv = std::fs::read_to_string(out.join("packets.csv")).unwrap();
    let garbage: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|c| c[2] == "v0" && c[3] != "-" && c[5] != "41")
        .collect();
    assert_eq!(garbage.len(), 60);
    let delivered = garbage.iter().filter(|r| r[7] == "delivered").count();
    assert!(delivered >= 30, "{delivered} garbage receptions delivered");
    assert!(s["totals"]["dropped"].get("decode_error").is_none());
    let decode_errors: u64 = ["v1", "v2", "target"]
        .iter()
        .map(|n| s["nodes"][n]["decode_errors"].as_u64().unwrap())
        .sum();
    assert_eq!(
        decode_errors as usize, delivered,
        "every garbage delivery fails to decode"
    );
    // Broadcasts by kind keep the garbage apart from what the vehicle meant to say.
    let kinds = &s["nodes"]["v0"]["broadcasts_by_kind"];
    assert_eq!(kinds["fault"], 20);
    assert_eq!(kinds["state"], 30, "a State broadcast every 4 s for 120 s");
    assert!(kinds.get("coordination").is_none());
    assert_eq!(s["nodes"]["v0"]["broadcasts"], 50);
    // Delivery by kind: the garbage's 60 attempts apart from State's, and together the totals.
    let by = &s["delivery_by_kind"];
    assert_eq!(by["fault"]["sent"], 20, "{by}");
    assert_eq!(by["fault"]["reception_attempts"], 60, "{by}");
    assert_eq!(
        by["fault"]["delivered"].as_u64().unwrap() as usize,
        delivered
    );
    let t = &s["totals"];
    for k in [
        "sent",
        "reception_attempts",
        "delivered",
        "in_flight_at_end",
    ] {
        let sum: u64 = ["fault", "state"]
            .iter()
            .map(|x| by[x][k].as_u64().unwrap())
            .sum();
        assert_eq!(sum, t[k].as_u64().unwrap(), "{k}: {by} vs {t}");
    }
    assert!(by.get("coordination").is_none());
}

#[test]
fn longer_windows_do_not_change_what_is_delivered_when() {
    // Without interference, the synchronisation window must not change any outcome or time:
    // compare the default lookahead with synchronising every tick.
    let d = tmp("windows");
    let f = write(&d, "s.toml", &scenario(0.5, 300.0));
    let (a, b) = (d.join("a"), d.join("b"));
    assert!(
        run(&f, &a, &["--in-process", "--loss", "0.2", "--delay", "0.5"])
            .status
            .success()
    );
    assert!(run(
        &f,
        &b,
        &[
            "--in-process",
            "--loss",
            "0.2",
            "--delay",
            "0.5",
            "--set",
            "sim.max_sync_window_ticks=1"
        ]
    )
    .status
    .success());
    let (sa, sb) = (summary(&a), summary(&b));
    assert!(
        sa["sync_windows"].as_u64().unwrap() * 4 < sb["sync_windows"].as_u64().unwrap(),
        "lookahead saves synchronisations"
    );
    assert_eq!(sb["sync_windows"], 3000);
    for f in ["packets.csv", "trace-v0.csv", "trace-target.csv"] {
        assert!(
            std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(),
            "{f} differs"
        );
    }
}

#[test]
fn a_killed_launcher_leaves_no_orphans_and_the_next_run_cleans_up() {
    let d = tmp("launcher");
    let f = write(&d, "s.toml", &scenario(0.5, 600.0));
    let mut child = spawn_paced(&f, &d.join("a"));
    let kids = wait_for_children(child.id(), 5);
    assert_eq!(kids.len(), 5);
    std::thread::sleep(Duration::from_millis(800));
    // The run's iceoryx2 files: all in its root, in the user's own folder (issue 24), none
    // directly in /dev/shm.
    let prefix = format!("iox2_shoal_{}_", child.id());
    let in_shm = || -> usize {
        std::fs::read_dir("/dev/shm")
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
            .count()
    };
    // SAFETY: geteuid has no preconditions.
    let base = PathBuf::from(format!("/dev/shm/shoal-iox2-{}", unsafe {
        libc::geteuid()
    }));
    let root_tag = format!("{}_", child.id());
    let left = || -> usize {
        let roots = std::fs::read_dir(&base)
            .map(|d| {
                d.flatten()
                    .filter(|e| e.file_name().to_string_lossy().starts_with(&root_tag))
                    .count()
            })
            .unwrap_or(0);
        roots + in_shm()
    };
    assert!(left() > 0, "the run has iceoryx2 files");
    assert_eq!(
        in_shm(),
        0,
        "the run's files are in its root, not in /dev/shm"
    );
    unsafe { libc::kill(child.id() as i32, libc::SIGKILL) };
    child.wait().unwrap();
    let t0 = Instant::now();
    while kids
        .iter()
        .any(|k| Path::new(&format!("/proc/{k}")).exists())
        && t0.elapsed() < Duration::from_secs(5)
    {
        std::thread::sleep(Duration::from_millis(20));
    }
    for k in &kids {
        let stat = std::fs::read_to_string(format!("/proc/{k}/stat")).unwrap_or_default();
        assert!(
            stat.is_empty() || stat.contains(") Z"),
            "child {k} outlived its launcher"
        );
    }
    // (A SIGKILLed launcher cannot clean up itself; any later run removes what it left. A
    // test running in parallel may already have done so, hence no check here.)
    let o = run(&f, &d.join("b"), &["--duration", "10"]);
    assert!(o.status.success());
    assert_eq!(left(), 0, "the next run removed what the killed one left");
}

#[test]
fn a_modem_preset_acts_in_a_run() {
    // The WHOI FSK frame holds 32 bytes: the 41-byte state messages are refused as too_long.
    let d = tmp("preset");
    let f = write(&d, "s.toml", &scenario(0.5, 60.0));
    let out = d.join("out");
    let o = run(
        &f,
        &out,
        &["--in-process", "--set", "channel.modem=\"whoi_fsk\""],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&out);
    let sent = s["totals"]["sent"].as_u64().unwrap();
    assert!(sent > 0);
    assert_eq!(
        s["totals"]["dropped_at_sender"]["too_long"]
            .as_u64()
            .unwrap(),
        sent
    );
    let resolved = std::fs::read_to_string(out.join("scenario.resolved.toml")).unwrap();
    assert!(
        resolved.contains("bitrate_bps = 80.0") && resolved.contains("modulation = \"fsk\""),
        "{resolved}"
    );
    // With a short-range low-power modem, far nodes lose packets to bit errors.
    let out2 = d.join("out2");
    let far =
        scenario(0.5, 120.0).replace("position_m = [300.0, 50.0]", "position_m = [3200.0, 50.0]");
    let f2 = write(&d, "far.toml", &far);
    let o = run(
        &f2,
        &out2,
        &["--in-process", "--set", "channel.modem=\"nanomodem\""],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&out2);
    assert!(
        s["nodes"]["target"]["dropped"]["bit_error"]
            .as_u64()
            .unwrap_or(0)
            > 0,
        "{}",
        s["nodes"]["target"]
    );
    assert!(
        s["nodes"]["v1"]["dropped"]["bit_error"].is_null(),
        "near nodes hear each other"
    );
}

#[test]
fn every_run_draws_its_figures_and_shoal_plot_redraws_them() {
    let d = tmp("plots");
    let f = write(&d, "s.toml", &scenario(0.5, 60.0));
    let out = d.join("out");
    assert!(run(&f, &out, &["--in-process"]).status.success());
    let figs = [
        "fig-trajectories.svg",
        "fig-cross-track.svg",
        "fig-speeds.svg",
        "fig-broadcasts.svg",
        "fig-channel.svg",
    ];
    let before: Vec<String> = figs
        .iter()
        .map(|n| std::fs::read_to_string(out.join(n)).unwrap())
        .collect();
    for (n, svg) in figs.iter().zip(&before) {
        assert!(
            svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"),
            "{n}"
        );
        assert!(
            svg.contains(">v0<") && svg.contains(">v2<"),
            "{n} names the vehicles"
        );
    }
    assert!(
        before[0].contains("(m)") && before[1].contains("time (s)"),
        "axes carry units"
    );
    for n in &figs {
        std::fs::remove_file(out.join(n)).unwrap();
    }
    let o = Command::new(SHOAL).arg("plot").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let after: Vec<String> = figs
        .iter()
        .map(|n| std::fs::read_to_string(out.join(n)).unwrap())
        .collect();
    assert_eq!(before, after);
}

#[test]
fn receptions_in_the_water_at_the_end_are_in_flight_not_drops() {
    // Broadcasts every 4 s with 3 s of extra delay: the ones handed at 8 s are still in the
    // water when the 10 s mission ends. A lossless channel: nothing is dropped.
    let d = tmp("in-flight");
    let f = write(&d, "s.toml", &scenario(0.0, 10.0));
    let out = d.join("a");
    let o = run(&f, &out, &["--delay", "3", "--in-process"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&out);
    let t = &s["totals"];
    assert!(t["in_flight_at_end"].as_u64().unwrap() > 0, "{t}");
    assert_eq!(t["dropped"], serde_json::json!({}), "{t}");
    assert_eq!(t["delivered_ratio"], 1.0, "{t}");
    // The fleet's latency: 3 s of extra delay plus airtime and sound, over every link.
    let lat = &t["latency_s"];
    let (lo, mean, hi) = (
        lat["min"].as_f64().unwrap(),
        lat["mean"].as_f64().unwrap(),
        lat["max"].as_f64().unwrap(),
    );
    assert!(3.0 < lo && lo <= mean && mean <= hi && hi < 4.0, "{lat}");
    let links = common::read_links(&out);
    assert_eq!(links.len() as u64, s["links"]["pairs"].as_u64().unwrap());
    assert!(!links.is_empty());
    for l in links {
        assert!(
            l["latency_min_s"].parse::<f64>().unwrap() >= lo - 1e-12,
            "{l:?}"
        );
    }
    for n in s["nodes"].as_object().unwrap().values() {
        assert!(n["in_flight_at_end"].as_u64().unwrap() > 0);
        assert_eq!(n["delivered_ratio"], 1.0);
    }
    // packets.csv still has every attempt, the unfinished ones with reason in_flight.
    let rows = std::fs::read_to_string(out.join("packets.csv")).unwrap();
    let in_flight = rows.lines().filter(|l| l.ends_with(",in_flight")).count() as u64;
    assert_eq!(in_flight, t["in_flight_at_end"].as_u64().unwrap());
}
