//! `shoal bench`: ticks per second, real-time factor and memory per node process, for fleets of
//! several sizes, multi-process against in-process, measured in one run on this machine.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Fleet sizes (vehicles plus one target), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,4,16,32")]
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
    /// A short smoke run (60 s missions, one repetition).
    #[arg(long)]
    quick: bool,
    /// Print the table as JSON instead.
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

struct Measured {
    wall_s: f64,
    /// Multi-process: wall time from launch to tick 0 (every node said hello).
    first_tick_s: Option<f64>,
    max_node_rss_kib: Option<i64>,
    emulator_rss_kib: Option<i64>,
}

fn run_once(exe: &Path, file: &Path, out: &Path, in_process: bool) -> Result<Measured, String> {
    let _ = std::fs::remove_dir_all(out);
    let mut cmd = Command::new(exe);
    cmd.arg("run")
        .arg(file)
        .arg("--out")
        .arg(out)
        .arg("-q")
        .arg("--no-plots");
    if in_process {
        cmd.arg("--in-process");
    }
    let t0 = Instant::now();
    let status = cmd.status().map_err(|e| e.to_string())?;
    let wall_s = t0.elapsed().as_secs_f64();
    if !status.success() {
        return Err(format!("benchmark run failed: {status}"));
    }
    let p: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("processes.json")).map_err(|e| e.to_string())?,
    )
    .map_err(|e| e.to_string())?;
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

pub fn run(a: &BenchArgs) -> i32 {
    let (duration, repeat) = if a.quick {
        (60.0, 1)
    } else {
        (a.duration, a.repeat.max(1))
    };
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
    let mut rows = Vec::new();
    if !a.json {
        b.print_header();
    }
    for &n in &a.nodes {
        match b.fleet_size(n) {
            Ok(row) => rows.push(row),
            Err(e) => {
                eprintln!("{e}");
                return shoal_runtime::exit::FAILURE;
            }
        }
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows).expect("json"));
    } else {
        println!("mp = multi-process (wall time of `shoal run`, process start-up included); ip = --in-process; RTF = simulated / wall time; per tick = mp/ip of the marginal cost of a tick (the full mission less a tenth of it: start-up excluded); RSS = peak resident memory (max over node processes); mp start = wall time from launch to tick 0 (every node process up and said hello), fastest repetition's");
    }
    let _ = std::fs::remove_dir_all(&b.dir);
    0
}

impl Bench<'_> {
    fn print_header(&self) {
        let (duration, ticks, repeat) = (self.duration, self.ticks, self.repeat);
        println!("shoal bench: {duration} s missions at a {} s tick ({ticks} ticks), best of {repeat}; {} cores", self.a.tick, std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1));
        println!(
            "{:>5} {:>12} {:>10} {:>12} {:>10} {:>9} {:>11} {:>14} {:>13} {:>12}",
            "nodes",
            "mp ticks/s",
            "mp RTF",
            "ip ticks/s",
            "ip RTF",
            "mp/ip",
            "per tick",
            "node RSS MiB",
            "emu RSS MiB",
            "mp start s"
        );
    }

    /// Ticks of the short mission.
    fn short_ticks(&self) -> f64 {
        (self.ticks / 10.0).round()
    }

    /// Measure a fleet of `n` nodes both ways; its JSON row (the table line is printed here).
    /// The error is the whole message.
    fn fleet_size(&self, n: usize) -> Result<serde_json::Value, String> {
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
            self.best(n, &file, false),
            self.best(n, &file, true),
            self.best(n, &short, false),
            self.best(n, &short, true),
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

    /// The fastest of `repeat` runs of `file`.
    fn best(&self, n: usize, file: &Path, in_process: bool) -> Result<Measured, String> {
        let mut best: Option<Measured> = None;
        for r in 0..self.repeat {
            let m = run_once(
                &self.exe,
                file,
                &self.dir.join(format!("out-{n}-{in_process}-{r}")),
                in_process,
            )?;
            if best.as_ref().is_none_or(|b| m.wall_s < b.wall_s) {
                best = Some(m);
            }
        }
        Ok(best.expect("at least one repetition"))
    }

    /// The JSON row of a fleet size, and (unless --json) its table line.
    fn row(&self, n: usize, t: &Timings) -> serde_json::Value {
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
        let mib = |k: Option<i64>| {
            k.map(|k| format!("{:.1}", k as f64 / 1024.0))
                .unwrap_or("-".into())
        };
        let row = serde_json::json!({
            "nodes": n,
            "multi_process": { "wall_s": mp.wall_s, "ticks_per_s": ticks / mp.wall_s, "real_time_factor": duration / mp.wall_s,
                               "max_node_rss_kib": mp.max_node_rss_kib, "emulator_rss_kib": mp.emulator_rss_kib },
            "in_process": { "wall_s": ip.wall_s, "ticks_per_s": ticks / ip.wall_s, "real_time_factor": duration / ip.wall_s, "rss_kib": ip.max_node_rss_kib },
            "multi_over_in_process_time": mp.wall_s / ip.wall_s,
            "first_tick_s": mp.first_tick_s,
            "startup_s": { "multi_process": mp_tick.map(|t| mp.wall_s - t * ticks), "in_process": ip_tick.map(|t| ip.wall_s - t * ticks) },
            "multi_over_in_process_per_tick": steady_ratio,
        });
        if !self.a.json {
            println!(
                "{:>5} {:>12.0} {:>9.0}x {:>12.0} {:>9.0}x {:>8.2}x {:>11} {:>14} {:>13} {:>12}",
                n,
                ticks / mp.wall_s,
                duration / mp.wall_s,
                ticks / ip.wall_s,
                duration / ip.wall_s,
                mp.wall_s / ip.wall_s,
                steady_ratio.map_or("-".into(), |r| format!("{r:.2}x")),
                mib(mp.max_node_rss_kib),
                mib(mp.emulator_rss_kib),
                mp.first_tick_s.map_or("-".into(), |t| format!("{t:.3}"))
            );
        }
        row
    }
}
