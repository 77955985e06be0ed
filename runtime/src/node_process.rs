//! The iceoryx2 shell of a node process: it only moves frames between the emulator and a
//! [`NodeRunner`], and writes the node's trace and summary part.

use crate::exit;
use crate::frames::{Downlink, FrameHeader, FrameKind, Hello};
use crate::liveness::Watched;
use crate::node_runner::NodeRunner;
use crate::transport::{self, RunIpc, Wake};
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use shoal_base::codec;
use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How long a node blocks before it checks that the emulator is still alive. The check runs
/// only once this much wall time has really passed since the last one (a wait can return early
/// with no event).
const LIVENESS_CHECK: Duration = Duration::from_millis(200);

pub struct NodeShell {
    pub ipc: RunIpc,
    pub nodes: usize,
    pub trace_path: PathBuf,
    pub part_path: PathBuf,
    /// Publish odometry for the live view.
    pub view: bool,
    pub tick_s: f64,
    /// The emulator's pid, when the launcher knows it: its liveness is then one poll of a
    /// pidfd (else a look at iceoryx2's node list).
    pub emulator_pid: Option<i32>,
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

/// The node's iceoryx2 ports: frames to and from the emulator, the wake-ups both ways, and
/// the odometry for the live view.
struct Ports {
    /// The iceoryx2 node the ports belong to, held for as long as they are used.
    _node: Node<ipc::Service>,
    publisher: transport::FramePublisher,
    subscriber: transport::FrameSubscriber,
    listener: transport::WakeListener,
    notifier: transport::WakeNotifier,
    odometry: Option<transport::OdometryPublisher>,
}

impl Ports {
    fn open(shell: &NodeShell, i: usize) -> Result<Self, String> {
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
        Ok(Self {
            _node: node,
            publisher,
            subscriber,
            listener,
            notifier,
            odometry,
        })
    }

    /// Send a frame to the emulator and wake it.
    fn send(&self, header: FrameHeader, body: &[u8]) -> Result<usize, String> {
        let n = transport::send_frame(&self.publisher, header, body)?;
        self.notifier
            .notify()
            .map_err(|e| format!("notify: {e:?}"))?;
        Ok(n)
    }
}

/// What the node writes: its trace as it goes, and its summary part at the end.
struct Outputs<'a> {
    trace: std::io::BufWriter<std::fs::File>,
    part_path: &'a std::path::Path,
}

impl Outputs<'_> {
    fn write_trace(&mut self, runner: &mut NodeRunner) -> Result<(), String> {
        self.trace
            .write_all(runner.take_trace().as_bytes())
            .map_err(|e| format!("trace: {e}"))
    }
    fn finish(&mut self, runner: &mut NodeRunner) -> Result<(), String> {
        self.write_trace(runner)?;
        self.trace.flush().map_err(|e| format!("trace: {e}"))?;
        let json = serde_json::to_string_pretty(&runner.summary()).expect("summary serialises");
        std::fs::write(self.part_path, json)
            .map_err(|e| format!("{}: {e}", self.part_path.display()))
    }
}

fn serve(runner: &mut NodeRunner, shell: &NodeShell) -> Result<i32, String> {
    let i = runner.index;
    let ports = Ports::open(shell, i)?;
    let mut outputs = Outputs {
        trace: std::io::BufWriter::new(
            std::fs::File::create(&shell.trace_path)
                .map_err(|e| format!("{}: {e}", shell.trace_path.display()))?,
        ),
        part_path: &shell.part_path,
    };
    // Hello: our ports exist; the emulator starts tick 0 once every node has said so.
    let hello = FrameHeader {
        kind: FrameKind::Hello,
        node: i as u32,
        window_start: 0,
        window_len: 0,
    };
    let me = Hello {
        pid: std::process::id(),
    };
    if ports.send(hello, &codec::encode(&me))? == 0 {
        return Err("the emulator's subscriber is missing".into());
    }
    let code = lockstep(runner, shell, &ports, &mut outputs)?;
    outputs.finish(runner)?;
    Ok(code)
}

/// Run granted windows until the emulator says stop, a signal arrives or the emulator is
/// gone; returns the exit code.
fn lockstep(
    runner: &mut NodeRunner,
    shell: &NodeShell,
    ports: &Ports,
    outputs: &mut Outputs,
) -> Result<i32, String> {
    let emulator = shell.emulator_pid.map(Watched::new);
    let mut last_check = Instant::now();
    loop {
        while let Some((h, body)) = transport::receive_frame(&ports.subscriber)? {
            match h.kind {
                FrameKind::Grant => {
                    let down: Downlink =
                        codec::decode(&body).map_err(|e| format!("bad grant: {e}"))?;
                    run_granted_window(runner, shell, ports, &down)?;
                    outputs.write_trace(runner)?;
                }
                FrameKind::Stop => return Ok(exit::OK),
                _ => {}
            }
        }
        match transport::wait_on(&ports.listener, LIVENESS_CHECK)? {
            Wake::Terminate => return Ok(exit::SIGTERM),
            Wake::Interrupt => return Ok(exit::SIGINT),
            Wake::Ready => continue,
            Wake::Timeout => {}
        }
        if ports.subscriber.has_samples().unwrap_or(true) || last_check.elapsed() < LIVENESS_CHECK {
            continue;
        }
        last_check = Instant::now();
        let gone = match &emulator {
            Some(e) => e.has_ended(),
            None => !shell
                .ipc
                .alive_node_names()
                .iter()
                .any(|n| n == transport::EMULATOR_NODE_NAME),
        };
        if gone {
            eprintln!(
                "shoal node {}: the channel emulator is gone; ending",
                runner.index
            );
            return Ok(exit::EMULATOR_DIED);
        }
    }
}

/// Run one granted window, report it, and publish the odometry.
fn run_granted_window(
    runner: &mut NodeRunner,
    shell: &NodeShell,
    ports: &Ports,
    down: &Downlink,
) -> Result<(), String> {
    let report = runner.run_window(down);
    let header = FrameHeader {
        kind: FrameKind::Report,
        node: runner.index as u32,
        window_start: down.window_start,
        window_len: down.window_len,
    };
    ports.send(header, &codec::encode(&report))?;
    if let Some(p) = &ports.odometry {
        let t = (down.window_start + down.window_len as u64) as f64 * shell.tick_s;
        if let Ok(sample) = p.loan_uninit() {
            let _ = sample.write_payload(runner.odometry(t)).send();
        }
    }
    Ok(())
}
