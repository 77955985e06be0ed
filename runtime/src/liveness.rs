//! Liveness and progress of a run's processes, for the waits of the emulator and the nodes.
//!
//! * Liveness (issue 14): a peer whose pid is known is watched through a pidfd, which turns
//!   readable when the process ends; one `poll(2)` with no timeout tells, no file is opened and
//!   nothing is listed. Waits check it only once their wait has really timed out by wall time.
//! * Progress (issue 12): [`StallClock`] is the wall-clock deadline by which a process must
//!   show progress (a report, a window) or be declared stalled; time spent pacing to the wall
//!   clock extends it, and time in which the watchdog itself did not run (a suspended run)
//!   does not count (issue 24). [`Progress`] is what the emulator tells the launcher on its stdout, so
//!   that the launcher can tell a stalled emulator from one waiting on a stalled node.

use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::time::{Duration, Instant};

/// A process id that can be signalled safely: 1 to `i32::MAX`. `kill(2)` reads 0 as "my process
/// group" and a negative pid as a group, or -1 as every process the user may signal; a pid of
/// 0 or above `i32::MAX` (read as negative) taken from a hello would let it kill them all
/// (issue 24). Every signal Shoal sends by pid goes through this type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pid(i32);

impl Pid {
    /// The pid, if it names one process (1 to `i32::MAX`).
    pub fn new(pid: i64) -> Option<Self> {
        (1..=i32::MAX as i64)
            .contains(&pid)
            .then_some(Self(pid as i32))
    }

    pub fn get(self) -> i32 {
        self.0
    }

    /// `kill(pid, sig)`, to this one process only. Returns whether it was sent.
    pub fn signal(self, sig: i32) -> bool {
        // SAFETY: plain kill(2) of one positive pid.
        unsafe { libc::kill(self.0, sig) == 0 }
    }
}

impl std::fmt::Display for Pid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

/// The pid, checked to name a live sibling of this process: one its own parent (the launcher)
/// started, which is what every peer of a run is (the emulator and each node are children of
/// the launcher). `what` names the pid's source in the error.
pub fn sibling(pid: i64, what: &str) -> Result<Watched, String> {
    let Some(p) = Pid::new(pid) else {
        return Err(format!(
            "{what} gives pid {pid}, which is no process id (allowed 1 to {})",
            i32::MAX
        ));
    };
    if p.get() as u32 == std::process::id() {
        return Err(format!("{what} gives pid {p}, which is this process's own"));
    }
    let w = Watched::new(p);
    // The parent is read after the pidfd is open, and the process checked alive after that: so
    // the parent read is that of the process the pidfd holds, not of one that reused its pid.
    let parent = std::fs::read_to_string(format!("/proc/{p}/stat"))
        .ok()
        .and_then(|s| {
            // After the command's closing parenthesis: state, then the parent's pid.
            let rest = &s[s.rfind(')')? + 1..];
            rest.split_whitespace().nth(1)?.parse::<i64>().ok()
        });
    if w.has_ended() {
        return Err(format!(
            "{what} gives pid {p}, and no such process is alive"
        ));
    }
    // SAFETY: getppid has no preconditions.
    let ours = unsafe { libc::getppid() } as i64;
    match parent {
        Some(pp) if pp == ours => Ok(w),
        Some(pp) => Err(format!(
            "{what} gives pid {p}, which is not a process of this run (its parent is {pp}, not the launcher {ours})"
        )),
        None => Err(format!(
            "{what} gives pid {p}, which cannot be checked (no /proc/{p}/stat)"
        )),
    }
}

/// A process watched by pid: through a pidfd where the kernel has them (Linux ≥ 5.3), else
/// through `kill(pid, 0)`.
#[derive(Debug)]
pub struct Watched {
    pid: Pid,
    pidfd: Option<OwnedFd>,
}

impl Watched {
    pub fn new(pid: Pid) -> Self {
        // SAFETY: pidfd_open takes a pid and flags and returns a new file descriptor or -1.
        let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid.get(), 0) };
        let pidfd = (fd >= 0).then(|| {
            // SAFETY: `fd` is a descriptor we just opened and own alone.
            unsafe { OwnedFd::from_raw_fd(fd as i32) }
        });
        Self { pid, pidfd }
    }

    pub fn pid(&self) -> Pid {
        self.pid
    }

    /// Has the process ended (exited or been killed, reaped or not)? A stopped process has not.
    pub fn has_ended(&self) -> bool {
        match &self.pidfd {
            Some(fd) => {
                let mut p = libc::pollfd {
                    fd: fd.as_raw_fd(),
                    events: libc::POLLIN,
                    revents: 0,
                };
                // SAFETY: one valid pollfd, no timeout.
                let r = unsafe { libc::poll(&mut p, 1, 0) };
                r > 0 && p.revents != 0
            }
            None => {
                !self.pid.signal(0)
                    && std::io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH)
            }
        }
    }

    /// SIGKILL the process (through its pidfd when there is one, so never another process
    /// that reused the pid).
    pub fn kill(&self) {
        match &self.pidfd {
            // SAFETY: pidfd_send_signal on our own descriptor, no siginfo, no flags.
            Some(fd) => unsafe {
                libc::syscall(
                    libc::SYS_pidfd_send_signal,
                    fd.as_raw_fd(),
                    libc::SIGKILL,
                    std::ptr::null::<libc::siginfo_t>(),
                    0,
                );
            },
            None => {
                self.pid.signal(libc::SIGKILL);
            }
        }
    }
}

/// The wall-clock deadline by which a process must make progress (None: no watchdog).
///
/// The clock counts only wall time in which the watchdog itself ran: each look adds the time
/// since the previous look, but at most [`StallClock::max_step`]. A watchdog that was not
/// scheduled for much longer than its period (its process stopped by Ctrl-Z or SIGSTOP, or
/// the machine suspended) counts that gap as one step, so that on resume it does not take a
/// peer that was stopped with it, or that ran on while it was stopped, for stalled. A peer
/// that makes no progress while the watchdog runs is still caught after the timeout.
#[derive(Debug, Clone, Copy)]
pub struct StallClock {
    timeout: Option<Duration>,
    /// Wall time counted since the last progress.
    watched: Duration,
    /// Legitimate waits (pacing) announced since the last progress.
    allowance: Duration,
    last_look: Instant,
}

impl StallClock {
    /// A clock that expires `timeout` of watched time after now (never, for None).
    pub fn new(timeout: Option<Duration>) -> Self {
        Self {
            timeout,
            watched: Duration::ZERO,
            allowance: Duration::ZERO,
            last_look: Instant::now(),
        }
    }
    /// Progress was made now: the deadline is `timeout` from now.
    pub fn progress(&mut self) {
        self.look();
        self.watched = Duration::ZERO;
        self.allowance = Duration::ZERO;
    }
    /// A legitimate wait of `d` (pacing to the wall clock) is not a stall: push the deadline.
    pub fn extend(&mut self, d: Duration) {
        self.allowance = self.allowance.saturating_add(d);
    }
    /// The most one look counts: half the timeout, at most 1 s. Every watchdog looks more
    /// often (the launcher every 5 ms, the emulator every 100 to 200 ms; timeouts are at
    /// least 0.5 s, so a step is at least 250 ms), so only a watchdog that was itself not
    /// running loses time, and one suspension alone never makes a stall.
    pub fn max_step(&self) -> Duration {
        self.timeout.map_or(Duration::from_secs(1), |t| {
            (t / 2).min(Duration::from_secs(1))
        })
    }
    /// Count the time since the last look; true if the watchdog's own process was not
    /// scheduled for longer than [`StallClock::max_step`] (suspended).
    pub fn look(&mut self) -> bool {
        let now = Instant::now();
        let step = now.saturating_duration_since(self.last_look);
        self.last_look = now;
        let max = self.max_step();
        self.watched = self.watched.saturating_add(step.min(max));
        step > max
    }
    /// Has the peer made no progress for the timeout (plus the announced waits) of watched
    /// time? Counts the time since the last look first.
    pub fn expired(&mut self) -> bool {
        self.look();
        self.timeout
            .is_some_and(|t| self.watched >= t.saturating_add(self.allowance))
    }
    pub fn timeout(&self) -> Option<Duration> {
        self.timeout
    }
}

/// One line the emulator writes on its stdout for the launcher after `READY`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Progress {
    /// The emulator is working (at simulated tick `tick`) and is about to pace for
    /// `pacing_s` s of wall time, which is not a stall.
    Alive { tick: u64, pacing_s: f64 },
    /// Node `node` made no progress for the stall timeout (window at `t_s`) and was killed.
    Stalled { node: usize, t_s: f64 },
    /// Every node has said hello: tick 0 starts now (the launcher times start-up by it).
    Started,
}

impl Progress {
    pub fn line(&self) -> String {
        match self {
            Progress::Alive { tick, pacing_s } => format!("alive {tick} {pacing_s}\n"),
            Progress::Stalled { node, t_s } => format!("stalled {node} {t_s}\n"),
            Progress::Started => "started\n".into(),
        }
    }
    pub fn parse(line: &str) -> Option<Self> {
        if line.trim() == "started" {
            return Some(Progress::Started);
        }
        let mut w = line.split_whitespace();
        match (w.next()?, w.next()?, w.next()?) {
            ("alive", a, b) => Some(Progress::Alive {
                tick: a.parse().ok()?,
                pacing_s: b.parse().ok()?,
            }),
            ("stalled", a, b) => Some(Progress::Stalled {
                node: a.parse().ok()?,
                t_s: b.parse().ok()?,
            }),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_child_is_alive_while_stopped_and_ended_once_killed() {
        let mut child = std::process::Command::new("sleep")
            .arg("30")
            .spawn()
            .unwrap();
        let w = Watched::new(Pid::new(child.id() as i64).unwrap());
        assert!(!w.has_ended());
        // SAFETY: stopping our own child.
        unsafe { libc::kill(child.id() as i32, libc::SIGSTOP) };
        std::thread::sleep(Duration::from_millis(50));
        assert!(!w.has_ended(), "a stopped process is alive");
        w.kill();
        let status = child.wait().unwrap();
        assert_eq!(
            std::os::unix::process::ExitStatusExt::signal(&status),
            Some(9)
        );
        assert!(w.has_ended());
    }

    /// Look every `period` until `limit`; whether the clock expired.
    fn watch(c: &mut StallClock, period: Duration, limit: Duration) -> bool {
        let t0 = Instant::now();
        while t0.elapsed() < limit {
            if c.expired() {
                return true;
            }
            std::thread::sleep(period);
        }
        false
    }

    #[test]
    fn pids_that_would_signal_a_group_or_everyone_are_no_pids() {
        for bad in [0, -1, -42, i32::MAX as i64 + 1, u32::MAX as i64] {
            assert_eq!(Pid::new(bad), None, "{bad}");
        }
        assert_eq!(Pid::new(1).map(Pid::get), Some(1));
        assert_eq!(Pid::new(i32::MAX as i64).map(Pid::get), Some(i32::MAX));
    }

    #[test]
    fn a_hello_pid_must_be_a_live_sibling() {
        // Our parent's children are our siblings; our own children are not.
        for bad in [0, -1, u32::MAX as i64, i32::MAX as i64 + 1] {
            let e = sibling(bad, "the hello").unwrap_err();
            assert!(e.contains("no process id"), "{e}");
        }
        let e = sibling(std::process::id() as i64, "the hello").unwrap_err();
        assert!(e.contains("own"), "{e}");
        let mut child = std::process::Command::new("sleep")
            .arg("30")
            .spawn()
            .unwrap();
        let e = sibling(child.id() as i64, "the hello").unwrap_err();
        assert!(e.contains("not a process of this run"), "{e}");
        child.kill().unwrap();
        child.wait().unwrap();
        let e = sibling(child.id() as i64, "the hello").unwrap_err();
        assert!(
            e.contains("alive") || e.contains("cannot be checked"),
            "{e}"
        );
    }

    #[test]
    fn a_stall_clock_expires_after_its_timeout_and_pacing_extends_it() {
        let ms = Duration::from_millis;
        let mut c = StallClock::new(Some(ms(200)));
        assert!(!c.expired());
        c.extend(ms(300));
        assert!(
            !watch(&mut c, ms(5), ms(400)),
            "the paced time is not a stall"
        );
        assert!(watch(&mut c, ms(5), ms(400)));
        c.progress();
        assert!(!c.expired());
        assert!(!StallClock::new(None).expired());
    }

    #[test]
    fn a_watchdog_that_was_itself_suspended_counts_the_gap_as_one_step() {
        let ms = Duration::from_millis;
        let mut c = StallClock::new(Some(ms(400)));
        assert_eq!(c.max_step(), ms(200));
        // Not looked at for three timeouts (its process stopped): one step of 200 ms counted.
        std::thread::sleep(ms(1200));
        assert!(!c.expired(), "its own suspension is no stall of the peer");
        // Watched while it runs, the peer's silence is a stall within the timeout.
        let t0 = Instant::now();
        assert!(watch(&mut c, ms(5), ms(1000)));
        assert!(t0.elapsed() < ms(1000), "{:?}", t0.elapsed());
        let mut d = StallClock::new(Some(ms(400)));
        std::thread::sleep(ms(300));
        assert!(d.look(), "a gap past max_step is a suspension");
        assert!(!d.look());
    }

    #[test]
    fn progress_lines_round_trip() {
        for p in [
            Progress::Alive {
                tick: 42,
                pacing_s: 0.25,
            },
            Progress::Stalled { node: 3, t_s: 12.5 },
            Progress::Started,
        ] {
            assert_eq!(Progress::parse(&p.line()), Some(p));
        }
        assert_eq!(Progress::parse("READY"), None);
    }
}
