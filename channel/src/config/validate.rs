//! The checks of the `[channel]` table's own values, a group per function; the MAC, the graph,
//! bursts and outages check themselves beside their types.

use super::{ChannelConfig, Modulation};
use shoal_base::{check_range, FieldError};

/// [`check_range`] for each (field, value, low, high, low open) of `[channel]`.
fn ranges(e: &mut Vec<FieldError>, fields: &[(&str, f64, f64, f64, bool)]) {
    for &(k, v, lo, hi, open) in fields {
        check_range(e, &format!("channel.{k}"), v, lo, hi, open);
    }
}

impl ChannelConfig {
    /// Check every value and every node name; `names` are the scenario's nodes in order.
    pub fn validate(&self, names: &[String]) -> Vec<FieldError> {
        let mut e = Vec::new();
        self.validate_link(&mut e);
        self.validate_modem(&mut e);
        self.validate_acoustics(&mut e);
        self.mac.validate(&mut e, names);
        self.graph.validate(&mut e, &self.edges, names);
        if let Some(b) = &self.burst {
            b.validate(&mut e);
        }
        for (k, o) in self.outages.iter().enumerate() {
            o.validate(&mut e, k, names);
        }
        e
    }

    /// The simple link: sound speed, bit rate, header, loss, delays, range, queue.
    fn validate_link(&self, e: &mut Vec<FieldError>) {
        ranges(
            e,
            &[
                (
                    "sound_speed_mps",
                    self.sound_speed_mps,
                    1400.0,
                    1600.0,
                    false,
                ),
                ("bitrate_bps", self.bitrate_bps, 1.0, 1e6, false),
            ],
        );
        if self.header_bits > 100_000 {
            e.push(FieldError::new(
                "channel.header_bits",
                "allowed [0, 100000] bits",
            ));
        }
        ranges(
            e,
            &[
                ("loss", self.loss, 0.0, 1.0, false),
                ("extra_delay_s", self.extra_delay_s, 0.0, 3600.0, false),
                ("jitter_s", self.jitter_s, 0.0, 3600.0, false),
                ("max_range_m", self.max_range_m, 0.0, f64::INFINITY, true),
            ],
        );
        if self.queue_capacity > 10_000 {
            e.push(FieldError::new(
                "channel.queue_capacity",
                "allowed [0, 10000] packets",
            ));
        }
    }

    /// The modem: timing, payload, airtime and PER tables, the preset's name.
    fn validate_modem(&self, e: &mut Vec<FieldError>) {
        ranges(
            e,
            &[
                ("preamble_s", self.preamble_s, 0.0, 60.0, false),
                ("processing_s", self.processing_s, 0.0, 60.0, false),
            ],
        );
        // A frame holds at most MAX_PACKET_BYTES: a modem may refuse less, never accept more.
        let most = shoal_base::codec::MAX_PACKET_BYTES as u32;
        if !(1..=most).contains(&self.max_payload_bytes) {
            e.push(FieldError::new(
                "channel.max_payload_bytes",
                format!(
                    "{} is out of range: allowed [1, {most}]",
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
        if !crate::modems::PRESETS.iter().any(|p| p.0 == self.modem) {
            let names: Vec<&str> = crate::modems::PRESETS.iter().map(|p| p.0).collect();
            e.push(FieldError::new(
                "channel.modem",
                format!("unknown modem {:?}; presets are {names:?}", self.modem),
            ));
        }
    }

    /// The acoustics: levels, band, spreading, water and ambient noise.
    fn validate_acoustics(&self, e: &mut Vec<FieldError>) {
        let max_band = 2.0 * self.carrier_khz.max(0.01);
        ranges(
            e,
            &[
                ("source_level_db", self.source_level_db, 100.0, 240.0, false),
                (
                    "implementation_loss_db",
                    self.implementation_loss_db,
                    0.0,
                    100.0,
                    false,
                ),
                ("carrier_khz", self.carrier_khz, 0.1, 1000.0, false),
                ("bandwidth_khz", self.bandwidth_khz, 0.01, max_band, false),
                ("spreading_factor", self.spreading_factor, 1.0, 2.0, false),
                ("temperature_c", self.temperature_c, -2.0, 40.0, false),
                ("salinity_ppt", self.salinity_ppt, 0.0, 45.0, false),
                ("depth_m", self.depth_m, 0.0, 11_000.0, false),
                ("ph", self.ph, 6.0, 9.5, false),
                ("wind_mps", self.wind_mps, 0.0, 60.0, false),
                ("shipping", self.shipping, 0.0, 1.0, false),
            ],
        );
    }
}
