//! `shoal bench`: ticks per second, real-time factor, memory and emulator cost per node
//! process, for fleets of several sizes, multi-process against in-process; the thesis mission
//! (Fig. 6.5) in both modes; the static workload against ns-3's UAN module; and issue 14's
//! targets, each with the figure measured beside it. Everything is measured in one run on this
//! machine.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Fleet sizes (vehicles plus one target), comma-separated [default: 1,4,16,32,64;
    /// with --quick: 4,64].
    #[arg(long, value_delimiter = ',')]
    nodes: Vec<usize>,
    /// Mission length of each benchmark run, s of simulated time.
    #[arg(long, default_value_t = 600.0)]
    duration: f64,
    /// Control period, s.
    #[arg(long, default_value_t = 0.1)]
    tick: f64,
    /// Runs per configuration; the fastest is reported.
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    /// A short smoke run (60 s missions, one repetition, fleets of 4 and 64).
    #[arg(long)]
    quick: bool,
    /// Also run 128 and 256 vehicle processes (plus a target) through a whole mission, once
    /// each, multi-process (600 s missions: 59 s and 174 s wall on 2 busy cores).
    #[arg(long)]
    scale: bool,
    /// Skip the comparison with ns-3 (run by default when its venv exists).
    #[arg(long)]
    no_ns3: bool,
    /// Python of the ns-3 venv [default: bench/.venv/bin/python of the source tree; create it
    /// with `bench/ns3_uan.py --setup`].
    #[arg(long)]
    ns3_python: Option<PathBuf>,
    /// Print the results as JSON instead.
    #[arg(long)]
    json: bool,
}

/// A synthetic fleet: N−1 vehicles on parallel lines 10 m apart and one target (N = 1: one
/// vehicle), each broadcasting every 4 s, phases spread by the launcher.
fn scenario(n: usize, duration: f64, tick: f64) -> String {
    let mut s = format!(
        "name = \"bench-{n}\"\nseed = 1\n[sim]\nduration_s = {duration:?}\ntick_s = {tick:?}\n[channel]\nmax_range_m = 5000.0\n"
    );
    let vehicles = if n == 1 { 1 } else { n - 1 };
    for i in 0..vehicles {
        let y = 10.0 * i as f64;
        s += &format!(
            "[[vehicle]]\nname = \"v{i}\"\nposition_m = [0.0, {:?}]\npath = {{ type = \"line\", start_m = [0.0, {y:?}], end_m = [100.0, {y:?}] }}\nbroadcast_period_s = 4.0\n",
            y + 3.0
        );
    }
    if n > 1 {
        s += "[[target]]\nname = \"target\"\nposition_m = [20.0, 5.0]\nbroadcast_period_s = 4.0\n";
    }
    s
}

/// The static workload compared with ns-3 (`bench/ns3_uan.py` builds the same in ns-3; the
/// constants below are its own): N moored modems (zero-velocity targets, no vehicle, no
/// controller) on a square grid 100 m apart, each broadcasting a 64-byte payload every
/// max(1, N/4) s (node i first at i·period/N on the tick), pure ALOHA, Thorp absorption,
/// FSK bit errors, 5000 bit/s, 24 header bits (ns-3's UanHeaderCommon: 3 bytes) and no
/// preamble: the airtime UanPhyGen charges, (64 + 3)·8 / 5000 s. 1000 s.
pub mod static_workload {
    pub const DURATION_S: f64 = 1000.0;
    pub const TICK_S: f64 = 0.1;
    pub const BITRATE_BPS: u32 = 5000;
    pub const PAYLOAD_BYTES: u32 = 64;
    pub const SPACING_M: f64 = 100.0;

    pub fn period_s(n: usize) -> f64 {
        (n as f64 / 4.0).max(1.0)
    }

    pub fn scenario(n: usize) -> String {
        let period = period_s(n);
        let side = (n as f64).sqrt().ceil() as usize;
        let mut s = format!(
            "name = \"ns3-static-{n}\"\nseed = 1\n[sim]\nduration_s = {DURATION_S:?}\ntick_s = {TICK_S:?}\n\
             [channel]\nbitrate_bps = {:?}\nheader_bits = 24\npreamble_s = 0.0\nmodulation = \"fsk\"\n\
             absorption = \"thorp\"\ncarrier_khz = 25.0\nbandwidth_khz = 5.0\nsource_level_db = 180.0\n\
             max_range_m = 10000.0\nmac = {{ type = \"aloha\" }}\n",
            BITRATE_BPS as f64
        );
        for i in 0..n {
            let phase = ((i as f64 * period / n as f64) / TICK_S).round() * TICK_S;
            s += &format!(
                "[[target]]\nname = \"m{i}\"\nposition_m = [{:?}, {:?}]\nvelocity_mps = [0.0, 0.0]\n\
                 broadcast_period_s = {period:?}\nbroadcast_phase_s = {phase:?}\nmin_payload_bytes = {PAYLOAD_BYTES}\n",
                SPACING_M * (i % side) as f64,
                SPACING_M * (i / side) as f64
            );
        }
        s
    }
}

/// The lockstep floor: what one synchronisation window costs the processes and iceoryx2 when
/// the models cost next to nothing. Four moored modems (zero-velocity targets: no controller,
/// no vehicle; each sends its default status broadcasts) in one-tick windows
/// (`max_sync_window_ticks = 1`) for 800 s: the fleet size and the 8,000 windows of the thesis
/// mission (Fig. 6.5), whose vehicles broadcast every tick and so force one-tick windows too.
pub mod floor_workload {
    pub const NODES: usize = 4;
    pub const DURATION_S: f64 = 800.0;
    pub const TICK_S: f64 = 0.1;

    pub fn scenario(duration_s: f64) -> String {
        let mut s = format!(
            "name = \"lockstep-floor\"\nseed = 1\n[sim]\nduration_s = {duration_s:?}\ntick_s = {TICK_S:?}\nmax_sync_window_ticks = 1\n"
        );
        for i in 0..NODES {
            s += &format!(
                "[[target]]\nname = \"m{i}\"\nposition_m = [{:?}, 0.0]\nvelocity_mps = [0.0, 0.0]\n",
                10.0 * i as f64
            );
        }
        s
    }
}

/// The lockstep floor, both ways: marginal wall time per window (the full run less a tenth of
/// it, so that start-up and outputs drop out), s.
struct Floor {
    mp_s_per_window: Option<f64>,
    ip_s_per_window: Option<f64>,
}

impl Floor {
    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "nodes": floor_workload::NODES,
            "windows": (floor_workload::DURATION_S / floor_workload::TICK_S).round(),
            "multi_process_us_per_window": self.mp_s_per_window.map(|s| s * 1e6),
            "in_process_us_per_window": self.ip_s_per_window.map(|s| s * 1e6),
        })
    }
    /// Fig. 6.5's windows: one per tick (its vehicles broadcast every tick).
    fn thesis_windows() -> f64 {
        (FIG6_05_DURATION_S / floor_workload::TICK_S).round()
    }
    /// The floor's multi-process time for Fig. 6.5's windows, s.
    fn thesis_windows_s(&self) -> Option<f64> {
        self.mp_s_per_window.map(|s| s * Self::thesis_windows())
    }
}

/// The thesis mission of Fig. 6.5, as shipped.
const FIG6_05: &str = include_str!("../scenarios/thesis/fig6-05-cmpf-medusa.toml");
const FIG6_05_DURATION_S: f64 = 800.0;

#[derive(Clone)]
struct Measured {
    wall_s: f64,
    /// Multi-process: wall time from launch to tick 0 (every node said hello).
    first_tick_s: Option<f64>,
    max_node_rss_kib: Option<i64>,
    emulator_rss_kib: Option<i64>,
    /// The emulator's CPU time (user + system), s.
    emulator_cpu_s: Option<f64>,
    sync_windows: Option<u64>,
    completed: bool,
    ticks_run: Option<u64>,
}

/// One `shoal run` of `file` into `out` (removed afterwards); `plots`: the default outputs.
fn run_once(
    exe: &Path,
    file: &Path,
    out: &Path,
    in_process: bool,
    plots: bool,
) -> Result<Measured, String> {
    let _ = std::fs::remove_dir_all(out);
    let mut cmd = Command::new(exe);
    cmd.arg("run").arg(file).arg("--out").arg(out).arg("-q");
    if !plots {
        cmd.arg("--no-plots");
    }
    if in_process {
        cmd.arg("--in-process");
    }
    let t0 = Instant::now();
    let status = cmd.status().map_err(|e| e.to_string())?;
    let wall_s = t0.elapsed().as_secs_f64();
    if !status.success() {
        return Err(format!(
            "benchmark run of {} failed: {status}",
            file.display()
        ));
    }
    let read = |name: &str| -> Result<serde_json::Value, String> {
        serde_json::from_str(
            &std::fs::read_to_string(out.join(name)).map_err(|e| format!("{name}: {e}"))?,
        )
        .map_err(|e| format!("{name}: {e}"))
    };
    let p = read("processes.json")?;
    let s = read("summary.json")?;
    let _ = std::fs::remove_dir_all(out);
    let procs = p["processes"].as_array().cloned().unwrap_or_default();
    let rss = |role_is_node: bool| {
        procs
            .iter()
            .filter(|x| (x["role"] != "emulator") == role_is_node)
            .filter_map(|x| x["max_rss_kib"].as_i64())
            .max()
    };
    Ok(Measured {
        wall_s,
        first_tick_s: p["first_tick_s"].as_f64(),
        max_node_rss_kib: rss(true),
        emulator_rss_kib: rss(false),
        emulator_cpu_s: procs
            .iter()
            .find(|x| x["role"] == "emulator")
            .and_then(|x| Some(x["user_cpu_s"].as_f64()? + x["system_cpu_s"].as_f64()?)),
        sync_windows: s["sync_windows"].as_u64(),
        completed: s["completed"].as_bool().unwrap_or(false),
        ticks_run: s["ticks_run"].as_u64(),
    })
}

/// What every benchmark run of one `shoal bench` shares.
struct Bench<'a> {
    a: &'a BenchArgs,
    exe: PathBuf,
    /// Scenario files and run folders, removed at the end.
    dir: PathBuf,
    duration: f64,
    repeat: usize,
    /// Ticks of a full mission.
    ticks: f64,
}

/// The fastest of the repetitions of the four runs of one fleet size.
struct Timings {
    mp: Measured,
    ip: Measured,
    /// The same with a tenth of the mission.
    mp_short: Measured,
    ip_short: Measured,
}

/// What a fleet size measured, for the targets.
struct FleetFigures {
    n: usize,
    first_tick_s: Option<f64>,
    emulator_us_per_node_window: Option<f64>,
    per_tick_ratio: Option<f64>,
}

/// One of issue 14's targets: its figure beside its threshold.
struct Target {
    name: String,
    threshold: String,
    measured: Option<f64>,
    unit: &'static str,
    /// None: not measured (the note says why).
    pass: Option<bool>,
    note: String,
}

impl Target {
    fn new(name: &str, threshold: &str, unit: &'static str) -> Self {
        Target {
            name: name.into(),
            threshold: threshold.into(),
            measured: None,
            unit,
            pass: None,
            note: String::new(),
        }
    }
    /// Measured `v`, passing when `ok(v)`.
    fn with(mut self, v: Option<f64>, ok: impl Fn(f64) -> bool, why_none: &str) -> Self {
        self.measured = v;
        self.pass = v.map(ok);
        if v.is_none() {
            self.note = why_none.into();
        }
        self
    }
    fn note(mut self, note: String) -> Self {
        if !note.is_empty() {
            self.note = if self.note.is_empty() {
                note
            } else {
                format!("{}; {note}", self.note)
            };
        }
        self
    }
    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "target": self.name, "threshold": self.threshold, "measured": self.measured,
            "unit": self.unit, "pass": self.pass, "note": self.note,
        })
    }
}

pub fn run(a: &BenchArgs) -> i32 {
    let (duration, repeat) = if a.quick {
        (60.0, 1)
    } else {
        (a.duration, a.repeat.max(1))
    };
    if !(duration > 0.0 && a.tick > 0.0 && duration >= 10.0 * a.tick) {
        eprintln!("shoal bench: --duration must be at least 10 ticks and --tick positive");
        return shoal_runtime::exit::BAD_INPUT;
    }
    if let Some(p) = a.ns3_python.as_ref().filter(|p| !p.exists()) {
        eprintln!("shoal bench: --ns3-python {}: no such file", p.display());
        return shoal_runtime::exit::BAD_INPUT;
    }
    if a.nodes.contains(&0) {
        eprintln!("shoal bench: --nodes: a fleet has at least 1 node");
        return shoal_runtime::exit::BAD_INPUT;
    }
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("shoal bench: {e}");
            return shoal_runtime::exit::FAILURE;
        }
    };
    let dir = std::env::temp_dir().join(format!("shoal-bench-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let ticks = (duration / a.tick).round();
    let b = Bench {
        a,
        exe,
        dir,
        duration,
        repeat,
        ticks,
    };
    let code = match b.all() {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("{e}");
            shoal_runtime::exit::FAILURE
        }
    };
    let _ = std::fs::remove_dir_all(&b.dir);
    code
}

impl Bench<'_> {
    fn nodes(&self) -> Vec<usize> {
        match (self.a.nodes.is_empty(), self.a.quick) {
            (false, _) => self.a.nodes.clone(),
            (true, false) => vec![1, 4, 16, 32, 64],
            (true, true) => vec![4, 64],
        }
    }

    fn all(&self) -> Result<(), String> {
        let mut rows = Vec::new();
        let mut figures = Vec::new();
        if !self.a.json {
            self.print_header();
        }
        for n in self.nodes() {
            let (row, f) = self.fleet_size(n)?;
            rows.push(row);
            figures.push(f);
        }
        if !self.a.json {
            println!("mp = multi-process (wall time of `shoal run`, process start-up included); ip = --in-process; RTF = simulated / wall time; per tick = mp/ip of the marginal cost of a tick (the full mission less a tenth of it: start-up excluded); RSS = peak resident memory (max over node processes); mp start = wall time from launch to tick 0 (every node process up and said hello), the earliest of the repetitions; emu µs = the emulator's CPU time (user + system) per node per synchronisation window, marginal (the full mission less the tenth: start-up excluded)\n");
        }
        let scale = if self.a.scale {
            Some(self.scale()?)
        } else {
            None
        };
        let thesis = self.thesis()?;
        let floor = self.floor()?;
        let ns3 = self.ns3()?;
        let targets = self.targets(&figures, scale.as_ref(), &thesis, &floor, ns3.as_ref());
        if self.a.json {
            let doc = serde_json::json!({
                "cores": cores(),
                "mission_s": self.duration, "tick_s": self.a.tick, "repeat": self.repeat,
                "fleets": rows,
                "scale": scale.as_ref().map(|s| s.iter().map(|(n, m)| serde_json::json!({
                    "vehicles": n, "completed": m.completed, "ticks_run": m.ticks_run,
                    "wall_s": m.wall_s, "first_tick_s": m.first_tick_s,
                })).collect::<Vec<_>>()),
                "thesis_fig6_05": {
                    "multi_process_wall_s": thesis.0.wall_s, "in_process_wall_s": thesis.1.wall_s,
                    "multi_process_real_time_factor": FIG6_05_DURATION_S / thesis.0.wall_s,
                    "in_process_real_time_factor": FIG6_05_DURATION_S / thesis.1.wall_s,
                },
                "lockstep_floor": floor.json(),
                "ns3": ns3.as_ref().map(|v| v.iter().map(Ns3Row::json).collect::<Vec<_>>()),
                "targets": targets.iter().map(Target::json).collect::<Vec<_>>(),
            });
            println!("{}", serde_json::to_string_pretty(&doc).expect("json"));
        } else {
            print_targets(&targets);
        }
        Ok(())
    }

    fn print_header(&self) {
        let (duration, ticks, repeat) = (self.duration, self.ticks, self.repeat);
        println!(
            "shoal bench: {duration} s missions at a {} s tick ({ticks} ticks), best of {repeat}; {} cores",
            self.a.tick,
            cores()
        );
        println!(
            "{:>5} {:>12} {:>10} {:>12} {:>10} {:>9} {:>11} {:>14} {:>13} {:>12} {:>8}",
            "nodes",
            "mp ticks/s",
            "mp RTF",
            "ip ticks/s",
            "ip RTF",
            "mp/ip",
            "per tick",
            "node RSS MiB",
            "emu RSS MiB",
            "mp start s",
            "emu µs"
        );
    }

    /// Ticks of the short mission.
    fn short_ticks(&self) -> f64 {
        (self.ticks / 10.0).round()
    }

    /// Measure a fleet of `n` nodes both ways; its JSON row (the table line is printed here).
    /// The error is the whole message.
    fn fleet_size(&self, n: usize) -> Result<(serde_json::Value, FleetFigures), String> {
        let file = self.dir.join(format!("bench-{n}.toml"));
        // A tenth of the mission: the difference of the two wall times is the cost of the
        // ticks alone, without process start-up and shutdown.
        let short = self.dir.join(format!("bench-{n}-short.toml"));
        let tick = self.a.tick;
        std::fs::write(&file, scenario(n, self.duration, tick))
            .and_then(|_| std::fs::write(&short, scenario(n, self.short_ticks() * tick, tick)))
            .map_err(|e| format!("shoal bench: {e}"))?;
        // All four are run even if one fails; the first failure is reported.
        let runs = (
            self.best(&file, false, false),
            self.best(&file, true, false),
            self.best(&short, false, false),
            self.best(&short, true, false),
        );
        let t = match runs {
            (Ok(mp), Ok(ip), Ok(mp_short), Ok(ip_short)) => Timings {
                mp,
                ip,
                mp_short,
                ip_short,
            },
            (Err(e), ..) | (_, Err(e), ..) | (_, _, Err(e), _) | (.., Err(e)) => {
                return Err(format!("shoal bench: {n} nodes: {e}"));
            }
        };
        Ok(self.row(n, &t))
    }

    /// The fastest of `repeat` runs of `file`, with the earliest first tick of any of them
    /// (start-up is measured on its own: the best of the repetitions, as the wall time).
    fn best(&self, file: &Path, in_process: bool, plots: bool) -> Result<Measured, String> {
        let mut best: Option<Measured> = None;
        let mut first_tick: Option<f64> = None;
        let out = self.dir.join("out");
        for _ in 0..self.repeat {
            let m = run_once(&self.exe, file, &out, in_process, plots)?;
            first_tick = match (first_tick, m.first_tick_s) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
            if best.as_ref().is_none_or(|b| m.wall_s < b.wall_s) {
                best = Some(m);
            }
        }
        let mut best = best.expect("at least one repetition");
        best.first_tick_s = first_tick;
        Ok(best)
    }

    /// The JSON row of a fleet size, its figures for the targets, and (unless --json) its
    /// table line.
    fn row(&self, n: usize, t: &Timings) -> (serde_json::Value, FleetFigures) {
        let (ticks, duration) = (self.ticks, self.duration);
        let short_ticks = self.short_ticks();
        let (mp, ip) = (&t.mp, &t.ip);
        // Marginal cost per tick, s (None when the difference drowns in noise).
        let marginal = |full: &Measured, part: &Measured| {
            let d = full.wall_s - part.wall_s;
            (d > 0.0).then(|| d / (ticks - short_ticks))
        };
        let (mp_tick, ip_tick) = (marginal(mp, &t.mp_short), marginal(ip, &t.ip_short));
        let steady_ratio = mp_tick.zip(ip_tick).map(|(m, i)| m / i);
        // The emulator's CPU per node per window, µs: the marginal cost (the full mission less
        // the short one, start-up excluded), or the whole run's when that drowns in noise.
        let cpu_windows = |m: &Measured| m.emulator_cpu_s.zip(m.sync_windows);
        let emu_us = match (cpu_windows(mp), cpu_windows(&t.mp_short)) {
            (Some((c, w)), Some((cs, ws))) if c > cs && w > ws => {
                Some((c - cs) * 1e6 / (n as f64 * (w - ws) as f64))
            }
            (Some((c, w)), _) if w > 0 => Some(c * 1e6 / (n as f64 * w as f64)),
            _ => None,
        };
        let mib = |k: Option<i64>| {
            k.map(|k| format!("{:.1}", k as f64 / 1024.0))
                .unwrap_or("-".into())
        };
        let row = serde_json::json!({
            "nodes": n,
            "multi_process": { "wall_s": mp.wall_s, "ticks_per_s": ticks / mp.wall_s, "real_time_factor": duration / mp.wall_s,
                               "max_node_rss_kib": mp.max_node_rss_kib, "emulator_rss_kib": mp.emulator_rss_kib,
                               "emulator_cpu_s": mp.emulator_cpu_s, "sync_windows": mp.sync_windows },
            "in_process": { "wall_s": ip.wall_s, "ticks_per_s": ticks / ip.wall_s, "real_time_factor": duration / ip.wall_s, "rss_kib": ip.max_node_rss_kib },
            "multi_over_in_process_time": mp.wall_s / ip.wall_s,
            "first_tick_s": mp.first_tick_s,
            "startup_s": { "multi_process": mp_tick.map(|t| mp.wall_s - t * ticks), "in_process": ip_tick.map(|t| ip.wall_s - t * ticks) },
            "multi_over_in_process_per_tick": steady_ratio,
            "emulator_us_per_node_window": emu_us,
        });
        if !self.a.json {
            println!(
                "{:>5} {:>12.0} {:>9.0}x {:>12.0} {:>9.0}x {:>8.2}x {:>11} {:>14} {:>13} {:>12} {:>8}",
                n,
                ticks / mp.wall_s,
                duration / mp.wall_s,
                ticks / ip.wall_s,
                duration / ip.wall_s,
                mp.wall_s / ip.wall_s,
                steady_ratio.map_or("-".into(), |r| format!("{r:.2}x")),
                mib(mp.max_node_rss_kib),
                mib(mp.emulator_rss_kib),
                mp.first_tick_s.map_or("-".into(), |t| format!("{t:.3}")),
                emu_us.map_or("-".into(), |u| format!("{u:.1}"))
            );
        }
        let f = FleetFigures {
            n,
            first_tick_s: mp.first_tick_s,
            emulator_us_per_node_window: emu_us,
            per_tick_ratio: steady_ratio,
        };
        (row, f)
    }

    /// 128 and 256 vehicles (and a target), multi-process, once each.
    fn scale(&self) -> Result<Vec<(usize, Measured)>, String> {
        let mut v = Vec::new();
        for vehicles in [128, 256] {
            let file = self.dir.join(format!("scale-{vehicles}.toml"));
            std::fs::write(&file, scenario(vehicles + 1, self.duration, self.a.tick))
                .map_err(|e| format!("shoal bench: {e}"))?;
            let m = run_once(&self.exe, &file, &self.dir.join("out"), false, false)
                .map_err(|e| format!("shoal bench: {vehicles} vehicles: {e}"))?;
            if !self.a.json {
                println!(
                    "scale: {vehicles} vehicle processes and a target, {} s mission: {} in {:.1} s wall (first tick at {:.2} s)",
                    self.duration,
                    if m.completed { "completed" } else { "NOT completed" },
                    m.wall_s,
                    m.first_tick_s.unwrap_or(f64::NAN)
                );
            }
            v.push((vehicles, m));
        }
        Ok(v)
    }

    /// Fig. 6.5 with its default outputs (figures and replay), multi-process and in-process.
    fn thesis(&self) -> Result<(Measured, Measured), String> {
        let file = self.dir.join("fig6-05-cmpf-medusa.toml");
        std::fs::write(&file, FIG6_05).map_err(|e| format!("shoal bench: {e}"))?;
        let mp = self.best(&file, false, true)?;
        let ip = self.best(&file, true, true)?;
        if !self.a.json {
            println!(
                "thesis mission (Fig. 6.5, {FIG6_05_DURATION_S} s, default outputs: figures and replay): multi-process {:.3} s wall ({:.0}x real time), in-process {:.3} s ({:.0}x)\n",
                mp.wall_s,
                FIG6_05_DURATION_S / mp.wall_s,
                ip.wall_s,
                FIG6_05_DURATION_S / ip.wall_s
            );
        }
        Ok((mp, ip))
    }

    /// The lockstep floor ([`floor_workload`]), multi-process and in-process, best of `repeat`.
    fn floor(&self) -> Result<Floor, String> {
        let full = self.dir.join("floor.toml");
        let short = self.dir.join("floor-short.toml");
        let d = floor_workload::DURATION_S;
        std::fs::write(&full, floor_workload::scenario(d))
            .and_then(|_| std::fs::write(&short, floor_workload::scenario(d / 10.0)))
            .map_err(|e| format!("shoal bench: {e}"))?;
        let windows = 0.9 * (d / floor_workload::TICK_S).round();
        let per_window = |in_process: bool| -> Result<Option<f64>, String> {
            let a = self.best(&full, in_process, false)?.wall_s;
            let b = self.best(&short, in_process, false)?.wall_s;
            Ok((a > b).then(|| (a - b) / windows))
        };
        let f = Floor {
            mp_s_per_window: per_window(false)?,
            ip_s_per_window: per_window(true)?,
        };
        if !self.a.json {
            let us = |v: Option<f64>| v.map_or("-".into(), |s| format!("{:.1} µs", s * 1e6));
            println!(
                "lockstep floor ({} near-idle node processes, one-tick windows, marginal): multi-process {} per window, in-process {} ({}); Fig. 6.5's {} windows at the floor: {} s multi-process\n",
                floor_workload::NODES,
                us(f.mp_s_per_window),
                us(f.ip_s_per_window),
                f.mp_s_per_window
                    .zip(f.ip_s_per_window)
                    .map_or("-".into(), |(m, i)| format!("{:.1}x", m / i)),
                Floor::thesis_windows(),
                f.thesis_windows_s().map_or("-".into(), |s| format!("{s:.3}"))
            );
        }
        Ok(f)
    }

    /// The ns-3 venv's python, if the comparison is to run.
    fn ns3_python(&self) -> Option<PathBuf> {
        if self.a.no_ns3 {
            return None;
        }
        let p = self.a.ns3_python.clone().unwrap_or_else(|| {
            Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/.venv/bin/python")
        });
        p.exists().then_some(p)
    }

    /// The static workload at N = 4 and 32: Shoal in-process and multi-process (best of
    /// `repeat`), and ns-3's `Simulator::Run` (best of `repeat`, in one Python process).
    fn ns3(&self) -> Result<Option<Vec<Ns3Row>>, String> {
        let Some(python) = self.ns3_python() else {
            return Ok(None);
        };
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("bench/ns3_uan.py");
        let mut rows = Vec::new();
        for n in [4, 32] {
            let file = self.dir.join(format!("ns3-static-{n}.toml"));
            std::fs::write(&file, static_workload::scenario(n))
                .map_err(|e| format!("shoal bench: {e}"))?;
            let ip = self.best(&file, true, false)?;
            let mp = self.best(&file, false, false)?;
            let o = Command::new(&python)
                .arg(&script)
                .args(["--nodes", &n.to_string()])
                .args(["--repeat", &self.repeat.to_string()])
                .args(["--duration", &format!("{:?}", static_workload::DURATION_S)])
                .args(["--bitrate", &static_workload::BITRATE_BPS.to_string()])
                .args([
                    "--payload-bytes",
                    &static_workload::PAYLOAD_BYTES.to_string(),
                ])
                .output()
                .map_err(|e| format!("shoal bench: {}: {e}", python.display()))?;
            let stdout = String::from_utf8_lossy(&o.stdout);
            let line = stdout.lines().rev().find(|l| l.starts_with('{'));
            let v: serde_json::Value = match (o.status.success(), line) {
                (true, Some(l)) => {
                    serde_json::from_str(l).map_err(|e| format!("ns3_uan.py: {e}"))?
                }
                _ => {
                    return Err(format!(
                        "shoal bench: {} failed ({}): {}",
                        script.display(),
                        o.status,
                        String::from_utf8_lossy(&o.stderr).trim()
                    ))
                }
            };
            let ns3_s = v["run_wall_s"]
                .as_f64()
                .ok_or("ns3_uan.py: no run_wall_s")?;
            let r = Ns3Row {
                n,
                ns3_run_s: ns3_s,
                ns3_received: v["received"].as_u64(),
                shoal_ip_s: ip.wall_s,
                shoal_mp_s: mp.wall_s,
            };
            if !self.a.json {
                println!(
                    "ns-3 static workload, {n} nodes, {} s: ns-3 Simulator::Run {:.3} s ({} receptions); Shoal in-process {:.3} s ({:.2}x ns-3), multi-process {:.3} s ({:.2}x)",
                    static_workload::DURATION_S,
                    ns3_s,
                    r.ns3_received.map_or("?".into(), |x| x.to_string()),
                    ip.wall_s,
                    ip.wall_s / ns3_s,
                    mp.wall_s,
                    mp.wall_s / ns3_s
                );
            }
            rows.push(r);
        }
        if !self.a.json {
            println!("(Shoal: wall time of the whole `shoal run --no-plots`, start-up and outputs included; ns-3: Simulator::Run only)\n");
        }
        Ok(Some(rows))
    }

    fn targets(
        &self,
        f: &[FleetFigures],
        scale: Option<&Vec<(usize, Measured)>>,
        thesis: &(Measured, Measured),
        floor: &Floor,
        ns3: Option<&Vec<Ns3Row>>,
    ) -> Vec<Target> {
        let mut t = Vec::new();
        let mission = format!("{} s mission", self.duration);
        for vehicles in [128, 256] {
            let m = scale.and_then(|s| s.iter().find(|(n, _)| *n == vehicles).map(|x| &x.1));
            let x = Target::new(
                &format!("{vehicles} vehicle processes run the mission to the end"),
                &format!("completed ({mission})"),
                "s wall",
            );
            t.push(match m {
                Some(m) => {
                    let mut x = x.with(Some(m.wall_s), |_| m.completed, "");
                    x.note = format!("{} ticks of {}", m.ticks_run.unwrap_or(0), self.ticks);
                    x
                }
                None => x.with(None, |_| true, "run with --scale"),
            });
        }
        let at64 = f.iter().find(|x| x.n == 64);
        t.push(
            Target::new("start-up (first tick) at 64 nodes", "<= 0.3 s", "s").with(
                at64.and_then(|x| x.first_tick_s),
                |v| v <= 0.3,
                "needs a fleet of 64 (--nodes)",
            ),
        );
        // The worst over the fleets of 4 to 64 nodes.
        let worst = |g: &dyn Fn(&FleetFigures) -> Option<f64>| {
            let v: Vec<(usize, f64)> = f
                .iter()
                .filter(|x| (4..=64).contains(&x.n))
                .filter_map(|x| g(x).map(|v| (x.n, v)))
                .collect();
            v.into_iter().max_by(|a, b| a.1.total_cmp(&b.1))
        };
        let emu = worst(&|x| x.emulator_us_per_node_window);
        t.push(
            Target::new(
                "emulator CPU per node per window (worst of 4-64 nodes)",
                "<= 15 µs",
                "µs",
            )
            .with(
                emu.map(|x| x.1),
                |v| v <= 15.0,
                "needs a fleet of 4 to 64 nodes",
            )
            .note(emu.map_or(String::new(), |x| format!("at {} nodes", x.0))),
        );
        let ratio = worst(&|x| x.per_tick_ratio);
        let in_range = f.iter().any(|x| (4..=64).contains(&x.n));
        let why_no_ratio = if in_range {
            "the marginal cost of a tick drowned in noise (try a longer --duration)"
        } else {
            "needs a fleet of 4 to 64 nodes"
        };
        t.push(
            Target::new(
                "multi-process / in-process per tick (worst of 4-64 nodes)",
                "<= 1.5x",
                "x",
            )
            .with(ratio.map(|x| x.1), |v| v <= 1.5, why_no_ratio)
            .note(ratio.map_or(String::new(), |x| format!("at {} nodes", x.0)))
            .note(
                floor
                    .mp_s_per_window
                    .zip(floor.ip_s_per_window)
                    .map_or(String::new(), |(m, i)| {
                        format!("lockstep floor {:.1}x per window", m / i)
                    }),
            ),
        );
        t.push(
            Target::new(
                "thesis mission (Fig. 6.5) multi-process, default outputs",
                ">= 2000x real time",
                "x real time",
            )
            .with(
                Some(FIG6_05_DURATION_S / thesis.0.wall_s),
                |v| v >= 2000.0,
                "",
            )
            .note(floor.thesis_windows_s().map_or(String::new(), |s| {
                format!(
                    "its {} windows at the lockstep floor alone: {s:.3} s (2000x: {:.3} s in all)",
                    Floor::thesis_windows(),
                    FIG6_05_DURATION_S / 2000.0
                )
            })),
        );
        t.push(
            Target::new(
                "thesis mission (Fig. 6.5) in-process, default outputs",
                ">= 5000x real time",
                "x real time",
            )
            .with(
                Some(FIG6_05_DURATION_S / thesis.1.wall_s),
                |v| v >= 5000.0,
                "",
            ),
        );
        for n in [4, 32] {
            let r = ns3.and_then(|v| v.iter().find(|r| r.n == n));
            t.push(
                Target::new(
                    &format!("Shoal in-process / ns-3 Simulator::Run, static workload, {n} nodes"),
                    "<= 1.0x",
                    "x",
                )
                .with(
                    r.map(|r| r.shoal_ip_s / r.ns3_run_s),
                    |v| v <= 1.0,
                    "no ns-3 venv (bench/ns3_uan.py --setup) or --no-ns3",
                ),
            );
        }
        t
    }
}

struct Ns3Row {
    n: usize,
    ns3_run_s: f64,
    ns3_received: Option<u64>,
    shoal_ip_s: f64,
    shoal_mp_s: f64,
}

impl Ns3Row {
    fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "nodes": self.n, "ns3_run_wall_s": self.ns3_run_s, "ns3_received": self.ns3_received,
            "shoal_in_process_wall_s": self.shoal_ip_s, "shoal_multi_process_wall_s": self.shoal_mp_s,
            "in_process_over_ns3": self.shoal_ip_s / self.ns3_run_s,
            "multi_process_over_ns3": self.shoal_mp_s / self.ns3_run_s,
        })
    }
}

fn cores() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

fn print_targets(targets: &[Target]) {
    let w = targets
        .iter()
        .map(|t| t.name.len())
        .max()
        .unwrap_or(6)
        .max(6);
    println!("issue 14's targets (measured in this run):");
    println!(
        "{:<w$}  {:>22}  {:>18}  {:<6}  note",
        "target", "threshold", "measured", "status"
    );
    for t in targets {
        let measured = t.measured.map_or("-".into(), |v| match t.unit {
            u if u.starts_with('x') => format!("{}{u}", fmt_fig(v)),
            u => format!("{} {u}", fmt_fig(v)),
        });
        let status = match t.pass {
            Some(true) => "pass",
            Some(false) => "FAIL",
            None => "-",
        };
        println!(
            "{:<w$}  {:>22}  {:>18}  {:<6}  {}",
            t.name, t.threshold, measured, status, t.note
        );
    }
}

/// A figure with about three significant digits.
fn fmt_fig(v: f64) -> String {
    if v.abs() >= 100.0 {
        format!("{v:.0}")
    } else if v.abs() >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.3}")
    }
}
