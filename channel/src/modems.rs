//! Modem presets. A preset fills in the `[channel]` fields a scenario does not write; fields
//! written in the scenario override it, and the command line overrides both. Figures from the
//! peers' documentation (see ../shared/notes/acoustic-channel.md); those marked "chosen" are not
//! published and are Shoal's estimates.

/// (name, description, [(field, TOML value)]).
pub type Preset = (
    &'static str,
    &'static str,
    &'static [(&'static str, &'static str)],
);

pub const PRESETS: &[Preset] = &[
    ("custom", "no preset: every field as written or defaulted", &[]),
    (
        "whoi_fsk",
        "WHOI Micro-Modem, 80 bit/s FH-FSK, 25 kHz, 32-byte frames",
        &[
            ("implementation_loss_db", "28.0"), // chosen: ranges of the order of the vendor's
            ("bitrate_bps", "80.0"),
            ("header_bits", "32"),
            ("modulation", "\"fsk\""),
            ("carrier_khz", "25.0"),
            ("bandwidth_khz", "5.0"),
            ("source_level_db", "185.0"),
            ("preamble_s", "0.5"),   // chosen
            ("processing_s", "0.2"), // chosen
            ("max_payload_bytes", "32"),
        ],
    ),
    (
        "whoi_psk",
        "WHOI Micro-Modem PSK mode, about 5000 bit/s, 25 kHz",
        &[
            ("implementation_loss_db", "35.0"), // chosen: ranges of the order of the vendor's
            ("bitrate_bps", "5000.0"),
            ("header_bits", "32"),
            ("modulation", "\"bpsk\""),
            ("carrier_khz", "25.0"),
            ("bandwidth_khz", "5.0"),
            ("source_level_db", "185.0"),
            ("preamble_s", "0.5"),   // chosen
            ("processing_s", "0.2"), // chosen
            ("max_payload_bytes", "256"),
        ],
    ),
    (
        "evologics_s2c",
        "EvoLogics S2C-like: measured airtime 1 B 0.172 s, 32 B 0.50 s, 64 B 0.86 s, +0.09 s processing, 64-byte instant messages",
        &[
            ("implementation_loss_db", "30.0"), // chosen: ranges of the order of the vendor's
            ("airtime_table", "[[1.0, 0.172], [32.0, 0.50], [64.0, 0.86]]"),
            ("header_bits", "0"),
            ("processing_s", "0.09"),
            ("max_payload_bytes", "64"),
            ("bitrate_bps", "711.0"), // the table's slope, for Eb/N0
            ("modulation", "\"bpsk\""),
            ("carrier_khz", "26.0"),
            ("bandwidth_khz", "16.0"),
            ("source_level_db", "184.0"), // chosen
        ],
    ),
    (
        "nanomodem",
        "Newcastle Nanomodem-like: 640 bit/s raw, about 460 bit/s effective, 64-byte messages, low power",
        &[
            ("implementation_loss_db", "24.0"), // chosen: ranges of the order of the vendor's
            ("bitrate_bps", "460.0"),
            ("header_bits", "64"),
            ("modulation", "\"fsk\""),
            ("carrier_khz", "26.0"),
            ("bandwidth_khz", "4.0"),
            ("source_level_db", "168.0"), // chosen
            ("preamble_s", "0.2"),        // chosen
            ("max_payload_bytes", "64"),
        ],
    ),
];

pub fn preset(name: &str) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.0 == name)
}
