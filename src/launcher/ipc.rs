//! The run's iceoryx2 files: a prefix and root unique to the run, and their removal, both after
//! the run and, for runs whose launcher died, at the start of the next.

use std::path::{Path, PathBuf};

const SHM_DIR: &str = "/dev/shm";
const SHM_TAG: &str = "iox2_shoal_";

/// Where runs' iceoryx2 roots go: beside their shared memory, on tmpfs, when /dev/shm is there
/// (every node creates and removes files in its run's root: on a disk file system that was
/// most of the start-up's time), else in the temporary directory.
fn ipc_root_base() -> PathBuf {
    if Path::new(SHM_DIR).is_dir() {
        Path::new(SHM_DIR).join("shoal-iox2")
    } else {
        std::env::temp_dir().join("shoal-iox2")
    }
}

/// This run's iceoryx2 prefix and root: unique per launcher process and run.
pub(super) fn run_ipc() -> shoal_runtime::transport::RunIpc {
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
