//! The channel emulator's core: [`EmulatorCore`] owns simulated time and the [`LinkModel`]
//! (no IPC, used by both execution modes); `crate::emulator_process` is its iceoryx2 shell.
//!
//! One window of the lockstep clock: the core finalises what is due in the window and hands
//! each live node a grant with its deliveries; each node runs the window's ticks and answers
//! with its report (packets handed at each tick, true positions), which is also its
//! end-of-window marker; the core waits for every live node's marker, then ingests them all in
//! node order.

use crate::frames::{Downlink, OracleState, Uplink};
use crate::records::{packet_rows, stats_json, PACKETS_CSV_HEADER};
use serde_json::{json, Value};
use shoal_agents::NodeLogic;
use shoal_channel::config::ChannelConfig;
use shoal_channel::model::{
    latency_ticks, safe_window_ticks, DropCounts, DropReason, LinkModel, NodeSpec,
};

/// A window granted to the nodes.
pub struct Grant {
    pub window_start: u64,
    pub window_len: u32,
    /// One per node (empty for dead nodes).
    pub downlinks: Vec<Downlink>,
}

pub struct EmulatorCore {
    model: LinkModel,
    pub(crate) names: Vec<String>,
    pub(crate) tick_s: f64,
    pub(crate) total_ticks: u64,
    /// A packet handed at tick j is never due before j + latency_ticks.
    latency_ticks: u64,
    max_window: u64,
    /// Per node: the tick before which it promised not to send (0 = no promise yet).
    quiet_until: Vec<u64>,
    /// Per node: its promise holds even if it receives packets first.
    quiet_despite_receptions: Vec<bool>,
    /// Per node: latency bound of its shortest possible packet, ticks.
    node_latency_ticks: Vec<u64>,
    cfg: ChannelConfig,
    windows: u64,
    pub(crate) next_tick: u64,
    current: Option<(u64, u32)>,
    alive: Vec<bool>,
    /// Nodes found dead: name, simulated time, and "stalled" for a node killed as stalled.
    deaths: Vec<(String, f64, Option<&'static str>)>,
    csv: String,
    /// Packet rows recorded and not yet formatted into `csv` (formatting waits for
    /// [`EmulatorCore::write_rows`], which the emulator process calls while the nodes step).
    unformatted: Vec<shoal_channel::model::PacketRecord>,
    /// With [`EmulatorCore::keep_records`]: every packet row, for an in-process run's summary
    /// and figures.
    kept_records: Option<Vec<shoal_channel::model::PacketRecord>>,
    /// False after [`EmulatorCore::keep_records_only`]: packet rows are kept, not formatted.
    format_rows: bool,
    /// The `ideal` option: nodes whose true state every grant carries, and the newest truths.
    oracle_sources: Vec<u32>,
    truths: Vec<OracleState>,
    /// Per oracle source, its own pure model when its motion depends on nothing it may
    /// receive (a Shoal target without Algorithm 1): the core steps it through each window
    /// to hand over the truth at every tick, so windows need not be one tick. None: the
    /// scenario keeps one-tick windows and the truths come from the reports.
    oracle_models: Vec<Option<Box<dyn NodeLogic>>>,
    /// The truths the models gave in the window running, tick-major, and the sources' truths
    /// at its start (checked against, and in case of a death restored from, the reports).
    oracle_predicted: Vec<OracleState>,
    oracle_at_start: Vec<OracleState>,
    /// Ticks at which a source's report differed from its model (a bug if ever non-zero).
    oracle_mismatches: u64,
}

impl EmulatorCore {
    /// `window_cap` bounds the synchronisation window, ticks (1 = synchronise every tick).
    ///
    /// Window rule (conservative lookahead, exact): node i cannot hand a packet before
    /// s_i = min(its promise, its first pending delivery), and a packet it hands at j is not due
    /// before j + L_i (the latency of its shortest possible packet); so the window may run to
    /// min_i(s_i + L_i) without anything sent in it being due in it. And it ends at or before
    /// the delivery tick of the earliest pending reception that cannot be judged yet
    /// ([`LinkModel::first_blocked_delivery`] with S = min_i s_i): a transmission not yet
    /// known starts no sooner than S·dt, so a reception whose sound ends by then is exact now.
    /// Outcomes are thereby the same for any window cap.
    pub fn new(
        cfg: &ChannelConfig,
        nodes: &[NodeSpec],
        tick_s: f64,
        total_ticks: u64,
        window_cap: u32,
        seed: u64,
    ) -> Self {
        Self {
            model: {
                let mut m = LinkModel::new(cfg, nodes, tick_s, seed);
                m.set_end_tick(total_ticks);
                m
            },
            names: nodes.iter().map(|n| n.name.clone()).collect(),
            tick_s,
            total_ticks,
            latency_ticks: safe_window_ticks(cfg, tick_s, u32::MAX) as u64,
            max_window: window_cap.max(1) as u64,
            quiet_until: vec![0; nodes.len()],
            quiet_despite_receptions: vec![false; nodes.len()],
            node_latency_ticks: vec![safe_window_ticks(cfg, tick_s, u32::MAX) as u64; nodes.len()],
            cfg: cfg.clone(),
            windows: 0,
            next_tick: 0,
            current: None,
            alive: vec![true; nodes.len()],
            deaths: Vec::new(),
            csv: PACKETS_CSV_HEADER.to_string(),
            unformatted: Vec::new(),
            kept_records: None,
            format_rows: true,
            oracle_sources: Vec::new(),
            oracle_models: Vec::new(),
            oracle_predicted: Vec::new(),
            oracle_at_start: Vec::new(),
            oracle_mismatches: 0,
            truths: nodes
                .iter()
                .enumerate()
                .map(|(i, n)| OracleState {
                    node: i as u32,
                    position_m: n.initial_position_m,
                    velocity_mps: [0.0; 2],
                })
                .collect(),
        }
    }

    /// The `ideal` option, with each source's own model where its motion is known in
    /// advance (see `oracle_models`): a model must be built exactly as the source's node is
    /// (same configuration, seed and index), so that stepping it alone gives the true state
    /// the node will report, tick by tick. Any window length is then exact.
    pub fn set_oracle(&mut self, sources: Vec<(u32, Option<Box<dyn NodeLogic>>)>) {
        let (sources, models) = sources.into_iter().unzip();
        self.oracle_sources = sources;
        self.oracle_models = models;
    }

    /// The oracle of the window `start..start + len`: per tick, the sources' truths at its
    /// start (the state after the previous tick, as that tick's report gives it; the initial
    /// position at rest before the first). Sources with a model are stepped through the
    /// window as their node will step (no inbox: nothing it receives changes its motion).
    fn oracle_window(&mut self, start: u64, len: u32) -> Vec<OracleState> {
        if self.oracle_sources.is_empty() {
            return Vec::new();
        }
        self.oracle_at_start = self
            .oracle_sources
            .iter()
            .map(|&j| self.truths[j as usize])
            .collect();
        let mut states = Vec::with_capacity(len as usize * self.oracle_sources.len());
        let mut outbox = Vec::new();
        self.oracle_predicted.clear();
        for k in 0..len as u64 {
            let tick = start + k;
            for (&j, model) in self.oracle_sources.iter().zip(&mut self.oracle_models) {
                let truth = &mut self.truths[j as usize];
                states.push(*truth);
                if let Some(m) = model {
                    outbox.clear();
                    m.step(
                        tick,
                        shoal_base::tick_time_s(tick, self.tick_s),
                        &[],
                        &mut outbox,
                    );
                    let t = m.truth();
                    truth.position_m = t.position_m;
                    truth.velocity_mps = t.velocity_mps;
                    self.oracle_predicted.push(*truth);
                }
            }
        }
        states
    }

    /// Check the modelled sources' truths against their reports of the window; a source
    /// that did not report (dead) keeps its truth at the window's start from now on, as a
    /// source without a model does.
    fn oracle_check(&mut self, uplinks: &[Option<Uplink>]) {
        let modelled: Vec<(usize, u32)> = self
            .oracle_sources
            .iter()
            .enumerate()
            .filter(|(s, _)| self.oracle_models[*s].is_some())
            .map(|(s, &j)| (s, j))
            .collect();
        let n = modelled.len();
        for (m, &(s, j)) in modelled.iter().enumerate() {
            match &uplinks[j as usize] {
                Some(u) => {
                    for (k, r) in u.ticks.iter().enumerate() {
                        let p = self.oracle_predicted[k * n + m];
                        if p.position_m != r.position_m || p.velocity_mps != r.velocity_mps {
                            if self.oracle_mismatches == 0 {
                                eprintln!(
                                    "shoal: the ideal oracle's model of {} differs from its report at tick {} (a bug)",
                                    self.names[j as usize],
                                    u.window_start + k as u64
                                );
                            }
                            self.oracle_mismatches += 1;
                        }
                    }
                }
                None => {
                    self.truths[j as usize] = self.oracle_at_start[s];
                    self.oracle_models[s] = None;
                }
            }
        }
    }

    pub fn names(&self) -> &[String] {
        &self.names
    }
    pub fn is_alive(&self, i: usize) -> bool {
        self.alive[i]
    }
    pub fn next_tick(&self) -> u64 {
        self.next_tick
    }

    /// The next window and its deliveries, or None when the mission is over.
    pub fn next_grant(&mut self) -> Option<Grant> {
        assert!(
            self.current.is_none(),
            "complete() the granted window first"
        );
        if self.next_tick >= self.total_ticks {
            return None;
        }
        let start = self.next_tick;
        let end = self.window_end(start);
        let len = (end - start) as u32;
        self.windows += 1;
        let due = self.model.finalise_until(start + len as u64);
        debug_assert!(
            due.iter().flatten().all(|d| d.tick >= start),
            "a delivery fell before its window: the lookahead promise was broken"
        );
        let oracle = self.oracle_window(start, len);
        let downlinks = due
            .into_iter()
            .map(|deliveries| Downlink {
                window_start: start,
                window_len: len,
                deliveries,
                oracle: oracle.clone(),
            })
            .collect();
        self.current = Some((start, len));
        Some(Grant {
            window_start: start,
            window_len: len,
            downlinks,
        })
    }

    /// Where the window starting at `start` must end (see [`EmulatorCore::new`]).
    fn window_end(&self, start: u64) -> u64 {
        let first_rx = self.model.earliest_pending_delivery();
        // s_i: the first tick at which node i may hand a packet (never, for a dead node).
        let send: Vec<u64> = (0..self.names.len())
            .map(|i| {
                if !self.alive[i] {
                    return u64::MAX;
                }
                let promise = self.quiet_until[i].max(start);
                if self.quiet_despite_receptions[i] {
                    promise
                } else {
                    promise.min(first_rx[i].unwrap_or(u64::MAX))
                }
            })
            .collect();
        let earliest_due = send
            .iter()
            .zip(&self.node_latency_ticks)
            .map(|(&s, &l)| s.saturating_add(l))
            .min()
            .unwrap_or(u64::MAX);
        let blocked = self.model.first_blocked_delivery(&send).unwrap_or(u64::MAX);
        debug_assert!(blocked > start, "a reception due now cannot be judged");
        earliest_due
            .min(blocked)
            .min(start + self.max_window)
            .min(self.total_ticks)
    }

    /// Node `i` died while the current window was running (or before it).
    pub fn node_died(&mut self, i: usize) {
        self.record_death(i, None);
    }

    /// Node `i` made no progress for the stall timeout and was killed (issue 12): dead, and
    /// `dead_nodes` says how.
    pub fn node_stalled(&mut self, i: usize) {
        self.record_death(i, Some("stalled"));
    }

    /// Node `i`'s hello was refused (it named another node, or a pid that is not a process of
    /// the run): dead from the start, how = "refused".
    pub fn node_refused(&mut self, i: usize) {
        self.record_death(i, Some("refused"));
    }

    fn record_death(&mut self, i: usize, how: Option<&'static str>) {
        if self.alive[i] {
            self.alive[i] = false;
            self.model.mark_dead(i);
            self.deaths
                .push((self.names[i].clone(), self.current_time_s(), how));
        }
    }

    /// Simulated time of the window running (or the next one), s.
    pub fn current_time_s(&self) -> f64 {
        shoal_base::tick_time_s(self.current.map_or(self.next_tick, |c| c.0), self.tick_s)
    }

    /// Every live node has reported the granted window (`None` for dead nodes).
    pub fn complete(&mut self, uplinks: &[Option<Uplink>]) {
        let (start, len) = self.current.take().expect("a window was granted");
        let reports: Vec<Option<&[crate::frames::TickReport]>> = uplinks
            .iter()
            .map(|u| u.as_ref().map(|u| u.ticks.as_slice()))
            .collect();
        self.model.ingest_window(start, len, &reports);
        self.oracle_check(uplinks);
        for (i, u) in uplinks.iter().enumerate() {
            // A node that did not report (dead) sends nothing more.
            self.quiet_until[i] = u.as_ref().map_or(u64::MAX, |u| u.quiet_until);
            self.quiet_despite_receptions[i] =
                u.as_ref().is_some_and(|u| u.quiet_despite_receptions);
            if let Some(u) = u {
                if let Some(last) = u.ticks.last().filter(|_| self.oracle_reported(i)) {
                    self.truths[i].position_m = last.position_m;
                    self.truths[i].velocity_mps = last.velocity_mps;
                }
                self.node_latency_ticks[i] =
                    latency_ticks(&self.cfg, self.tick_s, u.min_packet_bytes as usize);
            }
        }
        self.next_tick = start + len as u64;
        self.record_rows();
    }

    /// Whether node `i`'s truths come from its reports (every node's, unless the oracle
    /// models it).
    fn oracle_reported(&self, i: usize) -> bool {
        !self.oracle_sources.is_empty()
            && !self
                .oracle_sources
                .iter()
                .zip(&self.oracle_models)
                .any(|(&j, m)| j as usize == i && m.is_some())
    }

    /// Ticks at which an oracle model and its source's report differed (0 unless a bug).
    pub fn oracle_mismatches(&self) -> u64 {
        self.oracle_mismatches
    }

    fn record_rows(&mut self) {
        let from = self.unformatted.len();
        self.model.drain_records_into(&mut self.unformatted);
        if let Some(kept) = &mut self.kept_records {
            if self.format_rows {
                kept.extend_from_slice(&self.unformatted[from..]);
            } else {
                kept.extend(self.unformatted.drain(from..));
            }
        } else if !self.format_rows {
            self.unformatted.truncate(from);
        }
    }

    /// Format the rows recorded since the last call into `csv`.
    fn format_recorded_rows(&mut self) {
        packet_rows(&self.unformatted, &self.names, &mut self.csv);
        self.unformatted.clear();
    }

    /// Keep every packet row as a record and format none: [`EmulatorCore::take_csv`] stays
    /// empty, and the caller writes `packets.csv` from the records (an in-process run formats
    /// them on another thread while the fleet runs).
    pub fn keep_records_only(&mut self) {
        self.keep_records();
        self.format_rows = false;
        self.csv.clear();
    }

    /// Keep every packet row in memory as well (see [`EmulatorCore::take_records`]).
    pub fn keep_records(&mut self) {
        self.kept_records = Some(Vec::new());
    }

    /// Every packet row kept so far.
    pub fn take_records(&mut self) -> Vec<shoal_channel::model::PacketRecord> {
        self.kept_records
            .as_mut()
            .map(std::mem::take)
            .unwrap_or_default()
    }

    /// Deliveries and drops so far (drops in the order of `DropReason::ALL`), for the viewer.
    pub fn counters(&self) -> (u64, [u64; DropReason::COUNT]) {
        let st = self.model.stats();
        let mut drops = DropCounts::default();
        for c in st.as_receiver.iter().chain(&st.as_sender) {
            drops += &c.drops;
            drops += &c.sender_drops;
        }
        (
            st.as_receiver.iter().map(|c| c.delivered).sum(),
            *drops.as_array(),
        )
    }
    pub fn tick_s(&self) -> f64 {
        self.tick_s
    }
    /// Ticks of the whole mission.
    pub fn total_ticks(&self) -> u64 {
        self.total_ticks
    }

    /// CSV rows recorded since the last call.
    pub fn take_csv(&mut self) -> String {
        self.format_recorded_rows();
        std::mem::take(&mut self.csv)
    }

    /// Write the packet rows recorded since the last call: as CSV to `csv`, and in binary form
    /// to `binary`; the buffers keep their capacity (no allocation per window once grown).
    pub fn write_rows(
        &mut self,
        csv: &mut impl std::io::Write,
        binary: &mut crate::records::BinaryPacketWriter<impl std::io::Write>,
    ) -> std::io::Result<()> {
        binary.write(&self.unformatted)?;
        self.format_recorded_rows();
        csv.write_all(self.csv.as_bytes())?;
        self.csv.clear();
        Ok(())
    }

    /// End the run; everything still in the water is counted `in_flight`. Returns the
    /// channel's part of `summary.json`.
    pub fn finish(&mut self, completed: bool) -> Value {
        self.model.finish(self.next_tick);
        self.record_rows();
        let mut part = json!({
            "completed": completed,
            "ticks_run": self.next_tick,
            "latency_bound_ticks": self.latency_ticks,
            "sync_windows": self.windows,
            "dead_nodes": self.deaths.iter().map(|(n, t, how)| {
                let mut d = json!({"name": n, "detected_at_s": t});
                if let Some(how) = how {
                    d["how"] = json!(how);
                }
                d
            }).collect::<Vec<_>>(),
            "channel": stats_json(self.model.stats(), &self.names),
        });
        // Never expected (the model is the target's own code, stepped alike): if it happens,
        // the trackers saw the model's truth, and the summary must say so, not only stderr.
        if self.oracle_mismatches > 0 {
            part["oracle_mismatched_ticks"] = json!(self.oracle_mismatches);
        }
        part
    }

    /// The channel's per-link table (`parts/links.csv`, [`crate::records::write_link_rows`]),
    /// once the run is [`EmulatorCore::finish`]ed.
    pub fn write_link_rows(&self, out: &mut impl std::io::Write) -> std::io::Result<()> {
        crate::records::write_link_rows(self.model.stats(), &self.names, out)
    }
}
