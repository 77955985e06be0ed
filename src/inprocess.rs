//! `shoal run --in-process`: the same node logic and channel model stepped in one process,
//! without iceoryx2; its outputs are byte-identical to the multi-process run's. The frames are
//! handed over as values: their byte encoding is lossless (fixed-width floats; the round trip
//! is tested in `runtime::frames`), so it would only cost time (a fifth of an in-process run).

use crate::fleet;
use crate::report;
use crate::run::{node_paths, RunOptions};
use crate::rundata::{Parts, RunData, TraceHolder};
use crate::scenario::Loaded;
use serde_json::json;
use std::io::Write;
use std::time::Instant;

fn max_rss_kib() -> i64 {
    // SAFETY: getrusage writes into the zeroed struct we pass.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) };
    u.ru_maxrss
}

/// Step the fleet window by window; `after` runs after each
/// window (with its start tick) to write or discard what the window produced, and says
/// whether to go on (false: stop here, e.g. on a signal).
fn drive(
    core: &mut shoal_runtime::emulator::EmulatorCore,
    runners: &mut [shoal_runtime::NodeRunner],
    mut after: impl FnMut(
        &mut shoal_runtime::emulator::EmulatorCore,
        &mut [shoal_runtime::NodeRunner],
        u64,
    ) -> Result<bool, String>,
) -> Result<(), String> {
    while let Some(grant) = core.next_grant() {
        let mut uplinks = Vec::with_capacity(runners.len());
        for (down, r) in grant.downlinks.iter().zip(runners.iter_mut()) {
            uplinks.push(Some(r.run_window(down)));
        }
        core.complete(&uplinks);
        if !after(core, runners, grant.window_start)? {
            break;
        }
    }
    Ok(())
}

/// Run a scenario in memory and return every node's summary (traces and packet rows are
/// dropped): what `shoal reproduce` needs, with the same code paths as a run.
pub fn simulate(s: &crate::scenario::Scenario) -> Result<Vec<shoal_runtime::NodeSummary>, String> {
    let mut core = fleet::emulator_core(s);
    let mut runners: Vec<_> = (0..s.node_count())
        .map(|i| fleet::node_runner(s, i))
        .collect();
    drive(&mut core, &mut runners, |core, runners, _| {
        for r in runners.iter_mut() {
            r.take_trace();
        }
        core.take_csv();
        Ok(true)
    })?;
    core.finish(true);
    Ok(runners.iter().map(|r| r.summary()).collect())
}

/// `processes.json` of an in-process run: one process did everything.
fn write_processes_json(opts: &RunOptions, wall0: Instant) -> Result<(), String> {
    let out = &opts.out;
    let processes = json!({
        "mode": "in-process",
        "provenance": crate::provenance::for_processes(&crate::report::resolved(out)),
        "launcher_pid": std::process::id(),
        "realtime": opts.realtime,
        "out": out.display().to_string(),
        "wall_s": wall0.elapsed().as_secs_f64(),
        "processes": [{ "name": "shoal", "role": "all", "pid": std::process::id(), "max_rss_kib": max_rss_kib() }],
    });
    shoal_runtime::parts::write_atomic(
        &out.join("processes.json"),
        (serde_json::to_string_pretty(&processes).expect("json") + "\n").as_bytes(),
    )
}

/// What the fleet hands the writer thread: node `i`'s new trace rows (row-major), or the
/// packet records of the windows since the last chunk.
enum Chunk {
    Rows(usize, Vec<f64>),
    Packets(Vec<shoal_channel::model::PacketRecord>),
}

/// Trace rows and packet records go to the writer thread every this many ticks: formatting
/// them (shortest round-trip floats) cost as much as stepping the fleet, so it runs on the
/// other core while the fleet steps.
const CHUNK_TICKS: u64 = 500;

/// The writer thread: formats every chunk exactly as the multi-process shells do (the header
/// of a trace with its first rows, then `push_csv_row` per row; `packet_rows`), writes it,
/// and returns every packet record, in order, for the summary and the figures.
fn write_chunks(
    chunks: std::sync::mpsc::Receiver<Chunk>,
    mut traces: Vec<(std::io::BufWriter<std::fs::File>, Option<String>, usize)>,
    mut csv: std::io::BufWriter<std::fs::File>,
    names: Vec<String>,
) -> Result<Vec<shoal_channel::model::PacketRecord>, String> {
    let mut text = String::new();
    let mut packets = Vec::new();
    let mut flushed = std::time::Instant::now();
    for chunk in chunks {
        // As the process shells do (parts::FLUSH_EVERY): a run killed loses at most that.
        if flushed.elapsed() >= shoal_runtime::parts::FLUSH_EVERY {
            flushed = std::time::Instant::now();
            for (i, (file, _, _)) in traces.iter_mut().enumerate() {
                file.flush()
                    .map_err(|e| format!("{}: {e}", crate::fleet::trace_file(&names[i])))?;
            }
            csv.flush().map_err(|e| format!("packets.csv: {e}"))?;
        }
        text.clear();
        match chunk {
            Chunk::Rows(i, values) => {
                let (file, header, width) = &mut traces[i];
                if let Some(h) = header.take() {
                    text.push_str(&h);
                }
                for row in values.chunks((*width).max(1)) {
                    shoal_runtime::trace::push_csv_row(&mut text, row);
                }
                file.write_all(text.as_bytes())
                    .map_err(|e| format!("{}: {e}", crate::fleet::trace_file(&names[i])))?;
            }
            Chunk::Packets(recs) => {
                shoal_runtime::records::packet_rows(&recs, &names, &mut text);
                csv.write_all(text.as_bytes())
                    .map_err(|e| format!("packets.csv: {e}"))?;
                packets.extend(recs);
            }
        }
    }
    for (i, (file, _, _)) in traces.iter_mut().enumerate() {
        file.flush()
            .map_err(|e| format!("{}: {e}", crate::fleet::trace_file(&names[i])))?;
    }
    csv.flush().map_err(|e| format!("packets.csv: {e}"))?;
    Ok(packets)
}

/// The channel's per-link part (`parts/links.csv`), as the emulator process writes it.
fn write_link_part(
    out: &std::path::Path,
    core: &shoal_runtime::emulator::EmulatorCore,
) -> Result<(), String> {
    let path = out
        .join("parts")
        .join(shoal_runtime::records::LINKS_PART_FILE);
    let err = |e: std::io::Error| format!("{}: {e}", path.display());
    let mut file = std::io::BufWriter::new(std::fs::File::create(&path).map_err(err)?);
    core.write_link_rows(&mut file)
        .and_then(|()| file.flush())
        .map_err(err)
}

pub fn run(loaded: &Loaded, opts: &RunOptions) -> Result<i32, String> {
    let s = &loaded.scenario;
    let out = &opts.out;
    let wall0 = Instant::now();
    let mut pacer = shoal_runtime::pacing::Pacer::new(opts.realtime);
    let io = |what: &str| {
        let what = what.to_string();
        move |e: std::io::Error| format!("{what}: {e}")
    };
    let mut core = fleet::emulator_core(s);
    core.keep_records_only();
    let names = s.node_names();
    // The series stay in memory, bounded (`TraceHolder`): summary, figures and replay read
    // them from there.
    let mut runners: Vec<_> = (0..names.len()).map(|i| fleet::node_runner(s, i)).collect();
    let mut held: Vec<TraceHolder> = (runners.iter().enumerate())
        .map(|(i, r)| TraceHolder::new(s, i, r.trace().columns()))
        .collect();
    let traces = names
        .iter()
        .zip(&runners)
        .map(|(n, r)| {
            std::fs::File::create(node_paths(out, n).0).map(|f| {
                let t = r.trace();
                (
                    std::io::BufWriter::new(f),
                    Some(t.csv_header()),
                    t.columns().len(),
                )
            })
        })
        .collect::<Result<Vec<_>, _>>()
        .map_err(io("trace"))?;
    let mut csv = std::io::BufWriter::new(
        std::fs::File::create(out.join("packets.csv")).map_err(io("packets.csv"))?,
    );
    csv.write_all(shoal_runtime::records::PACKETS_CSV_HEADER.as_bytes())
        .map_err(io("packets.csv"))?;
    // SIGINT, SIGTERM and SIGHUP end the run at the next window, with its outputs so far (as
    // the multi-process launcher does).
    let signals = crate::signals::Signals::register()?;
    let mut progress =
        crate::launcher::ProgressLine::for_run(s, opts.quiet, opts.realtime.is_some());
    let (tx, chunks) = std::sync::mpsc::channel();
    let writer = {
        let names = names.clone();
        std::thread::spawn(move || write_chunks(chunks, traces, csv, names))
    };
    // The tick of the last chunk.
    let mut chunk_tick = 0u64;
    let mut windows = 0u64;
    let send_rows = |runners: &mut [shoal_runtime::NodeRunner], held: &mut [TraceHolder]| {
        for (i, r) in runners.iter_mut().enumerate() {
            let rows = r.take_rows();
            held[i].push_rows(&rows);
            // A send fails only if the writer has stopped on an error, which its join reports.
            let _ = tx.send(Chunk::Rows(i, rows));
        }
    };
    let driven = drive(&mut core, &mut runners, |core, runners, window_start| {
        if let Some(line) = &mut progress {
            line.show(window_start);
        }
        windows += 1;
        let next = core.next_tick();
        if windows == 1 || next - chunk_tick >= CHUNK_TICKS {
            chunk_tick = next;
            send_rows(runners, &mut held);
            let _ = tx.send(Chunk::Packets(core.take_records()));
        }
        // In slices: a slow pace still hears a signal at once.
        let t = shoal_base::tick_time_s(window_start, s.sim.tick_s);
        let paced = pacer.wait_until_or(t, |_| signals.received().is_none());
        Ok(paced && signals.received().is_none())
    });
    if let Some(line) = &mut progress {
        line.clear();
    }
    let code = signals.received().unwrap_or(shoal_runtime::exit::OK);
    let part = driven.map(|()| core.finish(code == shoal_runtime::exit::OK));
    if windows > 0 {
        send_rows(&mut runners, &mut held);
    }
    let _ = tx.send(Chunk::Packets(core.take_records()));
    drop(tx);
    let packets = writer.join().expect("the writer thread does not panic")?;
    let part = part?;
    let nodes = runners.iter().map(|r| r.summary()).collect::<Vec<_>>();
    write_link_part(out, &core)?;
    let parts = Parts::new(
        Some(part),
        nodes
            .iter()
            .map(|n| Some(serde_json::to_value(n).expect("a summary is JSON")))
            .collect(),
    );
    let data = RunData {
        broadcast_times_s: nodes.into_iter().map(|n| n.broadcast_times_s).collect(),
        packets,
        ..RunData::default()
    }
    .with_held(held);
    let summary = crate::run::write_outputs(out, s, &[], &parts, &data, opts)?;
    write_processes_json(opts, wall0)?;
    if !opts.quiet {
        print!("{}", report::table(&summary));
        println!("outputs in {}", out.display());
    }
    Ok(code)
}
