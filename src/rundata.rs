//! What a run produced, read once. Summary, figures and replay are computed from a
//! [`RunData`]: an in-process run hands over what it holds in memory; a multi-process run's
//! launcher, and `shoal plot`, read the files once (the launcher reads each node's trace from
//! its binary part when that is whole, which is the CSV's values without parsing text).

use crate::scenario::Scenario;
use serde_json::Value;
use shoal_channel::model::{DropReason, PacketRecord};
use shoal_runtime::node_runner::NewsSummary;
use shoal_runtime::trace::Trace;
use std::path::Path;

/// The series a run produced: every node's trace (in node order), every packet row, and
/// every node's broadcast instants. A long mission's traces are held decimated (see
/// [`TraceHolder`]): `traces` for the figures and the replay, `summary_traces` (the columns
/// the summary reads, every row) for `summary.json`.
#[derive(Debug, Clone, Default)]
pub struct RunData {
    pub traces: Vec<Trace>,
    /// Per node, the columns [`summary_columns`] names, every row; None: read `traces`
    /// (which then hold every row).
    pub summary_traces: Option<Vec<Trace>>,
    pub packets: Vec<PacketRecord>,
    /// Per node, the times it handed its modem a packet, s.
    pub broadcast_times_s: Vec<Vec<f64>>,
}

/// The parts the processes wrote for the summary: the channel's, and each node's (None where
/// the node's process died before writing it), without its news, which are held apart in
/// typed form (a JSON value per number of a large fleet's news took gigabytes).
#[derive(Debug, Clone, Default)]
pub struct Parts {
    pub channel: Option<Value>,
    pub nodes: Vec<Option<Value>>,
    /// Per receiving node (in node order), its news from each sender it heard, by sender.
    pub news: Vec<Vec<NewsSummary>>,
}

impl Parts {
    /// The parts from the channel's and each node's values (their `news` taken out).
    pub fn new(channel: Option<Value>, mut nodes: Vec<Option<Value>>) -> Self {
        let news = nodes
            .iter_mut()
            .map(|n| n.as_mut().map(take_news).unwrap_or_default())
            .collect();
        Self {
            channel,
            nodes,
            news,
        }
    }

    /// Read `parts/` as the processes of a multi-process run left it.
    pub fn read(out: &Path, s: &Scenario) -> Self {
        let read = |p: &Path| -> Option<Value> {
            serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()
        };
        let parts = out.join("parts");
        let mut all = Self::new(read(&parts.join("channel.json")), Vec::new());
        // One part at a time, so that only one node's news are ever JSON values.
        for n in s.node_names() {
            let mut part = read(&parts.join(crate::fleet::node_part_file(&n)));
            all.news
                .push(part.as_mut().map(take_news).unwrap_or_default());
            all.nodes.push(part);
        }
        all
    }
}

/// Take a node part's `news` out of it, typed (rows that do not read are left out).
fn take_news(part: &mut Value) -> Vec<NewsSummary> {
    let Some(news) = part.as_object_mut().and_then(|p| p.remove("news")) else {
        return Vec::new();
    };
    match news {
        Value::Array(rows) => rows
            .into_iter()
            .filter_map(|r| serde_json::from_value(r).ok())
            .collect(),
        _ => Vec::new(),
    }
}

impl RunData {
    /// Read the traces (from their binary parts where whole, else the CSV) and `packets.csv`
    /// of `out`; broadcast instants from the node parts.
    pub fn read(out: &Path, s: &Scenario, parts: &Parts) -> Self {
        let times = parts
            .nodes
            .iter()
            .map(|p| broadcast_times(p.as_ref().map(|p| &p["broadcast_times_s"])))
            .collect();
        Self::read_files(out, s, times, true)
    }

    /// Parse a finished run folder (`shoal plot`): broadcast instants from `summary.json`.
    pub fn read_finished(out: &Path, s: &Scenario) -> Self {
        let summary: Value = std::fs::read_to_string(out.join("summary.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or_default();
        let times = s
            .node_names()
            .iter()
            .map(|n| broadcast_times(Some(&summary["nodes"][n]["broadcast_times_s"])))
            .collect();
        Self::read_files(out, s, times, false)
    }

    /// Every file is read once; the traces and `packets.csv` on as many threads as there
    /// are cores (parsing is the launcher's main cost after a run). With `binary`, a trace or
    /// the packets whose binary part is whole are read from it (a process that died mid-run
    /// left its part unfinished: the CSV is parsed).
    fn read_files(
        out: &Path,
        s: &Scenario,
        broadcast_times_s: Vec<Vec<f64>>,
        binary: bool,
    ) -> Self {
        let names = s.node_names();
        // Held as a run holds them (decimated past the budget) as they are read: a long
        // mission's whole traces are never in memory (the binary part is streamed).
        let read_trace = |i: usize| {
            let n = &names[i];
            let whole = binary
                .then(|| {
                    Trace::stream_binary(
                        &crate::run::binary_trace_path(out, n),
                        |columns| TraceHolder::new(s, i, columns),
                        |h, rows| h.push_rows(rows),
                    )
                })
                .flatten();
            whole.unwrap_or_else(|| {
                let text = std::fs::read_to_string(out.join(crate::fleet::trace_file(n)));
                TraceHolder::of(s, i, Trace::parse_csv(&text.unwrap_or_default()))
            })
        };
        let read_packets = || {
            let part = out
                .join("parts")
                .join(shoal_runtime::records::PACKETS_PART_FILE);
            binary
                .then(|| std::fs::read(part).ok())
                .flatten()
                .and_then(|bytes| shoal_runtime::records::parse_binary_packets(&bytes))
                .unwrap_or_else(|| {
                    std::fs::read_to_string(out.join("packets.csv"))
                        .map(|t| parse_packets(&t, &names))
                        .unwrap_or_default()
                })
        };
        let workers = std::thread::available_parallelism()
            .map_or(1, |n| n.get())
            .clamp(1, names.len() + 1);
        let (traces, packets) = std::thread::scope(|scope| {
            // Worker w parses traces w, w + workers, ...; the packets go to the last worker,
            // whose share of traces is the smallest.
            let handles: Vec<_> = (0..workers)
                .map(|w| {
                    let (names, read_trace, read_packets) = (&names, &read_trace, &read_packets);
                    scope.spawn(move || {
                        let traces: Vec<(usize, TraceHolder)> = (w..names.len())
                            .step_by(workers)
                            .map(|i| (i, read_trace(i)))
                            .collect();
                        let packets = (w + 1 == workers).then(read_packets);
                        (traces, packets)
                    })
                })
                .collect();
            let mut traces: Vec<Option<TraceHolder>> = vec![None; names.len()];
            let mut packets = Vec::new();
            for h in handles {
                let (t, p) = h.join().expect("a reader thread does not panic");
                for (i, tr) in t {
                    traces[i] = Some(tr);
                }
                if let Some(p) = p {
                    packets = p;
                }
            }
            (traces, packets)
        });
        let holders = (traces.into_iter().enumerate())
            .map(|(i, h)| h.unwrap_or_else(|| TraceHolder::of(s, i, Trace::default())))
            .collect();
        Self {
            packets,
            broadcast_times_s,
            ..Self::default()
        }
        .with_held(holders)
    }

    /// Node `i`'s trace (empty if it has none), decimated past [`TraceHolder`]'s budget:
    /// for the figures and the replay.
    pub fn trace(&self, i: usize) -> &Trace {
        static EMPTY: std::sync::OnceLock<Trace> = std::sync::OnceLock::new();
        self.traces
            .get(i)
            .unwrap_or_else(|| EMPTY.get_or_init(Trace::default))
    }

    /// Node `i`'s columns that the summary reads ([`summary_columns`]), every row.
    pub fn summary_trace(&self, i: usize) -> &Trace {
        match &self.summary_traces {
            Some(t) => t.get(i).unwrap_or_else(|| self.trace(usize::MAX)),
            None => self.trace(i),
        }
    }

    /// The data of traces held by `holders` (in node order).
    pub fn with_held(mut self, holders: Vec<TraceHolder>) -> Self {
        let (wide, narrow): (Vec<Trace>, Vec<Trace>) =
            holders.into_iter().map(TraceHolder::finish).unzip();
        self.traces = wide;
        self.summary_traces = Some(narrow);
        self
    }
}

/// The trace columns of node `i` that `summary.json` reads (`report::coordination`,
/// `report::tracking`): kept at every row however long the mission.
pub fn summary_columns(s: &Scenario, i: usize) -> Vec<&'static str> {
    let name = match s.vehicles.get(i) {
        Some(v) => Some(&v.name),
        None => s.targets.get(i - s.vehicles.len()).map(|t| &t.name),
    };
    let mut c = Vec::new();
    if let Some(t) = &s.tracking {
        if i < s.vehicles.len() && s.is_tracker(i) {
            c.extend(["t_s", "x_m", "y_m", "target_est_x_m", "target_est_y_m"]);
        }
        // The target: a [[target]] or a vehicle.
        if name == Some(&t.target) {
            c.extend(["t_s", "x_m", "y_m"]);
        }
    }
    if i < s.vehicles.len() && crate::fleet::coordinated(s, i) {
        c.extend(["t_s", "along_track_m"]);
    }
    let mut seen = Vec::new();
    c.retain(|x| {
        let new = !seen.contains(x);
        seen.push(*x);
        new
    });
    c
}

/// Most trace values (rows × columns, over the fleet) held for the figures and the replay
/// before rows are decimated: 64 MB. Every shipped scenario is under it (the largest,
/// `ch7-mission`, holds 1.5 M), so their figures are drawn from every row; a 24 h mission is
/// drawn from every 8th or so (the figures thin each line to 2000 points anyway).
pub const HELD_VALUES: usize = 1 << 23;
/// Fewest rows held per node, whatever the fleet.
pub const MIN_HELD_ROWS: usize = 4096;

/// A node's trace as a run holds it for after the run, fed row by row: every row of the
/// columns the summary reads, and all columns of every `stride`-th row (the stride doubles
/// whenever the rows held would pass `cap`, so the rows held never exceed it; the last row is
/// always kept, for the figures' end markers).
#[derive(Debug, Clone)]
pub struct TraceHolder {
    wide: Trace,
    /// The last row fed, if `wide` did not keep it.
    last: Option<Vec<f64>>,
    narrow: Trace,
    narrow_of: Vec<usize>,
    cap: usize,
    stride: usize,
    seen: usize,
}

impl TraceHolder {
    /// A holder of trace `columns` of node `i` of `s`.
    pub fn new(s: &Scenario, i: usize, columns: &[String]) -> Self {
        let wanted = summary_columns(s, i);
        let narrow_of: Vec<usize> = wanted
            .iter()
            .filter_map(|c| columns.iter().position(|x| x == c))
            .collect();
        let names: Vec<&str> = narrow_of.iter().map(|&k| columns[k].as_str()).collect();
        let width = columns.len().max(1) * s.node_count().max(1);
        Self {
            wide: Trace::new(&columns.iter().map(String::as_str).collect::<Vec<_>>()),
            last: None,
            narrow: Trace::new(&names),
            narrow_of,
            cap: (HELD_VALUES / width).max(MIN_HELD_ROWS),
            stride: 1,
            seen: 0,
        }
    }

    /// Feed rows (row-major, the trace's width each).
    pub fn push_rows(&mut self, values: &[f64]) {
        let w = self.wide.columns().len().max(1);
        for row in values.chunks_exact(w) {
            self.push_row(row);
        }
    }

    fn push_row(&mut self, row: &[f64]) {
        let narrow = self.narrow.values_mut();
        narrow.extend(self.narrow_of.iter().map(|&k| row[k]));
        if self.seen.is_multiple_of(self.stride) {
            self.wide.values_mut().extend_from_slice(row);
            self.last = None;
            if self.wide.len() > self.cap {
                self.halve();
            }
        } else {
            self.last = Some(row.to_vec());
        }
        self.seen += 1;
    }

    /// Keep every other row held, and every `2 stride`-th from now on.
    fn halve(&mut self) {
        let w = self.wide.columns().len().max(1);
        let values = self.wide.values_mut();
        let rows = values.len() / w;
        for k in 0..rows.div_ceil(2) {
            values.copy_within(2 * k * w..(2 * k + 1) * w, k * w);
        }
        values.truncate(rows.div_ceil(2) * w);
        self.stride *= 2;
    }

    /// A whole trace, fed at once.
    pub fn of(s: &Scenario, i: usize, trace: Trace) -> Self {
        let mut h = Self::new(s, i, trace.columns());
        h.push_rows(trace.rows_from(0));
        h
    }

    /// (the trace for the figures, the summary's columns).
    pub fn finish(mut self) -> (Trace, Trace) {
        if let Some(last) = self.last.take() {
            self.wide.values_mut().extend_from_slice(&last);
        }
        (self.wide, self.narrow)
    }
}

fn broadcast_times(v: Option<&Value>) -> Vec<f64> {
    v.and_then(|a| a.as_array())
        .map(|a| a.iter().filter_map(|t| t.as_f64()).collect())
        .unwrap_or_default()
}

/// Read `packets.csv` rows back into records (rows that do not parse are skipped).
pub fn parse_packets(text: &str, names: &[String]) -> Vec<PacketRecord> {
    let index = |n: &str| names.iter().position(|m| m == n).map(|i| i as u32);
    let opt = |x: &str| x.parse::<f64>().ok();
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            if c.len() < 9 {
                return None;
            }
            let reason = match c[7] {
                "delivered" => None,
                _ => Some(DropReason::ALL.into_iter().find(|r| r.as_str() == c[8])?),
            };
            Some(PacketRecord {
                t_handed: c[0].parse().ok()?,
                t_tx: opt(c[1]),
                src: index(c[2])?,
                dst: if c[3] == "-" {
                    None
                } else {
                    Some(index(c[3])?)
                },
                seq: c[4].parse().ok()?,
                bytes: c[5].parse().ok()?,
                t_rx: opt(c[6]),
                reason,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn holder(rows: usize, cap: usize) -> (Trace, Trace) {
        let s = crate::scenario::load(
            &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("scenarios/thesis/fig4-05-parallel-lines.toml"),
            &[],
        )
        .unwrap()
        .scenario;
        let cols: Vec<String> = ["t_s", "x_m", "along_track_m"].map(String::from).to_vec();
        let mut h = TraceHolder::new(&s, 0, &cols);
        h.cap = cap;
        let values: Vec<f64> = (0..rows)
            .flat_map(|k| [k as f64, 2.0 * k as f64, 3.0 * k as f64])
            .collect();
        // In chunks, as a run feeds it.
        for chunk in values.chunks(3 * 7) {
            h.push_rows(chunk);
        }
        h.finish()
    }

    #[test]
    fn a_trace_under_the_budget_is_held_whole() {
        let (wide, narrow) = holder(100, 100);
        assert_eq!(wide.len(), 100);
        assert_eq!(wide.row(57), &[57.0, 114.0, 171.0]);
        // The columns the summary reads of a coordinated vehicle, every row.
        assert_eq!(narrow.columns(), &["t_s", "along_track_m"]);
        assert_eq!(narrow.len(), 100);
        assert_eq!(narrow.row(99), &[99.0, 297.0]);
    }

    /// Issue 24, item 11: a long mission's trace is held within its budget, evenly decimated,
    /// its first and last rows kept; the summary's columns keep every row.
    #[test]
    fn a_long_trace_is_held_decimated_within_its_budget_with_its_ends() {
        let rows = 100_003;
        let (wide, narrow) = holder(rows, 1000);
        assert!(wide.len() <= 1001 && wide.len() > 500, "{}", wide.len());
        let t: Vec<f64> = (0..wide.len()).map(|k| wide.row(k)[0]).collect();
        assert_eq!(t[0], 0.0);
        assert_eq!(*t.last().unwrap(), (rows - 1) as f64);
        let stride = t[1] - t[0];
        assert_eq!(stride, 128.0);
        assert!(t[..t.len() - 1].windows(2).all(|w| w[1] - w[0] == stride));
        assert!((0..wide.len()).all(|k| wide.row(k)[1] == 2.0 * wide.row(k)[0]));
        assert_eq!(narrow.len(), rows);
    }

    #[test]
    fn packet_rows_read_back_as_written() {
        let names = vec!["a".to_string(), "b".to_string()];
        let recs = vec![
            PacketRecord {
                t_handed: 0.1,
                t_tx: Some(0.1),
                src: 0,
                dst: Some(1),
                seq: 3,
                bytes: 41,
                t_rx: Some(0.9671),
                reason: None,
            },
            PacketRecord {
                t_handed: 2.0,
                t_tx: None,
                src: 1,
                dst: None,
                seq: 0,
                bytes: 25,
                t_rx: None,
                reason: Some(DropReason::QueueFull),
            },
        ];
        let mut text = shoal_runtime::records::PACKETS_CSV_HEADER.to_string();
        shoal_runtime::records::packet_rows(&recs, &names, &mut text);
        assert_eq!(parse_packets(&text, &names), recs);
    }

    /// The binary part holds exactly what the CSV reads back as, for every drop reason, and
    /// reads back only when whole.
    #[test]
    fn the_binary_packets_part_reads_back_as_the_csv_does_and_only_when_whole() {
        use shoal_runtime::records::{packet_rows, parse_binary_packets, BinaryPacketWriter};
        let names = vec!["a".to_string(), "b".to_string(), "c".to_string()];
        let mut recs: Vec<PacketRecord> = DropReason::ALL
            .iter()
            .enumerate()
            .map(|(k, &r)| PacketRecord {
                t_handed: 0.1 * k as f64,
                t_tx: (k % 2 == 0).then_some(0.1 * k as f64 + 1e-7),
                src: (k % 3) as u32,
                dst: (k % 4 != 0).then_some(((k + 1) % 3) as u32),
                seq: k as u32 * 1000,
                bytes: 41 + k as u32,
                t_rx: (k % 2 == 0).then_some(88.31200000000001 + k as f64),
                reason: Some(r),
            })
            .collect();
        recs.push(PacketRecord {
            t_handed: 22.7,
            t_tx: Some(22.7),
            src: 2,
            dst: Some(0),
            seq: u32::MAX,
            bytes: 1024,
            t_rx: Some(f64::INFINITY),
            reason: None,
        });
        let mut text = shoal_runtime::records::PACKETS_CSV_HEADER.to_string();
        packet_rows(&recs, &names, &mut text);
        let from_csv = parse_packets(&text, &names);
        let mut bytes = Vec::new();
        let mut unfinished = Vec::new();
        {
            let mut w = BinaryPacketWriter::new(&mut bytes).unwrap();
            let (first, second) = recs.split_at(3);
            w.write(first).unwrap();
            w.write(second).unwrap();
            w.finish().unwrap();
            let mut u = BinaryPacketWriter::new(&mut unfinished).unwrap();
            u.write(&recs).unwrap();
        }
        assert_eq!(parse_binary_packets(&bytes).as_ref(), Some(&from_csv));
        // What the CSV leaves out, the binary form does too: a dropped packet's t_rx.
        assert!(from_csv
            .iter()
            .all(|r| r.reason.is_none() || r.t_rx.is_none()));
        assert!(recs.iter().any(|r| r.reason.is_some() && r.t_rx.is_some()));
        for n in 0..bytes.len() {
            assert_eq!(parse_binary_packets(&bytes[..n]), None, "cut at {n}");
        }
        assert_eq!(parse_binary_packets(&unfinished), None);
    }
}
