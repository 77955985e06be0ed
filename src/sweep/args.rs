//! The command line of `shoal sweep`.

use std::path::PathBuf;

#[derive(clap::Args)]
pub struct SweepArgs {
    /// Scenario file (it needs a [coordination] table with an event policy, or
    /// `--vary coordination.policy.type=event`).
    pub(super) scenario: PathBuf,
    /// Event thresholds k_c (the key `coordination.policy.k_c` of an event policy): `a,b,c` or
    /// `start:stop:step` (stop included).
    #[arg(long, default_value = "0.15")]
    pub(super) kc: String,
    /// Loss probabilities, as for --kc.
    #[arg(long, default_value = "0")]
    pub(super) loss: String,
    /// Extra delays, s, as for --kc.
    #[arg(long, default_value = "0")]
    pub(super) delay: String,
    /// Sweep any scenario key too: KEY=VALUES (repeatable).
    #[arg(long = "vary", value_name = "KEY=VALUES")]
    pub(super) vary: Vec<String>,
    /// Seeds per grid point (seeds 1..=N).
    #[arg(long, default_value_t = 1)]
    pub(super) seeds: u64,
    /// Fleets run at once.
    #[arg(long, default_value_t = 2)]
    pub(super) jobs: usize,
    /// Name, per channel condition, the k_c with the fewest broadcasts that keeps the
    /// coordination-error bound (worst over seeds) within this, gamma units.
    #[arg(long, value_name = "X")]
    pub(super) max_coord_error: Option<f64>,
    /// Output folder (default runs/sweep-<scenario>). It must be new or empty.
    #[arg(long)]
    pub(super) out: Option<PathBuf>,
    /// Empty an existing --out folder first (refused while another run writes there).
    #[arg(long)]
    pub(super) force: bool,
    /// Run every fleet in-process (faster; identical results).
    #[arg(long)]
    pub(super) in_process: bool,
}
