//! `shoal run`: start one emulator process and one process per node, watch them, reap them,
//! clean up after them, and write the run's outputs.

mod children;
pub mod external;
mod ipc;
mod viewer;

use crate::report;
use crate::run::RunOptions;
use crate::scenario::Loaded;
use children::{start_emulator, start_nodes, ChildCommand, Children, Proc};
pub use ipc::cleanup_stale;
use ipc::{cleanup_run, run_ipc};
use serde_json::json;
use shoal_runtime::exit;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use viewer::Viewer;

/// SIGINT and SIGTERM, noted rather than acted on, so the watch loop can stop the fleet.
struct Signals {
    sigint: Arc<AtomicBool>,
    sigterm: Arc<AtomicBool>,
}

impl Signals {
    fn register() -> Result<Signals, String> {
        let sigint = Arc::new(AtomicBool::new(false));
        let sigterm = Arc::new(AtomicBool::new(false));
        signal_hook::flag::register(signal_hook::consts::SIGINT, sigint.clone())
            .map_err(|e| e.to_string())?;
        signal_hook::flag::register(signal_hook::consts::SIGTERM, sigterm.clone())
            .map_err(|e| e.to_string())?;
        Ok(Signals { sigint, sigterm })
    }

    /// The exit code the run ends with if a signal came (SIGTERM wins over SIGINT).
    fn received(&self) -> Option<i32> {
        if self.sigint.load(Ordering::Relaxed) || self.sigterm.load(Ordering::Relaxed) {
            Some(if self.sigterm.load(Ordering::Relaxed) {
                exit::SIGTERM
            } else {
                exit::SIGINT
            })
        } else {
            None
        }
    }
}

/// Watch the children until the emulator is done, a signal comes, or the emulator dies; a node
/// that fails is announced once and the fleet goes on without it. Returns the exit code of a
/// signal, if one stopped the run (every child has then been sent SIGTERM).
fn watch(
    children: &mut Children,
    signals: &Signals,
    viewer: Option<&Viewer>,
    quiet: bool,
) -> Option<i32> {
    let mut announced = vec![false; children.procs.len()];
    loop {
        for (k, p) in children.procs.iter_mut().enumerate() {
            let ended = p.poll();
            if k > 0 && ended && !announced[k] && p.exit_code() != Some(0) {
                announced[k] = true;
                if !quiet {
                    eprintln!(
                        "shoal: node {} {}; the fleet goes on without it",
                        p.name,
                        p.how()
                    );
                }
            }
        }
        if let Some(code) = signals.received() {
            children.signal_all(libc::SIGTERM);
            return Some(code);
        }
        if let Some(v) = viewer {
            v.update(children);
        }
        if !children.emulator().running() {
            return None;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// The nodes that failed, with how: a node stopped by the signal that stopped the run does
/// not count.
fn deaths(children: &Children, signalled: bool) -> Vec<(String, String)> {
    children
        .nodes()
        .iter()
        .filter(|p| {
            p.exit_code() != Some(0)
                && !(signalled && matches!(p.exit_code(), Some(exit::SIGINT) | Some(exit::SIGTERM)))
        })
        .map(|p| (p.name.clone(), p.how()))
        .collect()
}

/// `processes.json`: how the run was executed and each process's pid, end and peak memory.
fn write_processes_json(
    opts: &RunOptions,
    ipc: &shoal_runtime::transport::RunIpc,
    realtime: Option<f64>,
    wall: f64,
    children: &Children,
) -> Result<(), String> {
    let out = &opts.out;
    let processes = json!({
        "mode": "multi-process",
        "provenance": crate::provenance::for_processes(&crate::report::resolved(out)),
        "launcher_pid": std::process::id(),
        "iceoryx2_prefix": ipc.prefix,
        "iceoryx2_root": ipc.root,
        "realtime": realtime,
        "view": opts.view.is_some(),
        "out": out.display().to_string(),
        "wall_s": wall,
        "processes": children.procs.iter().map(|p| json!({
            "name": p.name, "role": p.role, "pid": p.pid,
            "exit_code": p.exit_code(), "signal": p.signal(),
            "max_rss_kib": p.max_rss_kib,
            "wall_s": p.ended.map(|e| (e - p.started).as_secs_f64()),
        })).collect::<Vec<_>>(),
    });
    std::fs::write(
        out.join("processes.json"),
        serde_json::to_string_pretty(&processes).expect("json") + "\n",
    )
    .map_err(|e| format!("processes.json: {e}"))
}

/// The run's exit code, with a message for whatever ended it badly: a signal, the emulator's
/// death (unless a signal stopped it), or failed nodes.
fn exit_code(
    out: &Path,
    signal_exit: Option<i32>,
    emulator: &Proc,
    deaths: &[(String, String)],
) -> i32 {
    let emulator_ok = emulator.exit_code() == Some(0);
    let emulator_signalled = matches!(
        emulator.exit_code(),
        Some(exit::SIGINT) | Some(exit::SIGTERM)
    );
    if let Some(code) = signal_exit {
        eprintln!(
            "shoal: interrupted; children stopped, partial outputs in {}",
            out.display()
        );
        return code;
    }
    if !emulator_ok && !emulator_signalled {
        eprintln!(
            "shoal: the channel emulator {}; the fleet was stopped",
            emulator.how()
        );
        return exit::EMULATOR_DIED;
    }
    if !deaths.is_empty() {
        for (n, how) in deaths {
            eprintln!("shoal: node {n} {how}");
        }
        return exit::NODE_DIED;
    }
    exit::OK
}

/// Run a validated scenario as a fleet of processes (the output folder is prepared).
/// Returns the exit code.
pub fn launch(loaded: &Loaded, opts: &RunOptions) -> Result<i32, String> {
    let out = &opts.out;
    cleanup_stale();
    let s = &loaded.scenario;
    let ipc = run_ipc();
    let signals = Signals::register()?;
    let exe = std::env::current_exe().map_err(|e| format!("cannot find the shoal binary: {e}"))?;
    let wall0 = Instant::now();
    // The live view paces the run to the wall clock, 1x unless --realtime says.
    let realtime = if opts.view.is_some() {
        opts.realtime.or(Some(1.0))
    } else {
        opts.realtime
    };
    let cmd = ChildCommand {
        exe,
        out,
        ipc: &ipc,
        view: opts.view.is_some(),
    };
    let mut children = start_emulator(&cmd, realtime)?;
    start_nodes(&mut children, &cmd, s)?;
    let viewer = match opts.view {
        Some(port) => Some(Viewer::start(port, &ipc, s)?),
        None => None,
    };
    let signal_exit = watch(&mut children, &signals, viewer.as_ref(), opts.quiet);
    // The emulator has ended (or we asked everyone to): nodes end on Stop, on SIGTERM, or on
    // noticing the emulator is gone. Give them a moment, then make sure.
    let grace_s = if signal_exit.is_some() { 2 } else { 5 };
    children.stop(Duration::from_secs(grace_s));
    if let Some(v) = viewer {
        v.finish();
    }
    cleanup_run(&ipc);

    let deaths = deaths(&children, signal_exit.is_some());
    // What the processes wrote, read once for the summary and the figures.
    let parts = crate::rundata::Parts::read(out, s);
    let data = crate::rundata::RunData::read(out, s, &parts);
    let summary = crate::run::write_outputs(out, s, &deaths, &parts, &data, opts)?;
    let wall = wall0.elapsed().as_secs_f64();
    write_processes_json(opts, &ipc, realtime, wall, &children)?;
    if !opts.quiet {
        print!("{}", report::table(&summary));
        println!("outputs in {}", out.display());
    }
    Ok(exit_code(out, signal_exit, children.emulator(), &deaths))
}
