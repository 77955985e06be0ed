//! The channel emulator's iceoryx2 shell: creates every service, waits for the nodes, then
//! runs the [`EmulatorCore`]'s lockstep clock over the transport.

use crate::emulator::EmulatorCore;
use crate::exit;
use crate::frames::{FrameHeader, FrameKind, Uplink};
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

fn emulate(core: &mut EmulatorCore, shell: &EmulatorShell) -> Result<i32, String> {
    let n = core.names.len();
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

    let mut csv = std::io::BufWriter::new(
        std::fs::File::create(shell.out_dir.join("packets.csv"))
            .map_err(|e| format!("packets.csv: {e}"))?,
    );
    let parts = shell.out_dir.join("parts");
    std::fs::create_dir_all(&parts).map_err(|e| format!("{}: {e}", parts.display()))?;
    let write_part = |v: &Value| -> Result<(), String> {
        std::fs::write(
            parts.join("channel.json"),
            serde_json::to_string_pretty(v).unwrap(),
        )
        .map_err(|e| format!("channel.json: {e}"))
    };

    println!("READY");
    let _ = std::io::stdout().flush();

    // Startup: wait (event-driven) for every node's hello; then every port has its peer.
    let mut hello = vec![false; n];
    let started = Instant::now();
    while hello.iter().any(|h| !h) {
        match transport::wait_on(&node, &listener, LIVENESS_CHECK)? {
            Wake::Terminate => return Ok(exit::SIGTERM),
            Wake::Interrupt => return Ok(exit::SIGINT),
            Wake::Ready | Wake::Timeout => {}
        }
        for i in 0..n {
            while let Some((h, _)) = transport::receive_frame(&subs[i])? {
                if h.kind == FrameKind::Hello {
                    hello[i] = true;
                }
            }
        }
        if started.elapsed() > shell.startup_timeout {
            let missing: Vec<&str> = (0..n)
                .filter(|&i| !hello[i])
                .map(|i| core.names[i].as_str())
                .collect();
            return Err(format!("nodes never came up: {missing:?}"));
        }
    }
    for p in &pubs {
        p.update_connections()
            .map_err(|e| format!("update_connections: {e:?}"))?;
    }
    for (i, s) in rx_services.iter().enumerate() {
        if s.dynamic_config().number_of_subscribers() < 1 {
            return Err(format!(
                "node {} has no rx subscriber after its hello",
                core.names[i]
            ));
        }
    }

    let view_ports = if shell.view {
        Some((
            transport::status_publisher(&node)?,
            transport::control_subscriber(&node)?,
        ))
    } else {
        None
    };
    // Pacing: simulated time `sim_anchor` was due at wall time `wall_anchor`, at `factor`×.
    let (mut wall_anchor, mut sim_anchor, mut factor) = (Instant::now(), 0.0f64, shell.realtime);
    let mut uplinks: Vec<Option<Uplink>> = vec![None; n];
    let mut exit = exit::OK;
    'run: loop {
        // Signals are also seen in every wait; check here too, for windows without one.
        if let Some(w) = transport::signalled(&node) {
            exit = if w == Wake::Terminate {
                exit::SIGTERM
            } else {
                exit::SIGINT
            };
            break;
        }
        if (0..n).all(|i| !core.is_alive(i)) {
            eprintln!("shoal emulator: every node has died; ending the run");
            break;
        }
        let Some(grant) = core.next_grant() else {
            break;
        };
        let t_now = grant.window_start as f64 * core.tick_s;
        if let Some((status, control)) = &view_ports {
            if let Some(f) = transport::latest(control).filter(|f| f.is_finite() && *f > 0.0) {
                (wall_anchor, sim_anchor, factor) = (Instant::now(), t_now, Some(f));
            }
            let (delivered, drops) = core.counters();
            if let Ok(sample) = status.loan_uninit() {
                let _ = sample
                    .write_payload(crate::frames::ViewStatus {
                        t_s: t_now,
                        delivered,
                        drops,
                        realtime_factor: factor.unwrap_or(0.0),
                    })
                    .send();
            }
        }
        if let Some(f) = factor {
            let due = Duration::from_secs_f64(((t_now - sim_anchor) / f).max(0.0));
            if let Some(wait) = due.checked_sub(wall_anchor.elapsed()) {
                std::thread::sleep(wait);
            }
        }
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
            let body = codec::encode(&grant.downlinks[i]);
            if transport::send_frame(&pubs[i], header, &body)? == 0 {
                core.node_died(i);
                continue;
            }
            wakers[i].notify().map_err(|e| format!("notify: {e:?}"))?;
            waiting[i] = true;
        }
        while waiting.iter().any(|w| *w) {
            for i in 0..n {
                if !waiting[i] {
                    continue;
                }
                match take_report(&subs[i], grant.window_start)? {
                    Some(Ok(u)) => uplinks[i] = Some(u),
                    // A report that does not decode is a broken node: treat it as dead.
                    Some(Err(e)) => {
                        eprintln!("shoal emulator: bad report from {}: {e}", core.names[i]);
                        core.node_died(i);
                    }
                    None => continue,
                }
                waiting[i] = false;
            }
            if !waiting.iter().any(|w| *w) {
                break;
            }
            let wake = transport::wait_on(&node, &listener, LIVENESS_CHECK)?;
            match wake {
                Wake::Terminate => {
                    exit = exit::SIGTERM;
                    break 'run;
                }
                Wake::Interrupt => {
                    exit = exit::SIGINT;
                    break 'run;
                }
                Wake::Ready | Wake::Timeout => {}
            }
            if wake == Wake::Timeout {
                // Nothing new for a while: is everyone we wait for still alive?
                let alive = shell.ipc.alive_node_names();
                for i in 0..n {
                    if waiting[i] && !alive.contains(&transport::node_name(i)) {
                        // Last look: it may have reported just before it died.
                        if let Some(Ok(u)) = take_report(&subs[i], grant.window_start)? {
                            uplinks[i] = Some(u);
                            waiting[i] = false;
                            continue;
                        }
                        eprintln!(
                            "shoal emulator: node {} died (window at t = {} s); the others go on",
                            core.names[i],
                            grant.window_start as f64 * core.tick_s
                        );
                        core.node_died(i);
                        waiting[i] = false;
                    }
                }
                node.try_cleanup_dead_nodes();
            }
        }
        core.complete(&uplinks);
        csv.write_all(core.take_csv().as_bytes())
            .map_err(|e| format!("packets.csv: {e}"))?;
    }
    let completed = exit == exit::OK && core.next_tick == core.total_ticks;
    let part = core.finish(completed);
    csv.write_all(core.take_csv().as_bytes())
        .map_err(|e| format!("packets.csv: {e}"))?;
    csv.flush().map_err(|e| format!("packets.csv: {e}"))?;
    write_part(&part)?;
    // Tell every live node the run is over.
    for i in 0..n {
        if core.is_alive(i) {
            let header = FrameHeader {
                kind: FrameKind::Stop,
                node: i as u32,
                window_start: core.next_tick,
                window_len: 0,
            };
            let _ = transport::send_frame(&pubs[i], header, &[]);
            let _ = wakers[i].notify();
        }
    }
    Ok(exit)
}
