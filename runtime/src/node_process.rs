//! The iceoryx2 shell of a node process: it only moves frames between the emulator and a
//! [`NodeRunner`], and writes the node's trace and summary part.

use crate::exit;
use crate::frames::{Downlink, FrameHeader, FrameKind};
use crate::node_runner::NodeRunner;
use crate::transport::{self, RunIpc, Wake};
use iceoryx2::port::update_connections::UpdateConnections;
use shoal_base::codec;
use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

/// How long a node blocks before it checks that the emulator is still alive.
const LIVENESS_CHECK: Duration = Duration::from_millis(200);

pub struct NodeShell {
    pub ipc: RunIpc,
    pub nodes: usize,
    pub trace_path: PathBuf,
    pub part_path: PathBuf,
    /// Publish odometry for the live view.
    pub view: bool,
    pub tick_s: f64,
}

pub fn run_node_process(mut runner: NodeRunner, shell: NodeShell) -> i32 {
    match serve(&mut runner, &shell) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("shoal node {}: {e}", runner.index);
            exit::FAILURE
        }
    }
}

fn serve(runner: &mut NodeRunner, shell: &NodeShell) -> Result<i32, String> {
    let i = runner.index;
    let node = shell.ipc.create_node(&transport::node_name(i))?;
    let tx = transport::frame_service(&node, &transport::tx_name(i))?;
    let publisher = transport::frame_publisher(&tx)?;
    let rx = transport::frame_service(&node, &transport::rx_name(i))?;
    let subscriber = transport::frame_subscriber(&rx)?;
    let rx_ev = transport::wake_service(&node, &transport::rx_event_name(i), 1)?;
    let listener = rx_ev
        .listener_builder()
        .create()
        .map_err(|e| format!("listener: {e:?}"))?;
    let up = transport::wake_service(&node, transport::UPLINK_EVENT, shell.nodes)?;
    let notifier = up
        .notifier_builder()
        .create()
        .map_err(|e| format!("notifier: {e:?}"))?;
    publisher
        .update_connections()
        .map_err(|e| format!("update_connections: {e:?}"))?;
    let odometry = if shell.view {
        Some(transport::odometry_publisher(&node, i)?)
    } else {
        None
    };

    let mut trace = std::io::BufWriter::new(
        std::fs::File::create(&shell.trace_path)
            .map_err(|e| format!("{}: {e}", shell.trace_path.display()))?,
    );
    let finish = |runner: &mut NodeRunner,
                  trace: &mut std::io::BufWriter<std::fs::File>|
     -> Result<(), String> {
        trace
            .write_all(runner.take_trace().as_bytes())
            .map_err(|e| format!("trace: {e}"))?;
        trace.flush().map_err(|e| format!("trace: {e}"))?;
        let json = serde_json::to_string_pretty(&runner.summary()).expect("summary serialises");
        std::fs::write(&shell.part_path, json)
            .map_err(|e| format!("{}: {e}", shell.part_path.display()))
    };

    // Hello: our ports exist; the emulator starts tick 0 once every node has said so.
    let hello = FrameHeader {
        kind: FrameKind::Hello,
        node: i as u32,
        window_start: 0,
        window_len: 0,
    };
    if transport::send_frame(&publisher, hello, &[])? == 0 {
        return Err("the emulator's subscriber is missing".into());
    }
    notifier.notify().map_err(|e| format!("notify: {e:?}"))?;

    loop {
        while let Some((h, body)) = transport::receive_frame(&subscriber)? {
            match h.kind {
                FrameKind::Grant => {
                    let down: Downlink =
                        codec::decode(&body).map_err(|e| format!("bad grant: {e}"))?;
                    let report = runner.run_window(&down);
                    let header = FrameHeader {
                        kind: FrameKind::Report,
                        node: i as u32,
                        window_start: down.window_start,
                        window_len: down.window_len,
                    };
                    transport::send_frame(&publisher, header, &codec::encode(&report))?;
                    notifier.notify().map_err(|e| format!("notify: {e:?}"))?;
                    if let Some(p) = &odometry {
                        let t = (down.window_start + down.window_len as u64) as f64 * shell.tick_s;
                        if let Ok(sample) = p.loan_uninit() {
                            let _ = sample.write_payload(runner.odometry(t)).send();
                        }
                    }
                    trace
                        .write_all(runner.take_trace().as_bytes())
                        .map_err(|e| format!("trace: {e}"))?;
                }
                FrameKind::Stop => {
                    finish(runner, &mut trace)?;
                    return Ok(exit::OK);
                }
                _ => {}
            }
        }
        match transport::wait_on(&node, &listener, LIVENESS_CHECK)? {
            Wake::Terminate => {
                finish(runner, &mut trace)?;
                return Ok(exit::SIGTERM);
            }
            Wake::Interrupt => {
                finish(runner, &mut trace)?;
                return Ok(exit::SIGINT);
            }
            Wake::Ready => continue,
            Wake::Timeout => {}
        }
        if subscriber.has_samples().unwrap_or(true) {
            continue;
        }
        if !shell
            .ipc
            .alive_node_names()
            .iter()
            .any(|n| n == transport::EMULATOR_NODE_NAME)
        {
            eprintln!("shoal node {i}: the channel emulator is gone; ending");
            finish(runner, &mut trace)?;
            return Ok(exit::EMULATOR_DIED);
        }
    }
}
