//! The short table `shoal run` prints at the end, from the summary.

use serde_json::Value;

fn num(v: &Value) -> String {
    match v {
        Value::Number(n) => {
            if let Some(f) = n.as_f64().filter(|_| !n.is_u64()) {
                format!("{f:.3}")
            } else {
                n.to_string()
            }
        }
        Value::Null => "-".into(),
        v => v.to_string(),
    }
}

/// One node's line of the table.
fn node_row(name: &str, n: &Value) -> String {
    let drops = n["dropped"]
        .as_object()
        .map(|m| {
            m.iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(" ")
        })
        .unwrap_or_default();
    let total = |v: &Value| -> u64 {
        v.as_object()
            .map(|m| m.values().filter_map(|v| v.as_u64()).sum())
            .unwrap_or(0)
    };
    format!(
        "{:<12} {:<8} {:>6} {:>6} {:>6} {:>8} {:>8} {:>7} {:>7} {:>9}  {}{}\n",
        name,
        n["kind"].as_str().unwrap_or(""),
        num(&n["sent"]),
        num(&n["broadcasts"]),
        num(&n["broadcasts_by_kind"]["coordination"]),
        num(&n["delivered"]),
        total(&n["dropped"]),
        num(&n["in_flight_at_end"]),
        total(&n["dropped_at_sender"]),
        num(&n["mission"]["cross_track_error_m"]["rms"]),
        drops,
        if n["process"] == "died" {
            "  [process died]"
        } else {
            ""
        }
    )
}

/// What the columns mean (summary.json names in brackets).
const LEGEND: &str =
    "columns: sent = packets handed to the modem [sent]; bcasts = broadcasts of every \
kind; coord = coordination broadcasts (what k_c tunes);\n  rx_ok = receptions delivered to the \
node [delivered]; rx_drop = receptions lost at it, by reason at the end [dropped]; in_flt = \
receptions still in the water when the mission ended [in_flight_at_end];\n  tx_drop = its packets \
dropped at its own modem [dropped_at_sender]; xtrack_rms = RMS cross-track error, m; by kind: \
[delivery_by_kind]\n";

/// The short table printed at the end of a run.
pub fn table(summary: &Value) -> String {
    let mut out = format!(
        "{:<12} {:<8} {:>6} {:>6} {:>6} {:>8} {:>8} {:>7} {:>7} {:>9}  {}\n",
        "node",
        "kind",
        "sent",
        "bcasts",
        "coord",
        "rx_ok",
        "rx_drop",
        "in_flt",
        "tx_drop",
        "xtrack_rms",
        "drops by reason"
    );
    for (name, n) in summary["nodes"].as_object().into_iter().flatten() {
        out.push_str(&node_row(name, n));
    }
    let t = &summary["totals"];
    out.push_str(&format!(
        "delivered {} of {} reception attempts (ratio {} of those judged; {} still in flight at the end); {} synchronisations; completed: {}\n",
        num(&t["delivered"]),
        num(&t["reception_attempts"]),
        num(&t["delivered_ratio"]),
        num(&t["in_flight_at_end"]),
        num(&summary["sync_windows"]),
        summary["completed"]
    ));
    // Per kind: what threshold tuning counts (coordination) apart from the rest.
    let kinds: Vec<String> = summary["delivery_by_kind"]
        .as_object()
        .into_iter()
        .flatten()
        .map(|(k, d)| {
            format!(
                "{k} {} sent, {} of {} delivered ({}), {} sender drops",
                num(&d["sent"]),
                num(&d["delivered"]),
                num(&d["reception_attempts"]),
                num(&d["delivered_ratio"]),
                num(&d["dropped_at_sender"]),
            )
        })
        .collect();
    if !kinds.is_empty() {
        out.push_str(&format!("by kind: {}\n", kinds.join("; ")));
    }
    out.push_str(LEGEND);
    let c = &summary["coordination"];
    if c.is_object() {
        out.push_str(&format!(
            "coordination: |zeta| bound over the final window {}, formation from {} s\n",
            num(&c["zeta_bound_final_window"]),
            num(&c["time_to_formation_s"])
        ));
    }
    let tr = &summary["tracking"];
    if let Some(trackers) = tr["trackers"].as_object() {
        let (mut lo, mut hi, mut belief) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
        for v in trackers.values() {
            let d = &v["distance_minus_radius_final_window_m"];
            if let (Some(a), Some(b)) = (d[0].as_f64(), d[1].as_f64()) {
                lo = lo.min(a);
                hi = hi.max(b);
            }
            belief = belief.max(v["target_belief_error_m"]["mean"].as_f64().unwrap_or(0.0));
        }
        let band = if lo.is_finite() {
            format!("[{lo:+.3}, {hi:+.3}] m")
        } else {
            "-".into()
        };
        out.push_str(&format!(
            "tracking {}: distance to it less the radius {band}, spread error {} rad, belief error (mean, worst tracker) {belief:.3} m{}\n",
            tr["target"].as_str().unwrap_or(""),
            num(&tr["spread_error_final_window_rad"]),
            if tr["ideal"] == true { " (ideal knowledge)" } else { "" },
        ));
    }
    out
}
