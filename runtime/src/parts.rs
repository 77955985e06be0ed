//! What the binary parts a run's processes leave in `parts/` for the launcher share (the
//! traces' [`crate::trace::BinaryTraceWriter`], the packets'
//! [`crate::records::BinaryPacketWriter`]): a buffered file, and the trailer that marks a part
//! complete, its item count (u64, little-endian) and `SHOALEND`, written once the CSV beside it
//! is flushed. And [`write_atomic`], how every whole file of a run (summary.json,
//! processes.json, the summary parts) is written: never seen half-written.

use std::io::Write;

/// The last 8 bytes of a complete part.
const END: &[u8; 8] = b"SHOALEND";

/// A new buffered output file; the error names it.
pub(crate) fn create(path: &std::path::Path) -> Result<std::io::BufWriter<std::fs::File>, String> {
    std::fs::File::create(path)
        .map(std::io::BufWriter::new)
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// Write `bytes` to `path` atomically: into a temporary file beside it, then renamed over it.
/// A reader (or a full disk, or a process killed mid-write) never leaves a cut or empty file
/// at `path`: it holds the whole new content or what it held before. The error names the
/// file (`summary.json: No space left on device (os error 28)`), and the temporary file is
/// removed.
pub fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> Result<(), String> {
    replace_file(path, bytes, true)
}

/// As [`write_atomic`] without the `sync_all` (a part of `parts/`, read back by the
/// launcher moments later and then removed: whole, but not worth a disk flush per node).
pub fn write_part(path: &std::path::Path, bytes: &[u8]) -> Result<(), String> {
    replace_file(path, bytes, false)
}

fn replace_file(path: &std::path::Path, bytes: &[u8], sync: bool) -> Result<(), String> {
    use std::os::unix::fs::OpenOptionsExt;
    static COUNT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let fail = |e: std::io::Error| format!("{}: {e}", path.display());
    // A new file of ours, never through a link that whoever can write the folder planted at
    // a name they guessed (create_new is O_EXCL: an existing name, link or not, is refused,
    // and another name tried).
    let (tmp, mut f) = (0..16)
        .find_map(|_| {
            let nanos = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.subsec_nanos());
            let n = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let tmp = path.with_file_name(format!(
                ".{name}.tmp-{}-{n}-{nanos:08x}",
                std::process::id()
            ));
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
                .mode(0o644)
                .open(&tmp)
            {
                Ok(f) => Some(Ok((tmp, f))),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => None,
                Err(e) => Some(Err(e)),
            }
        })
        .unwrap_or_else(|| Err(std::io::Error::other("no free temporary name")))
        .map_err(fail)?;
    // sync_all: a deferred error (a quota, a network file system) is seen here, not after
    // the rename put a cut file in place.
    let written = f
        .write_all(bytes)
        .and_then(|()| if sync { f.sync_all() } else { Ok(()) })
        .and_then(|()| std::fs::rename(&tmp, path));
    written.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        fail(e)
    })
}

/// How often a long-lived writer (a node's trace, the emulator's packets) pushes what it
/// buffered to its file: a process killed (SIGKILL: a stall, an OOM) loses at most this much
/// wall time of rows, for one `write` a second.
pub const FLUSH_EVERY: std::time::Duration = std::time::Duration::from_secs(1);

/// End a part holding `count` items, and flush it: only now does it read back.
pub(crate) fn finish(out: &mut impl Write, count: u64) -> std::io::Result<()> {
    out.write_all(&count.to_le_bytes())?;
    out.write_all(END)?;
    out.flush()
}

/// A part's body (after its own header) split into its items and the count its trailer gives;
/// None without the trailer (a process that died before finishing the part).
pub(crate) fn items_and_count(body: &[u8]) -> Option<(&[u8], u64)> {
    let (items, trailer) = body.split_last_chunk::<16>()?;
    let (count, end) = trailer.split_at(8);
    (end == END).then(|| {
        (
            items,
            u64::from_le_bytes(count.try_into().expect("8 bytes")),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::write_atomic;

    #[test]
    fn an_atomic_write_replaces_whole_or_keeps_the_old_and_names_the_file() {
        let d = std::env::temp_dir().join(format!("shoal-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("summary.json");
        write_atomic(&p, b"{\"a\": 1}\n").unwrap();
        write_atomic(&p, b"{\"a\": 2}\n").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "{\"a\": 2}\n");
        assert_eq!(
            std::fs::read_dir(&d).unwrap().count(),
            1,
            "no temporary file left"
        );
        // A link planted at the name is replaced, its target never written.
        let victim = d.join("victim");
        std::fs::write(&victim, "keep").unwrap();
        std::fs::remove_file(&p).unwrap();
        std::os::unix::fs::symlink(&victim, &p).unwrap();
        write_atomic(&p, b"{}").unwrap();
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
        assert!(std::fs::symlink_metadata(&p).unwrap().is_file());
        std::fs::remove_file(&victim).unwrap();
        let e = write_atomic(&d.join("no/such/summary.json"), b"x").unwrap_err();
        assert!(e.contains("no/such/summary.json: "), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
