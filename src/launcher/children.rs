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
    /// CPU time the process used, user and system, s (from wait4's rusage).
    pub(super) cpu_s: Option<(f64, f64)>,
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
            self.cpu_s = Some((secs(usage.ru_utime), secs(usage.ru_stime)));
            true
        } else {
            r < 0
        }
    }
    pub(super) fn signal_it(&self, sig: i32) {
        if self.running() {
            // Our own child, not reaped yet; a checked pid (never a group, never everyone).
            if let Some(p) = shoal_runtime::liveness::Pid::new(self.pid as i64) {
                p.signal(sig);
            }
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

    /// Has any child of the launcher ended and not been reaped yet? One `waitid` that reaps
    /// nothing (WNOWAIT), so that the watch loop calls `wait4` on each child only when one
    /// has ended, not every child every 5 ms.
    pub(super) fn any_child_ended() -> bool {
        // SAFETY: waitid with a zeroed siginfo it fills; WNOWAIT leaves the child waitable.
        let mut info: libc::siginfo_t = unsafe { std::mem::zeroed() };
        let r = unsafe {
            libc::waitid(
                libc::P_ALL,
                0,
                &mut info,
                libc::WEXITED | libc::WNOHANG | libc::WNOWAIT,
            )
        };
        // An error (no children left) also means: look.
        // SAFETY: si_pid is set by a successful waitid (0 if no child is waitable).
        r != 0 || unsafe { info.si_pid() } != 0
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
    /// The wall-clock pace of the run (`--realtime`, or 1 with `--view`), if paced.
    pub(super) realtime: Option<f64>,
    /// `-q`: the nodes' stdout (and so their external processes') goes nowhere.
    pub(super) quiet: bool,
}

impl ChildCommand<'_> {
    /// `shoal SUBCOMMAND...` with the shared arguments after it. The child ignores SIGHUP
    /// (a closed terminal sends it to the whole job): the launcher stops the fleet with
    /// SIGTERM then, so that every child writes what it has (issue 24).
    pub(super) fn command(&self, subcommand: &[&str]) -> Command {
        use std::os::unix::process::CommandExt;
        let mut cmd = Command::new(&self.exe);
        // SAFETY: between fork and exec only signal(2), async-signal-safe, runs; an ignored
        // disposition survives exec.
        unsafe {
            cmd.pre_exec(|| {
                libc::signal(libc::SIGHUP, libc::SIG_IGN);
                Ok(())
            });
        }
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
        if let Some(f) = self.realtime {
            cmd.arg("--realtime").arg(f.to_string());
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

/// The start gate of the node processes (start-up in parallel with the emulator's): a pipe
/// whose read end every child inherits (its number in `SHOAL_START_FD`). A node process does
/// its own start-up (exec, the scenario, its runner), then reads one byte before it opens its
/// ports; the launcher writes one byte per node once the emulator has said READY (its
/// services exist). Its write end is the launcher's alone: if the launcher dies, the nodes read
/// end-of-file and exit.
pub(super) struct StartGate {
    read: std::os::fd::OwnedFd,
    write: Option<std::fs::File>,
}

impl StartGate {
    pub(super) fn new() -> Result<Self, String> {
        use std::os::fd::FromRawFd;
        let mut fds = [0; 2];
        // Both ends close on exec, so that no other process ever inherits them (the read end is
        // handed to each node process by `start_nodes`' pre_exec, the write end to nobody: a
        // node then sees end-of-file as soon as the launcher is gone).
        // SAFETY: pipe2(2) writes two new descriptors into `fds`.
        if unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) } != 0 {
            return Err(format!("start gate: {}", std::io::Error::last_os_error()));
        }
        // SAFETY: the descriptors were just created and are ours alone.
        let (read, write) = unsafe {
            (
                std::os::fd::OwnedFd::from_raw_fd(fds[0]),
                std::fs::File::from_raw_fd(fds[1]),
            )
        };
        Ok(Self {
            read,
            write: Some(write),
        })
    }

    /// The read end, for `SHOAL_START_FD`.
    fn raw_fd(&self) -> i32 {
        use std::os::fd::AsRawFd;
        self.read.as_raw_fd()
    }

    /// Let `n` node processes through.
    pub(super) fn open(&mut self, n: usize) -> Result<(), String> {
        use std::io::Write;
        if let Some(mut w) = self.write.take() {
            w.write_all(&vec![1u8; n])
                .map_err(|e| format!("start gate: {e}"))?;
        }
        Ok(())
    }
}

/// Start the emulator; its READY line is awaited by [`await_ready`], so that the node
/// processes start meanwhile.
pub(super) fn start_emulator(
    cmd: &ChildCommand,
) -> Result<(Children, Option<std::process::ChildStdout>), String> {
    let mut child = cmd
        .command(&["__emulator"])
        .stdout(Stdio::piped())
        .spawn()
        .map_err(|e| format!("cannot start the emulator: {e}"))?;
    let (_, emulator_progress) = std::sync::mpsc::channel();
    let children = Children {
        procs: vec![started("emulator".into(), "emulator", child.id())],
        emulator_progress,
        first_tick: None,
    };
    Ok((children, child.stdout.take()))
}

/// Wait for the emulator's READY line (its services exist), at most the start-up timeout, then
/// follow its progress lines. On failure (no READY: the emulator ended, said something else, or
/// hung) every child is killed and reaped and the run's IPC files are removed.
pub(super) fn await_ready(
    children: &mut Children,
    cmd: &ChildCommand,
    stdout: Option<std::process::ChildStdout>,
) -> Result<(), String> {
    let (tell, emulator_progress) = std::sync::mpsc::channel();
    children.emulator_progress = emulator_progress;
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let Some(o) = stdout else {
        return Err(abandon(
            children,
            cmd,
            "the channel emulator has no stdout".into(),
        ));
    };
    // The pipe stays open for the emulator's whole life (a closed one would fail its
    // progress lines); the thread ends with it.
    std::thread::spawn(move || {
        let mut lines = std::io::BufReader::new(o).lines();
        let ready = lines
            .next()
            .is_some_and(|l| l.is_ok_and(|l| l.trim() == "READY"));
        let _ = ready_tx.send(ready);
        if !ready {
            return;
        }
        for line in lines {
            let Ok(line) = line else { break };
            if let Some(p) = Progress::parse(&line) {
                if tell.send(p).is_err() {
                    break;
                }
            }
        }
    });
    let timeout = shoal_runtime::emulator_process::STARTUP_TIMEOUT;
    let why = match ready_rx.recv_timeout(timeout) {
        Ok(true) => return Ok(()),
        Err(std::sync::mpsc::RecvTimeoutError::Timeout) => format!(
            "the channel emulator did not get its services ready within {} s",
            timeout.as_secs()
        ),
        Ok(false) | Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
            std::thread::sleep(Duration::from_millis(50));
            children.procs[0].poll();
            format!(
                "the channel emulator did not start ({})",
                children.emulator().how()
            )
        }
    };
    Err(abandon(children, cmd, why))
}

/// A start-up that cannot go on: kill and reap every child started so far, remove the run's
/// iceoryx2 files, and hand back `why` (nothing is left behind).
pub(super) fn abandon(children: &mut Children, cmd: &ChildCommand, why: String) -> String {
    children.signal_all(libc::SIGKILL);
    children.wait_all(Duration::from_secs(2));
    cleanup_run(cmd.ipc);
    why
}

/// Start one process per node. If one cannot start, every child is killed and reaped and the
/// run's IPC files are removed.
pub(super) fn start_nodes(
    children: &mut Children,
    cmd: &ChildCommand,
    s: &crate::scenario::Scenario,
    gate: &StartGate,
) -> Result<(), String> {
    use std::os::unix::process::CommandExt;
    let gate_fd = gate.raw_fd();
    let emulator_pid = children.emulator().pid.to_string();
    for (i, name) in s.node_names().iter().enumerate() {
        let index = i.to_string();
        let mut command = cmd.command(&["__node", "--index", &index]);
        if cmd.quiet {
            command.stdout(Stdio::null());
        }
        command.args(["--emulator-pid", &emulator_pid]).env(
            shoal_runtime::node_process::START_FD_ENV,
            gate_fd.to_string(),
        );
        // SAFETY: between fork and exec only fcntl(2), async-signal-safe, runs: the node (and
        // only it) keeps the gate's read end across exec.
        unsafe {
            command.pre_exec(move || {
                if libc::fcntl(gate_fd, libc::F_SETFD, 0) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        match command.spawn() {
            Ok(c) => {
                children
                    .procs
                    .push(started(name.clone(), crate::fleet::node_kind(s, i), c.id()))
            }
            Err(e) => {
                return Err(abandon(
                    children,
                    cmd,
                    format!("cannot start node {name}: {e}"),
                ))
            }
        }
    }
    Ok(())
}
