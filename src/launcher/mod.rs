//! `shoal run`: start one emulator process and one process per node, watch them, reap them,
//! clean up after them, and write the run's outputs.

mod children;
pub mod external;
mod ipc;
mod viewer;

use crate::report;
use crate::run::RunOptions;
use crate::scenario::Loaded;
use crate::signals::Signals;
use children::{
    abandon, await_ready, start_emulator, start_nodes, ChildCommand, Children, Proc, StartGate,
};
use ipc::{cleanup_run, run_ipc};
pub use ipc::{cleanup_stale, ipc_root_base};
use serde_json::json;
use shoal_runtime::exit;
use shoal_runtime::liveness::{Progress, StallClock};
use std::io::Write;
use std::path::Path;
use std::time::{Duration, Instant};
use viewer::Viewer;

/// What the stall watchdog found (issue 12): the nodes the emulator killed as stalled, and
/// whether the emulator itself stalled (then the launcher killed it).
#[derive(Debug, Default)]
struct Stalls {
    nodes: Vec<usize>,
    emulator: bool,
}

/// Watch the children until the emulator is done, a signal comes, or the emulator dies; a node
/// that fails is announced once and the fleet goes on without it. An emulator that shows no
/// progress (no line on its stdout: it writes one at least every quarter of the timeout, and
/// says before pacing to the wall clock for how long, which is not a stall) for `stall_timeout`
/// is killed as stalled; the nodes then find it gone and end. The stall clock counts only
/// time in which this loop ran (a launcher stopped by Ctrl-Z or SIGSTOP does not, on resume,
/// take the emulator's silence meanwhile for a stall: issue 24). Returns the exit code of a
/// signal, if one stopped the run (every child has then been sent SIGTERM), and the stalls.
fn watch(
    children: &mut Children,
    signals: &Signals,
    viewer: Option<&Viewer>,
    quiet: bool,
    stall_timeout: Option<Duration>,
    mut progress: Option<ProgressLine>,
) -> (Option<i32>, Stalls) {
    let mut announced = vec![false; children.procs.len()];
    let mut stalls = Stalls::default();
    let mut emulator_clock = StallClock::new(stall_timeout);
    loop {
        // First: after a SIGHUP, nothing below may write to the lost terminal.
        let signal = signals.received();
        while let Ok(p) = children.emulator_progress.try_recv() {
            match p {
                Progress::Alive { pacing_s, tick } => {
                    emulator_clock.progress();
                    emulator_clock.extend(
                        Duration::try_from_secs_f64(pacing_s.max(0.0)).unwrap_or(Duration::MAX),
                    );
                    if let Some(line) = &mut progress {
                        line.show(tick);
                    }
                }
                Progress::Stalled { node, .. } => stalls.nodes.push(node),
                Progress::Started => {
                    emulator_clock.progress();
                    children.first_tick = Some(Instant::now());
                }
            }
        }
        let look = Children::any_child_ended();
        for (k, p) in children.procs.iter_mut().enumerate() {
            let ended = if look { p.poll() } else { !p.running() };
            if k > 0 && ended && !announced[k] && p.exit_code() != Some(0) {
                announced[k] = true;
                if !quiet && !stalls.emulator {
                    let how = if stalls.nodes.contains(&(k - 1)) {
                        "stalled and was killed".to_string()
                    } else {
                        p.how()
                    };
                    eprintln!("shoal: node {} {how}; the fleet goes on without it", p.name);
                }
            }
        }
        if let Some(code) = signal {
            children.signal_all(libc::SIGTERM);
            return (Some(code), stalls);
        }
        if children.emulator().running() && !stalls.emulator && emulator_clock.expired() {
            eprintln!(
                "shoal: the channel emulator made no progress for {} s of wall time: stalled, killed; the nodes are stopped",
                stall_timeout.unwrap_or_default().as_secs_f64()
            );
            stalls.emulator = true;
            children.procs[0].signal_it(libc::SIGKILL);
        }
        if let Some(v) = viewer {
            v.update(children);
        }
        if !children.emulator().running() {
            if let Some(line) = &mut progress {
                line.clear();
            }
            return (None, stalls);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A progress line on stderr (mission time, share done, pace against the wall clock),
/// redrawn at most once a second from the emulator's progress lines: for runs at a set pace
/// (`--realtime`, `--view`) and whenever stderr is a terminal. None of it goes to a file.
pub struct ProgressLine {
    tick_s: f64,
    duration_s: f64,
    started: Instant,
    last_drawn: Option<Instant>,
}

impl ProgressLine {
    /// A progress line for this run, or None where it should not show (`-q`, or stderr not a
    /// terminal on an unpaced run).
    pub fn for_run(s: &crate::scenario::Scenario, quiet: bool, paced: bool) -> Option<Self> {
        use std::io::IsTerminal;
        (!quiet && (paced || std::io::stderr().is_terminal())).then(|| Self {
            tick_s: s.sim.tick_s,
            duration_s: s.sim.duration_s,
            started: Instant::now(),
            last_drawn: None,
        })
    }

    pub fn show(&mut self, tick: u64) {
        if self
            .last_drawn
            .is_some_and(|t| t.elapsed() < Duration::from_secs(1))
        {
            return;
        }
        self.last_drawn = Some(Instant::now());
        let t = shoal_base::tick_time_s(tick, self.tick_s);
        let wall = self.started.elapsed().as_secs_f64().max(1e-9);
        // Not eprint!: a write to a terminal that hung up fails, and must not end the run.
        let _ = write!(
            std::io::stderr(),
            "\r  t = {t:.1} s of {:.1} s ({:.0} %), {:.2}x real time   ",
            self.duration_s,
            100.0 * t / self.duration_s.max(1e-9),
            t / wall
        );
    }

    pub fn clear(&mut self) {
        if self.last_drawn.is_some() {
            let _ = write!(std::io::stderr(), "\r{:70}\r", "");
        }
    }
}

/// The nodes that failed, with how: a node stopped by the signal that stopped the run does
/// not count, nor one stopped because the emulator stalled; a stalled emulator is listed as
/// ("emulator", "stalled"), an emulator that died otherwise as ("emulator", how), and then the
/// nodes it stopped do not count either.
fn deaths(children: &Children, signalled: bool, stalls: &Stalls) -> Vec<(String, String)> {
    if stalls.emulator {
        return vec![("emulator".into(), "stalled".into())];
    }
    let stopped_by_run =
        |p: &Proc| signalled && matches!(p.exit_code(), Some(exit::SIGINT) | Some(exit::SIGTERM));
    let emulator = children.emulator();
    if emulator.exit_code() != Some(0) && !stopped_by_run(emulator) {
        return vec![("emulator".into(), emulator.how())];
    }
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
    wall0: Instant,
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
        "wall_s": wall0.elapsed().as_secs_f64(),
        "first_tick_s": children.first_tick.map(|t| (t - wall0).as_secs_f64()),
        "processes": children.procs.iter().map(|p| json!({
            "name": p.name, "role": p.role, "pid": p.pid,
            "exit_code": p.exit_code(), "signal": p.signal(),
            "max_rss_kib": p.max_rss_kib,
            "user_cpu_s": p.cpu_s.map(|c| c.0),
            "system_cpu_s": p.cpu_s.map(|c| c.1),
            "wall_s": p.ended.map(|e| (e - p.started).as_secs_f64()),
        })).collect::<Vec<_>>(),
    });
    shoal_runtime::parts::write_atomic(
        &out.join("processes.json"),
        (serde_json::to_string_pretty(&processes).expect("json") + "\n").as_bytes(),
    )
}

/// The run's exit code, with a message for whatever ended it badly: a signal, the emulator's
/// death (unless a signal stopped it), or failed nodes.
fn exit_code(
    out: &Path,
    signal_exit: Option<i32>,
    emulator: &Proc,
    deaths: &[(String, String)],
    stalls: &Stalls,
) -> i32 {
    let emulator_ok = emulator.exit_code() == Some(0);
    let emulator_signalled = matches!(
        emulator.exit_code(),
        Some(exit::SIGINT) | Some(exit::SIGTERM)
    );
    if let Some(code) = signal_exit {
        eprintln!(
            "shoal: interrupted ({}); children stopped, partial outputs in {}",
            crate::signals::name(code),
            out.display()
        );
        return code;
    }
    if stalls.emulator {
        eprintln!(
            "shoal: the channel emulator stalled and was killed; partial outputs in {}",
            out.display()
        );
        return exit::STALLED;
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
        return if stalls.nodes.is_empty() {
            exit::NODE_DIED
        } else {
            exit::STALLED
        };
    }
    exit::OK
}

/// Run a validated scenario as a fleet of processes (the output folder is prepared).
/// Returns the exit code.
pub fn launch(loaded: &Loaded, opts: &RunOptions) -> Result<i32, String> {
    let out = &opts.out;
    let ipc = run_ipc()?;
    cleanup_stale();
    let s = &loaded.scenario;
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
        realtime,
        quiet: opts.quiet,
    };
    // The nodes start while the emulator creates the services; they open their ports once it
    // has (the start gate).
    let (mut children, emulator_stdout) = start_emulator(&cmd)?;
    let mut gate = match StartGate::new() {
        Ok(g) => g,
        Err(e) => return Err(abandon(&mut children, &cmd, e)),
    };
    start_nodes(&mut children, &cmd, s, &gate)?;
    await_ready(&mut children, &cmd, emulator_stdout)?;
    if let Err(e) = gate.open(s.node_count()) {
        return Err(abandon(&mut children, &cmd, e));
    }
    let viewer = match &opts.view {
        Some(bound) => match Viewer::start(bound, &ipc, s) {
            Ok(v) => Some(v),
            Err(e) => return Err(abandon(&mut children, &cmd, e)),
        },
        None => None,
    };
    let (signal_exit, stalls) = watch(
        &mut children,
        &signals,
        viewer.as_ref(),
        opts.quiet,
        s.stall_timeout(),
        ProgressLine::for_run(s, opts.quiet, realtime.is_some()),
    );
    // The emulator has ended (or we asked everyone to): nodes end on Stop, on SIGTERM, or on
    // noticing the emulator is gone. Give them a moment, then make sure.
    let grace_s = if signal_exit.is_some() { 2 } else { 5 };
    children.stop(Duration::from_secs(grace_s));
    if let Some(v) = viewer {
        v.finish();
    }
    cleanup_run(&ipc);

    let mut deaths = deaths(&children, signal_exit.is_some(), &stalls);
    for &i in &stalls.nodes {
        if let Some(d) = deaths.iter_mut().find(|d| d.0 == children.nodes()[i].name) {
            d.1 = "stalled".into();
        }
    }
    // What the processes wrote, read once for the summary and the figures.
    let parts = crate::rundata::Parts::read(out, s);
    let data = crate::rundata::RunData::read(out, s, &parts);
    let summary = crate::run::write_outputs(out, s, &deaths, &parts, &data, opts)?;
    write_processes_json(opts, &ipc, realtime, wall0, &children)?;
    if !opts.quiet {
        print!("{}", report::table(&summary));
        println!("outputs in {}", out.display());
    }
    Ok(exit_code(
        out,
        signal_exit,
        children.emulator(),
        &deaths,
        &stalls,
    ))
}
