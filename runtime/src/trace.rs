//! A node's trace: named columns, one row of numbers per tick. Recorded once by the node
//! runner; written as `trace-<node>.csv`; read back (once) by `shoal plot` and by the launcher
//! of a multi-process run. Summary, figures and replay all read a [`Trace`], whichever way it
//! came.
//!
//! A node process also writes its rows in a binary form ([`BinaryTraceWriter`], read by
//! [`Trace::parse_binary`]) into the run's `parts/`, so that the launcher reads them without
//! parsing text; it reads back exactly what parsing the CSV gives.

use std::io::Write;

/// Named columns, one row per tick (row-major). NaN where a value does not apply: an empty
/// field in the CSV.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    columns: Vec<String>,
    values: Vec<f64>,
}

impl Trace {
    pub fn new(columns: &[&str]) -> Self {
        Self {
            columns: columns.iter().map(|c| c.to_string()).collect(),
            values: Vec::new(),
        }
    }
    pub fn columns(&self) -> &[String] {
        &self.columns
    }
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.values.len() / self.columns.len().max(1)
    }
    pub fn is_empty(&self) -> bool {
        self.values.is_empty()
    }
    /// The buffer a row's values are appended to; every row must add one value per column.
    pub fn values_mut(&mut self) -> &mut Vec<f64> {
        &mut self.values
    }
    pub fn row(&self, k: usize) -> &[f64] {
        let w = self.columns.len();
        &self.values[k * w..(k + 1) * w]
    }
    /// The values of rows `from..`, row-major.
    pub fn rows_from(&self, from: usize) -> &[f64] {
        &self.values[(from * self.columns.len()).min(self.values.len())..]
    }
    /// Forget the rows (a node process keeps none once written).
    pub fn clear_rows(&mut self) {
        self.values.clear();
    }
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }
    /// One column, row by row (NaN where missing); empty if there is no such column.
    pub fn column(&self, name: &str) -> Vec<f64> {
        match self.column_index(name) {
            Some(i) => (0..self.len()).map(|k| self.row(k)[i]).collect(),
            None => Vec::new(),
        }
    }
    /// Pairs of two columns, one per row, None where either value is missing (so that traces
    /// stay aligned by tick).
    pub fn pairs_by_row(&self, x: &str, y: &str) -> Vec<Option<(f64, f64)>> {
        let (Some(ix), Some(iy)) = (self.column_index(x), self.column_index(y)) else {
            return Vec::new();
        };
        (0..self.len())
            .map(|k| {
                let r = self.row(k);
                (!r[ix].is_nan() && !r[iy].is_nan()).then_some((r[ix], r[iy]))
            })
            .collect()
    }
    /// Pairs of two columns over the rows where both are present.
    pub fn pairs(&self, x: &str, y: &str) -> Vec<(f64, f64)> {
        self.pairs_by_row(x, y).into_iter().flatten().collect()
    }

    /// The CSV header line.
    pub fn csv_header(&self) -> String {
        self.columns.join(",") + "\n"
    }
    /// Append rows `from..` as CSV lines.
    pub fn csv_rows(&self, from: usize, out: &mut String) {
        for k in from..self.len() {
            push_csv_row(out, self.row(k));
        }
    }
    /// Read a trace CSV (as written by [`Trace::csv_header`] and [`Trace::csv_rows`]); a field
    /// that is empty or not a number is NaN, a short row is padded.
    pub fn parse_csv(text: &str) -> Self {
        let mut lines = text.lines();
        let columns = columns_of(lines.next().unwrap_or(""));
        let w = columns.len();
        let mut values = Vec::new();
        for line in lines {
            let mut n = 0;
            for field in line.split(',').take(w) {
                values.push(field.parse().unwrap_or(f64::NAN));
                n += 1;
            }
            values.extend(std::iter::repeat_n(f64::NAN, w - n));
        }
        Self { columns, values }
    }

    /// Read a trace's binary form (see [`BinaryTraceWriter`]). None unless the file is whole:
    /// its end marker is there and its size is that of the rows it counts (a node that died
    /// mid-run leaves no end marker; its CSV is then the one to read).
    pub fn parse_binary(bytes: &[u8]) -> Option<Self> {
        let rest = bytes.strip_prefix(BINARY_MAGIC)?;
        let (len, rest) = rest.split_first_chunk::<4>()?;
        let len = u32::from_le_bytes(*len) as usize;
        let (header, rest) = rest.split_at_checked(len)?;
        let columns = columns_of(std::str::from_utf8(header).ok()?);
        let (rows, count) = crate::parts::items_and_count(rest)?;
        if rows.len() as u64 != count.checked_mul(8 * columns.len() as u64)? {
            return None;
        }
        let values = rows
            .chunks_exact(8)
            .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
            .collect();
        Some(Self { columns, values })
    }
}

impl Trace {
    /// [`Trace::parse_binary`] of the file at `path`, streamed: `init` gets the columns, then
    /// `feed` the rows, row-major, a few thousand at a time, so the trace is never whole in
    /// memory (a 24 h mission's is 130 MB per vehicle). None (and no row fed) unless the file
    /// is whole, as for [`Trace::parse_binary`].
    pub fn stream_binary<S>(
        path: &std::path::Path,
        init: impl FnOnce(&[String]) -> S,
        mut feed: impl FnMut(&mut S, &[f64]),
    ) -> Option<S> {
        use std::io::{Read, Seek, SeekFrom};
        let mut f = std::fs::File::open(path).ok()?;
        let size = f.metadata().ok()?.len();
        let mut head = [0u8; 12];
        f.read_exact(&mut head).ok()?;
        if &head[..8] != BINARY_MAGIC {
            return None;
        }
        let len = u32::from_le_bytes(head[8..].try_into().expect("4 bytes")) as u64;
        let mut header = vec![0u8; len as usize];
        f.read_exact(&mut header).ok()?;
        let columns = columns_of(std::str::from_utf8(&header).ok()?);
        let body = size.checked_sub(12 + len + 16)?;
        f.seek(SeekFrom::Start(12 + len + body)).ok()?;
        let mut trailer = [0u8; 16];
        f.read_exact(&mut trailer).ok()?;
        let (_, count) = crate::parts::items_and_count(&trailer)?;
        let width = 8 * columns.len() as u64;
        if body != count.checked_mul(width)? {
            return None;
        }
        f.seek(SeekFrom::Start(12 + len)).ok()?;
        let mut state = init(&columns);
        let rows_per_chunk = 4096usize;
        let mut bytes = vec![0u8; rows_per_chunk * width.max(8) as usize];
        let mut values: Vec<f64> = Vec::with_capacity(bytes.len() / 8);
        let mut left = body;
        while left > 0 {
            let n = left.min(bytes.len() as u64 - bytes.len() as u64 % width.max(1)) as usize;
            f.read_exact(&mut bytes[..n]).ok()?;
            values.clear();
            values.extend(
                bytes[..n]
                    .chunks_exact(8)
                    .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes"))),
            );
            feed(&mut state, &values);
            left -= n as u64;
        }
        Some(state)
    }
}

/// The columns a header line names (`a,b,c`; empty names are dropped).
fn columns_of(header: &str) -> Vec<String> {
    header
        .split(',')
        .filter(|c| !c.is_empty())
        .map(String::from)
        .collect()
}

/// The first 8 bytes of a trace's binary form.
const BINARY_MAGIC: &[u8; 8] = b"SHOALTR1";

/// Writes a trace in its binary form, window by window, keeping nothing (the one place that
/// knows the layout, with [`Trace::parse_binary`]). Little-endian throughout:
///
/// | bytes | what |
/// |---|---|
/// | 8 | `SHOALTR1` |
/// | 4 | u32 L, the length of the header line |
/// | L | the CSV header line without its newline (the column names joined by `,`) |
/// | 8 per value | the rows, row-major, as f64; NaN always as `f64::NAN` (the CSV's empty field) |
/// | 8 | u64, the number of rows |
/// | 8 | `SHOALEND` |
///
/// The values are the CSV's bit for bit: the CSV holds every finite value in its shortest
/// round-trip form, ±inf as `inf`, and NaN (of any sign or payload) as an empty field, which
/// reads back as `f64::NAN`.
pub struct BinaryTraceWriter<W: Write> {
    out: W,
    width: usize,
    rows: u64,
    buf: Vec<u8>,
}

impl<W: Write> BinaryTraceWriter<W> {
    /// Start the binary form of a trace with these columns (the header is written at once).
    pub fn new(mut out: W, columns: &[String]) -> std::io::Result<Self> {
        let header = columns.join(",");
        let len = u32::try_from(header.len()).map_err(std::io::Error::other)?;
        out.write_all(BINARY_MAGIC)?;
        out.write_all(&len.to_le_bytes())?;
        out.write_all(header.as_bytes())?;
        Ok(Self {
            out,
            width: columns.len(),
            rows: 0,
            buf: Vec::new(),
        })
    }

    /// Append rows `from..` of `trace` (which has this writer's columns).
    pub fn write_rows(&mut self, trace: &Trace, from: usize) -> std::io::Result<()> {
        debug_assert_eq!(trace.columns().len(), self.width);
        let values = trace.rows_from(from);
        self.buf.clear();
        self.buf.reserve(8 * values.len());
        for &v in values {
            let v = if v.is_nan() { f64::NAN } else { v };
            self.buf.extend_from_slice(&v.to_le_bytes());
        }
        self.rows += (values.len() / self.width.max(1)) as u64;
        self.out.write_all(&self.buf)
    }

    /// Write the end marker and flush: only now does the file read back.
    pub fn finish(&mut self) -> std::io::Result<()> {
        crate::parts::finish(&mut self.out, self.rows)
    }
    /// Push what is buffered to the file (still incomplete: no trailer).
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// Append one CSV row of numbers (shortest round-trip form; empty for NaN). Every number is
/// written as a float (`0.0`, not `0`), so that a column reads back as floats whatever its
/// values. Formatting is most of the cost of writing a trace, so this avoids `write!`.
pub fn push_csv_row(out: &mut String, values: &[f64]) {
    for (i, v) in values.iter().enumerate() {
        if i > 0 {
            out.push(',');
        }
        push_float(out, *v);
    }
    out.push('\n');
}

/// Append a number as a float in its shortest round-trip form (`3.0`, `0.25`, `1e-7`, `inf`);
/// nothing for NaN.
pub fn push_float(out: &mut String, v: f64) {
    if v.is_finite() {
        let mut buf = ryu::Buffer::new();
        let s = buf.format_finite(v);
        out.push_str(s);
        // ryu writes 1e-7 and 1e21 without a fraction: still a float to every CSV reader.
    } else if !v.is_nan() {
        out.push_str(if v > 0.0 { "inf" } else { "-inf" });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_rows_are_short_and_round_trip() {
        let mut s = String::new();
        push_csv_row(&mut s, &[0.0, 3.0, -0.25, 0.1 + 0.2, 1e-7, f64::NAN]);
        assert_eq!(s, "0.0,3.0,-0.25,0.30000000000000004,1e-7,\n");
    }

    #[test]
    fn a_trace_reads_back_what_it_wrote() {
        let mut t = Trace::new(&["t_s", "x_m", "gamma"]);
        t.values_mut().extend([0.0, 1.5, f64::NAN, 0.1, -2.0, 0.3]);
        let text = t.csv_header()
            + &{
                let mut s = String::new();
                t.csv_rows(0, &mut s);
                s
            };
        assert_eq!(text, "t_s,x_m,gamma\n0.0,1.5,\n0.1,-2.0,0.3\n");
        let back = Trace::parse_csv(&text);
        assert_eq!(back.len(), 2);
        assert_eq!(back.column("x_m"), vec![1.5, -2.0]);
        assert_eq!(back.pairs("t_s", "gamma"), vec![(0.1, 0.3)]);
        assert_eq!(
            back.pairs_by_row("t_s", "gamma"),
            vec![None, Some((0.1, 0.3))]
        );
        assert!(back.column("nope").is_empty());
    }

    #[test]
    fn the_binary_form_reads_back_what_the_csv_does_bit_for_bit_and_only_when_whole() {
        let columns = ["t_s", "x_m", "gamma"];
        let windows: [&[f64]; 3] = [
            &[0.0, -0.0, f64::NAN, 0.1, 0.1 + 0.2, -f64::NAN],
            &[],
            &[
                0.2,
                f64::INFINITY,
                f64::NEG_INFINITY,
                0.3,
                1e-7,
                5e-324,
                0.4,
                f64::MAX,
                f64::from_bits(0x7ff0_0000_0000_0001), // a signalling NaN with a payload
            ],
        ];
        // As a node process writes: each window's rows, then forget them.
        let mut t = Trace::new(&columns);
        let mut csv = t.csv_header();
        let mut w = BinaryTraceWriter::new(Vec::new(), t.columns()).unwrap();
        for rows in windows {
            t.values_mut().extend_from_slice(rows);
            t.csv_rows(0, &mut csv);
            w.write_rows(&t, 0).unwrap();
            t.clear_rows();
        }
        let unfinished = w.out.clone();
        w.finish().unwrap();
        let bytes = w.out;

        let from_csv = Trace::parse_csv(&csv);
        let from_binary = Trace::parse_binary(&bytes).expect("a whole file reads back");
        assert_eq!(from_binary.columns(), from_csv.columns());
        assert_eq!(from_binary.len(), 5);
        let bits = |t: &Trace| {
            t.rows_from(0)
                .iter()
                .map(|v| v.to_bits())
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&from_binary), bits(&from_csv));

        // Cut anywhere (a node that died mid-run, or before it finished): not read.
        assert_eq!(Trace::parse_binary(&unfinished), None);
        for n in 0..bytes.len() {
            assert_eq!(Trace::parse_binary(&bytes[..n]), None, "cut at {n}");
        }
        // An end marker after a row too many, or a value too few: not read either.
        let footer = &bytes[unfinished.len()..];
        let body = |b: &[u8]| [b, footer].concat();
        let row_more = body(&[unfinished.as_slice(), &[0u8; 24]].concat());
        let value_less = body(&unfinished[..unfinished.len() - 8]);
        assert_eq!(Trace::parse_binary(&row_more), None);
        assert_eq!(Trace::parse_binary(&value_less), None);
        let rebuilt = Trace::parse_binary(&body(&unfinished)).expect("the same bytes");
        assert_eq!(bits(&rebuilt), bits(&from_csv));

        // Streamed from a file (the launcher, issue 24): the same rows, and only when whole.
        let dir = std::env::temp_dir().join(format!("shoal-trace-stream-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.f64");
        let stream = |b: &[u8]| {
            std::fs::write(&path, b).unwrap();
            Trace::stream_binary(
                &path,
                |c| Trace::new(&c.iter().map(String::as_str).collect::<Vec<_>>()),
                |t, rows| t.values_mut().extend_from_slice(rows),
            )
        };
        let streamed = stream(&bytes).expect("a whole file streams");
        assert_eq!(streamed.columns(), from_csv.columns());
        assert_eq!(bits(&streamed), bits(&from_csv));
        for n in (0..bytes.len()).step_by(5) {
            assert_eq!(stream(&bytes[..n]), None, "cut at {n}");
        }
        assert_eq!(stream(&row_more), None);
        assert_eq!(stream(&value_less), None);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
