//! Scenario-facing configuration of the acoustic channel (the `[channel]` table).
//! Every field says its unit in its name or its doc.

mod links;
mod mac;
mod validate;

pub use links::{BurstConfig, GraphKind, OutageConfig};
pub use mac::{AlohaConfig, CsmaConfig, Mac, TdmaConfig};

use serde::{Deserialize, Serialize};

/// The `[channel]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct ChannelConfig {
    /// Speed of sound in water, m/s (the nominal 1500; 1450–1550 in the sea).
    #[cfg_attr(feature = "schema", schemars(range(min = 1400.0, max = 1600.0)))]
    pub sound_speed_mps: f64,
    /// Modem bit rate, bit/s.
    #[cfg_attr(feature = "schema", schemars(range(min = 1.0, max = 1e6)))]
    pub bitrate_bps: f64,
    /// Bits every transmission carries besides the payload (preamble, addresses, CRC), bits.
    #[cfg_attr(feature = "schema", schemars(range(min = 0, max = 100_000)))]
    pub header_bits: u32,
    /// Independent loss probability per reception attempt, in [0, 1].
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 1.0)))]
    pub loss: f64,
    /// Extra delay added to every reception (modem processing, stack), s.
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 3600.0)))]
    pub extra_delay_s: f64,
    /// Seeded jitter added to every reception, uniform in [0, jitter_s], s.
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 3600.0)))]
    pub jitter_s: f64,
    /// Farthest distance at which a transmission is heard at all, m.
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0)))]
    pub max_range_m: f64,
    /// Packets a modem holds while it is transmitting another, packets.
    #[cfg_attr(feature = "schema", schemars(range(min = 0, max = 10_000)))]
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
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 60.0)))]
    pub preamble_s: f64,
    /// Receiver processing time added to every delivery, s.
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 60.0)))]
    pub processing_s: f64,
    /// Longest payload the modem accepts, bytes, at most 1024 (a packet's frame); longer
    /// packets are dropped at the sender as `too_long`.
    #[cfg_attr(feature = "schema", schemars(range(min = 1, max = shoal_base::codec::MAX_PACKET_BYTES)))]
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
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 100.0)))]
    pub implementation_loss_db: f64,
    /// Measured [[SNR dB, PER], ...] for `modulation = "table"`, by increasing SNR.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub per_table: Vec<[f64; 2]>,
    /// Source level, dB re 1 µPa at 1 m.
    #[cfg_attr(feature = "schema", schemars(range(min = 100.0, max = 240.0)))]
    pub source_level_db: f64,
    /// Carrier frequency and bandwidth of the modem, kHz.
    #[cfg_attr(feature = "schema", schemars(range(min = 0.1, max = 1000.0)))]
    pub carrier_khz: f64,
    #[cfg_attr(feature = "schema", schemars(range(min = 0.01)))]
    pub bandwidth_khz: f64,
    /// Spreading factor k of the transmission loss: 1 cylindrical, 1.5 practical, 2 spherical.
    #[cfg_attr(feature = "schema", schemars(range(min = 1.0, max = 2.0)))]
    pub spreading_factor: f64,
    /// Absorption model: "thorp" or "francois_garrison".
    pub absorption: Absorption,
    /// Sound speed: "constant" (`sound_speed_mps`) or "mackenzie" (from T, S, D).
    pub sound_speed_model: SoundSpeedModel,
    /// Water temperature (°C), salinity (ppt), depth (m), pH: for Mackenzie and Francois–Garrison.
    #[cfg_attr(feature = "schema", schemars(range(min = -2.0, max = 40.0)))]
    pub temperature_c: f64,
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 45.0)))]
    pub salinity_ppt: f64,
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 11_000.0)))]
    pub depth_m: f64,
    #[cfg_attr(feature = "schema", schemars(range(min = 6.0, max = 9.5)))]
    pub ph: f64,
    /// Ambient noise: wind speed (m/s) and shipping activity (0 to 1).
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 60.0)))]
    pub wind_mps: f64,
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 1.0)))]
    pub shipping: f64,
    /// Medium access, a table tagged by `type`: `{ type = "aloha" }` (transmit when the
    /// modem is free), `{ type = "tdma", ... }` (own slots), `{ type = "csma", ... }` (sense,
    /// back off).
    pub mac: Mac,
    /// Optional bursty loss on every link.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub burst: Option<BurstConfig>,
    /// Scheduled outages.
    #[serde(rename = "outage", skip_serializing_if = "Vec::is_empty")]
    pub outages: Vec<OutageConfig>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum QueuePolicy {
    #[default]
    Fifo,
    Newest,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum Modulation {
    #[default]
    None,
    Bpsk,
    Fsk,
    Table,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum Absorption {
    #[default]
    Thorp,
    FrancoisGarrison,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum SoundSpeedModel {
    #[default]
    Constant,
    Mackenzie,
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
            mac: Mac::default(),
        }
    }
}

pub use shoal_base::{check_range, FieldError};

impl ChannelConfig {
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
    /// airtime plus the extra delay and the receiver's processing (distance and jitter only
    /// add). The emulator may let nodes run this long without synchronising, since nothing
    /// they send can arrive sooner.
    pub fn min_latency_s(&self) -> f64 {
        self.min_latency_for_s(1)
    }

    /// [`Self::min_latency_s`] for a packet of at least `min_bytes` (a node that promises no
    /// shorter packet): its airtime, the extra delay and the processing, s.
    pub fn min_latency_for_s(&self, min_bytes: usize) -> f64 {
        self.airtime_s(min_bytes.max(1)) + self.extra_delay_s + self.processing_s
    }
}
