//! The run's iceoryx2 files: a prefix and root unique to the run, the root inside the user's
//! own folder (`/dev/shm/shoal-iox2-<uid>`, mode 0700), and their removal, both after the run
//! and, for runs whose launcher died, at the start of the next.
//!
//! Shoal's own services keep every file under the root (`runtime::futex_event`). Only an
//! external node's services (`ipc::Service`, which every language's bindings open) put POSIX
//! shared memory directly in /dev/shm, under the run's prefix: all mode 0600 but iceoryx2's node
//! counter, which it makes writable by all and the node process makes 0600
//! (`runtime::external`).

use std::path::{Path, PathBuf};

const SHM_DIR: &str = "/dev/shm";
const SHM_TAG: &str = "iox2_shoal_";

/// Where this user's runs' iceoryx2 roots go: `/dev/shm/shoal-iox2-<uid>`, beside their shared
/// memory, on tmpfs, when /dev/shm is there (every node creates and removes files in its run's
/// root: on a disk file system that was most of the start-up's time), else in the temporary
/// directory. One folder per user, never shared: a folder another user made (or could write)
/// would give them the run's files.
fn ipc_root_path() -> PathBuf {
    // SAFETY: geteuid has no preconditions.
    let uid = unsafe { libc::geteuid() };
    let parent = if Path::new(SHM_DIR).is_dir() {
        PathBuf::from(SHM_DIR)
    } else {
        std::env::temp_dir()
    };
    parent.join(format!("shoal-iox2-{uid}"))
}

/// This user's iceoryx2 root folder, made (mode 0700) if missing, and checked without following
/// a link: a directory, the user's own, that no one else may read or enter. Anything else is
/// refused (bad input: exit 2), with what is wrong and what to do.
pub fn ipc_root_base() -> Result<PathBuf, String> {
    use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
    let base = ipc_root_path();
    let shown = base.display();
    // SAFETY: geteuid has no preconditions.
    let uid = unsafe { libc::geteuid() };
    match std::fs::DirBuilder::new().mode(0o700).create(&base) {
        Ok(()) => {
            // The umask may have taken bits away, never added any; make it exactly 0700.
            std::fs::set_permissions(&base, std::fs::Permissions::from_mode(0o700))
                .map_err(|e| format!("{shown}: cannot set mode 0700: {e}"))?;
        }
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
        Err(e) => {
            return Err(format!(
                "{shown}: cannot create the folder of your runs' iceoryx2 files: {e}"
            ))
        }
    }
    let fix = format!("Shoal keeps your runs' iceoryx2 files in a folder of your own, mode 0700; remove {shown} (or have its owner remove it) and run again");
    let md = std::fs::symlink_metadata(&base).map_err(|e| format!("{shown}: {e}"))?;
    if md.file_type().is_symlink() {
        return Err(format!(
            "{shown} is a symbolic link, not a folder: refused. {fix}"
        ));
    }
    if !md.is_dir() {
        return Err(format!("{shown} is not a folder: refused. {fix}"));
    }
    if md.uid() != uid {
        return Err(format!(
            "{shown} belongs to uid {}, not to you (uid {uid}): refused, its owner could read and change your runs. {fix}",
            md.uid()
        ));
    }
    if md.mode() & 0o077 != 0 {
        return Err(format!(
            "{shown} has mode {:04o}: others may use it; refused. {fix} (or chmod 700 it)",
            md.mode() & 0o7777
        ));
    }
    Ok(base)
}

/// This run's iceoryx2 prefix and root: unique per launcher process and run, the root inside
/// the user's own folder ([`ipc_root_base`]).
pub(super) fn run_ipc() -> Result<shoal_runtime::transport::RunIpc, String> {
    let base = ipc_root_base()?;
    let pid = std::process::id();
    let nonce = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    let id = format!("{pid}_{nonce:x}");
    Ok(shoal_runtime::transport::RunIpc {
        prefix: format!("{SHM_TAG}{id}_"),
        root: base.join(&id).display().to_string(),
    })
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
    // Only in this user's own folder, once it is known to be theirs.
    let Ok(base) = ipc_root_base() else {
        return;
    };
    if let Ok(dir) = std::fs::read_dir(base) {
        for e in dir.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if owner(&name).is_some_and(|p| !pid_alive(p)) {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
}

pub(super) fn cleanup_run(ipc: &shoal_runtime::transport::RunIpc) {
    if let Ok(dir) = std::fs::read_dir(SHM_DIR) {
        for e in dir.flatten() {
            if e.file_name().to_string_lossy().starts_with(&ipc.prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
    let _ = std::fs::remove_dir_all(&ipc.root);
}
