//! Output folders that runs own: a unique default name, a lock while a run writes, and no
//! silent mixing with what an earlier run left.
//!
//! A run (or a sweep) claims its folder before it writes anything: the folder is created if
//! need be; an exclusive `flock` on `.shoal.lock` (which holds the owner's pid) refuses a
//! second writer while the first lives, and the kernel releases it however the first ends;
//! and a folder that already holds files is refused unless the user asked to `--force`, which
//! empties it first. The lock file is removed when the claim is dropped.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Name of the lock file inside a claimed folder.
pub const LOCK_FILE: &str = ".shoal.lock";

/// A folder this process owns until the claim is dropped: it holds an exclusive `flock` on
/// the lock file, which the kernel releases however the process ends (no stale locks).
#[derive(Debug)]
pub struct Claim {
    lock: PathBuf,
    _file: std::fs::File,
}

impl Drop for Claim {
    fn drop(&mut self) {
        // Unlink while still holding the lock: a waiter that opened this file finds it gone
        // (another inode at the path, or none) and tries again.
        let _ = std::fs::remove_file(&self.lock);
    }
}

/// Why a folder cannot be claimed; every case is bad input (exit code 2).
#[derive(Debug, Clone, PartialEq)]
pub struct ClaimError(pub String);

impl std::fmt::Display for ClaimError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// Claim `dir` for this process (see the module's documentation).
pub fn claim(dir: &Path, force: bool) -> Result<Claim, ClaimError> {
    let shown = dir.display();
    if dir.exists() && !dir.is_dir() {
        return Err(ClaimError(format!(
            "--out {shown}: is a file, not a folder"
        )));
    }
    std::fs::create_dir_all(dir).map_err(|e| ClaimError(format!("--out {shown}: {e}")))?;
    let lock = dir.join(LOCK_FILE);
    let file = take_lock(&lock, dir)?;
    let claim = Claim { lock, _file: file };
    let left = entries(dir)?;
    if !left.is_empty() {
        if !force {
            let some: Vec<String> = left.iter().take(3).map(|p| file_name(p)).collect();
            return Err(ClaimError(format!(
                "--out {shown}: the folder already holds {} entries ({}{}): give another --out, or --force to empty it first",
                left.len(),
                some.join(", "),
                if left.len() > 3 { ", ..." } else { "" }
            )));
        }
        for p in left {
            let gone = if p.is_dir() {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
            gone.map_err(|e| ClaimError(format!("--force: {}: {e}", p.display())))?;
        }
    }
    Ok(claim)
}

/// Claim `dir` without emptying it or refusing what it holds (a sweep resuming in its own
/// folder checks the contents itself): only the lock, so a second writer is still refused.
pub fn claim_to_resume(dir: &Path) -> Result<Claim, ClaimError> {
    if dir.exists() && !dir.is_dir() {
        return Err(ClaimError(format!(
            "--out {}: is a file, not a folder",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir)
        .map_err(|e| ClaimError(format!("--out {}: {e}", dir.display())))?;
    let lock = dir.join(LOCK_FILE);
    let file = take_lock(&lock, dir)?;
    Ok(Claim { lock, _file: file })
}

/// Lock the folder: open (or create) its lock file, take an exclusive `flock` without
/// waiting, and make sure the file is still the one at the path (a claim that ended may have
/// unlinked it in between). The owner's pid is written for the message a second run gets.
fn take_lock(lock: &Path, dir: &Path) -> Result<std::fs::File, ClaimError> {
    use std::os::unix::fs::MetadataExt;
    use std::os::unix::io::AsRawFd;
    let io = |e: std::io::Error| ClaimError(format!("{}: {e}", lock.display()));
    for _ in 0..100 {
        let mut f = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(lock)
            .map_err(io)?;
        // SAFETY: flock on a descriptor we own.
        if unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            let owner = std::fs::read_to_string(lock).unwrap_or_default();
            let owner = owner.trim();
            return Err(ClaimError(format!(
                "--out {}: in use by another shoal run{}; give another --out",
                dir.display(),
                if owner.is_empty() {
                    String::new()
                } else {
                    format!(" (pid {owner})")
                }
            )));
        }
        let same = std::fs::metadata(lock)
            .map(|m| m.ino() == f.metadata().map(|n| n.ino()).unwrap_or(0))
            .unwrap_or(false);
        if !same {
            continue;
        }
        f.set_len(0).map_err(io)?;
        writeln!(f, "{}", std::process::id()).map_err(io)?;
        return Ok(f);
    }
    Err(ClaimError(format!(
        "--out {}: could not take its lock",
        dir.display()
    )))
}

fn entries(dir: &Path) -> Result<Vec<PathBuf>, ClaimError> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| ClaimError(format!("--out {}: {e}", dir.display())))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.file_name().is_some_and(|n| n != LOCK_FILE))
        .collect();
    v.sort();
    Ok(v)
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// A default folder name that no other run takes: the scenario's name, the UTC time to the
/// millisecond and this process's id, e.g. `two-lines-20261215-170310.123-4242`.
pub fn default_name(prefix: &str) -> String {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    format!(
        "{prefix}-{}.{:03}-{}",
        utc_stamp(now.as_secs() as i64),
        now.subsec_millis(),
        std::process::id()
    )
}

/// `YYYYmmdd-HHMMSS` of a Unix time, UTC.
fn utc_stamp(secs: i64) -> String {
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + if m <= 2 { 1 } else { 0 };
    format!(
        "{y:04}{m:02}{d:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(tag: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("shoal-test-folder-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn dates_are_civil() {
        assert_eq!(utc_stamp(0), "19700101-000000");
        assert_eq!(utc_stamp(1_797_354_190), "20261215-170310");
    }

    #[test]
    fn a_held_folder_is_refused_and_a_stale_lock_taken_over() {
        let d = tmp("lock");
        let first = claim(&d, false).unwrap();
        let again = claim(&d, true).unwrap_err();
        assert!(again.0.contains("in use by another shoal run"), "{again}");
        drop(first);
        assert!(!d.join(LOCK_FILE).exists(), "the lock goes with its claim");
        // A lock file left by a process that is gone holds no flock: free to take.
        std::fs::write(d.join(LOCK_FILE), "12345\n").unwrap();
        drop(claim(&d, false).unwrap());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn leftovers_are_refused_unless_forced_away() {
        let d = tmp("left");
        std::fs::create_dir_all(d.join("sub")).unwrap();
        std::fs::write(d.join("fig-coordination.svg"), "old").unwrap();
        let e = claim(&d, false).unwrap_err();
        assert!(e.0.contains("already holds 2 entries"), "{e}");
        let c = claim(&d, true).unwrap();
        assert_eq!(entries(&d).unwrap(), Vec::<PathBuf>::new());
        drop(c);
        std::fs::write(d.join("x"), "").unwrap();
        assert!(claim(&d.join("x"), false)
            .unwrap_err()
            .0
            .contains("is a file"));
        std::fs::remove_dir_all(&d).unwrap();
    }
}
