//! What the binary parts a run's processes leave in `parts/` for the launcher share (the
//! traces' [`crate::trace::BinaryTraceWriter`], the packets'
//! [`crate::records::BinaryPacketWriter`]): a buffered file, and the trailer that marks a part
//! complete, its item count (u64, little-endian) and `SHOALEND`, written once the CSV beside it
//! is flushed.

use std::io::Write;

/// The last 8 bytes of a complete part.
const END: &[u8; 8] = b"SHOALEND";

/// A new buffered output file; the error names it.
pub(crate) fn create(path: &std::path::Path) -> Result<std::io::BufWriter<std::fs::File>, String> {
    std::fs::File::create(path)
        .map(std::io::BufWriter::new)
        .map_err(|e| format!("{}: {e}", path.display()))
}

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
