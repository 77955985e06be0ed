//! The command line of `shoal sweep` and `shoal sweep merge`.

use std::path::PathBuf;

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub(super) merge: Option<SweepCmd>,
    /// Scenario file (it needs a [coordination] table with an event policy, or
    /// `--vary coordination.policy.type=event`).
    #[arg(required = true)]
    pub(super) scenario: Option<PathBuf>,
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
    /// Set a scenario key for every fleet of the sweep: KEY=VALUE (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    pub(super) set: Vec<String>,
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
    /// Which fleets keep their full run folder (traces, figures, replay): `none` (only the
    /// summary, the default), `all`, `best` (the points `--max-coord-error` names), or grid
    /// point indices `3,7` (the `run_folder` column's runs/pINDEX).
    #[arg(long, default_value = "none", value_name = "WHICH")]
    pub(super) keep: String,
    /// Run only the K-th of N disjoint parts of the grid's fleets (K from 0); merge the parts
    /// with `shoal sweep merge`.
    #[arg(long, value_name = "K/N")]
    pub(super) shard: Option<String>,
    /// Reuse the --out folder of this same sweep (or shard): fleets that finished are kept,
    /// the rest run.
    #[arg(long)]
    pub(super) resume: bool,
    /// Do not run: write a Slurm job array (one shard per task) and its merge job into --out.
    #[arg(long)]
    pub(super) slurm: bool,
    /// With --slurm: the number of shards (array tasks); default one per fleet, at most 1000.
    #[arg(long, value_name = "N")]
    pub(super) shards: Option<usize>,
    /// With --slurm: submit the array and the merge job (sbatch) and print their job ids.
    #[arg(long)]
    pub(super) submit: bool,
    /// With --slurm: the partition (sbatch --partition).
    #[arg(long, value_name = "P")]
    pub(super) partition: Option<String>,
    /// With --slurm: the time limit of each task (sbatch --time), e.g. 00:30:00.
    #[arg(long, value_name = "T")]
    pub(super) time: Option<String>,
    /// With --slurm: CPUs per task (sbatch --cpus-per-task); each task runs that many fleets
    /// at once.
    #[arg(long, value_name = "C", default_value_t = 1)]
    pub(super) cpus_per_task: usize,
    /// Output folder (default runs/sweep-<scenario>). It must be new or empty.
    #[arg(long)]
    pub(super) out: Option<PathBuf>,
    /// Empty an existing --out folder first (refused while another run writes there).
    #[arg(long)]
    pub(super) force: bool,
    /// Run fleets even if their outputs or memory would pass the documented limits (as
    /// `shoal run --allow-large`).
    #[arg(long)]
    pub(super) allow_large: bool,
    /// Run every fleet in-process (faster; identical results).
    #[arg(long)]
    pub(super) in_process: bool,
}

#[derive(clap::Subcommand)]
pub(super) enum SweepCmd {
    /// Merge the folders of a sweep's shards into one sweep.csv, sweep.md and figure, the
    /// same as the sweep run on one machine; names the fleets that are missing.
    Merge(MergeArgs),
}

#[derive(clap::Args)]
pub(super) struct MergeArgs {
    /// The shards' output folders.
    #[arg(required = true)]
    pub(super) dirs: Vec<PathBuf>,
    /// Folder of the merged sweep. It must be new or empty.
    #[arg(long)]
    pub(super) out: PathBuf,
    /// Empty an existing --out folder first.
    #[arg(long)]
    pub(super) force: bool,
    /// Fleets re-run at once for `--keep best`.
    #[arg(long, default_value_t = 2)]
    pub(super) jobs: usize,
}
