//! Output folders that runs own: a unique default name, a lock while a run writes, and no
//! silent mixing with what an earlier run left.
//!
//! A run (or a sweep) claims its folder before it writes anything: the folder is created if
//! need be; an exclusive `flock` on `.shoal.lock` (which holds the owner's pid) refuses a
//! second writer while the first lives, and the kernel releases it however the first ends;
//! and a folder that already holds files is refused unless the user asked to `--force`, which
//! empties it first, and only if Shoal made it: a claimed folder holds the marker [`MARKER`],
//! and `--force` never empties a folder without one (a mistyped `--out`, or a path a crafted
//! scenario pointed elsewhere, is never emptied). The lock file is removed when the claim is
//! dropped; the marker stays.
//!
//! Neither file is opened through a symbolic link, and each must be a regular file of the
//! user's own with one link: whoever can write the folder cannot make a run write through
//! them into another file.

use std::io::Write;
use std::path::{Path, PathBuf};

/// Name of the lock file inside a claimed folder.
pub const LOCK_FILE: &str = ".shoal.lock";

/// The marker of a folder Shoal made (kept after the run): only such a folder may be emptied
/// by `--force`.
pub const MARKER: &str = ".shoal";

const MARKER_TEXT: &str =
    "This folder was made by shoal (a run or a sweep); `--force` may empty it.\n";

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
        if force {
            // The folder itself must be the user's own and no link: another user who planted
            // `runs/sweep-x` as a link to one of the user's Shoal folders would have it emptied.
            use std::os::unix::fs::MetadataExt;
            let m = std::fs::symlink_metadata(dir)
                .map_err(|e| ClaimError(format!("--out {shown}: {e}")))?;
            // SAFETY: geteuid cannot fail.
            if m.file_type().is_symlink() || m.uid() != unsafe { libc::geteuid() } {
                return Err(ClaimError(format!(
                    "--out {shown}: --force empties only a folder of your own that is not a symbolic link: give the folder itself, or another --out"
                )));
            }
        }
        if force && !has_marker(dir)? {
            return Err(ClaimError(format!(
                "--out {shown}: --force empties only a folder shoal made (one holding {MARKER}), and this one holds {} entries without it: remove them yourself, or give another --out",
                left.len()
            )));
        }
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
            // A link is removed, never followed.
            let is_dir = std::fs::symlink_metadata(&p).is_ok_and(|m| m.is_dir());
            let gone = if is_dir {
                std::fs::remove_dir_all(&p)
            } else {
                std::fs::remove_file(&p)
            };
            gone.map_err(|e| ClaimError(format!("--force: {}: {e}", p.display())))?;
        }
    }
    mark(dir)?;
    Ok(claim)
}

/// Does `dir` hold Shoal's marker, as a regular file (not a link)?
fn has_marker(dir: &Path) -> Result<bool, ClaimError> {
    use std::os::unix::fs::MetadataExt;
    let p = dir.join(MARKER);
    match std::fs::symlink_metadata(&p) {
        // SAFETY: geteuid cannot fail.
        Ok(m) if m.file_type().is_file() && m.uid() == unsafe { libc::geteuid() } && m.nlink() == 1 => {
            Ok(true)
        }
        Ok(_) => Err(ClaimError(format!(
            "--out {}: {MARKER} is not a regular file of yours with one link (a link, a folder, a device or another user's): refusing the folder",
            dir.display()
        ))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(false),
        Err(e) => Err(ClaimError(format!("{}: {e}", p.display()))),
    }
}

/// Put Shoal's marker in a claimed folder, unless it is there (created exclusively: never
/// through a link).
fn mark(dir: &Path) -> Result<(), ClaimError> {
    if has_marker(dir)? {
        return Ok(());
    }
    let p = dir.join(MARKER);
    let io = |e: std::io::Error| ClaimError(format!("{}: {e}", p.display()));
    let mut f = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&p)
        .map_err(io)?;
    f.write_all(MARKER_TEXT.as_bytes()).map_err(io)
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
    use std::os::unix::fs::OpenOptionsExt;
    use std::os::unix::io::AsRawFd;
    let io = |e: std::io::Error| ClaimError(format!("{}: {e}", lock.display()));
    let not_ours = || {
        ClaimError(format!(
            "--out {}: {LOCK_FILE} is not a regular file of yours with one link (a symbolic or hard link, a device, or another user's file): refusing to write through it; remove it, or give another --out",
            dir.display()
        ))
    };
    for _ in 0..100 {
        // No link followed (ELOOP), no FIFO waited for.
        let mut f = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK | libc::O_CLOEXEC)
            .open(lock)
            .map_err(|e| {
                if e.raw_os_error() == Some(libc::ELOOP) {
                    not_ours()
                } else {
                    io(e)
                }
            })?;
        let m = f.metadata().map_err(io)?;
        // SAFETY: geteuid cannot fail.
        if !m.file_type().is_file() || m.uid() != unsafe { libc::geteuid() } || m.nlink() != 1 {
            return Err(not_ours());
        }
        // SAFETY: flock on a descriptor we own.
        if unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            // From the descriptor checked above, not the path (which may have changed since).
            let mut owner = String::new();
            let _ = std::io::Read::read_to_string(&mut f, &mut owner);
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
        .filter(|p| p.file_name().is_some_and(|n| n != LOCK_FILE && n != MARKER))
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
        // Not made by shoal: --force leaves it whole.
        let e = claim(&d, true).unwrap_err();
        assert!(e.0.contains("empties only a folder shoal made"), "{e}");
        assert!(d.join("sub").is_dir() && d.join("fig-coordination.svg").is_file());
        std::fs::write(d.join(MARKER), MARKER_TEXT).unwrap();
        let c = claim(&d, true).unwrap();
        assert_eq!(entries(&d).unwrap(), Vec::<PathBuf>::new());
        assert!(d.join(MARKER).is_file(), "the marker stays");
        drop(c);
        std::fs::write(d.join("x"), "").unwrap();
        assert!(claim(&d.join("x"), false)
            .unwrap_err()
            .0
            .contains("is a file"));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_claimed_folder_is_marked_and_a_forced_one_loses_links_not_their_targets() {
        let d = tmp("mark");
        let outside = tmp("mark-outside");
        std::fs::create_dir_all(&outside).unwrap();
        std::fs::write(outside.join("precious"), "keep").unwrap();
        drop(claim(&d, false).unwrap());
        assert_eq!(
            std::fs::read_to_string(d.join(MARKER)).unwrap(),
            MARKER_TEXT
        );
        std::os::unix::fs::symlink(&outside, d.join("link-to-dir")).unwrap();
        std::os::unix::fs::symlink(outside.join("precious"), d.join("link-to-file")).unwrap();
        drop(claim(&d, true).unwrap());
        assert_eq!(entries(&d).unwrap(), Vec::<PathBuf>::new());
        assert_eq!(
            std::fs::read_to_string(outside.join("precious")).unwrap(),
            "keep"
        );
        // A link to a Shoal folder, given as --out with --force, is refused: it stays whole.
        std::fs::write(d.join("kept"), "").unwrap();
        let link = tmp("mark-link");
        std::os::unix::fs::symlink(&d, &link).unwrap();
        let e = claim(&link, true).unwrap_err();
        assert!(e.0.contains("not a symbolic link"), "{e}");
        assert!(d.join("kept").exists());
        std::fs::remove_file(&link).unwrap();
        std::fs::remove_file(d.join("kept")).unwrap();
        // A marker that is a link is refused, not trusted.
        std::fs::remove_file(d.join(MARKER)).unwrap();
        std::os::unix::fs::symlink(outside.join("precious"), d.join(MARKER)).unwrap();
        std::fs::write(d.join("x"), "").unwrap();
        let e = claim(&d, true).unwrap_err();
        assert!(e.0.contains("not a regular file"), "{e}");
        assert!(d.join("x").exists());
        std::fs::remove_dir_all(&d).unwrap();
        std::fs::remove_dir_all(&outside).unwrap();
    }

    #[test]
    fn a_lock_planted_as_a_link_is_refused_and_its_target_left_alone() {
        let d = tmp("planted");
        let victim = tmp("planted-victim");
        std::fs::create_dir_all(&d).unwrap();
        std::fs::create_dir_all(&victim).unwrap();
        let target = victim.join("secret");
        std::fs::write(&target, "root's data\n").unwrap();
        std::os::unix::fs::symlink(&target, d.join(LOCK_FILE)).unwrap();
        for force in [false, true] {
            let e = claim(&d, force).unwrap_err();
            assert!(e.0.contains("not a regular file of yours"), "{e}");
        }
        let e = claim_to_resume(&d).unwrap_err();
        assert!(e.0.contains("not a regular file of yours"), "{e}");
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "root's data\n");
        // A hard link to another file is refused too (two links).
        std::fs::remove_file(d.join(LOCK_FILE)).unwrap();
        std::fs::hard_link(&target, d.join(LOCK_FILE)).unwrap();
        let e = claim(&d, false).unwrap_err();
        assert!(e.0.contains("not a regular file of yours"), "{e}");
        assert_eq!(std::fs::read_to_string(&target).unwrap(), "root's data\n");
        // A FIFO is refused without waiting for a writer.
        std::fs::remove_file(d.join(LOCK_FILE)).unwrap();
        let fifo = std::ffi::CString::new(d.join(LOCK_FILE).to_str().unwrap()).unwrap();
        // SAFETY: mkfifo on a path we own.
        assert_eq!(unsafe { libc::mkfifo(fifo.as_ptr(), 0o600) }, 0);
        let e = claim(&d, false).unwrap_err();
        assert!(e.0.contains("not a regular file of yours"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
        std::fs::remove_dir_all(&victim).unwrap();
    }
}
