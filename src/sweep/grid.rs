//! The grid of a sweep: value lists, the axes, the Cartesian product of their values, and the
//! check that every point loads before any fleet runs.

use super::args::SweepArgs;
use std::path::Path;

/// `a,b,c` or `start:stop:step` with stop included; values keep the user's spelling.
pub fn parse_values(spec: &str) -> Result<Vec<String>, String> {
    if spec.contains(':') {
        let p: Vec<&str> = spec.split(':').collect();
        let num = |s: &str| {
            s.trim()
                .parse::<f64>()
                .map_err(|_| format!("{spec:?}: {s:?} is not a number"))
        };
        if p.len() != 3 {
            return Err(format!("{spec:?}: a range is start:stop:step"));
        }
        let (a, b, st) = (num(p[0])?, num(p[1])?, num(p[2])?);
        if st.is_nan() || st <= 0.0 || b < a {
            return Err(format!("{spec:?}: need step > 0 and stop >= start"));
        }
        let n = ((b - a) / st + 1e-9).floor() as usize;
        if n > 10_000 {
            return Err(format!("{spec:?}: more than 10000 values"));
        }
        // Round to the step's decimals so 0.1 + 0.2 prints as 0.3.
        let decimals = p[2]
            .trim()
            .split('.')
            .nth(1)
            .map_or(0, |d| d.len())
            .max(p[0].trim().split('.').nth(1).map_or(0, |d| d.len()));
        Ok((0..=n)
            .map(|k| format!("{:.*}", decimals, a + k as f64 * st))
            .collect())
    } else {
        let v: Vec<String> = spec
            .split(',')
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
            .collect();
        if v.is_empty() {
            return Err(format!("{spec:?}: no values"));
        }
        Ok(v)
    }
}

/// One grid point.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Point {
    /// (key, value) overrides of this grid point, in axis order.
    pub(super) settings: Vec<(String, String)>,
}

/// One axis of the grid: a scenario key and its values.
pub(super) type Axis = (String, Vec<String>);

/// The axes of the grid: k_c, loss and delay, then every `--vary`, in that order.
pub(super) fn axes(a: &SweepArgs) -> Result<Vec<Axis>, String> {
    let mut axes: Vec<Axis> = vec![
        (
            "coordination.policy.k_c".into(),
            parse_values(&a.kc).map_err(|e| format!("--kc {e}"))?,
        ),
        (
            "channel.loss".into(),
            parse_values(&a.loss).map_err(|e| format!("--loss {e}"))?,
        ),
        (
            "channel.extra_delay_s".into(),
            parse_values(&a.delay).map_err(|e| format!("--delay {e}"))?,
        ),
    ];
    for v in &a.vary {
        let (k, vals) = v
            .split_once('=')
            .ok_or_else(|| format!("--vary {v}: expected KEY=VALUES"))?;
        axes.push((
            k.trim().into(),
            parse_values(vals).map_err(|e| format!("--vary {e}"))?,
        ));
    }
    Ok(axes)
}

/// The Cartesian grid, first axis slowest.
pub(super) fn grid(axes: &[Axis]) -> Vec<Point> {
    let mut points = vec![Point { settings: vec![] }];
    for (k, vals) in axes {
        points = points
            .into_iter()
            .flat_map(|p| {
                vals.iter().map(move |v| Point {
                    settings: p
                        .settings
                        .iter()
                        .cloned()
                        .chain([(k.clone(), v.clone())])
                        .collect(),
                })
            })
            .collect();
    }
    points
}

/// `--set KEY=VALUE` of a sweep, as (key, value).
pub(super) fn parse_sets(sets: &[String]) -> Result<Vec<(String, String)>, String> {
    sets.iter()
        .map(|s| {
            s.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                .ok_or_else(|| format!("--set {s}: expected KEY=VALUE"))
        })
        .collect()
}

/// Every point must load (with the sweep's `--set`s first): check them all before running any.
pub(super) fn check_points(
    scenario: &Path,
    sets: &[(String, String)],
    points: &[Point],
    allow_large: bool,
) -> Result<(), String> {
    for p in points {
        let fixed = sets.iter().map(|(k, v)| crate::scenario::Override {
            key: k.clone(),
            value: v.clone(),
            origin: format!("command line --set {k}={v}"),
        });
        let ov: Vec<crate::scenario::Override> = fixed
            .chain(p.settings.iter().map(|(k, v)| crate::scenario::Override {
                key: k.clone(),
                value: v.clone(),
                origin: format!("sweep {k}={v}"),
            }))
            .collect();
        let loaded = crate::scenario::load(scenario, &ov).map_err(|e| {
            if e.0.starts_with("sweep coordination.policy.k_c=") {
                format!("{} (--kc sets the event policy's threshold: the scenario needs policy = {{ type = \"event\" }}, or --vary coordination.policy.type=event)", e.0)
            } else {
                e.0
            }
        })?;
        // Each fleet's run would refuse it; say so before the sweep's folder is made.
        if let Some(r) = crate::budget::estimate(&loaded.scenario).refusal() {
            if !allow_large {
                return Err(format!(
                    "{} at {}: {r}",
                    scenario.display(),
                    super::spec::point_name(p)
                ));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn value_lists_and_ranges() {
        assert_eq!(
            parse_values("0.05:0.2:0.05").unwrap(),
            vec!["0.05", "0.10", "0.15", "0.20"]
        );
        assert_eq!(parse_values("0,0.1,0.3").unwrap(), vec!["0", "0.1", "0.3"]);
        assert_eq!(parse_values("0:2:1").unwrap(), vec!["0", "1", "2"]);
        assert!(
            parse_values("1:0:1").is_err()
                && parse_values("a:b").is_err()
                && parse_values("").is_err()
        );
    }
}
