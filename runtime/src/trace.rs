//! A node's trace: named columns, one row of numbers per tick. Recorded once by the node
//! runner; written as `trace-<node>.csv`; read back (once) by `shoal plot` and by the launcher
//! of a multi-process run. Summary, figures and replay all read a [`Trace`], whichever way it
//! came.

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
        let columns: Vec<String> = lines
            .next()
            .unwrap_or("")
            .split(',')
            .filter(|c| !c.is_empty())
            .map(String::from)
            .collect();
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
}
