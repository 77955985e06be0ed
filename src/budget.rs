//! What a run will write and hold, estimated before anything starts (issue 24): `shoal check`
//! prints it, and `shoal run` refuses a scenario past the documented limits unless given
//! `--allow-large` (a `tick_s = 1e-9` typo would otherwise write tens of MB/s until the disk
//! is full).
//!
//! Traces: one row per tick per node, 12 bytes a value in the CSV (shortest round-trip
//! floats: 11.6 on the shipped scenarios). In memory (8 bytes a value) a run holds every row
//! of the few columns its summary reads and at most `rundata::HELD_VALUES` values of the rest
//! (`rundata::TraceHolder`). Packets: the periodic sources of
//! `load::offered_load` over the mission, one `packets.csv` row of about 60 bytes per
//! reception attempt (every other node); event-triggered broadcasts are not known before the
//! run, so packet figures are lower bounds for event-triggered fleets.

use crate::scenario::Scenario;
use shoal_agents::record::{TargetRecord, VehicleRecord};

/// The most a run writes without `--allow-large`, bytes.
pub const MAX_OUTPUT_BYTES: u64 = 20 << 30;
/// The most a run holds in memory without `--allow-large`, bytes.
pub const MAX_MEMORY_BYTES: u64 = 8 << 30;

const CSV_BYTES_PER_VALUE: u64 = 12;
const MEMORY_BYTES_PER_VALUE: u64 = 8;
const PACKET_ROW_BYTES: u64 = 60;
/// A packet record held in memory (`shoal_channel::model::PacketRecord`, with its vector).
const PACKET_RECORD_BYTES: u64 = 64;

/// A run's estimated size.
#[derive(Debug, Clone, PartialEq)]
pub struct Budget {
    pub ticks: u64,
    /// Every trace CSV, bytes.
    pub trace_bytes: u64,
    /// Reception attempts of the periodic sources (a lower bound with event triggering).
    pub packet_rows: u64,
    pub event_triggered: bool,
    /// Everything written, bytes (the traces and packets.csv dominate).
    pub output_bytes: u64,
    /// The traces and packet records held for the summary and the figures, bytes (what
    /// grows with the mission; the fleet's own state is not counted).
    pub memory_bytes: u64,
}

/// Estimate `s`'s outputs and memory (see the module's documentation).
pub fn estimate(s: &Scenario) -> Budget {
    let ticks = s.total_ticks();
    let values_per_tick = s.vehicles.len() as u64 * VehicleRecord::COLUMNS.len() as u64
        + s.targets.len() as u64 * TargetRecord::COLUMNS.len() as u64;
    let values = ticks.saturating_mul(values_per_tick);
    // What the trace holders keep: the summary's columns whole, the rest thinned.
    let narrow: u64 = (0..s.node_count())
        .map(|i| crate::rundata::summary_columns(s, i).len() as u64)
        .sum();
    let floor = (crate::rundata::MIN_HELD_ROWS as u64)
        .saturating_mul(values_per_tick)
        .max(crate::rundata::HELD_VALUES as u64);
    let held = ticks
        .saturating_mul(narrow)
        .saturating_add(values.min(floor));
    let load = crate::load::offered_load(s);
    let receivers = (load.nodes.len() as u64).saturating_sub(1).max(1);
    let packets: f64 = (load.nodes.iter())
        .flat_map(|n| n.sources.iter())
        .filter(|x| x.period_s > 0.0 && x.period_s.is_finite())
        .map(|x| s.sim.duration_s / x.period_s)
        .sum();
    let packet_rows = (packets as u64).saturating_mul(receivers);
    let trace_bytes = values.saturating_mul(CSV_BYTES_PER_VALUE);
    Budget {
        ticks,
        trace_bytes,
        packet_rows,
        event_triggered: load.nodes.iter().any(|n| n.event_triggered),
        output_bytes: trace_bytes.saturating_add(packet_rows.saturating_mul(PACKET_ROW_BYTES)),
        memory_bytes: held
            .saturating_mul(MEMORY_BYTES_PER_VALUE)
            .saturating_add(packet_rows.saturating_mul(PACKET_RECORD_BYTES)),
    }
}

/// Bytes as a person reads them.
pub fn human(bytes: u64) -> String {
    const UNITS: [&str; 5] = ["B", "kB", "MB", "GB", "TB"];
    let mut v = bytes as f64;
    let mut u = 0;
    while v >= 1000.0 && u + 1 < UNITS.len() {
        v /= 1000.0;
        u += 1;
    }
    if u == 0 {
        format!("{bytes} B")
    } else {
        format!("{v:.1} {}", UNITS[u])
    }
}

impl Budget {
    /// One line for `shoal check`.
    pub fn describe(&self) -> String {
        format!(
            "expected size: {} ticks, outputs about {} (traces {}, {} packet rows{}), memory about {}",
            self.ticks,
            human(self.output_bytes),
            human(self.trace_bytes),
            self.packet_rows,
            if self.event_triggered {
                " at least: event-triggered broadcasts not counted"
            } else {
                ""
            },
            human(self.memory_bytes)
        )
    }

    /// Why a run of this size is refused without `--allow-large`, if it is.
    pub fn refusal(&self) -> Option<String> {
        let over = |what: &str, v: u64, max: u64| {
            (v > max).then(|| format!("{what} about {} (limit {})", human(v), human(max)))
        };
        let reasons: Vec<String> = [
            over("outputs", self.output_bytes, MAX_OUTPUT_BYTES),
            over("memory", self.memory_bytes, MAX_MEMORY_BYTES),
        ]
        .into_iter()
        .flatten()
        .collect();
        (!reasons.is_empty()).then(|| {
            format!(
                "this run would be large: {} over {} ticks (sim.duration_s / sim.tick_s): check sim.tick_s and sim.duration_s, or give --allow-large",
                reasons.join(", "),
                self.ticks
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::load;
    use std::path::Path;

    fn two_lines(set: &[(&str, &str)]) -> Scenario {
        let o: Vec<_> = (set.iter())
            .map(|(k, v)| crate::scenario::Override {
                key: k.to_string(),
                value: v.to_string(),
                origin: format!("--set {k}={v}"),
            })
            .collect();
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/two-lines.toml");
        load(&p, &o).unwrap().scenario
    }

    #[test]
    fn the_estimate_is_near_what_the_shipped_run_writes_and_a_typo_is_refused() {
        // The shipped two-lines mission writes 3.96 MB of traces (6,000 rows of two vehicles
        // and a target) and 900 packet rows: within a few per cent.
        let b = estimate(&two_lines(&[]));
        assert_eq!(b.ticks, 6000);
        let traces = 1_735_295.0 + 1_703_374.0 + 520_010.0;
        assert!((b.trace_bytes as f64 / traces - 1.0).abs() < 0.1, "{b:?}");
        assert_eq!(b.refusal(), None);
        // A month at a 10 ms tick: 2.6e8 ticks, refused with the figures.
        let b = estimate(&two_lines(&[
            ("sim.tick_s", "0.01"),
            ("sim.duration_s", "2592000.0"),
        ]));
        let r = b.refusal().expect("refused");
        assert!(
            r.contains("outputs about") && r.contains("--allow-large"),
            "{r}"
        );
    }
}
