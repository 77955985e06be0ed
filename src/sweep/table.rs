//! What a sweep writes: the figures of each run, their statistics per grid point in
//! `sweep.csv` and `sweep.md`, the choice of k_c, and the broadcasts-against-error figure.

use super::args::SweepArgs;
use super::grid::{Axis, Point};
use serde_json::Value;
use std::path::Path;

fn field(v: &Value, path: &[&str]) -> Option<f64> {
    let mut x = v;
    for p in path {
        x = x.get(p)?;
    }
    x.as_f64()
}

/// Figures of one run.
#[derive(Clone, Default)]
pub(super) struct Figures {
    /// Coordination broadcasts of all vehicles (what k_c tunes).
    broadcasts: f64,
    /// Every packet the vehicles handed their modems (state, tracking, faults too).
    packets: f64,
    per_vehicle: Vec<f64>,
    delivered: f64,
    dropped: f64,
    zeta_bound: f64,
    zeta_rms: f64,
    cross_track_band: f64,
}

/// The figures a sweep tabulates, from one run's summary.json.
pub(super) fn figures(s: &Value) -> Figures {
    let nodes = s["nodes"].as_object().cloned().unwrap_or_default();
    let vehicles: Vec<&Value> = nodes.values().filter(|n| n["kind"] == "vehicle").collect();
    let per_vehicle: Vec<f64> = vehicles
        .iter()
        .map(|n| {
            n["broadcasts_by_kind"]["coordination"]
                .as_f64()
                .unwrap_or(0.0)
        })
        .collect();
    let packets = vehicles
        .iter()
        .map(|n| n["broadcasts"].as_f64().unwrap_or(0.0))
        .fold(0.0, |a, b| a + b);
    let band = vehicles
        .iter()
        .map(|n| {
            let c = &n["mission"]["cross_track_error_m"];
            c["max"]
                .as_f64()
                .unwrap_or(0.0)
                .abs()
                .max(c["min"].as_f64().unwrap_or(0.0).abs())
        })
        .fold(0.0, f64::max);
    Figures {
        // Folded from +0: an empty f64 sum is -0, which prints "-0".
        broadcasts: per_vehicle.iter().fold(0.0, |a, b| a + b),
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

fn stats(xs: &[f64]) -> (f64, f64, f64) {
    let mean = xs.iter().sum::<f64>() / xs.len() as f64;
    (
        mean,
        xs.iter().cloned().fold(f64::INFINITY, f64::min),
        xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    )
}

/// One grid point over its seeds: the statistics its table rows print.
struct PointStats {
    /// Coordination broadcasts of all vehicles: mean, min, max over seeds.
    broadcasts: (f64, f64, f64),
    /// Every packet of the vehicles, mean over seeds.
    packets: f64,
    /// Coordination-error bound: mean, min, max over seeds.
    zeta_bound: (f64, f64, f64),
    /// Mean broadcasts of each vehicle, formatted.
    per_vehicle: Vec<String>,
    delivered: f64,
    dropped: f64,
    zeta_rms: f64,
    /// Worst over seeds.
    cross_track_band: f64,
}

impl PointStats {
    fn of(f: &[&Figures]) -> PointStats {
        let col = |g: &dyn Fn(&Figures) -> f64| stats(&f.iter().map(|x| g(x)).collect::<Vec<_>>());
        let per_vehicle: Vec<String> = (0..f[0].per_vehicle.len())
            .map(|v| {
                format!(
                    "{:.1}",
                    stats(&f.iter().map(|x| x.per_vehicle[v]).collect::<Vec<_>>()).0
                )
            })
            .collect();
        PointStats {
            broadcasts: col(&|x| x.broadcasts),
            packets: col(&|x| x.packets).0,
            zeta_bound: col(&|x| x.zeta_bound),
            per_vehicle,
            delivered: col(&|x| x.delivered).0,
            dropped: col(&|x| x.dropped).0,
            zeta_rms: col(&|x| x.zeta_rms).0,
            cross_track_band: col(&|x| x.cross_track_band).2,
        }
    }

    fn csv_row(&self, vals: &[&str], seeds: usize) -> String {
        let (b, z) = (self.broadcasts, self.zeta_bound);
        format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            vals.join(","),
            seeds,
            b.0,
            b.1,
            b.2,
            self.per_vehicle.join(";"),
            self.delivered,
            self.dropped,
            z.0,
            z.1,
            z.2,
            self.zeta_rms,
            self.cross_track_band,
            self.packets
        )
    }

    fn md_row(&self, vals: &[&str]) -> String {
        let (b, z) = (self.broadcasts, self.zeta_bound);
        format!("| {} | {:.1} ({:.0}–{:.0}) | {} | {:.1} | {:.0} | {:.0} | {:.4} ({:.4}–{:.4}) | {:.4} | {:.3} |\n", vals.join(" | "), b.0, b.1, b.2, self.per_vehicle.join(" "), self.packets, self.delivered, self.dropped, z.0, z.1, z.2, self.zeta_rms, self.cross_track_band)
    }
}

/// A grid point with its mean broadcasts, mean and worst coordination-error bound.
type Row<'a> = (&'a Point, f64, f64, f64);

/// `sweep.csv`, `sweep.md` (with the choice of k_c if `--max-coord-error`) and the figure.
pub(super) fn write_outputs(
    a: &SweepArgs,
    axes: &[Axis],
    points: &[Point],
    results: &[Figures],
    out: &Path,
) -> Result<(), String> {
    let seeds = a.seeds as usize;
    let keys: Vec<&str> = axes.iter().map(|(k, _)| k.as_str()).collect();
    let mut csv = keys.join(",");
    csv.push_str(",seeds,coordination_broadcasts_mean,coordination_broadcasts_min,coordination_broadcasts_max,coordination_broadcasts_per_vehicle_mean,delivered_mean,dropped_mean,zeta_bound_mean,zeta_bound_min,zeta_bound_max,zeta_rms_mean,cross_track_band_max_m,packets_mean\n");
    let mut md = format!("| {} | coordination broadcasts (min–max) | per vehicle | all packets | delivered | dropped | zeta bound (min–max) | zeta RMS | cross-track band, m |\n|{}\n", keys.join(" | "), "---|".repeat(keys.len() + 8));
    let mut rows: Vec<Row> = Vec::new();
    for (pi, p) in points.iter().enumerate() {
        let f: Vec<&Figures> = results[pi * seeds..(pi + 1) * seeds].iter().collect();
        let st = PointStats::of(&f);
        let vals: Vec<&str> = p.settings.iter().map(|(_, v)| v.as_str()).collect();
        csv.push_str(&st.csv_row(&vals, seeds));
        md.push_str(&st.md_row(&vals));
        rows.push((p, st.broadcasts.0, st.zeta_bound.0, st.zeta_bound.2));
    }
    if let Some(x) = a.max_coord_error {
        md.push_str(&best_kc(&rows, x));
    }
    std::fs::write(out.join("sweep.csv"), csv).map_err(|e| e.to_string())?;
    std::fs::write(out.join("sweep.md"), &md).map_err(|e| e.to_string())?;
    std::fs::write(out.join("broadcasts-vs-error.svg"), plot(&rows)).map_err(|e| e.to_string())?;
    Ok(())
}

/// The section of `sweep.md` naming, per channel condition (every setting but k_c), the k_c
/// with the fewest broadcasts whose worst coordination-error bound is within `x`.
fn best_kc(rows: &[Row], x: f64) -> String {
    let mut md = format!(
        "\nFewest coordination broadcasts with the coordination-error bound (worst seed) within {x}:\n\n"
    );
    let mut conditions: Vec<Vec<(String, String)>> = Vec::new();
    for (p, ..) in rows {
        let c: Vec<(String, String)> = p.settings[1..].to_vec();
        if !conditions.contains(&c) {
            conditions.push(c);
        }
    }
    for c in conditions {
        let best = rows
            .iter()
            .filter(|(p, _, _, zmax)| p.settings[1..] == c[..] && *zmax <= x)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let cond: Vec<String> = c.iter().map(|(k, v)| format!("{k}={v}")).collect();
        md.push_str(&match best {
            // Quote the bound it was chosen on (the worst seed's), and the mean beside it.
            Some((p, b, z_mean, z_worst)) => format!(
                "- {}: k_c = {} ({:.1} coordination broadcasts, zeta bound {:.4} worst seed, {:.4} mean)\n",
                cond.join(", "),
                p.settings[0].1,
                b,
                z_worst,
                z_mean
            ),
            None => format!(
                "- {}: no k_c in the sweep keeps the bound within {x}\n",
                cond.join(", ")
            ),
        });
    }
    md
}

/// Broadcasts (x) against the coordination-error bound (y): one curve per channel condition
/// (every swept setting but the first, k_c, which labels the points).
fn plot(rows: &[Row]) -> String {
    // Name a condition by the settings that vary across the sweep (the legend stays short).
    let varies = |i: usize| {
        rows.iter()
            .any(|r| r.0.settings[i] != rows[0].0.settings[i])
    };
    let varying: Vec<usize> = (1..rows.first().map_or(1, |r| r.0.settings.len()))
        .filter(|&i| varies(i))
        .collect();
    let condition = |p: &Point| {
        let rest: Vec<String> = varying
            .iter()
            .map(|&i| {
                let key = &p.settings[i].0;
                let short = key.rsplit('.').next().unwrap_or(key);
                format!("{short}={}", p.settings[i].1)
            })
            .collect();
        if rest.is_empty() {
            "all".to_string()
        } else {
            rest.join(" ")
        }
    };
    let mut groups: Vec<crate::figure::PointGroup> = Vec::new();
    for (p, broadcasts, bound, _) in rows {
        let name = condition(p);
        let point = (*broadcasts, *bound, p.settings[0].1.clone());
        match groups.iter_mut().find(|g| g.0 == name) {
            Some(g) => g.1.push(point),
            None => groups.push((name, vec![point])),
        }
    }
    for g in &mut groups {
        g.1.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    crate::figure::point_chart(
        &format!(
            "Broadcasts against the coordination-error bound (points: {})",
            rows.first().map_or("k_c", |r| r.0.settings[0].0.as_str())
        ),
        "coordination broadcasts (all vehicles, mean over seeds)",
        "coordination-error bound |zeta| (rad on circles, m on lines)",
        &groups,
    )
}
