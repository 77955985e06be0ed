//! The node runner: drives one [`NodeLogic`] through synchronisation windows, turning a
//! [`Downlink`] into an [`Uplink`]. Shared by both execution modes (the iceoryx2 shell and the
//! in-process driver only move the frames). It decodes what arrives (bytes that do not decode
//! are the node's `decode_errors`), encodes what the node says, injects the stack faults of
//! the scenario, keeps the age of information, and records the node's trace once.

use crate::frames::{Delivery, Downlink, Odometry, TickReport, Uplink};
use crate::trace::Trace;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use shoal_agents::config::{FaultConfig, FaultKind};
use shoal_agents::message::{self, Message};
use shoal_agents::node::{NodeLogic, Periodic, Received};
use shoal_agents::Mission;
use std::collections::BTreeMap;

/// Age of information of one neighbour: how old the newest news from it is, sampled per tick.
#[derive(Debug, Clone, Default)]
struct NewsAge {
    newest_t_tx: Option<f64>,
    sum_s: f64,
    max_s: f64,
    samples: u64,
    received: u64,
}

/// What `summary.json` says of one node.
#[derive(Debug, Clone, Serialize)]
pub struct NodeSummary {
    pub name: String,
    pub kind: &'static str,
    /// Packets the node handed its modem (including faulty ones).
    pub broadcasts: u64,
    /// The same by what they carry: `state`, `coordination` (the count threshold tuning
    /// uses), `exosystem`, `tracking`, and `fault` (the random bytes of `garbage_packets`);
    /// kinds the node never sent are left out.
    pub broadcasts_by_kind: BTreeMap<&'static str, u64>,
    /// Times of the broadcasts, s.
    pub broadcast_times_s: Vec<f64>,
    /// What each packet it handed its modem carried, in sequence-number order: one
    /// [`kind_letter`] per packet (the report's delivery by kind joins it to `packets.csv`).
    pub kinds_handed: String,
    /// Packets delivered to the node that decoded.
    pub received: u64,
    /// Packets delivered to the node that did not decode (should be 0: the channel drops them).
    pub decode_errors: u64,
    /// Per sender it heard (by index, in index order): packets received and age of
    /// information, s. Only the senders heard: a row per node of the fleet made every node's
    /// part, and the summary, grow with the square of the fleet (`links.csv` carries them).
    pub news: Vec<NewsSummary>,
    pub mission: Mission,
    /// Ticks the node ran.
    pub ticks: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct NewsSummary {
    /// The sender's node index.
    pub src: u32,
    pub received: u64,
    /// Mean and max over the ticks after the first reception of how old the newest news was.
    pub age_mean_s: Option<f64>,
    pub age_max_s: Option<f64>,
}

/// The kinds a packet can carry, each with its letter in [`NodeSummary::kinds_handed`]:
/// [`shoal_agents::Message::kind`]'s names, and `fault` for the random bytes of
/// `garbage_packets`.
pub const PACKET_KINDS: [(&str, char); 5] = [
    ("coordination", 'c'),
    ("exosystem", 'e'),
    ("fault", 'f'),
    ("state", 's'),
    ("tracking", 't'),
];

/// The letter of a packet kind (`?` for a kind not in [`PACKET_KINDS`]).
pub fn kind_letter(kind: &str) -> char {
    PACKET_KINDS
        .iter()
        .find(|(k, _)| *k == kind)
        .map_or('?', |(_, c)| *c)
}

/// The kind of a letter of [`NodeSummary::kinds_handed`].
pub fn kind_of_letter(letter: char) -> Option<&'static str> {
    PACKET_KINDS
        .iter()
        .find(|(_, c)| *c == letter)
        .map(|(k, _)| *k)
}

/// Seed stream of node i's generator: 100 + i (the channel uses stream 1).
pub fn node_rng_stream(index: usize) -> u64 {
    100 + index as u64
}

/// Drives one node through synchronisation windows.
pub struct NodeRunner {
    pub index: usize,
    /// Its own name (not every node's: N runners of a run in one process held N² names).
    name: String,
    kind: &'static str,
    logic: Box<dyn NodeLogic>,
    tick_s: f64,
    faults: Vec<(FaultConfig, Periodic)>,
    rng: ChaCha8Rng,
    /// Per sender heard, by index, sorted (sparse: see [`NodeSummary::news`]).
    news: Vec<(u32, NewsAge)>,
    broadcast_times: Vec<f64>,
    broadcasts_by_kind: BTreeMap<&'static str, u64>,
    kinds_handed: String,
    received: u64,
    decode_errors: u64,
    ticks_run: u64,
    trace: Trace,
    /// Rows of `trace` already handed out by [`NodeRunner::take_trace`] (with `keep_trace`).
    trace_taken: usize,
    header_taken: bool,
    /// Keep every row in memory (in-process runs read them for the summary and figures);
    /// otherwise rows are forgotten once taken.
    keep_trace: bool,
    inbox: Vec<Received>,
    outbox: Vec<Message>,
    /// The trace's `gamma` column and its latest value (NaN: none), for the odometry.
    gamma_column: Option<usize>,
    last_gamma: f64,
    /// Messages are padded with zeros to at least this size, bytes (`min_payload_bytes`).
    min_payload_bytes: usize,
}

impl NodeRunner {
    /// `names` are all nodes' names in index order; `faults` are this node's.
    pub fn new(
        index: usize,
        names: Vec<String>,
        kind: &'static str,
        logic: Box<dyn NodeLogic>,
        tick_s: f64,
        seed: u64,
        faults: Vec<FaultConfig>,
    ) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(node_rng_stream(index));
        let trace = Trace::new(logic.trace_columns());
        let gamma_column = trace.column_index("gamma");
        let faults = faults
            .into_iter()
            .map(|f| {
                let p = Periodic::from_seconds(f.period_s, f.from_s, tick_s);
                (f, p)
            })
            .collect();
        Self {
            index,
            news: Vec::new(),
            name: names.into_iter().nth(index).unwrap_or_default(),
            kind,
            logic,
            tick_s,
            faults,
            rng,
            broadcast_times: Vec::new(),
            broadcasts_by_kind: BTreeMap::new(),
            kinds_handed: String::new(),
            received: 0,
            decode_errors: 0,
            ticks_run: 0,
            trace,
            trace_taken: 0,
            header_taken: false,
            keep_trace: false,
            inbox: Vec::new(),
            outbox: Vec::new(),
            gamma_column,
            last_gamma: f64::NAN,
            min_payload_bytes: 0,
        }
    }

    /// The node's name (messages name nodes by name, not index).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Pad every message the node says to at least `bytes` (the node's `min_payload_bytes`).
    pub fn with_min_payload_bytes(mut self, bytes: usize) -> Self {
        self.min_payload_bytes = bytes;
        self
    }

    /// Run the window the downlink grants and report it.
    pub fn run_window(&mut self, down: &Downlink) -> Uplink {
        let mut up = Uplink::default();
        self.run_window_into(down, &mut up);
        up
    }

    /// [`NodeRunner::run_window`] into a report the caller keeps from window to window: its
    /// `ticks` keep their capacity, so a steady run allocates no report.
    pub fn run_window_into(&mut self, down: &Downlink, up: &mut Uplink) {
        up.ticks.clear();
        up.ticks.reserve(down.window_len as usize);
        let mut next = 0;
        // The `ideal` oracle: each tick's true states (tick-major, see `Downlink::oracle`).
        let per_tick = down.oracle.len() / (down.window_len as usize).max(1);
        debug_assert_eq!(down.oracle.len() % (down.window_len as usize).max(1), 0);
        for k in 0..down.window_len as u64 {
            let tick = down.window_start + k;
            let t = shoal_base::tick_time_s(tick, self.tick_s);
            if per_tick > 0 {
                let k = k as usize;
                self.logic
                    .oracle(&down.oracle[k * per_tick..(k + 1) * per_tick]);
            }
            next = self.receive(&down.deliveries, next, tick);
            self.age_news(t);
            let report = self.step(tick, t);
            up.ticks.push(report);
        }
        let (quiet_until, min_packet_bytes) =
            self.promises(down.window_start + down.window_len as u64);
        up.window_start = down.window_start;
        up.quiet_until = quiet_until;
        up.quiet_despite_receptions = self.logic.quiet_despite_receptions();
        up.min_packet_bytes = min_packet_bytes;
    }

    /// Decode the deliveries due by `tick` (from index `next` on) into the inbox; returns the
    /// index of the first one left for later.
    fn receive(&mut self, deliveries: &[Delivery], mut next: usize, tick: u64) -> usize {
        self.inbox.clear();
        while next < deliveries.len() && deliveries[next].tick <= tick {
            let d = &deliveries[next];
            next += 1;
            match message::decode_packet(&d.bytes) {
                Ok(message) => {
                    self.received += 1;
                    let k = match self.news.binary_search_by_key(&d.src, |(j, _)| *j) {
                        Ok(k) => k,
                        Err(k) => {
                            self.news.insert(k, (d.src, NewsAge::default()));
                            k
                        }
                    };
                    let n = &mut self.news[k].1;
                    n.received += 1;
                    n.newest_t_tx = Some(n.newest_t_tx.map_or(d.t_tx, |x: f64| x.max(d.t_tx)));
                    self.inbox.push(Received {
                        src: d.src,
                        seq: d.seq,
                        t_tx: d.t_tx,
                        t_rx: d.t_rx,
                        message,
                    });
                }
                Err(_) => self.decode_errors += 1,
            }
        }
        next
    }

    /// Sample the age of the newest news from every neighbour heard so far.
    fn age_news(&mut self, t: f64) {
        for (_, n) in &mut self.news {
            if let Some(tx) = n.newest_t_tx {
                let age = t - tx;
                n.sum_s += age;
                n.max_s = n.max_s.max(age);
                n.samples += 1;
            }
        }
    }

    /// One tick of the node: its step, its record, its packets (encoded, with the stack's
    /// faults), and its ground truth.
    fn step(&mut self, tick: u64, t: f64) -> TickReport {
        self.outbox.clear();
        let record = self.logic.step(tick, t, &self.inbox, &mut self.outbox);
        record.push_values(self.trace.values_mut());
        if let Some(g) = self.gamma_column {
            self.last_gamma = self.trace.row(self.trace.len() - 1)[g];
        }
        for m in &self.outbox {
            *self.broadcasts_by_kind.entry(m.kind()).or_default() += 1;
            self.kinds_handed.push(kind_letter(m.kind()));
        }
        let pad = self.min_payload_bytes;
        let mut packets: Vec<Vec<u8>> = (self.outbox.iter())
            .map(|m| message::encode_padded(m, pad))
            .collect();
        for (f, p) in &self.faults {
            if f.kind == FaultKind::GarbagePackets && t >= f.from_s && t < f.to_s && p.fires(tick) {
                let len = self.rng.random_range(1..=40);
                let mut bytes: Vec<u8> = (0..len).map(|_| self.rng.random::<u8>()).collect();
                // A corrupted stack: never a message. 0xFF opens a 16-byte variant index in
                // bincode's varint encoding, so no Message tag can follow.
                bytes[0] = 0xFF;
                packets.push(bytes);
                *self.broadcasts_by_kind.entry("fault").or_default() += 1;
                self.kinds_handed.push(kind_letter("fault"));
            }
        }
        self.broadcast_times
            .extend(std::iter::repeat_n(t, packets.len()));
        self.ticks_run += 1;
        let truth = self.logic.truth();
        TickReport {
            packets,
            position_m: truth.position_m,
            velocity_mps: truth.velocity_mps,
        }
    }

    /// The node's promises from tick `next` on (see [`Uplink`]): no packet before this tick
    /// unless it hears one first, and none shorter than this many bytes.
    fn promises(&self, next: u64) -> (u64, u32) {
        let mut quiet_until = self.logic.quiet_until(next);
        let mut min_packet_bytes = self.logic.min_packet_bytes().max(self.min_payload_bytes);
        for (f, p) in &self.faults {
            let fire = p.next_fire(next);
            if fire != u64::MAX && shoal_base::tick_time_s(fire, self.tick_s) < f.to_s {
                quiet_until = quiet_until.min(fire);
                min_packet_bytes = 1;
            }
        }
        (quiet_until, min_packet_bytes as u32)
    }

    /// What the viewer shows of this node now: its odometry.
    pub fn odometry(&self, t_s: f64) -> Odometry {
        let tr = self.logic.truth();
        let news_age_s = self
            .news
            .iter()
            .filter(|(j, _)| *j as usize != self.index)
            .filter_map(|(_, n)| n.newest_t_tx.map(|tx| t_s - tx))
            .fold(f64::INFINITY, f64::min);
        let mut link_news_age_s = [-1.0; crate::frames::ODOMETRY_LINKS];
        for &(j, ref n) in &self.news {
            if let (Some(a), Some(tx)) = (link_news_age_s.get_mut(j as usize), n.newest_t_tx) {
                *a = t_s - tx;
            }
        }
        if let Some(a) = link_news_age_s.get_mut(self.index) {
            *a = f64::NAN;
        }
        Odometry {
            t_s,
            x_m: tr.position_m[0],
            y_m: tr.position_m[1],
            heading_rad: tr.velocity_mps[1].atan2(tr.velocity_mps[0]),
            speed_mps: tr.velocity_mps[0].hypot(tr.velocity_mps[1]),
            broadcasts: self.broadcast_times.len() as u64,
            news_age_s: if news_age_s.is_finite() {
                news_age_s
            } else {
                -1.0
            },
            link_news_age_s,
            gamma: self.last_gamma,
        }
    }

    /// Keep every trace row in memory (see [`NodeRunner::trace`]).
    pub fn keep_trace(mut self) -> Self {
        self.keep_trace = true;
        self
    }

    /// CSV text of the trace rows recorded since the last call (the header first), for the
    /// shell to write out.
    pub fn take_trace(&mut self) -> String {
        let mut out = String::new();
        self.append_trace(&mut out);
        out
    }

    /// [`NodeRunner::take_trace`], appended to `out` (a buffer the caller reuses).
    pub fn append_trace(&mut self, out: &mut String) {
        if !self.header_taken {
            out.push_str(&self.trace.csv_header());
        }
        self.header_taken = true;
        self.trace.csv_rows(self.trace_taken, out);
        if self.keep_trace {
            self.trace_taken = self.trace.len();
        } else {
            self.trace.clear_rows();
        }
    }

    /// The trace and the first of its rows that [`NodeRunner::append_trace`] has not handed
    /// out yet.
    pub fn pending_trace(&self) -> (&Trace, usize) {
        (&self.trace, self.trace_taken)
    }

    /// The trace rows recorded since the last call (row-major), which the runner then
    /// forgets: an in-process run hands them to its writer and holds them decimated.
    pub fn take_rows(&mut self) -> Vec<f64> {
        std::mem::take(self.trace.values_mut())
    }

    /// The trace recorded so far (every row with [`NodeRunner::keep_trace`]).
    pub fn trace(&self) -> &Trace {
        &self.trace
    }

    /// The trace, for the run's summary and figures once the run is over.
    pub fn into_trace(self) -> Trace {
        self.trace
    }

    pub fn summary(&self) -> NodeSummary {
        let news = self
            .news
            .iter()
            .filter(|(j, _)| *j as usize != self.index)
            .map(|&(src, ref n)| {
                let (mean, max) = if n.samples > 0 {
                    (Some(n.sum_s / n.samples as f64), Some(n.max_s))
                } else {
                    (None, None)
                };
                NewsSummary {
                    src,
                    received: n.received,
                    age_mean_s: mean,
                    age_max_s: max,
                }
            })
            .collect();
        NodeSummary {
            name: self.name.clone(),
            kind: self.kind,
            broadcasts: self.broadcast_times.len() as u64,
            broadcast_times_s: self.broadcast_times.clone(),
            broadcasts_by_kind: self.broadcasts_by_kind.clone(),
            kinds_handed: self.kinds_handed.clone(),
            received: self.received,
            decode_errors: self.decode_errors,
            news,
            mission: self.logic.mission_summary(),
            ticks: self.ticks_run,
        }
    }
}
