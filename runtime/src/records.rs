//! Text forms of what the channel counted: `packets.csv` rows and the channel's part of
//! `summary.json`. Pure formatting; the shells write the strings.

use serde_json::{json, Value};
use shoal_channel::model::{ChannelStats, Counters, DropCounts, DropReason, PacketRecord};

/// The binary form's file in the run's `parts/` ([`BinaryPacketWriter`]).
pub const PACKETS_PART_FILE: &str = "packets.bin";
const PACKETS_MAGIC: &[u8; 8] = b"SHOALPK1";
/// Bytes of one record in the binary form.
const PACKET_RECORD_BYTES: usize = 3 * 8 + 4 * 4 + 2;

/// `packets.csv`'s records in binary form, which the emulator writes into the run's `parts/`
/// beside the CSV so that the launcher reads them back without parsing text (the one place
/// that knows the layout, with [`parse_binary_packets`]). Little-endian throughout:
///
/// | bytes | what |
/// |---|---|
/// | 8 | `SHOALPK1` |
/// | 42 per record | `t_handed`, `t_tx`, `t_rx` (f64); `src`, `dst`, `seq`, `bytes` (u32); which options are present (u8: bit 0 `t_tx`, bit 1 `dst`, bit 2 `t_rx`); the reason (u8: 0 delivered, k + 1 `DropReason::ALL[k]`) |
/// | 8 | the record count (u64), written by [`BinaryPacketWriter::finish`] |
/// | 8 | `SHOALEND` |
pub struct BinaryPacketWriter<W: std::io::Write> {
    out: W,
    records: u64,
    buf: Vec<u8>,
}

impl<W: std::io::Write> BinaryPacketWriter<W> {
    pub fn new(mut out: W) -> std::io::Result<Self> {
        out.write_all(PACKETS_MAGIC)?;
        Ok(Self {
            out,
            records: 0,
            buf: Vec::new(),
        })
    }

    /// Append `records` as `packets.csv` holds them ([`packet_rows`]): a dropped packet has
    /// no `t_rx`, a NaN time is absent, and a row whose `t_handed` is NaN is left out (the CSV
    /// reader skips it).
    pub fn write(&mut self, records: &[PacketRecord]) -> std::io::Result<()> {
        self.buf.clear();
        let written = records.iter().filter(|r| !r.t_handed.is_nan());
        let mut n = 0;
        for r in written {
            n += 1;
            let t_tx = r.t_tx.filter(|t| !t.is_nan());
            let t_rx = r.t_rx.filter(|t| !t.is_nan() && r.reason.is_none());
            for v in [r.t_handed, t_tx.unwrap_or(0.0), t_rx.unwrap_or(0.0)] {
                self.buf.extend_from_slice(&v.to_le_bytes());
            }
            for v in [r.src, r.dst.unwrap_or(0), r.seq, r.bytes] {
                self.buf.extend_from_slice(&v.to_le_bytes());
            }
            let present =
                t_tx.is_some() as u8 | (r.dst.is_some() as u8) << 1 | (t_rx.is_some() as u8) << 2;
            let reason = r.reason.map_or(0, |x| {
                1 + DropReason::ALL
                    .iter()
                    .position(|&a| a == x)
                    .expect("a reason of ALL") as u8
            });
            self.buf.extend_from_slice(&[present, reason]);
        }
        self.records += n;
        self.out.write_all(&self.buf)
    }

    /// Write the end marker and flush: only now does the file read back.
    pub fn finish(&mut self) -> std::io::Result<()> {
        crate::parts::finish(&mut self.out, self.records)
    }
    /// Push what is buffered to the file (still incomplete: no end marker).
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// Read [`BinaryPacketWriter`]'s file back. None unless it is whole (its end marker, and as
/// many records as it counts): a run whose emulator died leaves it unfinished, and the
/// caller parses `packets.csv` instead.
pub fn parse_binary_packets(bytes: &[u8]) -> Option<Vec<PacketRecord>> {
    let (records, count) = crate::parts::items_and_count(bytes.strip_prefix(PACKETS_MAGIC)?)?;
    if records.len() % PACKET_RECORD_BYTES != 0
        || (records.len() / PACKET_RECORD_BYTES) as u64 != count
    {
        return None;
    }
    let f = |b: &[u8], at: usize| f64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"));
    let u = |b: &[u8], at: usize| u32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"));
    records
        .chunks_exact(PACKET_RECORD_BYTES)
        .map(|b| {
            let (present, reason) = (b[40], b[41]);
            Some(PacketRecord {
                t_handed: f(b, 0),
                t_tx: (present & 1 != 0).then(|| f(b, 8)),
                t_rx: (present & 4 != 0).then(|| f(b, 16)),
                src: u(b, 24),
                dst: (present & 2 != 0).then(|| u(b, 28)),
                seq: u(b, 32),
                bytes: u(b, 36),
                reason: match reason {
                    0 => None,
                    k => Some(*DropReason::ALL.get(k as usize - 1)?),
                },
            })
        })
        .collect()
}

pub const PACKETS_CSV_HEADER: &str = "t_handed_s,t_tx_s,src,dst,seq,bytes,t_rx_s,outcome,reason\n";

/// Append `records` as CSV rows; `names` maps node indices to names. Times always as floats
/// ([`crate::trace::push_float`]); a dropped packet has no `t_rx_s` (it was never received).
pub fn packet_rows(records: &[PacketRecord], names: &[String], out: &mut String) {
    use crate::trace::push_float;
    // Plain pushes, not `write!`: one row per receiver of every packet makes this the
    // emulator's busiest text (the bytes are the same as Display's).
    for r in records {
        push_float(out, r.t_handed);
        out.push(',');
        if let Some(t) = r.t_tx {
            push_float(out, t);
        }
        out.push(',');
        out.push_str(&names[r.src as usize]);
        out.push(',');
        out.push_str(r.dst.map(|d| names[d as usize].as_str()).unwrap_or("-"));
        out.push(',');
        push_u64(out, r.seq as u64);
        out.push(',');
        push_u64(out, r.bytes as u64);
        out.push(',');
        if let (Some(t), None) = (r.t_rx, r.reason) {
            push_float(out, t);
        }
        out.push(',');
        out.push_str(if r.reason.is_none() {
            "delivered"
        } else {
            "dropped"
        });
        out.push(',');
        out.push_str(r.reason.map(|x| x.as_str()).unwrap_or(""));
        out.push('\n');
    }
}

/// `v` in decimal, as `Display` writes it.
fn push_u64(out: &mut String, mut v: u64) {
    let mut digits = [0u8; 20];
    let mut k = digits.len();
    loop {
        k -= 1;
        digits[k] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    out.push_str(std::str::from_utf8(&digits[k..]).expect("ASCII digits"));
}

fn latency(c: &Counters) -> Value {
    if c.delivered == 0 {
        json!({ "mean": null, "min": null, "max": null })
    } else {
        json!({ "mean": c.latency_sum_s / c.delivered as f64, "min": c.latency_min_s, "max": c.latency_max_s })
    }
}

/// Drop counts as a JSON object: the reasons that happened, by name in alphabetical order.
fn by_name(d: &DropCounts) -> Value {
    Value::Object(
        d.nonzero_by_name()
            .map(|(name, n)| (name.to_string(), json!(n)))
            .collect(),
    )
}

/// Drops less the `in_flight` ones, and how many those are: a reception still in the water at
/// the end of the mission (or a packet still queued at its sender) is not a loss, so it is
/// reported apart, and the delivered ratio is taken over the receptions that were judged.
fn drops_and_in_flight(d: &DropCounts) -> (Value, u64) {
    (
        by_name(&d.without(DropReason::InFlight)),
        d.get(DropReason::InFlight),
    )
}

fn ratio(a: u64, b: u64) -> Value {
    if b == 0 {
        Value::Null
    } else {
        json!(a as f64 / b as f64)
    }
}

/// The channel's counters as JSON: per node (as sender and receiver) and over the fleet. The
/// per-link counters are a table of their own ([`write_link_rows`]): as JSON they made
/// `summary.json` grow with the square of the fleet.
pub fn stats_json(stats: &ChannelStats, names: &[String]) -> Value {
    let nodes: serde_json::Map<String, Value> = names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let s = &stats.as_sender[i];
            let r = &stats.as_receiver[i];
            let (sender_drops, queued_at_end) = drops_and_in_flight(&s.sender_drops);
            let (drops, in_flight) = drops_and_in_flight(&r.drops);
            (
                n.clone(),
                json!({
                    "sent": s.handed,
                    "transmitted": s.transmitted,
                    "dropped_at_sender": sender_drops,
                    "queued_at_end": queued_at_end,
                    "reception_attempts": r.attempts,
                    "delivered": r.delivered,
                    "dropped": drops,
                    "in_flight_at_end": in_flight,
                    "delivered_ratio": ratio(r.delivered, r.attempts - in_flight),
                }),
            )
        })
        .collect();
    let attempts: u64 = stats.as_receiver.iter().map(|c| c.attempts).sum();
    let delivered: u64 = stats.as_receiver.iter().map(|c| c.delivered).sum();
    let mut dropped = DropCounts::default();
    for c in &stats.as_receiver {
        dropped += &c.drops;
    }
    let mut sender_drops = DropCounts::default();
    for c in &stats.as_sender {
        sender_drops += &c.sender_drops;
    }
    let (sender_drops, queued_at_end) = drops_and_in_flight(&sender_drops);
    let (dropped, in_flight) = drops_and_in_flight(&dropped);
    // Latency over every delivered reception of the fleet.
    let fleet = stats.as_receiver.iter().fold(
        Counters {
            latency_min_s: f64::INFINITY,
            latency_max_s: f64::NEG_INFINITY,
            ..Counters::default()
        },
        |mut f, c| {
            if c.delivered > 0 {
                f.delivered += c.delivered;
                f.latency_sum_s += c.latency_sum_s;
                f.latency_min_s = f.latency_min_s.min(c.latency_min_s);
                f.latency_max_s = f.latency_max_s.max(c.latency_max_s);
            }
            f
        },
    );
    json!({
        "nodes": nodes,
        "totals": {
            "sent": stats.as_sender.iter().map(|c| c.handed).sum::<u64>(),
            "transmitted": stats.as_sender.iter().map(|c| c.transmitted).sum::<u64>(),
            "dropped_at_sender": sender_drops,
            "queued_at_end": queued_at_end,
            "reception_attempts": attempts,
            "delivered": delivered,
            "dropped": dropped,
            "in_flight_at_end": in_flight,
            "delivered_ratio": ratio(delivered, attempts - in_flight),
            "latency_s": latency(&fleet),
        }
    })
}

/// The channel's per-link table in the run's `parts/` ([`write_link_rows`]), which the
/// launcher joins with the receivers' news into `links.csv`.
pub const LINKS_PART_FILE: &str = "links.csv";

/// The columns of `links.csv` that the channel fills, after `src` and `dst`: counts of the
/// receptions of that link, one `dropped_<reason>` per drop reason but `in_flight` (its own
/// column), and the latency of the delivered ones.
pub fn link_columns() -> String {
    let mut h = String::from(
        "src,dst,attempts,delivered,dropped,in_flight_at_end,delivered_ratio,\
         latency_mean_s,latency_min_s,latency_max_s",
    );
    for r in DropReason::ALL {
        if r != DropReason::InFlight {
            h.push_str(",dropped_");
            h.push_str(r.as_str());
        }
    }
    h
}

/// Write one line per directed link with at least one reception attempt, in (src, dst) index
/// order: the two indices, then the [`link_columns`] (names for `src` and `dst`). A value
/// that does not exist (a ratio of no judged attempt, the latency of no delivery) is empty.
pub fn write_link_rows(
    stats: &ChannelStats,
    names: &[String],
    out: &mut impl std::io::Write,
) -> std::io::Result<()> {
    use crate::trace::push_float;
    let mut line = String::new();
    for (&(src, dst), l) in &stats.links {
        line.clear();
        push_u64(&mut line, src as u64);
        line.push(',');
        push_u64(&mut line, dst as u64);
        line.push(',');
        line.push_str(&names[src as usize]);
        line.push(',');
        line.push_str(&names[dst as usize]);
        let in_flight = l.drops.get(DropReason::InFlight);
        let dropped = l.drops.without(DropReason::InFlight);
        for v in [l.attempts, l.delivered, dropped.total(), in_flight] {
            line.push(',');
            push_u64(&mut line, v);
        }
        let judged = l.attempts - in_flight;
        let ratio = (judged > 0).then(|| l.delivered as f64 / judged as f64);
        let latency = (l.delivered > 0).then(|| {
            [
                l.latency_sum_s / l.delivered as f64,
                l.latency_min_s,
                l.latency_max_s,
            ]
        });
        let latency = latency.map_or([None; 3], |x| x.map(Some));
        for v in std::iter::once(ratio).chain(latency) {
            line.push(',');
            if let Some(v) = v {
                push_float(&mut line, v);
            }
        }
        for r in DropReason::ALL {
            if r != DropReason::InFlight {
                line.push(',');
                push_u64(&mut line, l.drops.get(r));
            }
        }
        line.push('\n');
        out.write_all(line.as_bytes())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::push_u64;

    #[test]
    fn integers_are_written_as_display_writes_them() {
        for v in [0, 7, 10, 99, 1234567890, u32::MAX as u64, u64::MAX] {
            let mut s = String::from("x");
            push_u64(&mut s, v);
            assert_eq!(s, format!("x{v}"));
        }
    }
}
