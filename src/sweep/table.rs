//! What a sweep writes: the figures of each fleet (read from its summary.json), their
//! statistics per grid point in `sweep.csv` and `sweep.md`, the choice of k_c, and the
//! broadcasts-against-error figure. A sweep on one machine and a merge of its shards both
//! write these from the same fleet folders, so their tables are identical.

use super::grid::Point;
use super::spec::{point_folder, Spec};
use serde_json::Value;
use std::path::Path;

/// The message kinds a node's `broadcasts_by_kind` counts (runtime's NodeSummary), in the
/// order of the table. `coordination` is what the event trigger (k_c) tunes.
pub(super) const KINDS: [&str; 5] = ["coordination", "state", "tracking", "exosystem", "fault"];

fn field(v: &Value, path: &[&str]) -> Option<f64> {
    let mut x = v;
    for p in path {
        x = x.get(p)?;
    }
    x.as_f64()
}

/// Figures of one fleet.
#[derive(Clone, Default, Debug)]
pub(super) struct Figures {
    /// Broadcasts of every node per message kind, in [`KINDS`] order.
    by_kind: [f64; 5],
    /// Every packet the nodes handed their modems (the sum over kinds).
    packets: f64,
    /// Coordination broadcasts of each vehicle, by name.
    per_vehicle: Vec<(String, f64)>,
    delivered: f64,
    dropped: f64,
    zeta_bound: f64,
    zeta_rms: f64,
    cross_track_band: f64,
}

impl Figures {
    fn coordination(&self) -> f64 {
        self.by_kind[0]
    }
}

/// The figures a sweep tabulates, from one run's summary.json.
pub(super) fn figures(s: &Value) -> Figures {
    let nodes = s["nodes"].as_object().cloned().unwrap_or_default();
    let vehicles: Vec<(&String, &Value)> = nodes
        .iter()
        .filter(|(_, n)| n["kind"] == "vehicle")
        .collect();
    let per_vehicle: Vec<(String, f64)> = vehicles
        .iter()
        .map(|(name, n)| {
            let c = n["broadcasts_by_kind"]["coordination"]
                .as_f64()
                .unwrap_or(0.0);
            ((*name).clone(), c)
        })
        .collect();
    // Folded from +0: an empty f64 sum is -0, which prints "-0".
    let mut by_kind = [0.0; 5];
    for (i, kind) in KINDS.iter().enumerate() {
        by_kind[i] = nodes
            .values()
            .map(|n| n["broadcasts_by_kind"][kind].as_f64().unwrap_or(0.0))
            .fold(0.0, |a, b| a + b);
    }
    let packets = nodes
        .values()
        .map(|n| n["broadcasts"].as_f64().unwrap_or(0.0))
        .fold(0.0, |a, b| a + b);
    let band = vehicles
        .iter()
        .map(|(_, n)| {
            let c = &n["mission"]["cross_track_error_m"];
            c["max"]
                .as_f64()
                .unwrap_or(0.0)
                .abs()
                .max(c["min"].as_f64().unwrap_or(0.0).abs())
        })
        .fold(0.0, f64::max);
    Figures {
        by_kind,
        packets,
        per_vehicle,
        delivered: field(s, &["totals", "delivered"]).unwrap_or(0.0),
        dropped: s["totals"]["dropped"].as_object().map_or(0.0, |m| {
            m.values()
                .filter_map(|v| v.as_f64())
                .fold(0.0, |a, b| a + b)
        }),
        zeta_bound: field(s, &["coordination", "zeta_bound_final_window"]).unwrap_or(f64::NAN),
        zeta_rms: field(s, &["coordination", "zeta_rms_final_window"]).unwrap_or(f64::NAN),
        cross_track_band: band,
    }
}

/// Mean, min and max.
fn stats(xs: &[f64]) -> (f64, f64, f64) {
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    (
        mean,
        xs.iter().cloned().fold(f64::INFINITY, f64::min),
        xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    )
}

/// A float for the CSV, always written as one (`3.0`, not `3`), so a column keeps its type
/// from sweep to sweep; shortest round-trip digits otherwise.
fn num(x: f64) -> String {
    if x.is_finite() && x.fract() == 0.0 && x.abs() < 1e15 {
        format!("{x:.1}")
    } else {
        format!("{x}")
    }
}

/// One grid point over its seeds: the statistics its table rows print.
struct PointStats {
    /// Coordination broadcasts of all vehicles: mean, min, max over seeds.
    broadcasts: (f64, f64, f64),
    /// Broadcasts per kind, mean over seeds, in [`KINDS`] order.
    by_kind: [f64; 5],
    /// Every packet of the nodes, mean over seeds.
    packets: f64,
    /// Coordination-error bound: mean, min, max over seeds.
    zeta_bound: (f64, f64, f64),
    /// Mean coordination broadcasts of each vehicle (names of the sweep's vehicles; NaN for
    /// one this point does not have).
    per_vehicle: Vec<f64>,
    delivered: f64,
    dropped: f64,
    zeta_rms: f64,
    /// Worst over seeds.
    cross_track_band: f64,
}

impl PointStats {
    fn of(f: &[&Figures], vehicles: &[String]) -> PointStats {
        let col = |g: &dyn Fn(&Figures) -> f64| stats(&f.iter().map(|x| g(x)).collect::<Vec<_>>());
        let per_vehicle: Vec<f64> = vehicles
            .iter()
            .map(|name| {
                col(&|x| {
                    x.per_vehicle
                        .iter()
                        .find(|(n, _)| n == name)
                        .map_or(f64::NAN, |v| v.1)
                })
                .0
            })
            .collect();
        let mut by_kind = [0.0; 5];
        for (i, b) in by_kind.iter_mut().enumerate() {
            *b = col(&|x| x.by_kind[i]).0;
        }
        PointStats {
            broadcasts: col(&|x| x.coordination()),
            by_kind,
            packets: col(&|x| x.packets).0,
            zeta_bound: col(&|x| x.zeta_bound),
            per_vehicle,
            delivered: col(&|x| x.delivered).0,
            dropped: col(&|x| x.dropped).0,
            zeta_rms: col(&|x| x.zeta_rms).0,
            cross_track_band: col(&|x| x.cross_track_band).2,
        }
    }

    fn csv_row(&self, vals: &[&str], seeds: usize, folder: &str) -> String {
        let (b, z) = (self.broadcasts, self.zeta_bound);
        let mut cells: Vec<String> = vals.iter().map(|v| v.to_string()).collect();
        cells.push(seeds.to_string());
        cells.extend([b.0, b.1, b.2].map(num));
        cells.extend(self.by_kind[1..].iter().map(|x| num(*x)));
        cells.extend(
            [
                self.packets,
                self.delivered,
                self.dropped,
                z.0,
                z.1,
                z.2,
                self.zeta_rms,
                self.cross_track_band,
            ]
            .map(num),
        );
        cells.extend(self.per_vehicle.iter().map(|x| num(*x)));
        cells.push(folder.to_string());
        cells.join(",") + "\n"
    }

    fn md_row(&self, vals: &[&str], folder: &str) -> String {
        let (b, z) = (self.broadcasts, self.zeta_bound);
        let per_vehicle: Vec<String> = self.per_vehicle.iter().map(|x| format!("{x:.1}")).collect();
        let others: Vec<String> = self.by_kind[1..]
            .iter()
            .map(|x| format!("{x:.1}"))
            .collect();
        format!(
            "| {} | {:.1} ({:.0}–{:.0}) | {} | {} | {:.1} | {:.0} | {:.0} | {:.4} ({:.4}–{:.4}) | {:.4} | {:.3} | {folder} |\n",
            vals.join(" | "),
            b.0,
            b.1,
            b.2,
            per_vehicle.join(" | "),
            others.join(" | "),
            self.packets,
            self.delivered,
            self.dropped,
            z.0,
            z.1,
            z.2,
            self.zeta_rms,
            self.cross_track_band
        )
    }
}

/// A grid point's summary over seeds, for the choice of k_c and the figure.
pub(super) struct Row<'a> {
    pub(super) index: usize,
    point: &'a Point,
    broadcasts: (f64, f64, f64),
    by_kind: [f64; 5],
    zeta_bound: (f64, f64, f64),
}

/// `sweep.csv`, `sweep.md` (with the choice of k_c if `max_coord_error`) and the figure, from
/// every fleet's figures in (point, seed) order. Returns the indices of the points chosen.
pub(super) fn write_outputs(
    spec: &Spec,
    points: &[Point],
    results: &[Figures],
    out: &Path,
) -> Result<Vec<usize>, String> {
    let seeds = spec.seeds as usize;
    let keys: Vec<&str> = spec.axes.iter().map(|(k, _)| k.as_str()).collect();
    // The vehicles of the sweep, by name, in the order they first appear.
    let mut vehicles: Vec<String> = Vec::new();
    for f in results {
        for (n, _) in &f.per_vehicle {
            if !vehicles.contains(n) {
                vehicles.push(n.clone());
            }
        }
    }
    let mut header: Vec<String> = keys.iter().map(|k| k.to_string()).collect();
    header.push("seeds".into());
    header.extend(["mean", "min", "max"].map(|s| format!("coordination_broadcasts_{s}")));
    header.extend(KINDS[1..].iter().map(|k| format!("{k}_broadcasts_mean")));
    header.extend(
        [
            "packets_mean",
            "delivered_mean",
            "dropped_mean",
            "zeta_bound_mean",
            "zeta_bound_min",
            "zeta_bound_max",
            "zeta_rms_mean",
            "cross_track_band_max_m",
        ]
        .map(String::from),
    );
    header.extend(
        vehicles
            .iter()
            .map(|v| format!("coordination_broadcasts_mean.{v}")),
    );
    header.push("run_folder".into());
    let mut csv = header.join(",") + "\n";
    let md_cols = keys.len() + 1 + vehicles.len() + 4 + 7;
    let mut md = format!(
        "| {} | coordination broadcasts (min–max) | {} | {} | all packets | delivered | dropped | zeta bound (min–max) | zeta RMS | cross-track band, m | run folder |\n|{}\n",
        keys.join(" | "),
        vehicles.iter().map(|v| format!("coord. {v}")).collect::<Vec<_>>().join(" | "),
        KINDS[1..].join(" | "),
        "---|".repeat(md_cols)
    );
    let mut rows: Vec<Row> = Vec::new();
    for (pi, p) in points.iter().enumerate() {
        let f: Vec<&Figures> = results[pi * seeds..(pi + 1) * seeds].iter().collect();
        let st = PointStats::of(&f, &vehicles);
        let vals: Vec<&str> = p.settings.iter().map(|(_, v)| v.as_str()).collect();
        let folder = point_folder(pi);
        csv.push_str(&st.csv_row(&vals, seeds, &folder));
        md.push_str(&st.md_row(&vals, &folder));
        rows.push(Row {
            index: pi,
            point: p,
            broadcasts: st.broadcasts,
            by_kind: st.by_kind,
            zeta_bound: st.zeta_bound,
        });
    }
    let mut chosen = Vec::new();
    if let Some(x) = spec.max_coord_error {
        let (section, best) = best_kc(&rows, x);
        md.push_str(&section);
        chosen = best;
    }
    std::fs::write(out.join("sweep.csv"), csv).map_err(|e| e.to_string())?;
    std::fs::write(out.join("sweep.md"), &md).map_err(|e| e.to_string())?;
    std::fs::write(out.join("broadcasts-vs-error.svg"), plot(&rows)).map_err(|e| e.to_string())?;
    Ok(chosen)
}

/// The section of `sweep.md` naming, per channel condition (every setting but k_c), the k_c
/// with the fewest coordination broadcasts whose worst coordination-error bound is within
/// `x`; and the indices of the points it names.
fn best_kc(rows: &[Row], x: f64) -> (String, Vec<usize>) {
    let mut md = format!(
        "\nFewest coordination broadcasts with the coordination-error bound (worst seed) within {x}:\n\n"
    );
    let mut conditions: Vec<Vec<(String, String)>> = Vec::new();
    for r in rows {
        let c: Vec<(String, String)> = r.point.settings[1..].to_vec();
        if !conditions.contains(&c) {
            conditions.push(c);
        }
    }
    let mut chosen = Vec::new();
    for c in conditions {
        let best = rows
            .iter()
            .filter(|r| r.point.settings[1..] == c[..] && r.zeta_bound.2 <= x)
            .min_by(|a, b| a.broadcasts.0.total_cmp(&b.broadcasts.0));
        let cond: Vec<String> = c.iter().map(|(k, v)| format!("{k}={v}")).collect();
        md.push_str(&match best {
            // Quote the bound it was chosen on (the worst seed's), and the mean beside it.
            Some(r) => {
                chosen.push(r.index);
                format!(
                    "- {}: k_c = {} ({:.1} coordination broadcasts, zeta bound {:.4} worst seed, {:.4} mean; {})\n",
                    cond.join(", "),
                    r.point.settings[0].1,
                    r.broadcasts.0,
                    r.zeta_bound.2,
                    r.zeta_bound.0,
                    point_folder(r.index)
                )
            }
            None => format!(
                "- {}: no k_c in the sweep keeps the bound within {x}\n",
                cond.join(", ")
            ),
        });
    }
    (md, chosen)
}

/// The legend name of a point's curve: every swept setting but k_c whose value varies across
/// the sweep (short key names), or "all".
fn curve_name(rows: &[Row], p: &Point) -> String {
    let varies = |i: usize| {
        rows.iter()
            .any(|r| r.point.settings[i] != rows[0].point.settings[i])
    };
    let rest: Vec<String> = (1..p.settings.len())
        .filter(|&i| varies(i))
        .map(|i| {
            let key = &p.settings[i].0;
            // The legend is narrow: the key's last part, and the delay by its flag's name.
            let short = match key.as_str() {
                "channel.extra_delay_s" => "delay",
                _ => key.rsplit('.').next().unwrap_or(key),
            };
            format!("{short}={}", p.settings[i].1)
        })
        .collect();
    if rest.is_empty() {
        "all".to_string()
    } else {
        rest.join(" ")
    }
}

/// Coordination broadcasts (x) against the coordination-error bound (y), means over seeds
/// with min–max bars on both: one curve per combination of every varied setting but k_c
/// (which labels the points); each point's tooltip gives the broadcasts of every kind.
fn plot(rows: &[Row]) -> String {
    let mut groups: Vec<crate::figure::RangeGroup> = Vec::new();
    for r in rows {
        let name = curve_name(rows, r.point);
        let kinds: Vec<String> = KINDS
            .iter()
            .zip(r.by_kind)
            .map(|(k, b)| format!("{k} {b:.1}"))
            .collect();
        let point = crate::figure::RangePoint {
            x: r.broadcasts,
            y: r.zeta_bound,
            label: r.point.settings[0].1.clone(),
            tooltip: format!(
                "{}: broadcasts (mean over seeds) {}",
                super::spec::point_name(r.point),
                kinds.join(", ")
            ),
        };
        match groups.iter_mut().find(|g| g.0 == name) {
            Some(g) => g.1.push(point),
            None => groups.push((name, vec![point])),
        }
    }
    for g in &mut groups {
        g.1.sort_by(|a, b| a.x.0.total_cmp(&b.x.0));
    }
    crate::figure::range_point_chart(
        &format!(
            "Broadcasts against the coordination-error bound (points: {})",
            rows.first()
                .map_or("k_c", |r| r.point.settings[0].0.as_str())
        ),
        "coordination (event-trigger) broadcasts, all vehicles (mean; bars: min–max over seeds)",
        "coordination-error bound |zeta| (rad on circles, m on lines)",
        &groups,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_stay_floats() {
        assert_eq!(num(0.0), "0.0");
        assert_eq!(num(691.0), "691.0");
        assert_eq!(num(0.25), "0.25");
        assert_eq!(num(f64::NAN), "NaN");
    }

    #[test]
    fn per_kind_counts_and_vehicles_by_name() {
        let s: Value = serde_json::from_str(
            r#"{"nodes": {
                "v1": {"kind": "vehicle", "broadcasts": 12, "broadcasts_by_kind": {"coordination": 5, "state": 7}},
                "v2": {"kind": "vehicle", "broadcasts": 40, "broadcasts_by_kind": {"coordination": 3, "fault": 37}},
                "target": {"kind": "target", "broadcasts": 4, "broadcasts_by_kind": {"exosystem": 4}}},
              "totals": {"delivered": 9, "dropped": {"loss": 2}}}"#,
        )
        .unwrap();
        let f = figures(&s);
        assert_eq!(f.by_kind, [8.0, 7.0, 0.0, 4.0, 37.0]);
        assert_eq!(f.packets, 56.0);
        assert_eq!(
            f.per_vehicle,
            vec![("v1".to_string(), 5.0), ("v2".to_string(), 3.0)]
        );
        assert_eq!(f.dropped, 2.0);
    }
}
