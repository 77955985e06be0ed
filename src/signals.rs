//! SIGINT, SIGTERM and SIGHUP for the processes that own a run or a sweep (the launcher, the
//! in-process runner, `shoal sweep`): noted rather than acted on, so that their loops stop the
//! work, write what was done and clean up. SIGHUP (a closed terminal, a dropped ssh) is treated
//! as SIGTERM (issue 24), unless it was ignored when Shoal started (`nohup`): then it stays so.

use shoal_runtime::exit;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

pub struct Signals {
    sigint: Arc<AtomicBool>,
    sigterm: Arc<AtomicBool>,
    sighup: Arc<AtomicBool>,
    /// Standard output and error were terminals when the process started.
    terminals: [bool; 2],
    muted: AtomicBool,
}

/// Is `sig` ignored (SIG_IGN) in this process now?
fn ignored(sig: i32) -> bool {
    // SAFETY: sigaction with a null new action only reads the current one into `old`.
    let mut old: libc::sigaction = unsafe { std::mem::zeroed() };
    let r = unsafe { libc::sigaction(sig, std::ptr::null(), &mut old) };
    r == 0 && old.sa_sigaction == libc::SIG_IGN
}

impl Signals {
    pub fn register() -> Result<Signals, String> {
        use std::io::IsTerminal;
        let s = Signals {
            sigint: Arc::new(AtomicBool::new(false)),
            sigterm: Arc::new(AtomicBool::new(false)),
            sighup: Arc::new(AtomicBool::new(false)),
            terminals: [
                std::io::stdout().is_terminal(),
                std::io::stderr().is_terminal(),
            ],
            muted: AtomicBool::new(false),
        };
        let mut flags = vec![
            (signal_hook::consts::SIGINT, &s.sigint),
            (signal_hook::consts::SIGTERM, &s.sigterm),
        ];
        if !ignored(libc::SIGHUP) {
            flags.push((signal_hook::consts::SIGHUP, &s.sighup));
        }
        for (sig, flag) in flags {
            signal_hook::flag::register(sig, flag.clone()).map_err(|e| e.to_string())?;
        }
        Ok(s)
    }

    /// The exit code the work ends with if a signal came (SIGTERM wins over SIGHUP, which
    /// wins over SIGINT). After a SIGHUP, standard output and error stop going to the
    /// terminal (see [`Signals::mute_lost_terminal`]).
    pub fn received(&self) -> Option<i32> {
        if self.sighup.load(Ordering::Relaxed) {
            self.mute_lost_terminal();
        }
        if self.sigterm.load(Ordering::Relaxed) {
            Some(exit::SIGTERM)
        } else if self.sighup.load(Ordering::Relaxed) {
            Some(exit::SIGHUP)
        } else if self.sigint.load(Ordering::Relaxed) {
            Some(exit::SIGINT)
        } else {
            None
        }
    }

    /// A hung-up terminal fails every write (EIO), and Rust's print macros panic on a failed
    /// write: the run would die before its summary. Standard output and error, where they were
    /// a terminal, go to /dev/null from now on (files and pipes are left alone).
    fn mute_lost_terminal(&self) {
        use std::os::fd::AsRawFd;
        if self.muted.swap(true, Ordering::Relaxed) {
            return;
        }
        let Ok(null) = std::fs::OpenOptions::new().write(true).open("/dev/null") else {
            return;
        };
        for (fd, was_terminal) in [1, 2].into_iter().zip(self.terminals) {
            if was_terminal {
                // SAFETY: dup2 onto our own standard descriptor from a descriptor we hold.
                unsafe { libc::dup2(null.as_raw_fd(), fd) };
            }
        }
    }
}

/// The name of the signal behind an exit code of [`Signals::received`].
pub fn name(code: i32) -> &'static str {
    match code {
        exit::SIGHUP => "SIGHUP",
        exit::SIGTERM => "SIGTERM",
        _ => "SIGINT",
    }
}
