//! What defines a sweep, written to `sweep.json` in its folder (and in every shard's folder) so
//! that `shoal sweep merge` can check that its parts belong to one sweep, name a missing fleet
//! by its settings, and re-run a point: the scenario, the grid's axes, the fixed settings, the
//! seeds, the choice rule and what to keep. How a sweep is executed (jobs, in-process or not,
//! which shard) is not part of it: it never changes a number.

use super::grid::{Axis, Point};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The file every sweep folder holds.
pub(super) const MANIFEST: &str = "sweep.json";
/// The file a fleet's folder gets once its run succeeded (with its point and seed).
pub(super) const DONE: &str = "done.json";

#[derive(Serialize, Deserialize, Clone, PartialEq, Debug)]
pub(super) struct Spec {
    /// The scenario file, absolute (tasks on other machines read it on the shared folder).
    pub(super) scenario: PathBuf,
    /// FNV-1a hash of the scenario file's bytes: every part must have read the same file.
    pub(super) scenario_fnv1a64: String,
    /// The grid's axes: k_c, loss, delay, then every `--vary`.
    pub(super) axes: Vec<Axis>,
    /// `--set KEY=VALUE` for every fleet.
    pub(super) set: Vec<String>,
    pub(super) seeds: u64,
    pub(super) max_coord_error: Option<f64>,
    /// `--keep` as given: none, all, best or indices.
    pub(super) keep: String,
}

/// A sweep folder's `sweep.json`: the spec, and which shard (K, N) the folder holds, if any.
#[derive(Serialize, Deserialize, Clone, Debug)]
pub(super) struct Manifest {
    pub(super) shoal_version: String,
    pub(super) spec: Spec,
    pub(super) shard: Option<(usize, usize)>,
}

/// Which fleets keep their full run folder.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Keep {
    None,
    All,
    Best,
    Points(Vec<usize>),
}

impl Keep {
    pub(super) fn parse(s: &str, points: usize) -> Result<Keep, String> {
        match s.trim() {
            "none" => Ok(Keep::None),
            "all" => Ok(Keep::All),
            "best" => Ok(Keep::Best),
            list => {
                let mut v = Vec::new();
                for x in list.split(',') {
                    let i: usize = x.trim().parse().map_err(|_| {
                        format!(
                            "--keep {s}: expected none, all, best or grid point indices like 0,3"
                        )
                    })?;
                    if i >= points {
                        return Err(format!(
                            "--keep {s}: point {i} is not in the grid (points 0 to {})",
                            points - 1
                        ));
                    }
                    v.push(i);
                }
                Ok(Keep::Points(v))
            }
        }
    }

    /// Whether a fleet of point `pi` runs with its full outputs from the start (`best` is
    /// known only once the table is, and re-runs its points then).
    pub(super) fn full(&self, pi: usize) -> bool {
        match self {
            Keep::All => true,
            Keep::Points(v) => v.contains(&pi),
            Keep::None | Keep::Best => false,
        }
    }
}

/// `K/N` with 0 <= K < N.
pub(super) fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("--shard {s}: expected K/N with 0 <= K < N, e.g. 0/4");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if n == 0 || k >= n {
        return Err(bad());
    }
    Ok((k, n))
}

/// A fleet of the sweep: a grid point and a seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(super) struct Fleet {
    pub(super) point: usize,
    pub(super) seed: u64,
}

impl Fleet {
    /// Its folder inside the sweep folder: `runs/pPOINT/sSEED`.
    pub(super) fn dir(&self, out: &Path) -> PathBuf {
        out.join(point_folder(self.point))
            .join(format!("s{}", self.seed))
    }
}

/// The folder of a grid point's fleets, relative to the sweep folder (the `run_folder` column).
pub(super) fn point_folder(point: usize) -> String {
    format!("runs/p{point:04}")
}

/// Every fleet, in (point, seed) order: the order of the table.
pub(super) fn all_fleets(points: usize, seeds: u64) -> Vec<Fleet> {
    (0..points)
        .flat_map(|point| (1..=seeds).map(move |seed| Fleet { point, seed }))
        .collect()
}

/// The shard a fleet belongs to: fleets are dealt round-robin in table order, so the
/// assignment depends only on the grid, the seeds and N (disjoint, covering, balanced across
/// k_c and channel levels).
pub(super) fn shard_of(f: Fleet, seeds: u64, n: usize) -> usize {
    ((f.point as u64 * seeds + (f.seed - 1)) % n as u64) as usize
}

/// A point named by its settings, e.g. `coordination.policy.k_c=0.3, channel.loss=0.1`.
pub(super) fn point_name(p: &Point) -> String {
    p.settings
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

pub(super) fn read_manifest(dir: &Path) -> Result<Manifest, String> {
    let path = dir.join(MANIFEST);
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

pub(super) fn write_manifest(dir: &Path, m: &Manifest) -> Result<(), String> {
    let path = dir.join(MANIFEST);
    let text = serde_json::to_string_pretty(m).map_err(|e| e.to_string())?;
    std::fs::write(&path, text + "\n").map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_are_disjoint_and_cover_every_fleet() {
        for (points, seeds, n) in [(7, 3, 4), (1, 1, 1), (5, 2, 10), (12, 1, 5)] {
            let fleets = all_fleets(points, seeds);
            let mut seen = vec![0usize; fleets.len()];
            for k in 0..n {
                for (j, f) in fleets.iter().enumerate() {
                    if shard_of(*f, seeds, n) == k {
                        seen[j] += 1;
                    }
                }
            }
            assert!(seen.iter().all(|&c| c == 1), "{points} {seeds} {n}");
            // Balanced: shard sizes differ by at most one.
            let sizes: Vec<usize> = (0..n)
                .map(|k| {
                    fleets
                        .iter()
                        .filter(|f| shard_of(**f, seeds, n) == k)
                        .count()
                })
                .collect();
            let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
            assert!(hi - lo <= 1, "{sizes:?}");
        }
    }

    #[test]
    fn shard_and_keep_arguments_are_checked() {
        assert_eq!(parse_shard("2/4"), Ok((2, 4)));
        assert!(parse_shard("4/4").is_err() && parse_shard("0/0").is_err());
        assert!(parse_shard("1").is_err() && parse_shard("a/2").is_err());
        assert_eq!(Keep::parse("0,3", 5), Ok(Keep::Points(vec![0, 3])));
        assert_eq!(Keep::parse("best", 5), Ok(Keep::Best));
        assert!(Keep::parse("5", 5).unwrap_err().contains("points 0 to 4"));
        assert!(Keep::parse("some", 5).is_err());
    }
}
