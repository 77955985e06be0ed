//! The emulator process: the iceoryx2 shell of [`EmulatorCore`]. It creates every service,
//! prints `READY`, waits for every node's hello, then runs the lockstep clock to the end:
//! grant a window, wait for every live node's report (noticing the dead), complete it. Writes
//! `packets.csv` and `parts/channel.json`.

use crate::emulator::{EmulatorCore, Grant};
use crate::exit;
use crate::frames::{FrameHeader, FrameKind, Uplink};
use crate::pacing::Pacer;
use crate::transport::{self, RunIpc, Wake};
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use serde_json::Value;
use shoal_base::codec;
use std::io::Write;
use std::time::{Duration, Instant};

/// What the emulator process needs besides the core.
pub struct EmulatorShell {
    pub ipc: RunIpc,
    pub out_dir: std::path::PathBuf,
    /// Pace windows to the wall clock at this many times real time.
    pub realtime: Option<f64>,
    pub startup_timeout: Duration,
    /// Publish fleet counters for the live view and take pacing changes from it.
    pub view: bool,
}

/// How long a wait blocks before the emulator checks that the nodes it waits for are alive.
const LIVENESS_CHECK: Duration = Duration::from_millis(100);

/// Node's report for the window starting at `window_start`, if it has arrived (decoded, or the
/// decoding error of a broken one).
fn take_report(
    sub: &transport::FrameSubscriber,
    window_start: u64,
) -> Result<Option<Result<Uplink, codec::DecodeError>>, String> {
    while let Some((h, body)) = transport::receive_frame(sub)? {
        if h.kind == FrameKind::Report && h.window_start == window_start {
            return Ok(Some(codec::decode::<Uplink>(&body)));
        }
    }
    Ok(None)
}

/// Run the emulator process: create every service, print `READY`, wait for every node's hello,
/// then run the lockstep clock to the end. Writes `packets.csv` and `parts/channel.json`.
pub fn run_emulator_process(mut core: EmulatorCore, shell: EmulatorShell) -> i32 {
    match emulate(&mut core, &shell) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("shoal emulator: {e}");
            exit::FAILURE
        }
    }
}

/// The emulator's iceoryx2 ports: per node a frame subscriber (its reports), a frame
/// publisher (its grants) and a notifier (its wake-up); one listener for every node's reports;
/// the live view's status and control.
struct Ports {
    node: Node<ipc::Service>,
    subs: Vec<transport::FrameSubscriber>,
    pubs: Vec<transport::FramePublisher>,
    wakers: Vec<transport::WakeNotifier>,
    listener: transport::WakeListener,
    rx_services: Vec<transport::FrameService>,
    // Kept open for the run: the nodes' report services.
    _tx_services: Vec<transport::FrameService>,
}

impl Ports {
    fn open(shell: &EmulatorShell, n: usize) -> Result<Self, String> {
        let node = shell.ipc.create_node(transport::EMULATOR_NODE_NAME)?;
        let mut tx_services = Vec::new();
        let mut rx_services = Vec::new();
        let mut subs = Vec::new();
        let mut pubs = Vec::new();
        let mut wakers = Vec::new();
        for i in 0..n {
            let tx = transport::frame_service(&node, &transport::tx_name(i))?;
            subs.push(transport::frame_subscriber(&tx)?);
            tx_services.push(tx);
            let rx = transport::frame_service(&node, &transport::rx_name(i))?;
            pubs.push(transport::frame_publisher(&rx)?);
            rx_services.push(rx);
            let ev = transport::wake_service(&node, &transport::rx_event_name(i), 1)?;
            wakers.push(
                ev.notifier_builder()
                    .create()
                    .map_err(|e| format!("notifier: {e:?}"))?,
            );
        }
        let up = transport::wake_service(&node, transport::UPLINK_EVENT, n)?;
        let listener = up
            .listener_builder()
            .create()
            .map_err(|e| format!("listener: {e:?}"))?;
        Ok(Self {
            node,
            subs,
            pubs,
            wakers,
            listener,
            rx_services,
            _tx_services: tx_services,
        })
    }

    /// Send node `i` a frame and wake it; false if its subscriber is gone.
    fn send(&self, i: usize, header: FrameHeader, body: &[u8]) -> Result<bool, String> {
        if transport::send_frame(&self.pubs[i], header, body)? == 0 {
            return Ok(false);
        }
        self.wakers[i]
            .notify()
            .map_err(|e| format!("notify: {e:?}"))?;
        Ok(true)
    }

    fn wait(&self) -> Result<Wake, String> {
        transport::wait_on(&self.listener, LIVENESS_CHECK)
    }
}

/// `packets.csv` as the run goes, and the channel's summary part at the end.
struct Outputs {
    csv: std::io::BufWriter<std::fs::File>,
    part_path: std::path::PathBuf,
}

impl Outputs {
    fn create(out_dir: &std::path::Path) -> Result<Self, String> {
        let csv = std::io::BufWriter::new(
            std::fs::File::create(out_dir.join("packets.csv"))
                .map_err(|e| format!("packets.csv: {e}"))?,
        );
        let parts = out_dir.join("parts");
        std::fs::create_dir_all(&parts).map_err(|e| format!("{}: {e}", parts.display()))?;
        Ok(Self {
            csv,
            part_path: parts.join("channel.json"),
        })
    }
    fn write_rows(&mut self, core: &mut EmulatorCore) -> Result<(), String> {
        self.csv
            .write_all(core.take_csv().as_bytes())
            .map_err(|e| format!("packets.csv: {e}"))
    }
    fn finish(&mut self, core: &mut EmulatorCore, part: &Value) -> Result<(), String> {
        self.write_rows(core)?;
        self.csv.flush().map_err(|e| format!("packets.csv: {e}"))?;
        std::fs::write(&self.part_path, serde_json::to_string_pretty(part).unwrap())
            .map_err(|e| format!("channel.json: {e}"))
    }
}

fn emulate(core: &mut EmulatorCore, shell: &EmulatorShell) -> Result<i32, String> {
    let n = core.names().len();
    let ports = Ports::open(shell, n)?;
    let mut outputs = Outputs::create(&shell.out_dir)?;
    println!("READY");
    let _ = std::io::stdout().flush();
    if let Some(code) = await_hellos(core, shell, &ports)? {
        return Ok(code);
    }
    let view_ports = if shell.view {
        Some((
            transport::status_publisher(&ports.node)?,
            transport::control_subscriber(&ports.node)?,
        ))
    } else {
        None
    };
    let mut pacer = Pacer::new(shell.realtime);
    let mut uplinks: Vec<Option<Uplink>> = vec![None; n];
    let mut exit = exit::OK;
    loop {
        // Signals are also seen in every wait; check here too, for windows without one.
        if let Some(w) = transport::signalled() {
            exit = exit_code(w);
            break;
        }
        if (0..n).all(|i| !core.is_alive(i)) {
            eprintln!("shoal emulator: every node has died; ending the run");
            break;
        }
        let Some(grant) = core.next_grant() else {
            break;
        };
        let t_now = grant.window_start as f64 * core.tick_s();
        if let Some((status, control)) = &view_ports {
            publish_status(core, status, control, &mut pacer, t_now);
        }
        pacer.wait_until(t_now);
        let mut waiting = send_grants(core, &ports, &grant, &mut uplinks)?;
        if let Some(w) = collect_reports(core, shell, &ports, &grant, &mut uplinks, &mut waiting)? {
            exit = exit_code(w);
            break;
        }
        core.complete(&uplinks);
        outputs.write_rows(core)?;
    }
    let completed = exit == exit::OK && core.next_tick() == core.total_ticks();
    let part = core.finish(completed);
    outputs.finish(core, &part)?;
    stop_nodes(core, &ports);
    Ok(exit)
}

fn exit_code(w: Wake) -> i32 {
    if w == Wake::Terminate {
        exit::SIGTERM
    } else {
        exit::SIGINT
    }
}

/// Startup: wait (event-driven) for every node's hello; then every port has its peer.
/// Returns an exit code if a signal ended the wait.
fn await_hellos(
    core: &EmulatorCore,
    shell: &EmulatorShell,
    ports: &Ports,
) -> Result<Option<i32>, String> {
    let n = core.names().len();
    let mut hello = vec![false; n];
    let started = Instant::now();
    while hello.iter().any(|h| !h) {
        match ports.wait()? {
            w @ (Wake::Terminate | Wake::Interrupt) => return Ok(Some(exit_code(w))),
            Wake::Ready | Wake::Timeout => {}
        }
        for (i, seen) in hello.iter_mut().enumerate() {
            while let Some((h, _)) = transport::receive_frame(&ports.subs[i])? {
                if h.kind == FrameKind::Hello {
                    *seen = true;
                }
            }
        }
        if started.elapsed() > shell.startup_timeout {
            let missing: Vec<&str> = (0..n)
                .filter(|&i| !hello[i])
                .map(|i| core.names()[i].as_str())
                .collect();
            return Err(format!("nodes never came up: {missing:?}"));
        }
    }
    for p in &ports.pubs {
        p.update_connections()
            .map_err(|e| format!("update_connections: {e:?}"))?;
    }
    for (i, s) in ports.rx_services.iter().enumerate() {
        if s.dynamic_config().number_of_subscribers() < 1 {
            return Err(format!(
                "node {} has no rx subscriber after its hello",
                core.names()[i]
            ));
        }
    }
    Ok(None)
}

/// The live view: take a pace change from the page, publish the fleet's counters.
fn publish_status(
    core: &EmulatorCore,
    status: &transport::StatusPublisher,
    control: &transport::ControlSubscriber,
    pacer: &mut Pacer,
    t_now: f64,
) {
    if let Some(f) = transport::latest(control).filter(|f| f.is_finite() && *f > 0.0) {
        pacer.retime(t_now, f);
    }
    let (delivered, drops) = core.counters();
    if let Ok(sample) = status.loan_uninit() {
        let _ = sample
            .write_payload(crate::frames::ViewStatus {
                t_s: t_now,
                delivered,
                drops,
                realtime_factor: pacer.factor().unwrap_or(0.0),
            })
            .send();
    }
}

/// Send every live node its grant; returns whom to wait for.
fn send_grants(
    core: &mut EmulatorCore,
    ports: &Ports,
    grant: &Grant,
    uplinks: &mut [Option<Uplink>],
) -> Result<Vec<bool>, String> {
    let n = uplinks.len();
    let mut waiting = vec![false; n];
    for i in 0..n {
        uplinks[i] = None;
        if !core.is_alive(i) {
            continue;
        }
        let header = FrameHeader {
            kind: FrameKind::Grant,
            node: i as u32,
            window_start: grant.window_start,
            window_len: grant.window_len,
        };
        if !ports.send(i, header, &codec::encode(&grant.downlinks[i]))? {
            core.node_died(i);
            continue;
        }
        waiting[i] = true;
    }
    Ok(waiting)
}

/// Wait for every node in `waiting` to report the granted window, noticing the ones that died.
/// Returns the signal that ended the wait, if one did.
fn collect_reports(
    core: &mut EmulatorCore,
    shell: &EmulatorShell,
    ports: &Ports,
    grant: &Grant,
    uplinks: &mut [Option<Uplink>],
    waiting: &mut [bool],
) -> Result<Option<Wake>, String> {
    while waiting.iter().any(|w| *w) {
        for i in 0..waiting.len() {
            if !waiting[i] {
                continue;
            }
            match take_report(&ports.subs[i], grant.window_start)? {
                Some(Ok(u)) => uplinks[i] = Some(u),
                // A report that does not decode is a broken node: treat it as dead.
                Some(Err(e)) => {
                    eprintln!("shoal emulator: bad report from {}: {e}", core.names()[i]);
                    core.node_died(i);
                }
                None => continue,
            }
            waiting[i] = false;
        }
        if !waiting.iter().any(|w| *w) {
            break;
        }
        match ports.wait()? {
            w @ (Wake::Terminate | Wake::Interrupt) => return Ok(Some(w)),
            Wake::Ready => {}
            Wake::Timeout => notice_dead(core, shell, ports, grant, uplinks, waiting)?,
        }
    }
    Ok(None)
}

/// Nothing new for a while: is everyone we wait for still alive?
fn notice_dead(
    core: &mut EmulatorCore,
    shell: &EmulatorShell,
    ports: &Ports,
    grant: &Grant,
    uplinks: &mut [Option<Uplink>],
    waiting: &mut [bool],
) -> Result<(), String> {
    let alive = shell.ipc.alive_node_names();
    for i in 0..waiting.len() {
        if waiting[i] && !alive.contains(&transport::node_name(i)) {
            // Last look: it may have reported just before it died.
            if let Some(Ok(u)) = take_report(&ports.subs[i], grant.window_start)? {
                uplinks[i] = Some(u);
                waiting[i] = false;
                continue;
            }
            eprintln!(
                "shoal emulator: node {} died (window at t = {} s); the others go on",
                core.names()[i],
                grant.window_start as f64 * core.tick_s()
            );
            core.node_died(i);
            waiting[i] = false;
        }
    }
    ports.node.try_cleanup_dead_nodes();
    Ok(())
}

/// Tell every live node the run is over.
fn stop_nodes(core: &EmulatorCore, ports: &Ports) {
    for i in 0..core.names().len() {
        if core.is_alive(i) {
            let header = FrameHeader {
                kind: FrameKind::Stop,
                node: i as u32,
                window_start: core.next_tick(),
                window_len: 0,
            };
            let _ = transport::send_frame(&ports.pubs[i], header, &[]);
            let _ = ports.wakers[i].notify();
        }
    }
}
