//! Text forms of what the channel counted: `packets.csv` rows and the channel's part of
//! `summary.json`. Pure formatting; the shells write the strings.

use serde_json::{json, Value};
use shoal_channel::model::{ChannelStats, Counters, DropCounts, DropReason, PacketRecord};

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

/// The channel's counters as JSON: per node (as sender and receiver) and per directed link.
pub fn stats_json(stats: &ChannelStats, names: &[String], adjacency: &[Vec<bool>]) -> Value {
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
    let mut links = Vec::new();
    for (i, a) in names.iter().enumerate() {
        for (j, b) in names.iter().enumerate() {
            if !adjacency[i][j] {
                continue;
            }
            let l = &stats.links[i][j];
            let (drops, in_flight) = drops_and_in_flight(&l.drops);
            links.push(json!({
                "src": a, "dst": b,
                "attempts": l.attempts,
                "delivered": l.delivered,
                "dropped": drops,
                "in_flight_at_end": in_flight,
                "delivered_ratio": ratio(l.delivered, l.attempts - in_flight),
                "latency_s": latency(l),
            }));
        }
    }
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
        "links": links,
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
