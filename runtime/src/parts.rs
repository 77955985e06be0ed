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
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    let written = std::fs::File::create(&tmp)
        .and_then(|mut f| f.write_all(bytes).and_then(|()| f.flush()))
        .and_then(|()| std::fs::rename(&tmp, path));
    written.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        format!("{}: {e}", path.display())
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
        let e = write_atomic(&d.join("no/such/summary.json"), b"x").unwrap_err();
        assert!(e.contains("no/such/summary.json: "), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
