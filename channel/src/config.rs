//! Scenario-facing configuration of the acoustic channel (the `[channel]` table).
//! Every field says its unit in its name or its doc.

use serde::{Deserialize, Serialize};

/// Who may decode whom. Sound ignores this graph: any transmission in range can collide.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum GraphKind {
    /// Every node hears every other node.
    #[default]
    Complete,
    /// Node i hears i-1 and i+1 (modulo N), in scenario order.
    Ring,
    /// Node i hears i-1 and i+1, without closing the ring.
    Line,
    /// Only the undirected pairs listed in `edges`.
    Edges,
}

/// Two-state Gilbert–Elliott bursty loss, per directed link, stepped once per packet on the link.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BurstConfig {
    /// Probability of going from the good to the bad state at a packet, in [0, 1].
    pub p_good_to_bad: f64,
    /// Probability of leaving the bad state at a packet, in (0, 1]; mean burst = 1/p packets.
    pub p_bad_to_good: f64,
    /// Loss probability in the good state, in [0, 1].
    #[serde(default)]
    pub loss_good: f64,
    /// Loss probability in the bad state, in [0, 1].
    #[serde(default = "one")]
    pub loss_bad: f64,
}

fn one() -> f64 {
    1.0
}

/// A scheduled outage: a whole node (deaf and mute) or one undirected link, over [from_s, to_s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutageConfig {
    /// Node name: the node's modem neither delivers nor receives.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub node: Option<String>,
    /// Pair of node names: the link between them is cut both ways.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub link: Option<[String; 2]>,
    /// Start of the outage, s of simulated time.
    pub from_s: f64,
    /// End of the outage (exclusive), s.
    pub to_s: f64,
}

/// The `[channel]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChannelConfig {
    /// Speed of sound in water, m/s (the nominal 1500; 1450–1550 in the sea).
    pub sound_speed_mps: f64,
    /// Modem bit rate, bit/s.
    pub bitrate_bps: f64,
    /// Bits every transmission carries besides the payload (preamble, addresses, CRC), bits.
    pub header_bits: u32,
    /// Independent loss probability per reception attempt, in [0, 1].
    pub loss: f64,
    /// Extra delay added to every reception (modem processing, stack), s.
    pub extra_delay_s: f64,
    /// Seeded jitter added to every reception, uniform in [0, jitter_s], s.
    pub jitter_s: f64,
    /// Farthest distance at which a transmission is heard at all, m.
    pub max_range_m: f64,
    /// Packets a modem holds while it is transmitting another, packets.
    pub queue_capacity: u32,
    /// "fifo": waiting packets go out in order; "newest": a new packet replaces the waiting
    /// ones (dropped as `superseded`): state messages where only the latest matters.
    pub queue_policy: QueuePolicy,
    /// Whether overlapping receptions at a node destroy each other.
    pub collisions: bool,
    /// Who may decode whom.
    pub graph: GraphKind,
    /// Undirected node-name pairs, used when `graph = "edges"`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub edges: Vec<[String; 2]>,
    /// Modem preset that filled in the fields the scenario does not write (see
    /// `shoal_channel::modems`): "custom" (none), "whoi_fsk", "whoi_psk", "evologics_s2c",
    /// "nanomodem".
    pub modem: String,
    /// Airtime overhead on the air before the payload (preamble, synchronisation), s.
    pub preamble_s: f64,
    /// Receiver processing time added to every delivery, s.
    pub processing_s: f64,
    /// Longest payload the modem accepts, bytes; longer packets are dropped as `too_long`.
    pub max_payload_bytes: u32,
    /// Measured airtime per payload size, [[bytes, seconds], ...] (interpolated, extrapolated
    /// from the last two points); replaces (8·bytes + header_bits)/bitrate when not empty.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub airtime_table: Vec<[f64; 2]>,
    /// Bit errors from SNR: "none" (off: only the loss knobs), "bpsk", "fsk" (non-coherent),
    /// or "table" (`per_table`). Counted as `bit_error`; interference counts as `collision`.
    pub modulation: Modulation,
    /// How far a real receiver falls short of the AWGN bound (multipath, Doppler), dB: the
    /// BER formulas see SINR minus this. Not applied to `per_table` (already measured).
    pub implementation_loss_db: f64,
    /// Measured [[SNR dB, PER], ...] for `modulation = "table"`, by increasing SNR.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub per_table: Vec<[f64; 2]>,
    /// Source level, dB re 1 µPa at 1 m.
    pub source_level_db: f64,
    /// Carrier frequency and bandwidth of the modem, kHz.
    pub carrier_khz: f64,
    pub bandwidth_khz: f64,
    /// Spreading factor k of the transmission loss: 1 cylindrical, 1.5 practical, 2 spherical.
    pub spreading_factor: f64,
    /// Absorption model: "thorp" or "francois_garrison".
    pub absorption: Absorption,
    /// Sound speed: "constant" (`sound_speed_mps`) or "mackenzie" (from T, S, D).
    pub sound_speed_model: SoundSpeedModel,
    /// Water temperature (°C), salinity (ppt), depth (m), pH: for Mackenzie and Francois–Garrison.
    pub temperature_c: f64,
    pub salinity_ppt: f64,
    pub depth_m: f64,
    pub ph: f64,
    /// Ambient noise: wind speed (m/s) and shipping activity (0 to 1).
    pub wind_mps: f64,
    pub shipping: f64,
    /// Medium access: "aloha" (transmit when the modem is free), "tdma" (own slots), "csma"
    /// (sense, back off).
    pub mac: Mac,
    /// TDMA: slot length (s), guard at the end of each slot (s), slot order (node names, each
    /// once; nodes not listed take the following slots in scenario order; a frame has one slot
    /// per node).
    pub tdma_slot_s: f64,
    pub tdma_guard_s: f64,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub tdma_order: Vec<String>,
    /// CSMA: back-offs before giving up (`backoff_exhausted`), and the longest random back-off, s.
    pub csma_max_backoffs: u32,
    pub csma_backoff_s: f64,
    /// Optional bursty loss on every link.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub burst: Option<BurstConfig>,
    /// Scheduled outages.
    #[serde(rename = "outage", skip_serializing_if = "Vec::is_empty")]
    pub outages: Vec<OutageConfig>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum QueuePolicy {
    #[default]
    Fifo,
    Newest,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Modulation {
    #[default]
    None,
    Bpsk,
    Fsk,
    Table,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Absorption {
    #[default]
    Thorp,
    FrancoisGarrison,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SoundSpeedModel {
    #[default]
    Constant,
    Mackenzie,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Mac {
    #[default]
    Aloha,
    Tdma,
    Csma,
}

/// Default bit rate: 500 bit/s, between the WHOI Micro-Modem's FSK (80 bit/s) and the
/// effective rates of the Nanomodem and UnetStack (about 440–460 bit/s) and PSK modes.
pub const DEFAULT_BITRATE_BPS: f64 = 500.0;
/// Default header: 64 bits (8 bytes: source, destination, type, length, CRC), UnetStack's figure.
pub const DEFAULT_HEADER_BITS: u32 = 64;

impl Default for ChannelConfig {
    fn default() -> Self {
        Self {
            sound_speed_mps: 1500.0,
            bitrate_bps: DEFAULT_BITRATE_BPS,
            header_bits: DEFAULT_HEADER_BITS,
            loss: 0.0,
            extra_delay_s: 0.0,
            jitter_s: 0.0,
            max_range_m: 5000.0,
            queue_capacity: 8,
            queue_policy: QueuePolicy::Fifo,
            collisions: true,
            graph: GraphKind::Complete,
            edges: Vec::new(),
            burst: None,
            outages: Vec::new(),
            modem: "custom".into(),
            preamble_s: 0.0,
            processing_s: 0.0,
            max_payload_bytes: 1024,
            airtime_table: Vec::new(),
            modulation: Modulation::None,
            per_table: Vec::new(),
            implementation_loss_db: 0.0,
            source_level_db: 180.0,
            carrier_khz: 25.0,
            bandwidth_khz: 5.0,
            spreading_factor: 1.5,
            absorption: Absorption::Thorp,
            sound_speed_model: SoundSpeedModel::Constant,
            temperature_c: 10.0,
            salinity_ppt: 35.0,
            depth_m: 10.0,
            ph: 8.0,
            wind_mps: 5.0,
            shipping: 0.5,
            mac: Mac::Aloha,
            tdma_slot_s: 5.0,
            tdma_guard_s: 0.3,
            tdma_order: Vec::new(),
            csma_max_backoffs: 4,
            csma_backoff_s: 1.0,
        }
    }
}

pub use shoal_base::{check_range, FieldError};

impl ChannelConfig {
    /// Check every value and every node name; `names` are the scenario's nodes in order.
    pub fn validate(&self, names: &[String]) -> Vec<FieldError> {
        let mut e = Vec::new();
        check_range(
            &mut e,
            "channel.sound_speed_mps",
            self.sound_speed_mps,
            1400.0,
            1600.0,
            false,
        );
        check_range(
            &mut e,
            "channel.bitrate_bps",
            self.bitrate_bps,
            1.0,
            1e6,
            false,
        );
        if self.header_bits > 100_000 {
            e.push(FieldError::new(
                "channel.header_bits",
                "allowed [0, 100000] bits",
            ));
        }
        check_range(&mut e, "channel.loss", self.loss, 0.0, 1.0, false);
        check_range(
            &mut e,
            "channel.extra_delay_s",
            self.extra_delay_s,
            0.0,
            3600.0,
            false,
        );
        check_range(
            &mut e,
            "channel.jitter_s",
            self.jitter_s,
            0.0,
            3600.0,
            false,
        );
        check_range(
            &mut e,
            "channel.max_range_m",
            self.max_range_m,
            0.0,
            f64::INFINITY,
            true,
        );
        if self.queue_capacity > 10_000 {
            e.push(FieldError::new(
                "channel.queue_capacity",
                "allowed [0, 10000] packets",
            ));
        }
        check_range(
            &mut e,
            "channel.preamble_s",
            self.preamble_s,
            0.0,
            60.0,
            false,
        );
        check_range(
            &mut e,
            "channel.processing_s",
            self.processing_s,
            0.0,
            60.0,
            false,
        );
        if !(1..=65_536).contains(&self.max_payload_bytes) {
            e.push(FieldError::new(
                "channel.max_payload_bytes",
                format!(
                    "{} is out of range: allowed [1, 65536]",
                    self.max_payload_bytes
                ),
            ));
        }
        for (k, w) in self.airtime_table.windows(2).enumerate() {
            if !(w[1][0] > w[0][0] && w[1][1] >= w[0][1]) {
                e.push(FieldError::new(
                    format!("channel.airtime_table.{}", k + 1),
                    "sizes must increase and airtimes not decrease",
                ));
            }
        }
        if self.modulation == Modulation::Table && self.per_table.is_empty() {
            e.push(FieldError::new(
                "channel.per_table",
                "modulation = \"table\" needs a per_table of [snr_db, per] points",
            ));
        }
        for (k, p) in self.per_table.iter().enumerate() {
            if !(0.0..=1.0).contains(&p[1]) || (k > 0 && p[0] <= self.per_table[k - 1][0]) {
                e.push(FieldError::new(
                    format!("channel.per_table.{k}"),
                    "points are [snr_db increasing, per in [0, 1]]",
                ));
            }
        }
        check_range(
            &mut e,
            "channel.source_level_db",
            self.source_level_db,
            100.0,
            240.0,
            false,
        );
        check_range(
            &mut e,
            "channel.implementation_loss_db",
            self.implementation_loss_db,
            0.0,
            100.0,
            false,
        );
        check_range(
            &mut e,
            "channel.carrier_khz",
            self.carrier_khz,
            0.1,
            1000.0,
            false,
        );
        check_range(
            &mut e,
            "channel.bandwidth_khz",
            self.bandwidth_khz,
            0.01,
            2.0 * self.carrier_khz.max(0.01),
            false,
        );
        check_range(
            &mut e,
            "channel.spreading_factor",
            self.spreading_factor,
            1.0,
            2.0,
            false,
        );
        check_range(
            &mut e,
            "channel.temperature_c",
            self.temperature_c,
            -2.0,
            40.0,
            false,
        );
        check_range(
            &mut e,
            "channel.salinity_ppt",
            self.salinity_ppt,
            0.0,
            45.0,
            false,
        );
        check_range(
            &mut e,
            "channel.depth_m",
            self.depth_m,
            0.0,
            11_000.0,
            false,
        );
        check_range(&mut e, "channel.ph", self.ph, 6.0, 9.5, false);
        check_range(&mut e, "channel.wind_mps", self.wind_mps, 0.0, 60.0, false);
        check_range(&mut e, "channel.shipping", self.shipping, 0.0, 1.0, false);
        check_range(
            &mut e,
            "channel.tdma_slot_s",
            self.tdma_slot_s,
            0.0,
            3600.0,
            true,
        );
        check_range(
            &mut e,
            "channel.tdma_guard_s",
            self.tdma_guard_s,
            0.0,
            self.tdma_slot_s.max(0.0),
            false,
        );
        check_range(
            &mut e,
            "channel.csma_backoff_s",
            self.csma_backoff_s,
            0.0,
            3600.0,
            false,
        );
        if self.csma_max_backoffs > 1000 {
            e.push(FieldError::new(
                "channel.csma_max_backoffs",
                "allowed [0, 1000]",
            ));
        }
        if !crate::modems::PRESETS.iter().any(|p| p.0 == self.modem) {
            let names: Vec<&str> = crate::modems::PRESETS.iter().map(|p| p.0).collect();
            e.push(FieldError::new(
                "channel.modem",
                format!("unknown modem {:?}; presets are {names:?}", self.modem),
            ));
        }
        for (k, n) in self.tdma_order.iter().enumerate() {
            if !names.contains(n) {
                e.push(FieldError::new(
                    format!("channel.tdma_order.{k}"),
                    format!("unknown node {n:?}; nodes are {names:?}"),
                ));
            } else if self.tdma_order[..k].contains(n) {
                e.push(FieldError::new(
                    format!("channel.tdma_order.{k}"),
                    format!("{n:?} is listed twice; a node has one slot"),
                ));
            }
        }
        let known = |n: &String| names.iter().any(|m| m == n);
        for (k, [a, b]) in self.edges.iter().enumerate() {
            for (w, n) in [a, b].into_iter().enumerate() {
                if !known(n) {
                    e.push(FieldError::new(
                        format!("channel.edges.{k}.{w}"),
                        format!("unknown node {n:?}; nodes are {names:?}"),
                    ));
                }
            }
            if a == b {
                e.push(FieldError::new(
                    format!("channel.edges.{k}"),
                    "an edge needs two distinct nodes",
                ));
            }
        }
        if self.graph == GraphKind::Edges && self.edges.is_empty() {
            e.push(FieldError::new(
                "channel.graph",
                "graph = \"edges\" needs a non-empty `edges` list",
            ));
        }
        if self.graph != GraphKind::Edges && !self.edges.is_empty() {
            e.push(FieldError::new(
                "channel.edges",
                "`edges` is only read when graph = \"edges\"",
            ));
        }
        if let Some(b) = &self.burst {
            check_range(
                &mut e,
                "channel.burst.p_good_to_bad",
                b.p_good_to_bad,
                0.0,
                1.0,
                false,
            );
            check_range(
                &mut e,
                "channel.burst.p_bad_to_good",
                b.p_bad_to_good,
                0.0,
                1.0,
                true,
            );
            check_range(
                &mut e,
                "channel.burst.loss_good",
                b.loss_good,
                0.0,
                1.0,
                false,
            );
            check_range(
                &mut e,
                "channel.burst.loss_bad",
                b.loss_bad,
                0.0,
                1.0,
                false,
            );
        }
        for (k, o) in self.outages.iter().enumerate() {
            let p = format!("channel.outage.{k}");
            match (&o.node, &o.link) {
                (Some(n), None) if !known(n) => e.push(FieldError::new(
                    format!("{p}.node"),
                    format!("unknown node {n:?}; nodes are {names:?}"),
                )),
                (None, Some([a, b])) => {
                    for n in [a, b] {
                        if !known(n) {
                            e.push(FieldError::new(
                                format!("{p}.link"),
                                format!("unknown node {n:?}; nodes are {names:?}"),
                            ));
                        }
                    }
                }
                (Some(_), Some(_)) | (None, None) => e.push(FieldError::new(
                    p.clone(),
                    "an outage names exactly one of `node` or `link`",
                )),
                _ => {}
            }
            check_range(
                &mut e,
                &format!("{p}.from_s"),
                o.from_s,
                0.0,
                f64::INFINITY,
                false,
            );
            if o.to_s.partial_cmp(&o.from_s) != Some(std::cmp::Ordering::Greater) {
                e.push(FieldError::new(
                    format!("{p}.to_s"),
                    format!("must be greater than from_s = {}", o.from_s),
                ));
            }
        }
        e
    }

    /// Airtime of a packet of `payload_bytes`, s: the preamble plus (payload bits + header
    /// bits) / bitrate, or the measured `airtime_table` when given.
    pub fn airtime_s(&self, payload_bytes: usize) -> f64 {
        let b = payload_bytes as f64;
        let body = match self.airtime_table.as_slice() {
            [] => (b * 8.0 + self.header_bits as f64) / self.bitrate_bps,
            [only] => only[1],
            t => {
                let k = t
                    .windows(2)
                    .position(|w| b <= w[1][0])
                    .unwrap_or(t.len() - 2);
                let (p, q) = (t[k], t[k + 1]);
                (p[1] + (b - p[0]) * (q[1] - p[1]) / (q[0] - p[0])).max(0.0)
            }
        };
        self.preamble_s + body
    }

    /// Sound speed in use, m/s.
    pub fn sound_speed(&self) -> f64 {
        match self.sound_speed_model {
            SoundSpeedModel::Constant => self.sound_speed_mps,
            SoundSpeedModel::Mackenzie => crate::acoustics::mackenzie_sound_speed(
                self.temperature_c,
                self.salinity_ppt,
                self.depth_m,
            ),
        }
    }

    /// Absorption at the carrier, dB/km.
    pub fn absorption_db_per_km(&self) -> f64 {
        match self.absorption {
            Absorption::Thorp => crate::acoustics::thorp_db_per_km(self.carrier_khz),
            Absorption::FrancoisGarrison => crate::acoustics::francois_garrison_db_per_km(
                self.carrier_khz,
                self.temperature_c,
                self.salinity_ppt,
                self.depth_m,
                self.ph,
            ),
        }
    }

    /// Ambient noise over the modem's band, dB re µPa².
    pub fn band_noise_db(&self) -> f64 {
        crate::acoustics::band_noise_db(
            self.carrier_khz,
            self.bandwidth_khz,
            self.shipping,
            self.wind_mps,
        )
    }

    /// Received level of a transmission after `distance_m`, dB re µPa.
    pub fn received_level_db(&self, distance_m: f64) -> f64 {
        self.source_level_db
            - crate::acoustics::transmission_loss_db(
                distance_m,
                self.spreading_factor,
                self.absorption_db_per_km(),
            )
    }

    /// Packet error rate of a `payload_bytes` packet at `sinr_db` (0 with `modulation = none`).
    pub fn per(&self, sinr_db: f64, payload_bytes: usize) -> f64 {
        use crate::acoustics as a;
        let bits = payload_bytes as f64 * 8.0 + self.header_bits as f64;
        let ebn0 = a::ebn0_from_snr(
            sinr_db - self.implementation_loss_db,
            self.bandwidth_khz,
            self.bitrate_bps,
        );
        match self.modulation {
            Modulation::None => 0.0,
            Modulation::Bpsk => a::per_from_ber(a::ber_bpsk(ebn0), bits),
            Modulation::Fsk => a::per_from_ber(a::ber_fsk(ebn0), bits),
            Modulation::Table => a::per_from_table(&self.per_table, sinr_db),
        }
    }

    /// Adjacency (who may decode whom) for nodes `names`, in order; `adj[src][dst]`.
    pub fn adjacency(&self, names: &[String]) -> Vec<Vec<bool>> {
        let n = names.len();
        let mut adj = vec![vec![false; n]; n];
        let mut link = |a: usize, b: usize| {
            if a != b {
                adj[a][b] = true;
                adj[b][a] = true;
            }
        };
        match self.graph {
            GraphKind::Complete => (0..n).for_each(|a| (0..n).for_each(|b| link(a, b))),
            GraphKind::Ring if n > 1 => (0..n).for_each(|a| link(a, (a + 1) % n)),
            GraphKind::Line | GraphKind::Ring => (1..n).for_each(|a| link(a - 1, a)),
            GraphKind::Edges => {
                let idx = |s: &String| names.iter().position(|m| m == s);
                for [a, b] in &self.edges {
                    if let (Some(a), Some(b)) = (idx(a), idx(b)) {
                        link(a, b);
                    }
                }
            }
        }
        adj
    }

    /// The shortest possible time from handing a packet to its delivery, s: a one-byte payload's
    /// airtime plus the extra delay (distance and jitter only add). The emulator may let nodes
    /// run this long without synchronising, since nothing they send can arrive sooner.
    pub fn min_latency_s(&self) -> f64 {
        self.airtime_s(1) + self.extra_delay_s + self.processing_s
    }
}
