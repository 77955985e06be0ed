//! The child processes of a run: how they are started, polled, signalled and reaped.

use super::ipc::cleanup_run;
use shoal_runtime::liveness::Progress;
use std::io::BufRead;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// One child process, and what processes.json records of it.
pub(super) struct Proc {
    pub(super) name: String,
    pub(super) role: &'static str,
    pub(super) pid: i32,
    pub(super) started: Instant,
    pub(super) ended: Option<Instant>,
    pub(super) status: Option<i32>,
    pub(super) max_rss_kib: Option<i64>,
    /// User plus system CPU time, s (from wait4).
    pub(super) cpu_s: Option<f64>,
}

impl Proc {
    pub(super) fn exit_code(&self) -> Option<i32> {
        self.status
            .filter(|s| libc::WIFEXITED(*s))
            .map(|s| libc::WEXITSTATUS(s))
    }
    pub(super) fn signal(&self) -> Option<i32> {
        self.status
            .filter(|s| libc::WIFSIGNALED(*s))
            .map(|s| libc::WTERMSIG(s))
    }
    pub(super) fn running(&self) -> bool {
        self.status.is_none()
    }
    /// Reap without blocking; true if it has ended.
    pub(super) fn poll(&mut self) -> bool {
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
            let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
            self.cpu_s = Some(secs(usage.ru_utime) + secs(usage.ru_stime));
            true
        } else {
            r < 0
        }
    }
    pub(super) fn signal_it(&self, sig: i32) {
        if self.running() {
            // SAFETY: signalling our own child, which we have not reaped yet.
            unsafe { libc::kill(self.pid, sig) };
        }
    }
    pub(super) fn how(&self) -> String {
        match (self.exit_code(), self.signal()) {
            (Some(c), _) => format!("exited with code {c}"),
            (_, Some(s)) => format!("killed by signal {s}"),
            _ => "still running".into(),
        }
    }
}

/// The child processes of a run, the emulator first, then one per node in index order (so
/// node `i` is `procs[i + 1]`).
pub(super) struct Children {
    pub(super) procs: Vec<Proc>,
    /// What the emulator says on its stdout after `READY` (its progress, the nodes it killed
    /// as stalled), read by a thread until the emulator ends.
    pub(super) emulator_progress: std::sync::mpsc::Receiver<Progress>,
    /// When the emulator said tick 0 starts (every node said hello).
    pub(super) first_tick: Option<Instant>,
}

impl Children {
    pub(super) fn emulator(&self) -> &Proc {
        &self.procs[0]
    }

    pub(super) fn nodes(&self) -> &[Proc] {
        &self.procs[1..]
    }

    pub(super) fn signal_all(&self, sig: i32) {
        for p in &self.procs {
            p.signal_it(sig);
        }
    }

    /// Reap until every child has ended or `limit` has passed.
    pub(super) fn wait_all(&mut self, limit: Duration) {
        let t0 = Instant::now();
        while self
            .procs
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

    /// Let the children end by themselves for `grace`, then kill what is left and reap it.
    pub(super) fn stop(&mut self, grace: Duration) {
        self.wait_all(grace);
        self.signal_all(libc::SIGKILL);
        self.wait_all(Duration::from_secs(2));
    }
}

/// What every child's command line shares: the binary, the output folder, the run's iceoryx2
/// prefix and root, and whether the live view is on.
pub(super) struct ChildCommand<'a> {
    pub(super) exe: PathBuf,
    pub(super) out: &'a Path,
    pub(super) ipc: &'a shoal_runtime::transport::RunIpc,
    pub(super) view: bool,
}

impl ChildCommand<'_> {
    /// `shoal SUBCOMMAND...` with the shared arguments after it.
    pub(super) fn command(&self, subcommand: &[&str]) -> Command {
        let mut cmd = Command::new(&self.exe);
        cmd.args(subcommand)
            .arg("--out")
            .arg(self.out)
            .arg("--prefix")
            .arg(&self.ipc.prefix)
            .arg("--root")
            .arg(&self.ipc.root);
        if self.view {
            cmd.arg("--view");
        }
        cmd
    }
}

/// A child just started.
pub(super) fn started(name: String, role: &'static str, pid: u32) -> Proc {
    Proc {
        name,
        role,
        pid: pid as i32,
        started: Instant::now(),
        ended: None,
        status: None,
        max_rss_kib: None,
        cpu_s: None,
    }
}

/// Start the emulator and wait for its READY line: the nodes may only start once its services
/// exist. On failure nothing is left running and the run's IPC files are removed.
pub(super) fn start_emulator(
    cmd: &ChildCommand,
    realtime: Option<f64>,
) -> Result<Children, String> {
    let mut emu = cmd.command(&["__emulator"]);
    if let Some(f) = realtime {
        emu.arg("--realtime").arg(f.to_string());
    }
    let mut child = emu
        .stdout(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start the emulator: {e}"))?;
    let (tell, emulator_progress) = std::sync::mpsc::channel();
    let mut children = Children {
        procs: vec![started("emulator".into(), "emulator", child.id())],
        emulator_progress,
        first_tick: None,
    };
    let mut line = String::new();
    let mut stdout = child.stdout.take().map(std::io::BufReader::new);
    let ready = stdout
        .as_mut()
        .is_some_and(|o| o.read_line(&mut line).is_ok() && line.trim() == "READY");
    if let Some(o) = stdout.filter(|_| ready) {
        // The pipe stays open for the emulator's whole life (a closed one would fail its
        // progress lines); the thread ends with it.
        std::thread::spawn(move || {
            for line in o.lines() {
                let Ok(line) = line else { break };
                if let Some(p) = Progress::parse(&line) {
                    if tell.send(p).is_err() {
                        break;
                    }
                }
            }
        });
    }
    if !ready {
        std::thread::sleep(Duration::from_millis(50));
        children.procs[0].poll();
        cleanup_run(cmd.ipc);
        return Err(format!(
            "the channel emulator did not start ({})",
            children.emulator().how()
        ));
    }
    Ok(children)
}

/// Start one process per node. If one cannot start, every child is killed and reaped and the
/// run's IPC files are removed.
pub(super) fn start_nodes(
    children: &mut Children,
    cmd: &ChildCommand,
    s: &crate::scenario::Scenario,
) -> Result<(), String> {
    let emulator_pid = children.emulator().pid.to_string();
    for (i, name) in s.node_names().iter().enumerate() {
        let index = i.to_string();
        match cmd
            .command(&["__node", "--index", &index])
            .args(["--emulator-pid", &emulator_pid])
            .spawn()
        {
            Ok(c) => {
                children
                    .procs
                    .push(started(name.clone(), crate::fleet::node_kind(s, i), c.id()))
            }
            Err(e) => {
                children.signal_all(libc::SIGKILL);
                children.wait_all(Duration::from_secs(2));
                cleanup_run(cmd.ipc);
                return Err(format!("cannot start node {name}: {e}"));
            }
        }
    }
    Ok(())
}
