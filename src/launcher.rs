//! `shoal run`: start one emulator process and one process per node, watch them, reap them,
//! clean up after them, and write the run's outputs.

use crate::report;
use crate::scenario::Loaded;
use serde_json::json;
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::run::RunOptions;
use shoal_runtime::exit;

const SHM_DIR: &str = "/dev/shm";
const SHM_TAG: &str = "iox2_shoal_";

fn ipc_root_base() -> PathBuf {
    std::env::temp_dir().join("shoal-iox2")
}

/// This run's iceoryx2 prefix and root: unique per launcher process and run.
fn run_ipc() -> shoal_runtime::transport::RunIpc {
    let pid = std::process::id();
    let nonce = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    let id = format!("{pid}_{nonce:x}");
    shoal_runtime::transport::RunIpc {
        prefix: format!("{SHM_TAG}{id}_"),
        root: ipc_root_base().join(&id).display().to_string(),
    }
}

fn pid_alive(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

/// Remove what runs whose launcher is gone left in /dev/shm and under the root base.
pub fn cleanup_stale() {
    let owner = |id: &str| id.split('_').next().and_then(|p| p.parse::<u32>().ok());
    if let Ok(dir) = std::fs::read_dir(SHM_DIR) {
        for e in dir.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if let Some(rest) = name.strip_prefix(SHM_TAG) {
                if owner(rest).is_some_and(|p| !pid_alive(p)) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
    if let Ok(dir) = std::fs::read_dir(ipc_root_base()) {
        for e in dir.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if owner(&name).is_some_and(|p| !pid_alive(p)) {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
}

fn cleanup_run(ipc: &shoal_runtime::transport::RunIpc) {
    if let Ok(dir) = std::fs::read_dir(SHM_DIR) {
        for e in dir.flatten() {
            if e.file_name().to_string_lossy().starts_with(&ipc.prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    let _ = std::fs::remove_dir_all(&ipc.root);
}

struct Proc {
    name: String,
    role: &'static str,
    pid: i32,
    started: Instant,
    ended: Option<Instant>,
    status: Option<i32>,
    max_rss_kib: Option<i64>,
}

impl Proc {
    fn exit_code(&self) -> Option<i32> {
        self.status
            .filter(|s| libc::WIFEXITED(*s))
            .map(|s| libc::WEXITSTATUS(s))
    }
    fn signal(&self) -> Option<i32> {
        self.status
            .filter(|s| libc::WIFSIGNALED(*s))
            .map(|s| libc::WTERMSIG(s))
    }
    fn running(&self) -> bool {
        self.status.is_none()
    }
    /// Reap without blocking; true if it has ended.
    fn poll(&mut self) -> bool {
        if self.status.is_some() {
            return true;
        }
        let mut status = 0;
        // SAFETY: plain FFI calls on our own child's pid with valid out-pointers.
        let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
        let r = unsafe { libc::wait4(self.pid, &mut status, libc::WNOHANG, &mut usage) };
        if r == self.pid {
            self.status = Some(status);
            self.ended = Some(Instant::now());
            self.max_rss_kib = Some(usage.ru_maxrss);
            true
        } else {
            r < 0
        }
    }
    fn signal_it(&self, sig: i32) {
        if self.running() {
            // SAFETY: signalling our own child, which we have not reaped yet.
            unsafe { libc::kill(self.pid, sig) };
        }
    }
    fn how(&self) -> String {
        match (self.exit_code(), self.signal()) {
            (Some(c), _) => format!("exited with code {c}"),
            (_, Some(s)) => format!("killed by signal {s}"),
            _ => "still running".into(),
        }
    }
}

/// Run a validated scenario as a fleet of processes (the output folder is prepared).
/// Returns the exit code.
pub fn launch(loaded: &Loaded, opts: &RunOptions) -> Result<i32, String> {
    let out = &opts.out;
    cleanup_stale();
    let s = &loaded.scenario;
    let ipc = run_ipc();
    let sigint = Arc::new(AtomicBool::new(false));
    let sigterm = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGINT, sigint.clone())
        .map_err(|e| e.to_string())?;
    signal_hook::flag::register(signal_hook::consts::SIGTERM, sigterm.clone())
        .map_err(|e| e.to_string())?;
    let exe = std::env::current_exe().map_err(|e| format!("cannot find the shoal binary: {e}"))?;
    let wall0 = Instant::now();
    let realtime = if opts.view.is_some() {
        opts.realtime.or(Some(1.0))
    } else {
        opts.realtime
    };
    let common = |cmd: &mut Command| {
        cmd.arg("--out")
            .arg(out)
            .arg("--prefix")
            .arg(&ipc.prefix)
            .arg("--root")
            .arg(&ipc.root);
        if opts.view.is_some() {
            cmd.arg("--view");
        }
    };

    let mut procs: Vec<Proc> = Vec::new();
    let mut emu = Command::new(&exe);
    emu.arg("__emulator");
    common(&mut emu);
    if let Some(f) = realtime {
        emu.arg("--realtime").arg(f.to_string());
    }
    let mut child = emu
        .stdout(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start the emulator: {e}"))?;
    procs.push(Proc {
        name: "emulator".into(),
        role: "emulator",
        pid: child.id() as i32,
        started: Instant::now(),
        ended: None,
        status: None,
        max_rss_kib: None,
    });
    let mut line = String::new();
    let ready = child
        .stdout
        .take()
        .map(|o| std::io::BufReader::new(o).read_line(&mut line).is_ok() && line.trim() == "READY")
        .unwrap_or(false);
    if !ready {
        std::thread::sleep(Duration::from_millis(50));
        procs[0].poll();
        cleanup_run(&ipc);
        return Err(format!(
            "the channel emulator did not start ({})",
            procs[0].how()
        ));
    }
    for (i, name) in s.node_names().iter().enumerate() {
        let mut cmd = Command::new(&exe);
        cmd.arg("__node").arg("--index").arg(i.to_string());
        common(&mut cmd);
        match cmd.spawn() {
            Ok(c) => procs.push(Proc {
                name: name.clone(),
                role: if i < s.vehicles.len() {
                    "vehicle"
                } else {
                    "target"
                },
                pid: c.id() as i32,
                started: Instant::now(),
                ended: None,
                status: None,
                max_rss_kib: None,
            }),
            Err(e) => {
                for p in &procs {
                    p.signal_it(libc::SIGKILL);
                }
                wait_all(&mut procs, Duration::from_secs(2));
                cleanup_run(&ipc);
                return Err(format!("cannot start node {name}: {e}"));
            }
        }
    }

    // The live view: odometry and counters from iceoryx2, served over HTTP by its own thread.
    let view_stop = Arc::new(AtomicBool::new(false));
    let mut viewer = None;
    if let Some(port) = opts.view {
        let node = ipc.create_node("shoal-viewer")?;
        let odo = (0..s.node_count())
            .map(|i| shoal_runtime::transport::odometry_subscriber(&node, i))
            .collect::<Result<Vec<_>, _>>()?;
        let status = shoal_runtime::transport::status_subscriber(&node)?;
        let control = shoal_runtime::transport::control_publisher(&node)?;
        let state = Arc::new(Mutex::new(crate::view::ViewState {
            names: s.node_names(),
            kinds: (0..s.node_count())
                .map(|i| {
                    if i < s.vehicles.len() {
                        "vehicle"
                    } else {
                        "target"
                    }
                })
                .collect(),
            odometry: vec![None; s.node_count()],
            dead: vec![false; s.node_count()],
            paths: crate::fleet::drawn_paths(s)
                .iter()
                .map(|(_, p)| p.to_json())
                .collect(),
            ..Default::default()
        }));
        let (port, handle) = crate::view::serve(port, state.clone(), view_stop.clone())
            .map_err(|e| format!("live view: {e}"))?;
        println!("live view: http://127.0.0.1:{port}/");
        let _ = std::io::Write::flush(&mut std::io::stdout());
        viewer = Some((node, odo, status, control, state, handle));
    }
    // Watch the children until the emulator is done, a signal comes, or the emulator dies.
    let mut signal_exit = None;
    let mut announced = vec![false; procs.len()];
    loop {
        for (k, p) in procs.iter_mut().enumerate() {
            let ended = p.poll();
            if k > 0 && ended && !announced[k] && p.exit_code() != Some(0) {
                announced[k] = true;
                if !opts.quiet {
                    eprintln!(
                        "shoal: node {} {}; the fleet goes on without it",
                        p.name,
                        p.how()
                    );
                }
            }
        }
        if sigint.load(Ordering::Relaxed) || sigterm.load(Ordering::Relaxed) {
            signal_exit = Some(if sigterm.load(Ordering::Relaxed) {
                exit::SIGTERM
            } else {
                exit::SIGINT
            });
            for p in &procs {
                p.signal_it(libc::SIGTERM);
            }
            break;
        }
        if let Some((_, odo, status, control, state, _)) = &viewer {
            let mut st = state.lock().unwrap();
            for (i, sub) in odo.iter().enumerate() {
                if let Some(o) = shoal_runtime::transport::latest(sub) {
                    st.odometry[i] = Some(o);
                }
                st.dead[i] = !procs[i + 1].running() && procs[i + 1].exit_code() != Some(0);
            }
            if let Some(x) = shoal_runtime::transport::latest(status) {
                st.status = Some(x);
            }
            if let Some(f) = st.pending_factor.take() {
                if let Ok(sample) = control.loan_uninit() {
                    let _ = sample.write_payload(f).send();
                }
            }
        }
        if !procs[0].running() {
            break;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    // The emulator has ended (or we asked everyone to): nodes end on Stop, on SIGTERM, or on
    // noticing the emulator is gone. Give them a moment, then make sure.
    wait_all(
        &mut procs,
        Duration::from_secs(if signal_exit.is_some() { 2 } else { 5 }),
    );
    for p in &procs {
        p.signal_it(libc::SIGKILL);
    }
    wait_all(&mut procs, Duration::from_secs(2));
    if let Some((node, odo, status, control, state, handle)) = viewer.take() {
        state.lock().unwrap().finished = true;
        view_stop.store(true, Ordering::Relaxed);
        let _ = handle.join();
        drop((odo, status, control));
        drop(node);
    }
    cleanup_run(&ipc);

    let emulator_ok = procs[0].exit_code() == Some(0);
    let emulator_signalled = matches!(procs[0].exit_code(), Some(130) | Some(143));
    let deaths: Vec<(String, String)> = procs[1..]
        .iter()
        .filter(|p| {
            p.exit_code() != Some(0)
                && !(signal_exit.is_some() && matches!(p.exit_code(), Some(130) | Some(143)))
        })
        .map(|p| (p.name.clone(), p.how()))
        .collect();
    // What the processes wrote, read once for the summary and the figures.
    let parts = crate::rundata::Parts::read(out, s);
    let data = crate::rundata::RunData::read(out, s, &parts);
    let summary = crate::run::write_outputs(out, s, &deaths, &parts, &data, opts)?;
    let wall = wall0.elapsed().as_secs_f64();
    let processes = json!({
        "mode": "multi-process",
        "launcher_pid": std::process::id(),
        "iceoryx2_prefix": ipc.prefix,
        "iceoryx2_root": ipc.root,
        "realtime": realtime,
        "view": opts.view.is_some(),
        "out": out.display().to_string(),
        "wall_s": wall,
        "processes": procs.iter().map(|p| json!({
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
    .map_err(|e| format!("processes.json: {e}"))?;
    if !opts.quiet {
        print!("{}", report::table(&summary));
        println!("outputs in {}", out.display());
    }
    if let Some(code) = signal_exit {
        eprintln!(
            "shoal: interrupted; children stopped, partial outputs in {}",
            out.display()
        );
        return Ok(code);
    }
    if !emulator_ok && !emulator_signalled {
        eprintln!(
            "shoal: the channel emulator {}; the fleet was stopped",
            procs[0].how()
        );
        return Ok(exit::EMULATOR_DIED);
    }
    if !deaths.is_empty() {
        for (n, how) in &deaths {
            eprintln!("shoal: node {n} {how}");
        }
        return Ok(exit::NODE_DIED);
    }
    Ok(exit::OK)
}

fn wait_all(procs: &mut [Proc], limit: Duration) {
    let t0 = Instant::now();
    while procs
        .iter_mut()
        .map(|p| p.poll())
        .filter(|done| !done)
        .count()
        > 0
        && t0.elapsed() < limit
    {
        std::thread::sleep(Duration::from_millis(5));
    }
}
