//! A hello that names a pid that is not a process of the run (issue 24, item 8). The emulator
//! watches a node's process by the pid of its hello and kills it if it stalls; a pid of 0 made
//! `pidfd_open` fail and the fallback `kill(0, SIGKILL)` killed the emulator's whole process
//! group (and a pid above `i32::MAX`, read as -1, every process of the user). Now such a hello
//! is refused: a located error, the node ended, the others go on.
//!
//! This test plays two of the three nodes itself (over the run's iceoryx2 services, as a
//! hostile or broken process could), with a pid of 0 and with a pid that is no sibling of the
//! emulator (the test's own); the third node is a real `shoal __node`. The emulator runs in a
//! process group of its own, so that a regression kills nothing but it.

mod common;

use common::{test_dir, SHOAL};
use shoal_runtime::frames::{FrameHeader, FrameKind, Hello};
use shoal_runtime::transport::{self, RunIpc, ShoalIpc};
use std::io::{BufRead, BufReader};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const SCENARIO: &str = r#"name = "hello-pid"
seed = 1
[sim]
duration_s = 3.0
tick_s = 0.1
stall_timeout_s = 1.0
[channel]
collisions = false
[[vehicle]]
name = "v0"
position_m = [0.0, 2.0]
speed_mps = 0.5
path = { type = "line", start_m = [0.0, 0.0], end_m = [100.0, 0.0] }
broadcast_period_s = 1.0
[[vehicle]]
name = "v1"
position_m = [0.0, 42.0]
speed_mps = 0.5
path = { type = "line", start_m = [0.0, 40.0], end_m = [100.0, 40.0] }
broadcast_period_s = 1.0
[[target]]
name = "target"
position_m = [300.0, 50.0]
velocity_mps = [0.05, 0.05]
broadcast_period_s = 1.0
"#;

fn wait_for(child: &mut std::process::Child, limit: Duration) -> Option<std::process::ExitStatus> {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if let Some(s) = child.try_wait().unwrap() {
            return Some(s);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

#[test]
fn a_hello_with_pid_0_or_a_foreign_pid_is_refused_and_the_run_goes_on() {
    let d = test_dir("hello-pid");
    let file = d.join("s.toml");
    std::fs::write(&file, SCENARIO).unwrap();
    // The resolved scenario the children read, from a run of its own.
    let out = d.join("run");
    let prep = Command::new(SHOAL)
        .args(["run", "-q", "--no-plots", "--in-process", "--out"])
        .arg(&out)
        .arg(&file)
        .output()
        .unwrap();
    assert!(
        prep.status.success(),
        "{}",
        String::from_utf8_lossy(&prep.stderr)
    );
    std::fs::create_dir_all(out.join("parts")).unwrap();
    let ipc = RunIpc {
        prefix: format!("iox2_shoal_{}_hellotest_", std::process::id()),
        root: d.join("iox2").display().to_string(),
    };
    let child = |args: &[&str]| {
        let mut c = Command::new(SHOAL);
        c.args(args)
            .arg("--out")
            .arg(&out)
            .args(["--prefix", &ipc.prefix, "--root", &ipc.root])
            .process_group(0)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        c
    };
    let mut emulator = child(&["__emulator"]).spawn().unwrap();
    let mut lines = BufReader::new(emulator.stdout.take().unwrap()).lines();
    assert_eq!(lines.next().unwrap().unwrap(), "READY");
    std::thread::spawn(move || lines.for_each(drop));
    let emu_pid = emulator.id().to_string();
    let mut target = child(&["__node", "--index", "2", "--emulator-pid", &emu_pid])
        .spawn()
        .unwrap();

    // Nodes v0 and v1, played here: ports as a node's, and a hello each.
    let node = ipc.create_node::<ShoalIpc>("shoal-hello-test").unwrap();
    let up = transport::wake_service(&node, transport::UPLINK_EVENT, 3).unwrap();
    let notifier = up.notifier_builder().create().unwrap();
    let mut keep = Vec::new();
    for (i, pid) in [(0usize, 0u32), (1, std::process::id())] {
        let tx = transport::frame_service(&node, &transport::tx_name(i)).unwrap();
        let publisher = transport::frame_publisher(&tx).unwrap();
        let rx = transport::frame_service(&node, &transport::rx_name(i)).unwrap();
        let subscriber = transport::frame_subscriber(&rx).unwrap();
        use iceoryx2::port::update_connections::UpdateConnections;
        publisher.update_connections().unwrap();
        let header = FrameHeader {
            kind: FrameKind::Hello,
            node: i as u32,
            window_start: 0,
            window_len: 0,
        };
        let mut buf = Vec::new();
        let sent = transport::send_encoded(&publisher, header, &Hello { pid }, &mut buf).unwrap();
        assert_eq!(sent, 1, "the emulator's subscriber of node {i}");
        transport::notify_node_id(&notifier, i).unwrap();
        keep.push((tx, publisher, rx, subscriber));
    }

    let status = wait_for(&mut emulator, Duration::from_secs(30));
    let target_status = wait_for(&mut target, Duration::from_secs(10));
    let read = |c: &mut std::process::Child| {
        let mut s = String::new();
        use std::io::Read;
        c.stderr.take().unwrap().read_to_string(&mut s).unwrap();
        s
    };
    let err = read(&mut emulator);
    let status = status.expect("the emulator ended");
    assert_eq!(status.signal(), None, "the emulator was killed: {err}");
    assert_eq!(status.code(), Some(0), "{err}");
    assert!(
        err.contains("node v0's hello gives pid 0, which is no process id (allowed 1 to 2147483647): refused"),
        "{err}"
    );
    assert!(
        err.contains(&format!(
            "node v1's hello gives pid {}, which is not a process of this run",
            std::process::id()
        )) && err
            .matches("refused, the node is ended; the others go on")
            .count()
            == 2,
        "{err}"
    );
    // The real node ran to the end, and the channel's part lists both as refused.
    assert_eq!(
        target_status.and_then(|s| s.code()),
        Some(0),
        "{}",
        read(&mut target)
    );
    let channel: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("parts").join("channel.json")).unwrap(),
    )
    .unwrap();
    let dead = channel["dead_nodes"].as_array().unwrap();
    let refused: Vec<_> = dead
        .iter()
        .filter(|d| d["how"] == "refused")
        .map(|d| d["name"].as_str().unwrap())
        .collect();
    assert_eq!(refused, ["v0", "v1"], "{dead:?}");
    drop(keep);
}
