//! External nodes (issue 16, docs/protocol.md): Python and Rust processes in a Shoal fleet.
//! Python comes from $SHOAL_PYTHON or the repository's .venv (made by scripts/python-venv,
//! as .ci/run does, if it is missing). Every run has its own iceoryx2 prefix and root.

mod common;

use common::{TestDir, SHOAL};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const REPO: &str = env!("CARGO_MANIFEST_DIR");

/// A python with iceoryx2==0.10.0.
fn python() -> &'static str {
    static PY: OnceLock<String> = OnceLock::new();
    PY.get_or_init(|| {
        if let Ok(p) = std::env::var("SHOAL_PYTHON") {
            return p;
        }
        let o = Command::new(Path::new(REPO).join("scripts/python-venv"))
            .output()
            .expect("scripts/python-venv runs");
        assert!(
            o.status.success(),
            "scripts/python-venv failed: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        String::from_utf8(o.stdout).unwrap().trim().to_string()
    })
}

/// The Rust example controller, built by cargo for this test run.
fn rust_controller() -> PathBuf {
    static BUILT: OnceLock<PathBuf> = OnceLock::new();
    BUILT
        .get_or_init(|| {
            let o = Command::new(env!("CARGO"))
                .args([
                    "build",
                    "--release",
                    "-q",
                    "-p",
                    "shoal-external",
                    "--example",
                    "line_controller",
                ])
                .current_dir(REPO)
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            Path::new(REPO).join("target/release/examples/line_controller")
        })
        .clone()
}

/// The shipped mixed-fleet example with this machine's python and absolute paths.
fn mixed_fleet(duration_s: f64) -> String {
    std::fs::read_to_string(Path::new(REPO).join("examples/external/mixed-fleet.toml"))
        .unwrap()
        .replace("\"python3\"", &format!("{:?}", python()))
        .replace(
            "\"examples/external/",
            &format!("\"{REPO}/examples/external/"),
        )
        .replace(
            "duration_s = 300.0",
            &format!("duration_s = {duration_s:?}"),
        )
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run(file: &Path, out: &Path) -> Output {
    Command::new(SHOAL)
        .arg("run")
        .arg(file)
        .arg("--out")
        .arg(out)
        .arg("-q")
        .output()
        .unwrap()
}

fn summary(out: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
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

/// The parent of a process (0 if unknown).
fn parent(pid: u32) -> u32 {
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .unwrap_or_default()
        .rsplit(") ")
        .next()
        .and_then(|r| r.split_whitespace().nth(1))
        .and_then(|p| p.parse().ok())
        .unwrap_or(0)
}

/// Nothing of the run is left in /dev/shm or its root directory.
fn assert_clean(out: &Path) {
    let p: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("processes.json")).unwrap())
            .unwrap();
    let prefix = p["iceoryx2_prefix"].as_str().unwrap();
    let left: Vec<String> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with(prefix))
        .collect();
    assert!(left.is_empty(), "left in /dev/shm: {left:?}");
}

/// A one-vehicle-and-one-external scenario of `duration_s` with the external table `ext`.
fn small(duration_s: f64, ext: &str) -> String {
    format!(
        r#"name = "ext"
seed = 1
[sim]
duration_s = {duration_s:?}
tick_s = 0.1
[[vehicle]]
name = "v1"
position_m = [0.0, 0.0]
path = {{ type = "line", start_m = [0.0, 0.0], end_m = [100.0, 0.0] }}
[[vehicle]]
name = "x"
position_m = [0.0, 10.0]
path = {{ type = "line", start_m = [0.0, 10.0], end_m = [100.0, 10.0] }}
external = {ext}
"#
    )
}

/// A Python controller script (in `dir`) whose `step` body is `body` (it may use `t`, `sn`).
fn python_node(dir: &Path, name: &str, serve: &str, body: &str) -> PathBuf {
    let serve: String = serve.lines().map(|l| format!("    {l}\n")).collect();
    write(
        dir,
        name,
        &format!(
            "import sys, math\nsys.path.insert(0, {:?})\nimport shoal_node as sn\n\
             class N:\n    kind = sn.CONTROLLER\n    def step(self, t):\n{body}\n\
             try:\n{serve}except Exception as e:\n    sys.exit(f'node: {{e}}')\n",
            format!("{REPO}/python")
        ),
    )
}

fn external_python(script: &Path) -> String {
    format!(
        "{{ kind = \"controller\", command = [{:?}, {:?}], timeout_s = 20.0 }}",
        python(),
        script.display().to_string()
    )
}

#[test]
fn the_mixed_fleet_reaches_formation_and_its_python_vehicle_is_counted_like_the_others() {
    let d = TestDir::new("ext-mixed");
    let f = write(&d, "mixed.toml", &mixed_fleet(300.0));
    let out = d.join("out");
    let o = run(&f, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&out);
    let c = &s["coordination"];
    let t = c["time_to_formation_s"]
        .as_f64()
        .expect("formation reached");
    assert!(t < 200.0, "formation at {t} s");
    assert!(c["zeta_bound_final_window"].as_f64().unwrap() < 0.5);
    // Broadcasts: every node's count in summary.json equals its rows in packets.csv (one
    // reception attempt per other node), and the Python vehicle's too.
    let csv = std::fs::read_to_string(out.join("packets.csv")).unwrap();
    let mut lossy = 0;
    for n in ["v1", "v2", "v3", "target"] {
        let sent = s["nodes"][n]["broadcasts"].as_u64().unwrap();
        let rows = csv
            .lines()
            .skip(1)
            .filter(|l| l.split(',').nth(2) == Some(n))
            .count() as u64;
        assert!(sent > 0, "{n} sent nothing");
        assert_eq!(
            rows,
            3 * sent,
            "{n}: every broadcast is tried at 3 receivers"
        );
        lossy += csv
            .lines()
            .filter(|l| l.split(',').nth(2) == Some(n) && l.ends_with(",loss"))
            .count();
    }
    assert!(lossy > 0, "the channel loses packets");
    let v2 = &s["nodes"]["v2"];
    assert_eq!(v2["broadcasts_by_kind"]["coordination"], v2["broadcasts"]);
    // Charged as Shoal's own coordination messages: 25 bytes each.
    assert!(csv
        .lines()
        .filter(|l| l.split(',').nth(2) == Some("v2"))
        .all(|l| l.split(',').nth(5) == Some("25")));
    let received = |src: &str, dst: &str| -> u64 {
        common::link(&out, src, dst)["news_received"]
            .parse()
            .unwrap()
    };
    for n in ["v1", "v3"] {
        assert!(received("v2", n) > 0);
    }
    assert!(received("v1", "v2") > 0);
    assert_eq!(s["nodes"]["v2"]["ticks"], 3000);
    assert_clean(&out);
}

#[test]
fn a_deterministic_external_node_gives_byte_identical_outputs() {
    let d = TestDir::new("ext-det");
    let f = write(&d, "mixed.toml", &mixed_fleet(60.0));
    let (a, b) = (d.join("a"), d.join("b"));
    for out in [&a, &b] {
        let o = run(&f, out);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let mut files: Vec<String> = std::fs::read_dir(&a)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n != "processes.json")
        .collect();
    files.sort();
    assert!(files.contains(&"trace-v2.csv".to_string()));
    for n in files {
        assert!(
            std::fs::read(a.join(&n)).unwrap() == std::fs::read(b.join(&n)).unwrap(),
            "{n} differs"
        );
    }
}

#[test]
fn the_rust_controller_and_its_python_twin_drive_the_same_body_with_promises() {
    let d = TestDir::new("ext-rust");
    let rust = format!(
        "{{ kind = \"controller\", command = [{:?}, \"10\"] }}",
        rust_controller().display().to_string()
    );
    let f = write(&d, "rust.toml", &small(60.0, &rust));
    let out = d.join("out");
    let o = run(&f, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = summary(&out);
    assert_eq!(s["nodes"]["x"]["broadcasts"], 60);
    let x = s["nodes"]["x"]["mission"]["final_position_m"][1]
        .as_f64()
        .unwrap();
    assert!((x - 10.0).abs() < 0.5, "on its line: y = {x}");
    // Its promises (quiet until its next broadcast) let Shoal grant windows of many ticks.
    let windows = s["sync_windows"].as_u64().unwrap();
    assert!(
        windows > 0 && windows < 300,
        "{windows} windows for 600 ticks"
    );
}

#[test]
fn killing_the_python_vehicle_ends_the_run_with_exit_3_and_the_others_finish() {
    let d = TestDir::new("ext-kill");
    let f = write(&d, "mixed.toml", &mixed_fleet(300.0));
    let out = d.join("out");
    let mut child = Command::new(SHOAL)
        .arg("run")
        .arg(&f)
        .arg("--out")
        .arg(&out)
        .arg("-q")
        .arg("--realtime=50")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Find the Python vehicle: a grandchild running line_vehicle.py.
    let t0 = Instant::now();
    let victim = loop {
        let found = std::fs::read_dir("/proc").unwrap().flatten().find_map(|e| {
            let pid: u32 = e.file_name().to_str()?.parse().ok()?;
            let cmd = std::fs::read_to_string(format!("/proc/{pid}/cmdline")).ok()?;
            // Ours: a line_vehicle.py whose parent is a node process of this run.
            (cmd.contains("line_vehicle.py") && parent(parent(pid)) == child.id()).then_some(pid)
        });
        if let Some(p) = found {
            break p;
        }
        assert!(t0.elapsed() < Duration::from_secs(20), "no Python vehicle");
        std::thread::sleep(Duration::from_millis(20));
    };
    std::thread::sleep(Duration::from_millis(1500));
    unsafe { libc::kill(victim as i32, libc::SIGKILL) };
    let status = wait_exit(&mut child, Duration::from_secs(60)).expect("the run ends");
    let mut err = String::new();
    use std::io::Read;
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert_eq!(status.code(), Some(3), "{err}");
    assert!(
        err.contains("shoal node v2: external node: its process ended"),
        "{err}"
    );
    let s = summary(&out);
    assert_eq!(s["nodes"]["v2"]["process"], "died");
    for n in ["v1", "v3", "target"] {
        assert_eq!(s["nodes"][n]["process"], "finished", "{n}");
        assert_eq!(s["nodes"][n]["ticks"], 3000, "{n} ran the whole mission");
    }
    assert_clean(&out);
}

/// Run a small scenario with a misbehaving Python node: the run ends (no hang) with exit 3,
/// and stderr says why.
/// Wait (at most 60 s: a hang fails the test) for a run started with its stderr piped; its
/// status and stderr.
fn finish_run(child: &mut std::process::Child) -> (std::process::ExitStatus, String) {
    use std::io::Read;
    let status = wait_exit(child, Duration::from_secs(60)).expect("no hang");
    let mut err = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    (status, err)
}

fn misbehaving(tag: &str, serve: &str, body: &str) -> String {
    misbehaving_as(tag, serve, body, "controller")
}

/// [`misbehaving`], for a node of `kind` ("controller" or "full"; a full node's script sets
/// `N.kind = sn.FULL` in `serve`).
fn misbehaving_as(tag: &str, serve: &str, body: &str, kind: &str) -> String {
    let d = TestDir::new(tag);
    let script = python_node(&d, "node.py", serve, body);
    let ext = external_python(&script).replace("\"controller\"", &format!("{kind:?}"));
    let f = write(&d, "s.toml", &small(5.0, &ext));
    let out = d.join("out");
    let mut child = Command::new(SHOAL)
        .arg("run")
        .arg(&f)
        .arg("--out")
        .arg(&out)
        .arg("-q")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (status, err) = finish_run(&mut child);
    assert_eq!(status.code(), Some(3), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let s = summary(&out);
    assert_eq!(s["nodes"]["v1"]["process"], "finished");
    assert_clean(&out);
    err
}

const STEADY: &str = "        return sn.Reply(t.tick, heading_speed=(0.0, 0.5))";

#[test]
fn a_protocol_version_mismatch_is_a_clear_error_on_both_sides() {
    let err = misbehaving("ext-version", "sn.serve(N(), version=2)", STEADY);
    assert!(
        err.contains(
            "shoal node x: external node: protocol version mismatch: the external node speaks version 2, this side speaks version 1"
        ),
        "{err}"
    );
    assert!(
        err.contains("node: Shoal: protocol version mismatch"),
        "the node is told too: {err}"
    );
}

#[test]
fn malformed_frames_are_clear_errors_never_a_panic_or_a_hang() {
    // A frame too short for its header (sent raw on the node's link).
    let raw = "import shoal_node.link as L\n\
               old = L.Link.send\n\
               L.Link.send = lambda self, f: old(self, f if f[6] != 4 else b'junk')\n\
               sn.serve(N())";
    let err = misbehaving("ext-short", raw, STEADY);
    assert!(
        err.contains(
            "malformed frame for tick 0: frame of 4 bytes: shorter than its 16-byte header"
        ),
        "{err}"
    );
    // A reply whose message kind does not exist.
    let err = misbehaving(
        "ext-kind",
        "sn.serve(N())",
        "        return sn.Reply(t.tick, heading_speed=(0.0, 0.5), messages=[sn.Message(9, (t.t_s, 1.0))])",
    );
    assert!(
        err.contains("malformed reply to tick 0: unknown message kind 9 (allowed 1 to 5)"),
        "{err}"
    );
    // A broken promise.
    let err = misbehaving(
        "ext-promise",
        "sn.serve(N())",
        "        return sn.Reply(t.tick, heading_speed=(0.0, 0.5), quiet_until=1000, quiet_despite_receptions=True, \
         messages=[sn.Message.state(t.t_s, 0, 0, 0, 0)] if t.tick == 3 else [])",
    );
    assert!(
        err.contains("it sends at tick 3 after promising quiet until tick 1000"),
        "{err}"
    );
    // A promise taken back by a later reply: the emulator had relied on it for its window.
    let err = misbehaving(
        "ext-lowered",
        "sn.serve(N())",
        "        late = t.tick >= 20\n        return sn.Reply(t.tick, heading_speed=(0.0, 0.5), quiet_until=0 if late else 1000, quiet_despite_receptions=True, \
         messages=[sn.Message.state(t.t_s, 0, 0, 0, 0)] if t.tick == 21 else [])",
    );
    assert!(
        err.contains("it sends at tick 21, but a reply before promised quiet until tick 1000"),
        "{err}"
    );
    // A command that is not finite.
    let err = misbehaving(
        "ext-nan",
        "sn.serve(N())",
        "        return sn.Reply(t.tick, heading_speed=(math.nan, 0.5))",
    );
    assert!(
        err.contains("malformed reply to tick 0: reply of tick 0: its command is not finite"),
        "{err}"
    );
}

/// Issue 24, item 3: a node process that fails keeps its whole trace up to the failing tick
/// (a `process::exit` deep in the step lost the buffered 8 KiB: 35 of 50 rows, or the header).
#[test]
fn a_node_that_fails_keeps_every_row_it_recorded() {
    let d = TestDir::new("ext-keeps");
    let script = python_node(
        &d,
        "node.py",
        "sn.serve(N())",
        "        return sn.Reply(t.tick, heading_speed=(math.nan if t.tick == 50 else 0.0, 0.5))",
    );
    let f = write(&d, "s.toml", &small(20.0, &external_python(&script)));
    let out = d.join("out");
    let o = run(&f, &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.contains("reply of tick 50: its command is not finite"),
        "{err}"
    );
    let trace = std::fs::read_to_string(out.join("trace-x.csv")).unwrap();
    let rows: Vec<&str> = trace.lines().collect();
    assert!(rows[0].starts_with("t"), "the header: {}", rows[0]);
    assert_eq!(rows.len(), 1 + 50, "ticks 0 to 49, every one");
    let last: f64 = rows[50].split(',').next().unwrap().parse().unwrap();
    assert!(
        (last - 4.9).abs() < 1e-9,
        "the last row is tick 49's: {}",
        rows[50]
    );
    // The node that failed before its first tick keeps its header.
    let d2 = TestDir::new("ext-keeps-header");
    let script = python_node(&d2, "node.py", "sn.serve(N(), version=2)", STEADY);
    let f = write(&d2, "s.toml", &small(5.0, &external_python(&script)));
    let o = run(&f, &d2.join("out"));
    assert_eq!(o.status.code(), Some(3));
    let trace = std::fs::read_to_string(d2.join("out/trace-x.csv")).unwrap();
    assert_eq!(trace.lines().count(), 1, "{trace}");
    assert!(trace.starts_with("t"), "{trace}");
}

#[test]
fn frames_naming_another_node_or_absurd_values_end_the_node_with_the_reason() {
    // Node x is index 1; its replies claim index 0 (v1's) in their header.
    let err = misbehaving(
        "ext-index",
        "import shoal_node.link as L, shoal_node.protocol as P\n\
         old = L.Link.send\n\
         L.Link.send = lambda self, f: old(self, f[:8] + (0).to_bytes(4, 'little') + f[12:] if f[6] == P.REPLY else f)\n\
         sn.serve(N())",
        STEADY,
    );
    assert!(
        err.contains(
            "its reply to tick 0 names node index 0 in its header (another node's), not its own 1"
        ),
        "{err}"
    );
    // A finite but absurd reference.
    let err = misbehaving(
        "ext-huge-ref",
        "sn.serve(N())",
        "        return sn.Reply(t.tick, heading_speed=(0.0, 1e300))",
    );
    assert!(
        err.contains("implausible reply of tick 0: its speed reference = 1e300 m/s is not plausible (allowed [-100, 100] m/s)"),
        "{err}"
    );
    // A full node: a velocity of 1e300 m/s, a position out of the world, a jump of 500 km.
    let full = "N.kind = sn.FULL\nsn.serve(N())";
    let err = misbehaving_as(
        "ext-huge-v",
        full,
        "        return sn.Reply(t.tick, truth=(0.0, 10.0, 1e300, 0.0, 0.0))",
        "full",
    );
    assert!(
        err.contains("its true speed |velocity| = 1e300 m/s is not plausible"),
        "{err}"
    );
    let err = misbehaving_as(
        "ext-far",
        full,
        "        return sn.Reply(t.tick, truth=(1e9, 10.0, 0.5, 0.0, 0.0))",
        "full",
    );
    assert!(
        err.contains(
            "its true position x = 1000000000 m is not plausible (allowed [-1000000, 1000000] m)"
        ),
        "{err}"
    );
    let err = misbehaving_as(
        "ext-jump",
        full,
        "        return sn.Reply(t.tick, truth=(5e5 if t.tick == 3 else 0.05 * (t.tick + 1), 10.0, 0.5, 0.0, 0.0))",
        "full",
    );
    assert!(
        err.contains("implausible reply of tick 3: its true position jumps 49999")
            && err.contains(
                "m in one tick, more than its speed allows (0.5 m/s x 0.1 s + 1 m = 1.05 m)"
            ),
        "{err}"
    );
    // A message with an absurd position, which other nodes would have believed.
    let err = misbehaving(
        "ext-msg",
        "sn.serve(N())",
        "        return sn.Reply(t.tick, heading_speed=(0.0, 0.5), messages=[sn.Message.state(t.t_s, 1e300, 0, 0, 0)])",
    );
    assert!(
        err.contains("a state message's position x = 1e300 m is not plausible"),
        "{err}"
    );
}

#[test]
fn an_attach_that_never_comes_times_out_with_a_message() {
    let d = TestDir::new("ext-attach");
    let f = write(
        &d,
        "s.toml",
        &small(
            5.0,
            "{ kind = \"controller\", attach = true, timeout_s = 1.0 }",
        ),
    );
    let out = d.join("out");
    let t0 = Instant::now();
    let o = run(&f, &out);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(t0.elapsed() < Duration::from_secs(20));
    assert!(
        err.contains("shoal: node x waits 1 s for an external controller node; start it with SHOAL_IOX2_PREFIX="),
        "{err}"
    );
    assert!(
        err.contains("its hello did not come within 1 s (external.timeout_s)"),
        "{err}"
    );
    assert_eq!(summary(&out)["nodes"]["v1"]["process"], "finished");
}

#[test]
fn a_process_started_by_hand_attaches_with_what_shoal_prints() {
    // Built before the run starts: its timeout must not run while cargo builds.
    let controller = rust_controller();
    let d = TestDir::new("ext-attach-ok");
    let f = write(
        &d,
        "s.toml",
        &small(
            20.0,
            "{ kind = \"controller\", attach = true, timeout_s = 30.0 }",
        ),
    );
    let out = d.join("out");
    let mut run = Command::new(SHOAL)
        .arg("run")
        .arg(&f)
        .arg("--out")
        .arg(&out)
        .arg("-q")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let env_file = out.join("attach-x.env");
    let t0 = Instant::now();
    while !env_file.exists() {
        assert!(t0.elapsed() < Duration::from_secs(20), "no attach-x.env");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(50));
    let env: Vec<(String, String)> = std::fs::read_to_string(&env_file)
        .unwrap()
        .lines()
        .filter_map(|l| l.split_once('='))
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    assert_eq!(env.len(), 4);
    let node = Command::new(controller)
        .arg("10")
        .envs(env)
        .status()
        .unwrap();
    assert!(node.success());
    let status = wait_exit(&mut run, Duration::from_secs(30)).expect("the run ends");
    assert_eq!(status.code(), Some(0));
    assert_eq!(summary(&out)["nodes"]["x"]["broadcasts"], 20);
}

#[test]
fn bad_external_tables_exit_2_with_a_located_message() {
    let d = TestDir::new("ext-bad");
    for (ext, want) in [
        (
            "{ kind = \"controller\" }",
            "vehicle[1].external.command: give either a command to start or attach = true",
        ),
        (
            "{ kind = \"controller\", attach = true, timeout_s = 0.0 }",
            "vehicle[1].external.timeout_s",
        ),
        (
            "{ kind = \"brain\", attach = true }",
            "unknown variant `brain`",
        ),
    ] {
        let f = write(&d, "bad.toml", &small(5.0, ext));
        let o = run(&f, &d.join("out"));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{ext}: {err}");
        assert!(err.contains(want), "{ext}: {err}");
        assert!(err.contains("bad.toml:"), "located: {err}");
    }
    let target = small(5.0, "{ kind = \"full\", attach = true }")
        .replace("[[vehicle]]\nname = \"x\"", "[[target]]\nname = \"x\"");
    let target = target.replace(
        "path = { type = \"line\", start_m = [0.0, 10.0], end_m = [100.0, 10.0] }\n",
        "",
    );
    let f = write(
        &d,
        "target.toml",
        &target.replace("kind = \"full\"", "kind = \"controller\""),
    );
    let o = run(&f, &d.join("out2"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("target[0].external.kind"), "{err}");
    let f = write(&d, "ok.toml", &target);
    let o = Command::new(SHOAL)
        .args(["run", "--in-process", "-q", "--out"])
        .arg(d.join("out3"))
        .arg(&f)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("external nodes need the multi-process run")
    );
}

#[test]
fn a_node_that_stops_answering_times_out_instead_of_hanging_the_run() {
    let d = TestDir::new("ext-stuck");
    let script = python_node(
        &d,
        "node.py",
        "sn.serve(N())",
        "        import time\n        time.sleep(3600 if t.tick == 2 else 0)\n        return sn.Reply(t.tick, heading_speed=(0.0, 0.5))",
    );
    let ext = external_python(&script).replace("timeout_s = 20.0", "timeout_s = 1.0");
    let f = write(&d, "s.toml", &small(5.0, &ext));
    let t0 = Instant::now();
    let o = run(&f, &d.join("out"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(t0.elapsed() < Duration::from_secs(30));
    assert!(
        err.contains("its reply to tick 2 did not come within 1 s (external.timeout_s)"),
        "{err}"
    );
}

/// Issue 24, item 6: a run with an external node, suspended (Ctrl-Z, the whole job) for
/// longer than `external.timeout_s`, finishes on resume. It failed on the Python client,
/// whose wait raised on the SIGCONT ("node: InterruptSignal"). (The node process's reply
/// timeout now also counts only the time in which it ran, but this test does not tell that
/// from the old wall-time deadline: the reply is there as soon as both resume.)
#[test]
fn a_suspended_run_does_not_take_its_external_node_for_late() {
    use std::os::unix::process::CommandExt;
    let d = TestDir::new("ext-suspended");
    let script = python_node(&d, "node.py", "sn.serve(N())", STEADY);
    let ext = external_python(&script).replace("timeout_s = 20.0", "timeout_s = 1.0");
    let f = write(&d, "s.toml", &small(10.0, &ext));
    let mut child = Command::new(SHOAL)
        .arg("run")
        .arg(&f)
        .args(["-q", "--realtime=2", "--out"])
        .arg(d.join("out"))
        .process_group(0)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(2500));
    let group = child.id() as i32;
    // SAFETY: signalling the process group of our own child.
    unsafe { libc::killpg(group, libc::SIGSTOP) };
    std::thread::sleep(Duration::from_secs(3));
    // SAFETY: as above.
    unsafe { libc::killpg(group, libc::SIGCONT) };
    let (status, err) = finish_run(&mut child);
    assert!(status.success(), "{status}: {err}");
    let s = summary(&d.join("out"));
    assert_eq!(s["completed"], true, "{err}");
}

#[test]
fn a_medusa_controller_may_command_thrust_and_torque_and_a_unicycle_may_not() {
    let d = TestDir::new("ext-thrust");
    let script = python_node(
        &d,
        "node.py",
        "sn.serve(N())",
        "        return sn.Reply(t.tick, thrust_torque=(10.0, 99.0))",
    );
    let f = write(&d, "s.toml", &small(20.0, &external_python(&script)));
    let out = d.join("out");
    let o = run(&f, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let trace = std::fs::read_to_string(out.join("trace-x.csv")).unwrap();
    let header: Vec<&str> = trace.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let last: Vec<&str> = trace.lines().last().unwrap().split(',').collect();
    assert_eq!(last[col("tau_u_n")].parse::<f64>().unwrap(), 10.0);
    // The yaw moment is clamped to MEDUSA's thruster limit (5 N·m by default).
    assert_eq!(last[col("tau_r_nm")].parse::<f64>().unwrap(), 5.0);
    assert!(
        last[col("surge_mps")].parse::<f64>().unwrap() > 0.1,
        "it moved"
    );
    let uni = small(5.0, &external_python(&script)).replace(
        "name = \"x\"\n",
        "name = \"x\"\nmodel = { type = \"unicycle\" }\n",
    );
    let f = write(&d, "u.toml", &uni);
    let o = run(&f, &d.join("out2"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.contains(
            "it commands thrust and torque (code 4), which only model.type = \"medusa\" takes"
        ),
        "{err}"
    );
}

/// A padded external node (`min_payload_bytes = 64`) that promises 64-byte packets keeps its
/// promise: each message is charged for its padded size, so the node runs to the end and
/// every packet it sends is 64 bytes on the air.
#[test]
fn a_padded_external_node_may_promise_its_padded_size() {
    let d = TestDir::new("ext-padded");
    let script = python_node(
        &d,
        "node.py",
        "sn.serve(N())",
        "        msgs = [sn.Message.coordination(t.t_s, 0.0, 0.0)] if t.tick % 10 == 0 else []\n\
         \x20       return sn.Reply(t.tick, heading_speed=(0.0, 0.5), min_packet_bytes=64, messages=msgs)",
    );
    let scenario = small(5.0, &external_python(&script))
        .replace("name = \"x\"\n", "name = \"x\"\nmin_payload_bytes = 64\n");
    let f = write(&d, "s.toml", &scenario);
    let out = d.join("out");
    let o = run(&f, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(summary(&out)["nodes"]["x"]["process"], "finished");
    let packets = std::fs::read_to_string(out.join("packets.csv")).unwrap();
    let header: Vec<&str> = packets.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let sizes: Vec<&str> = packets
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|r| r[col("src")] == "x")
        .map(|r| r[col("bytes")])
        .collect();
    assert!(sizes.len() >= 5, "{} packets from x", sizes.len());
    assert!(sizes.iter().all(|b| *b == "64"), "{sizes:?}");
}

#[test]
fn shoal_check_lists_the_commands_a_run_will_execute_and_q_silences_their_stdout() {
    let d = TestDir::new("ext-check-quiet");
    let ext = "{ kind = \"controller\", command = [\"sh\", \"-c\", \"echo LEAKED-STDOUT; exit 1\"], timeout_s = 10.0 }";
    let f = write(&d, "s.toml", &small(1.0, ext));
    let o = Command::new(SHOAL).arg("check").arg(&f).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}");
    assert!(
        text.contains("external commands `shoal run` will execute, as you, from the current folder:\n  node x: \"sh\" \"-c\" \"echo LEAKED-STDOUT; exit 1\"\n"),
        "{text}"
    );
    let attach = write(
        &d,
        "a.toml",
        &small(
            1.0,
            "{ kind = \"controller\", attach = true, timeout_s = 5.0 }",
        ),
    );
    let o = Command::new(SHOAL)
        .arg("check")
        .arg(&attach)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("  node x: none, it waits 5 s for a process started by hand (attach)"),
        "{text}"
    );
    // -q: nothing on stdout, the external process's included (its node fails: exit 3).
    let o = Command::new(SHOAL)
        .arg("run")
        .arg(&f)
        .arg("--out")
        .arg(d.join("out"))
        .args(["-q", "--no-plots"])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(String::from_utf8_lossy(&o.stdout), "", "stdout with -q");
}
