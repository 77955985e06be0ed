//! `summary.json` (from the parts the emulator and nodes produced, and the series of the
//! run, read once) and the table on stdout.

mod coordination;
pub mod links;
mod table;
mod tracking;

pub use coordination::{coordination_report, zeta_series, CoordinationReport};
pub use table::table;
pub use tracking::{distance_series, tracking_report, TrackingReport};

use crate::rundata::{Parts, RunData};
use crate::scenario::Scenario;
use serde::Serialize;
use serde_json::{json, Map, Value};
use std::path::Path;

pub const SCHEMA_VERSION: u32 = 1;

/// `summary.json`, typed where Shoal computes it; the channel's and the nodes' parts are
/// carried as their processes wrote them. Serialised through a JSON map, so keys are sorted.
#[derive(Debug, Serialize)]
struct Summary<'a> {
    schema_version: u32,
    scenario: &'a str,
    seed: u64,
    duration_s: f64,
    tick_s: f64,
    completed: Value,
    ticks_run: Value,
    latency_bound_ticks: Value,
    sync_windows: Value,
    /// The `ideal` oracle's model of a target differed from the target's reports at this many
    /// ticks (never expected; absent when 0): the trackers then saw the model's truth.
    #[serde(skip_serializing_if = "Option::is_none")]
    oracle_mismatched_ticks: Option<Value>,
    dead_nodes: Vec<Value>,
    nodes: Map<String, Value>,
    /// What `links.csv` holds: how many pairs, the worst ones.
    links: Value,
    totals: Value,
    /// Per kind of packet: sent, sender drops, attempts, delivered, in flight, ratio.
    delivery_by_kind: Value,
    coordination: Option<CoordinationReport>,
    tracking: Option<TrackingReport>,
    provenance: Value,
}

/// Write `summary.json` from the parts and the run's series, remove `parts/` (if any), and
/// return the summary. `process_deaths` are nodes the launcher saw die, with how (e.g.
/// "killed by signal 9").
pub fn write_summary(
    out: &Path,
    s: &Scenario,
    process_deaths: &[(String, String)],
    parts: &Parts,
    data: &RunData,
) -> std::io::Result<Value> {
    let channel = parts.channel.as_ref();
    let field = |k: &str| channel.map_or(Value::Null, |c| c[k].clone());
    let coordination = s
        .coordination
        .as_ref()
        .map(|c| coordination_report(data, s, c.formation_threshold));
    let mut nodes = node_entries(s, parts);
    for (name, v) in coordination.iter().flat_map(|c| &c.vehicles) {
        if let Some(Value::Object(n)) = nodes.get_mut(name) {
            n.insert("coordination".into(), json!(v));
        }
    }
    let summary = Summary {
        schema_version: SCHEMA_VERSION,
        scenario: &s.name,
        seed: s.seed,
        duration_s: s.sim.duration_s,
        tick_s: s.sim.tick_s,
        completed: channel.map_or(json!(false), |c| c["completed"].clone()),
        ticks_run: field("ticks_run"),
        latency_bound_ticks: field("latency_bound_ticks"),
        sync_windows: field("sync_windows"),
        oracle_mismatched_ticks: channel.and_then(|c| c.get("oracle_mismatched_ticks").cloned()),
        dead_nodes: dead_nodes(channel, process_deaths),
        nodes,
        links: links::write_links(out, parts)?,
        totals: channel.map_or(Value::Null, |c| c["channel"]["totals"].clone()),
        delivery_by_kind: delivery_by_kind(parts, data),
        coordination,
        tracking: s
            .tracking
            .as_ref()
            .and_then(|t| tracking_report(data, s, t)),
        provenance: crate::provenance::for_summary(&resolved(out)),
    };
    let summary = serde_json::to_value(&summary).expect("a summary is JSON");
    shoal_runtime::parts::write_atomic(
        &out.join("summary.json"),
        (serde_json::to_string_pretty(&summary).expect("json") + "\n").as_bytes(),
    )
    .map_err(std::io::Error::other)?;
    let _ = std::fs::remove_dir_all(out.join("parts"));
    Ok(summary)
}

/// Per kind of packet (coordination, state, tracking, exosystem, fault): how many were handed,
/// dropped at their senders, and of their reception attempts how many were delivered, dropped,
/// or still in flight at the end, with the delivered ratio over those judged. Joins each
/// sender's `kinds_handed` (its packets' kinds in sequence order) to `packets.csv`; packets of
/// a node whose process died before writing its part are left out (their kinds are unknown).
fn delivery_by_kind(parts: &Parts, data: &RunData) -> Value {
    use shoal_channel::DropReason;
    use shoal_runtime::node_runner::{kind_of_letter, PACKET_KINDS};
    let kinds: Vec<Vec<Option<&str>>> = parts
        .nodes
        .iter()
        .map(|p| {
            p.as_ref()
                .and_then(|p| p["kinds_handed"].as_str())
                .map_or(Vec::new(), |k| k.chars().map(kind_of_letter).collect())
        })
        .collect();
    #[derive(Default)]
    struct Tally {
        handed: u64,
        dropped_at_sender: u64,
        queued_at_end: u64,
        attempts: u64,
        delivered: u64,
        in_flight_at_end: u64,
    }
    let mut tally: Vec<Tally> = PACKET_KINDS.iter().map(|_| Tally::default()).collect();
    let index = |kind: &str| PACKET_KINDS.iter().position(|(k, _)| *k == kind);
    for k in kinds.iter().flatten().flatten() {
        if let Some(i) = index(k) {
            tally[i].handed += 1;
        }
    }
    for r in &data.packets {
        let kind = kinds
            .get(r.src as usize)
            .and_then(|k| k.get(r.seq as usize).copied().flatten());
        let Some(t) = kind.and_then(index).map(|i| &mut tally[i]) else {
            continue;
        };
        let in_flight = r.reason == Some(DropReason::InFlight);
        match r.dst {
            None if in_flight => t.queued_at_end += 1,
            None => t.dropped_at_sender += 1,
            Some(_) => {
                t.attempts += 1;
                t.delivered += u64::from(r.reason.is_none());
                t.in_flight_at_end += u64::from(in_flight);
            }
        }
    }
    let by_kind: Map<String, Value> = PACKET_KINDS
        .iter()
        .zip(&tally)
        .filter(|(_, t)| t.handed > 0)
        .map(|((kind, _), t)| {
            let judged = t.attempts - t.in_flight_at_end;
            let ratio = (judged > 0).then(|| t.delivered as f64 / judged as f64);
            (
                kind.to_string(),
                json!({
                    "sent": t.handed,
                    "dropped_at_sender": t.dropped_at_sender,
                    "queued_at_end": t.queued_at_end,
                    "reception_attempts": t.attempts,
                    "delivered": t.delivered,
                    "dropped": t.attempts - t.delivered - t.in_flight_at_end,
                    "in_flight_at_end": t.in_flight_at_end,
                    "delivered_ratio": ratio,
                }),
            )
        })
        .collect();
    Value::Object(by_kind)
}

/// What each node's entry merges: its kind, the channel's counts of it as sender and
/// receiver, and its own part (or that its process died before writing one).
fn node_entries(s: &Scenario, parts: &Parts) -> Map<String, Value> {
    let channel = parts.channel.as_ref();
    let mut nodes = Map::new();
    for (i, name) in s.node_names().iter().enumerate() {
        let mut n = Map::new();
        n.insert("kind".into(), json!(crate::fleet::node_kind(s, i)));
        if let Some(c) = channel.and_then(|c| c["channel"]["nodes"].get(name)) {
            for (k, v) in c.as_object().into_iter().flatten() {
                n.insert(k.clone(), v.clone());
            }
        }
        match parts.nodes.get(i).and_then(|p| p.as_ref()) {
            Some(p) => {
                for k in NODE_PART_FIELDS {
                    n.insert(k.into(), p[k].clone());
                }
                n.insert(
                    "news".into(),
                    news_entry(parts.news.get(i).map_or(&[], |n| n)),
                );
                n.insert("process".into(), json!("finished"));
            }
            None => {
                n.insert("process".into(), json!("died"));
            }
        }
        nodes.insert(name.clone(), Value::Object(n));
    }
    nodes
}

/// The fields of a node's part (`NodeSummary`) that its summary entry carries.
const NODE_PART_FIELDS: [&str; 7] = [
    "broadcasts",
    "broadcasts_by_kind",
    "broadcast_times_s",
    "received",
    "decode_errors",
    "mission",
    "ticks",
];

/// `nodes.<name>.news`: how many senders the node heard and the oldest its news from any of
/// them got (the news per sender are rows of `links.csv`).
fn news_entry(news: &[shoal_runtime::node_runner::NewsSummary]) -> Value {
    let oldest = news
        .iter()
        .filter_map(|n| n.age_max_s)
        .fold(None, |m: Option<f64>, a| Some(m.map_or(a, |m| m.max(a))));
    json!({ "senders_heard": news.len(), "age_max_s": oldest })
}

/// The nodes the emulator found dead, with how the launcher saw them die (a node the emulator
/// killed as stalled keeps how = "stalled"), then what the launcher found stalled that the
/// emulator could not list, and the emulator itself when it died (no `detected_at_s`).
fn dead_nodes(channel: Option<&Value>, process_deaths: &[(String, String)]) -> Vec<Value> {
    let mut dead: Vec<Value> = channel
        .and_then(|c| c["dead_nodes"].as_array().cloned())
        .unwrap_or_default()
        .into_iter()
        .map(|mut d| {
            let name = d["name"].as_str().unwrap_or("").to_string();
            if let Some((_, how)) = process_deaths.iter().find(|(n, _)| *n == name) {
                if d["how"].is_null() {
                    d["how"] = json!(how);
                }
            }
            d
        })
        .collect();
    for (name, how) in process_deaths {
        // The emulator is in no channel list (it wrote none when it died).
        if (how == "stalled" || name == "emulator")
            && !dead.iter().any(|d| d["name"] == json!(name))
        {
            dead.push(json!({"name": name, "how": how, "detected_at_s": null}));
        }
    }
    dead
}

/// The run folder's `scenario.resolved.toml`, which every process of the run read.
pub fn resolved(out: &Path) -> Vec<u8> {
    std::fs::read(out.join("scenario.resolved.toml")).unwrap_or_default()
}
