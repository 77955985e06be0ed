//! `shoal`: cooperative marine-vehicle control over an emulated underwater acoustic channel.

mod bench;
mod budget;
mod compare;
mod figure;
mod fleet;
mod folder;
mod inprocess;
mod keys;
mod launcher;
mod link;
mod load;
mod plot;
mod provenance;
mod replay;
mod report;
mod reproduce;
mod run;
mod rundata;
mod scenario;
mod signals;
mod sweep;
mod view;

use clap::{Args, Parser, Subcommand};
use scenario::Override;
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "shoal",
    version,
    about = "Run fleets of marine vehicles, each its own process, over an emulated acoustic channel",
    after_help = "Examples:\n  shoal run scenarios/two-lines.toml\n  shoal run scenarios/two-lines.toml --loss 0.3 --delay 1.0 --seed 7\n  shoal run scenarios/two-lines.toml --set channel.bitrate_bps=80 --set vehicle.0.speed_mps=0.7\n  shoal run scenarios/two-lines.toml --realtime=10\n  shoal run scenarios/thesis/fig4-ring-5-lines.toml --view --port 8080\n  shoal plot runs/two-lines-20261214-120000.123-4242\n  shoal check scenarios/two-lines.toml\n  shoal sweep scenarios/thesis/fig4-ring-5-lines.toml --kc 0.1:0.5:0.1 --loss 0,0.1,0.3 --seeds 3 --max-coord-error 0.5\n  shoal link --range 100:3000:500 --preset whoi_fsk\n  shoal run scenarios/thesis/ch7-mission.toml --view\n  shoal reproduce --table 6.1\n  shoal bench --quick\n\nExit codes: 0 ok, 1 failure, 2 bad input, 3 a node died, 4 the emulator died, 5 a process stalled and was killed, 129/130/143 ended by SIGHUP/SIGINT/SIGTERM."
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

/// Scenario overrides: they change the simulation and are recorded in scenario.resolved.toml.
#[derive(Args, Clone)]
struct Overrides {
    /// Independent loss probability per reception attempt (channel.loss), in [0, 1].
    #[arg(long, value_name = "P", allow_negative_numbers = true)]
    loss: Option<String>,
    /// Extra delay added to every reception (channel.extra_delay_s), s.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    delay: Option<String>,
    /// Jitter, uniform in [0, S], added to every reception (channel.jitter_s), s.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    jitter: Option<String>,
    /// Modem bit rate (channel.bitrate_bps), bit/s.
    #[arg(long, value_name = "BPS", allow_negative_numbers = true)]
    bitrate: Option<String>,
    /// Seed of every random source (seed).
    #[arg(long, value_name = "N", allow_negative_numbers = true)]
    seed: Option<String>,
    /// Mission length (sim.duration_s), s.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    duration: Option<String>,
    /// Stall watchdog (sim.stall_timeout_s): a process without progress this long is killed,
    /// s of wall time; 0 turns it off.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    stall_timeout: Option<String>,
    /// Set any scenario key, e.g. channel.max_range_m=800 or vehicle.1.speed_mps=0.4.
    #[arg(long = "set", value_name = "KEY=VALUE", allow_hyphen_values = true)]
    set: Vec<String>,
}

impl Overrides {
    fn list(&self) -> Result<Vec<Override>, String> {
        let mut v = Vec::new();
        for (flag, key, val) in [
            ("--loss", "channel.loss", &self.loss),
            ("--delay", "channel.extra_delay_s", &self.delay),
            ("--jitter", "channel.jitter_s", &self.jitter),
            ("--bitrate", "channel.bitrate_bps", &self.bitrate),
            ("--seed", "seed", &self.seed),
            ("--duration", "sim.duration_s", &self.duration),
            (
                "--stall-timeout",
                "sim.stall_timeout_s",
                &self.stall_timeout,
            ),
        ] {
            if let Some(x) = val {
                v.push(Override {
                    key: key.into(),
                    value: x.clone(),
                    origin: format!("command line {flag} {}", scenario::shorten(x, 80)),
                });
            }
        }
        for s in &self.set {
            let (k, x) = s
                .split_once('=')
                .ok_or_else(|| format!("command line --set {s}: expected KEY=VALUE"))?;
            v.push(Override {
                key: k.trim().into(),
                value: x.trim().into(),
                origin: format!("command line --set {}", scenario::shorten(s, 80)),
            });
        }
        Ok(v)
    }
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scenario: one channel-emulator process and one process per vehicle and target.
    Run(RunArgs),
    /// Load and validate a scenario without running it.
    Check {
        scenario: PathBuf,
        #[command(flatten)]
        overrides: Overrides,
    },
    /// Run a grid of fleets over k_c, loss, delay (and any key) to choose the event threshold.
    Sweep(sweep::SweepArgs),
    /// Link budget of one acoustic link: transmission loss, noise, SNR, BER, PER, airtime, delay.
    Link(link::LinkArgs),
    /// Redraw the SVG figures of a run folder.
    Plot {
        /// A run's output folder.
        run_dir: PathBuf,
    },
    /// Measure speed and memory for fleets of 1 to 64 nodes (128 and 256 with --scale), the thesis mission and ns-3 on a static workload, against issue 14's targets.
    Bench(bench::BenchArgs),
    /// Run the thesis' Tables 6.1-6.3 again and print Shoal's bounds beside the thesis'.
    Reproduce {
        /// One table only: 6.1 (radius), 6.2 (target speed) or 6.3 (ellipse).
        #[arg(long, value_name = "TABLE")]
        table: Option<String>,
        /// Print JSON instead of the tables.
        #[arg(long)]
        json: bool,
        /// Runs at once (default: the machine's cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Changes to the base scenario (scenarios/thesis/fig6-05-cmpf-medusa.toml), applied
        /// before each table's condition, e.g. --set vehicle.0.guidance.local.omega_n_rad_s=0.1.
        #[command(flatten)]
        overrides: Overrides,
    },
    /// Compare two finished runs: the metrics of their summary.json that differ, and an
    /// overlay of their trajectories.
    Compare(compare::CompareArgs),
    /// List every scenario key with its type, unit, default, allowed range and doc, or print
    /// the JSON Schema of scenario files (for editors).
    Keys(keys::KeysArgs),
    /// Print a shell completion script, e.g. `shoal completions bash > ~/.local/share/bash-completion/completions/shoal`.
    Completions {
        /// bash, zsh, fish, elvish or powershell.
        shell: clap_complete::Shell,
    },
    #[command(name = "__emulator", hide = true)]
    Emulator(ChildArgs),
    #[command(name = "__node", hide = true)]
    Node {
        #[arg(long)]
        index: usize,
        #[command(flatten)]
        child: ChildArgs,
    },
}

// The arguments of `shoal run` (a plain comment: a doc comment would become the subcommand's
// help, which the variant's doc comment gives).
#[derive(Args)]
struct RunArgs {
    /// Scenario file (TOML).
    scenario: PathBuf,
    #[command(flatten)]
    overrides: Overrides,
    /// Output folder (default runs/<scenario>-<UTC time>-<pid>). It must be new or empty.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Empty an existing --out folder first (refused while another run writes there).
    #[arg(long)]
    force: bool,
    /// Run even if its outputs or memory would pass the documented limits (20 GB written,
    /// 8 GB held: `shoal check` prints the estimate).
    #[arg(long)]
    allow_large: bool,
    /// Pace ticks to the wall clock, FACTOR times real time (default 1; 0.01 to 10000).
    #[arg(long, value_name = "FACTOR", num_args = 0..=1, require_equals = true, default_missing_value = "1")]
    realtime: Option<f64>,
    /// Step every node and the channel in this one process, without iceoryx2.
    #[arg(long)]
    in_process: bool,
    /// Print nothing but errors.
    #[arg(long, short)]
    quiet: bool,
    /// Do not draw the SVG figures (`shoal plot` draws them later).
    #[arg(long)]
    no_plots: bool,
    /// Serve a live view on localhost (paced to the wall clock, 1x unless --realtime says).
    #[arg(long)]
    view: bool,
    /// Port of the live view on 127.0.0.1 (0: any free port).
    #[arg(long, default_value_t = 8080)]
    port: u16,
}

#[derive(Args)]
struct ChildArgs {
    #[arg(long)]
    out: PathBuf,
    #[arg(long)]
    prefix: String,
    #[arg(long)]
    root: String,
    #[arg(long)]
    realtime: Option<f64>,
    #[arg(long)]
    view: bool,
    /// The emulator's pid (nodes watch it through a pidfd).
    #[arg(long)]
    emulator_pid: Option<i32>,
}

fn load_or_exit(path: &std::path::Path, o: &Overrides) -> scenario::Loaded {
    let list = o.list().unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(shoal_runtime::exit::BAD_INPUT)
    });
    let l = scenario::load(path, &list).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(shoal_runtime::exit::BAD_INPUT)
    });
    if l.scenario.coordination.is_some()
        && !shoal_agents::coordination::connected(&fleet::coordination_graph(&l.scenario))
    {
        eprintln!(
            "warning: {}: the communication graph among the coordinated vehicles is disconnected: they cannot reach consensus (summary: coordination.graph_connected = false)",
            path.display()
        );
    }
    l
}

/// A child dies with its launcher: SIGTERM when the parent goes (no orphans), and nothing at
/// all if the launcher is already gone.
fn die_with_parent() {
    // SAFETY: prctl and getppid have no memory-safety preconditions.
    unsafe {
        libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
        if libc::getppid() == 1 {
            std::process::exit(shoal_runtime::exit::FAILURE);
        }
    }
}

/// Children read the resolved scenario the launcher wrote, so every process sees the same one
/// (its JSON form, fast to decode; the TOML if that is missing).
fn child_scenario(out: &std::path::Path) -> scenario::Scenario {
    die_with_parent();
    if let Some(s) = std::fs::read(out.join(run::CHILD_SCENARIO))
        .ok()
        .and_then(|j| serde_json::from_slice::<scenario::Scenario>(&j).ok())
    {
        return s;
    }
    match scenario::load(&out.join("scenario.resolved.toml"), &[]) {
        Ok(l) => l.scenario,
        Err(e) => {
            eprintln!("shoal child: {e}");
            std::process::exit(shoal_runtime::exit::FAILURE)
        }
    }
}

fn main() {
    // iceoryx2 warns on stderr that it uses its default configuration: that is intended.
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    let cli = Cli::try_parse().unwrap_or_else(|e| {
        // `--realtime 10`: the factor is optional, so it must be attached (`--realtime=10`).
        let args: Vec<String> = std::env::args().collect();
        if let Some(w) = args
            .windows(2)
            .find(|w| w[0] == "--realtime" && w[1].parse::<f64>().is_ok())
        {
            eprintln!(
                "error: the pace factor attaches with '=': --realtime={} (a bare --realtime is 1x)",
                w[1]
            );
            std::process::exit(shoal_runtime::exit::BAD_INPUT);
        }
        e.exit()
    });
    if matches!(
        cli.command,
        Cmd::Check { .. }
            | Cmd::Reproduce { .. }
            | Cmd::Link(_)
            | Cmd::Compare(_)
            | Cmd::Completions { .. }
            | Cmd::Keys(_)
    ) {
        // Commands that only print end quietly when their reader goes (`shoal check x | head`),
        // as Unix tools do; the others keep Rust's default (a write error, not a signal), so
        // that the live view's server survives a closed browser tab.
        // SAFETY: restoring the default disposition of one signal before any thread starts.
        unsafe { libc::signal(libc::SIGPIPE, libc::SIG_DFL) };
    }
    let code = match cli.command {
        Cmd::Run(args) => run_scenario(args),
        Cmd::Check {
            scenario,
            overrides,
        } => check(&scenario, &overrides),
        Cmd::Bench(args) => bench::run(&args),
        Cmd::Reproduce {
            table,
            json,
            jobs,
            overrides,
        } => reproduce_tables(table, json, jobs, &overrides),
        Cmd::Sweep(args) => sweep::run(&args),
        Cmd::Link(args) => link::run(&args),
        Cmd::Plot { run_dir } => plot_again(&run_dir),
        Cmd::Compare(args) => compare::run(&args),
        Cmd::Keys(args) => keys::run(&args),
        Cmd::Completions { shell } => {
            use clap::CommandFactory;
            clap_complete::generate(shell, &mut Cli::command(), "shoal", &mut std::io::stdout());
            0
        }
        Cmd::Emulator(c) => emulator(c),
        Cmd::Node { index, child } => node(index, child),
    };
    std::process::exit(code);
}

/// `shoal run`: the execution options are checked after the scenario loads.
fn run_scenario(a: RunArgs) -> i32 {
    let loaded = load_or_exit(&a.scenario, &a.overrides);
    if a.view && a.in_process {
        eprintln!("error: command line --view: the live view needs the multi-process run (drop --in-process)");
        std::process::exit(shoal_runtime::exit::BAD_INPUT);
    }
    if a.in_process && launcher::external::any_external(&loaded.scenario) {
        eprintln!("error: command line --in-process: external nodes need the multi-process run");
        std::process::exit(shoal_runtime::exit::BAD_INPUT);
    }
    if let Some(f) = a.realtime {
        if !shoal_runtime::pacing::factor_in_range(f) {
            eprintln!(
                "error: command line --realtime={f}: {}",
                shoal_runtime::pacing::factor_range()
            );
            std::process::exit(shoal_runtime::exit::BAD_INPUT);
        }
    }
    // The live view's port first: a busy one is bad input, found before anything is written.
    let view = a.view.then(|| {
        view::bind(a.port)
            .map(std::sync::Arc::new)
            .unwrap_or_else(|e| {
                eprintln!("error: {e}");
                std::process::exit(shoal_runtime::exit::BAD_INPUT)
            })
    });
    // The user's own folder of iceoryx2 files, checked before anything is made.
    if !a.in_process {
        if let Err(e) = launcher::ipc_root_base() {
            eprintln!("error: {e}");
            std::process::exit(shoal_runtime::exit::BAD_INPUT);
        }
    }
    let out = a
        .out
        .unwrap_or_else(|| PathBuf::from("runs").join(folder::default_name(&loaded.scenario.name)));
    if let Some(r) = budget::estimate(&loaded.scenario).refusal() {
        if !a.allow_large {
            eprintln!("error: {}: {r}", a.scenario.display());
            std::process::exit(shoal_runtime::exit::BAD_INPUT);
        }
    }
    if !a.quiet {
        for w in load::warnings(&load::offered_load(&loaded.scenario), &loaded.scenario) {
            eprintln!("warning: {w}");
        }
    }
    // The folder is this run's until it ends: nothing of another run mixes in.
    let _claim = folder::claim(&out, a.force).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(shoal_runtime::exit::BAD_INPUT)
    });
    run::run(
        &loaded,
        &run::RunOptions {
            out,
            realtime: a.realtime,
            in_process: a.in_process,
            quiet: a.quiet,
            no_plots: a.no_plots,
            view,
        },
    )
}

/// `shoal check`: load and validate, and say what the scenario holds.
fn check(scenario: &std::path::Path, overrides: &Overrides) -> i32 {
    let l = load_or_exit(scenario, overrides);
    let s = &l.scenario;
    let w = shoal_channel::model::safe_window_ticks(&s.channel, s.sim.tick_s, u32::MAX);
    println!(
        "{}: ok: {} vehicles, {} targets, {} ticks of {} s, channel latency bound {} ticks",
        scenario.display(),
        s.vehicles.len(),
        s.targets.len(),
        s.total_ticks(),
        s.sim.tick_s,
        w
    );
    let budget = budget::estimate(s);
    println!("{}", budget.describe());
    if let Some(r) = budget.refusal() {
        println!("warning: {r}");
    }
    print!("{}", launcher::external::describe_commands(s));
    let load = load::offered_load(s);
    print!("channel load:\n{}", load::describe(&load));
    for w in load::warnings(&load, s) {
        println!("warning: {w}");
    }
    0
}

/// `shoal reproduce`: the overrides are checked before any run, and the runs at once default
/// to the machine's cores.
fn reproduce_tables(
    table: Option<String>,
    json: bool,
    jobs: Option<usize>,
    overrides: &Overrides,
) -> i32 {
    reproduce::run(&reproduce::ReproduceArgs {
        table,
        json,
        overrides: match overrides.list() {
            Ok(o) => o,
            Err(e) => {
                eprintln!("shoal: {e}");
                std::process::exit(shoal_runtime::exit::BAD_INPUT);
            }
        },
        jobs: jobs.unwrap_or_else(|| {
            std::thread::available_parallelism().map_or(2, std::num::NonZeroUsize::get)
        }),
    })
}

/// `shoal plot`: redraw a run's figures from its resolved scenario and its files.
fn plot_again(run_dir: &std::path::Path) -> i32 {
    match scenario::load(&run_dir.join("scenario.resolved.toml"), &[]) {
        Ok(l) => match plot::plot_run(
            run_dir,
            &l.scenario,
            &rundata::RunData::read_finished(run_dir, &l.scenario),
        ) {
            Ok(files) => {
                println!("{}: {}", run_dir.display(), files.join(", "));
                0
            }
            Err(e) => {
                eprintln!("error: {}: {e}", run_dir.display());
                shoal_runtime::exit::FAILURE
            }
        },
        Err(e) => {
            eprintln!("error: {e}");
            shoal_runtime::exit::BAD_INPUT
        }
    }
}

/// How long the child's waits poll: never in a paced run, whose waits are long by design.
fn wait_spin(s: &scenario::Scenario, c: &ChildArgs) -> std::time::Duration {
    if c.realtime.is_some() || c.view {
        std::time::Duration::ZERO
    } else {
        s.sim.wait_spin()
    }
}

/// The hidden `__emulator` child of a multi-process run.
fn emulator(c: ChildArgs) -> i32 {
    let s = child_scenario(&c.out);
    let core = fleet::emulator_core(&s);
    let wait_spin = wait_spin(&s, &c);
    let shell = shoal_runtime::emulator_process::EmulatorShell {
        ipc: shoal_runtime::transport::RunIpc {
            prefix: c.prefix,
            root: c.root,
        },
        out_dir: c.out,
        realtime: c.realtime,
        startup_timeout: shoal_runtime::emulator_process::STARTUP_TIMEOUT,
        wait_spin,
        view: c.view,
        stall_timeout: s.stall_timeout(),
    };
    shoal_runtime::emulator_process::run_emulator_process(core, shell)
}

/// The hidden `__node` child of a multi-process run: node `index` of the resolved scenario.
fn node(index: usize, c: ChildArgs) -> i32 {
    let s = child_scenario(&c.out);
    if index >= s.node_count() {
        eprintln!("shoal node: index {index} out of range");
        std::process::exit(shoal_runtime::exit::FAILURE);
    }
    let name = &s.node_names()[index];
    let (trace_path, part_path) = run::node_paths(&c.out, name);
    let wait_spin = wait_spin(&s, &c);
    let ipc = shoal_runtime::transport::RunIpc {
        prefix: c.prefix,
        root: c.root,
    };
    let runner = match launcher::external::external_config(&s, index) {
        Some(ext) => {
            // The gate first: the user's process must not inherit it.
            if let Err(e) = shoal_runtime::node_process::pass_start_gate() {
                eprintln!("shoal node {name}: {e}");
                std::process::exit(shoal_runtime::exit::FAILURE);
            }
            launcher::external::node_runner(&s, index, ext, &ipc, &c.out).unwrap_or_else(|e| {
                eprintln!("shoal node {name}: {e}");
                std::process::exit(shoal_runtime::exit::FAILURE)
            })
        }
        None => fleet::node_runner(&s, index),
    };
    let shell = shoal_runtime::node_process::NodeShell {
        ipc,
        nodes: s.node_count(),
        trace_path,
        binary_trace_path: run::binary_trace_path(&c.out, name),
        part_path,
        view: c.view,
        tick_s: s.sim.tick_s,
        emulator_pid: c.emulator_pid,
        wait_spin,
    };
    shoal_runtime::node_process::run_node_process(runner, shell)
}
