//! The iceoryx2 shell of a node process: it only moves frames between the emulator and a
//! [`NodeRunner`], and writes the node's trace (CSV, and its binary part for the launcher) and
//! summary part.

use crate::exit;
use crate::frames::{Downlink, FrameHeader, FrameKind, Hello};
use crate::liveness;
use crate::node_runner::NodeRunner;
use crate::trace::BinaryTraceWriter;
use crate::transport::{self, RunIpc, ShoalIpc, Wake};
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
    /// The trace's binary form, for the launcher ([`crate::trace::BinaryTraceWriter`]).
    pub binary_trace_path: PathBuf,
    pub part_path: PathBuf,
    /// Publish odometry for the live view.
    pub view: bool,
    pub tick_s: f64,
    /// The emulator's pid, when the launcher knows it: its liveness is then one poll of a
    /// pidfd (else a look at iceoryx2's node list).
    pub emulator_pid: Option<i32>,
    /// How long a wait polls before it sleeps (`sim.wait_spin_us`).
    pub wait_spin: Duration,
}

/// A line on stderr in one write (the fleet's processes share the terminal).
fn say(line: &str) {
    use std::io::Write;
    let _ = std::io::stderr().write_all(line.as_bytes());
}

pub fn run_node_process(mut runner: NodeRunner, shell: NodeShell) -> i32 {
    crate::transport::take_signals();
    let mut outputs = None;
    // An external node's logic ends the process by unwinding with exit::EndProcess.
    let served = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        serve(&mut runner, &shell, &mut outputs)
    }));
    let mut said = String::new();
    let code = match served {
        Ok(Ok(code)) => return code,
        Ok(Err(e)) => {
            // One write, so that the fleet's lines do not interleave.
            say(&format!("shoal node {}: {e}\n", runner.name()));
            said = e;
            exit::FAILURE
        }
        Err(payload) => match payload.downcast::<exit::EndProcess>() {
            Ok(end) => end.0,
            Err(other) => std::panic::resume_unwind(other),
        },
    };
    // Every exit path keeps what was recorded: the rows of the windows run so far and of the
    // window that failed up to its failing tick (whose own row was never recorded).
    if let Some(o) = &mut outputs {
        match o.keep(&mut runner) {
            Err(e) if e != said => say(&format!("shoal node {}: {e}\n", runner.name())),
            _ => {}
        }
    }
    code
}

/// The node's iceoryx2 ports: frames to and from the emulator, the wake-ups both ways, and
/// the odometry for the live view.
struct Ports {
    /// The iceoryx2 node the ports belong to, held for as long as they are used.
    _node: Node<ShoalIpc>,
    publisher: transport::FramePublisher,
    subscriber: transport::FrameSubscriber,
    listener: transport::WakeListener,
    notifier: transport::WakeNotifier,
    odometry: Option<transport::OdometryPublisher>,
    /// This node's index: its event id on the shared uplink event.
    index: usize,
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
            index: i,
        })
    }

    /// Send a frame (`value` encoded into `buf`) to the emulator and wake it, saying who we
    /// are (our index as the event id).
    fn send<T: serde::Serialize>(
        &self,
        header: FrameHeader,
        value: &T,
        buf: &mut Vec<u8>,
    ) -> Result<usize, String> {
        let n = transport::send_encoded(&self.publisher, header, value, buf)?;
        transport::notify_node_id(&self.notifier, self.index)?;
        Ok(n)
    }
}

/// What the node reuses from window to window, so that a steady run allocates none of it: its
/// report, the encoding buffer, the trace's text.
#[derive(Default)]
struct Scratch {
    report: crate::frames::Uplink,
    buf: Vec<u8>,
    trace: String,
}

/// What the node writes: its trace as it goes (as CSV, and in binary form), and its summary
/// part at the end.
struct Outputs<'a> {
    trace: std::io::BufWriter<std::fs::File>,
    binary_trace: BinaryTraceWriter<std::io::BufWriter<std::fs::File>>,
    part_path: &'a std::path::Path,
    trace_path: &'a std::path::Path,
    binary_path: &'a std::path::Path,
    /// When the buffered rows were last pushed to the files ([`crate::parts::FLUSH_EVERY`]).
    flushed: Instant,
}

impl Outputs<'_> {
    fn write_trace(&mut self, runner: &mut NodeRunner, text: &mut String) -> Result<(), String> {
        let (trace, from) = runner.pending_trace();
        self.binary_trace
            .write_rows(trace, from)
            .map_err(|e| format!("{}: {e}", self.binary_path.display()))?;
        text.clear();
        runner.append_trace(text);
        self.trace
            .write_all(text.as_bytes())
            .map_err(|e| format!("{}: {e}", self.trace_path.display()))?;
        if self.flushed.elapsed() >= crate::parts::FLUSH_EVERY {
            self.flush()?;
        }
        Ok(())
    }
    /// Push the buffered rows to both files (the CSV first: the binary part is only ever read
    /// once whole).
    fn flush(&mut self) -> Result<(), String> {
        self.flushed = Instant::now();
        self.trace
            .flush()
            .map_err(|e| format!("{}: {e}", self.trace_path.display()))?;
        self.binary_trace
            .flush()
            .map_err(|e| format!("{}: {e}", self.binary_path.display()))
    }
    /// A node that fails keeps the rows it recorded, flushed, without its summary part (the
    /// launcher reads such a trace from its CSV).
    fn keep(&mut self, runner: &mut NodeRunner) -> Result<(), String> {
        self.write_trace(runner, &mut String::new())?;
        self.flush()
    }
    fn finish(&mut self, runner: &mut NodeRunner) -> Result<(), String> {
        self.write_trace(runner, &mut String::new())?;
        self.trace
            .flush()
            .map_err(|e| format!("{}: {e}", self.trace_path.display()))?;
        // Complete only once the CSV is: the launcher then reads it instead.
        self.binary_trace
            .finish()
            .map_err(|e| format!("{}: {e}", self.binary_path.display()))?;
        let json = serde_json::to_string_pretty(&runner.summary()).expect("summary serialises");
        crate::parts::write_part(self.part_path, json.as_bytes())
    }
}

/// The environment variable that names the start gate's descriptor (see
/// [`pass_start_gate`]).
pub const START_FD_ENV: &str = "SHOAL_START_FD";

/// The launcher starts the node processes while the emulator is still creating the run's
/// services, so that their own start-up overlaps the emulator's; a node then waits here, before
/// it opens any port, until the launcher lets it through (one byte on an inherited pipe, written
/// once the emulator is READY). End-of-file means the launcher is gone. Without
/// [`START_FD_ENV`] (a node started by hand) there is no gate.
/// Call it before starting any process of our own (an external node's command), so that
/// nothing we start inherits the gate; a second call is a no-op.
pub fn pass_start_gate() -> Result<(), String> {
    let fd = std::env::var(START_FD_ENV)
        .ok()
        .and_then(|v| v.parse::<i32>().ok());
    // Not for our own children, and passed once (still single-threaded here).
    std::env::remove_var(START_FD_ENV);
    match fd {
        Some(fd) => pass_gate(fd),
        None => Ok(()),
    }
}

/// Read the one byte that lets us through from `fd`, then close it.
fn pass_gate(fd: i32) -> Result<(), String> {
    let mut byte = 0u8;
    let got = loop {
        // SAFETY: reading one byte into a local from a descriptor the launcher gave us.
        let r = unsafe { libc::read(fd, (&mut byte as *mut u8).cast(), 1) };
        if r < 0 && std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted {
            continue;
        }
        break r;
    };
    // Before close(2), which may change errno.
    let read_error = std::io::Error::last_os_error();
    // SAFETY: the descriptor is ours and not used again (it closes on exec, and the gate is
    // passed before the node starts any process of its own).
    unsafe { libc::close(fd) };
    match got {
        1 => Ok(()),
        0 => Err("the launcher ended before the channel emulator was ready".into()),
        _ => Err(format!("start gate: {read_error}")),
    }
}

fn serve<'a>(
    runner: &mut NodeRunner,
    shell: &'a NodeShell,
    slot: &mut Option<Outputs<'a>>,
) -> Result<i32, String> {
    let i = runner.index;
    pass_start_gate()?;
    let ports = Ports::open(shell, i)?;
    let outputs = slot.insert(Outputs {
        trace: crate::parts::create(&shell.trace_path)?,
        binary_trace: BinaryTraceWriter::new(
            crate::parts::create(&shell.binary_trace_path)?,
            runner.trace().columns(),
        )
        .map_err(|e| format!("{}: {e}", shell.binary_trace_path.display()))?,
        part_path: &shell.part_path,
        trace_path: &shell.trace_path,
        binary_path: &shell.binary_trace_path,
        flushed: Instant::now(),
    });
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
    let mut scratch = Scratch::default();
    if ports.send(hello, &me, &mut scratch.buf)? == 0 {
        return Err("the emulator's subscriber is missing".into());
    }
    let code = lockstep(runner, shell, &ports, outputs, &mut scratch)?;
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
    scratch: &mut Scratch,
) -> Result<i32, String> {
    // Checked: a pid of 0 or below would make a kill(2) fallback signal a whole group.
    let emulator = shell
        .emulator_pid
        .map(|p| liveness::sibling(p as i64, "--emulator-pid"))
        .transpose()?;
    let mut last_check = Instant::now();
    // No polling before the first grant: the fleet is still starting, and a polling node
    // would take CPU from the processes that are.
    let mut spin = Duration::ZERO;
    loop {
        while let Some(sample) = transport::receive_frame(&ports.subscriber)? {
            match sample.user_header().kind {
                FrameKind::Grant => {
                    // Decoded in place from shared memory; the sample is released at once.
                    let down: Downlink =
                        codec::decode(sample.payload()).map_err(|e| format!("bad grant: {e}"))?;
                    drop(sample);
                    spin = shell.wait_spin;
                    run_granted_window(runner, shell, ports, &down, scratch)?;
                    outputs.write_trace(runner, &mut scratch.trace)?;
                }
                FrameKind::Stop => return Ok(exit::OK),
                _ => {}
            }
        }
        let wait = transport::WaitPolicy {
            timeout: LIVENESS_CHECK,
            spin,
        };
        match transport::wait_on(&ports.listener, wait)? {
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
            // One write, so that the fleet's lines do not interleave.
            say(&format!(
                "shoal node {}: the channel emulator is gone; ending\n",
                runner.name()
            ));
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
    scratch: &mut Scratch,
) -> Result<(), String> {
    runner.run_window_into(down, &mut scratch.report);
    let header = FrameHeader {
        kind: FrameKind::Report,
        node: runner.index as u32,
        window_start: down.window_start,
        window_len: down.window_len,
    };
    ports.send(header, &scratch.report, &mut scratch.buf)?;
    if let Some(p) = &ports.odometry {
        let t = shoal_base::tick_time_s(down.window_start + down.window_len as u64, shell.tick_s);
        if let Ok(sample) = p.loan_uninit() {
            let _ = sample.write_payload(runner.odometry(t)).send();
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::pass_gate;

    fn pipe() -> (i32, i32) {
        let mut fds = [0; 2];
        // SAFETY: pipe(2) writes two new descriptors into `fds`.
        assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0);
        (fds[0], fds[1])
    }

    #[test]
    fn the_start_gate_lets_one_node_through_per_byte_and_fails_once_the_launcher_is_gone() {
        let (r1, w1) = pipe();
        let (r2, w2) = pipe();
        // SAFETY: writing to and closing our own descriptors.
        unsafe {
            assert_eq!(libc::write(w1, [1u8].as_ptr().cast(), 1), 1);
            libc::close(w1);
            libc::close(w2);
        }
        assert_eq!(pass_gate(r1), Ok(()));
        let e = pass_gate(r2).unwrap_err();
        assert!(e.contains("launcher ended"), "{e}");
    }
}
