//! `shoal link`: the link budget of one acoustic link, for the planning of a mission.

use shoal_channel::acoustics;
use shoal_channel::config::{ChannelConfig, Modulation};

#[derive(clap::Args)]
pub struct LinkArgs {
    /// Range(s), m: a value, a list `a,b,c`, or a range `start:stop:step`.
    #[arg(long)]
    range: String,
    /// Carrier frequency, kHz (default: the preset's, else 25).
    #[arg(long)]
    freq: Option<f64>,
    /// Modem preset (custom, whoi_fsk, whoi_psk, evologics_s2c, nanomodem).
    #[arg(long, default_value = "custom")]
    preset: String,
    /// Payload, bytes.
    #[arg(long, default_value_t = 25)]
    bytes: usize,
    /// Wind speed, m/s.
    #[arg(long)]
    wind: Option<f64>,
    /// Shipping activity, 0 to 1.
    #[arg(long)]
    shipping: Option<f64>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

fn config(a: &LinkArgs) -> Result<ChannelConfig, String> {
    // The same preset mechanism as scenarios: a minimal scenario with this modem.
    let mut text = format!("name = \"link\"\n[channel]\nmodem = \"{}\"\n", a.preset);
    if let Some(f) = a.freq {
        text += &format!("carrier_khz = {f:?}\n");
    }
    if let Some(w) = a.wind {
        text += &format!("wind_mps = {w:?}\n");
    }
    if let Some(s) = a.shipping {
        text += &format!("shipping = {s:?}\n");
    }
    text += "[[target]]\nname = \"t\"\nposition_m = [0.0, 0.0]\n";
    let loaded = crate::scenario::load_str("command line", &text, &[]).map_err(|e| e.0)?;
    let mut c = loaded.scenario.channel;
    if c.modulation == Modulation::None {
        // A link budget needs an error model: the custom modem is taken as BPSK.
        c.modulation = Modulation::Bpsk;
    }
    Ok(c)
}

pub fn run(a: &LinkArgs) -> i32 {
    let c = match config(a) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return shoal_runtime::exit::BAD_INPUT;
        }
    };
    let ranges = match ranges(&a.range) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return shoal_runtime::exit::BAD_INPUT;
        }
    };
    if a.bytes == 0 || a.bytes > c.max_payload_bytes as usize {
        eprintln!(
            "error: --bytes {}: allowed [1, {}] for modem {}",
            a.bytes, c.max_payload_bytes, c.modem
        );
        return shoal_runtime::exit::BAD_INPUT;
    }
    let rows = links(&c, &ranges, a.bytes);
    if a.json {
        print_json(&c, a.bytes, rows);
    } else {
        print_table(&c, a.bytes, &rows);
    }
    0
}

/// The `--range` values, m: positive numbers.
fn ranges(spec: &str) -> Result<Vec<f64>, String> {
    match crate::sweep::parse_values(spec).and_then(|v| {
        v.iter()
            .map(|x| {
                x.parse::<f64>()
                    .map_err(|_| format!("--range: {x:?} is not a number"))
            })
            .collect::<Result<Vec<f64>, String>>()
    }) {
        Ok(r) if r.iter().all(|x| *x > 0.0 && x.is_finite()) => Ok(r),
        Ok(_) => Err("--range: ranges are positive, m".into()),
        Err(e) => Err(format!("--range {e}")),
    }
}

/// The budget of a `bytes`-byte packet at each range.
fn links(c: &ChannelConfig, ranges: &[f64], bytes: usize) -> Vec<serde_json::Value> {
    let noise = c.band_noise_db();
    let alpha = c.absorption_db_per_km();
    let airtime = c.airtime_s(bytes);
    let speed = c.sound_speed();
    ranges
        .iter()
        .map(|&d| {
            let tl = acoustics::transmission_loss_db(d, c.spreading_factor, alpha);
            let snr = c.source_level_db - tl - noise;
            let ebn0 = acoustics::ebn0_from_snr(snr - c.implementation_loss_db, c.bandwidth_khz, c.bitrate_bps);
            let ber = match c.modulation {
                Modulation::Fsk => acoustics::ber_fsk(ebn0),
                _ => acoustics::ber_bpsk(ebn0),
            };
            serde_json::json!({
                "range_m": d, "transmission_loss_db": tl, "noise_db": noise, "snr_db": snr,
                "ebn0_db": 10.0 * ebn0.log10(), "implementation_loss_db": c.implementation_loss_db, "ber": ber, "per": c.per(snr, bytes),
                "airtime_s": airtime, "propagation_delay_s": d / speed,
            })
        })
        .collect()
}

/// `--json`: the modem and the links.
fn print_json(c: &ChannelConfig, bytes: usize, rows: Vec<serde_json::Value>) {
    let out = serde_json::json!({
        "modem": c.modem, "modulation": c.modulation, "carrier_khz": c.carrier_khz, "bandwidth_khz": c.bandwidth_khz,
        "source_level_db": c.source_level_db, "bitrate_bps": c.bitrate_bps, "bytes": bytes,
        "absorption_db_per_km": c.absorption_db_per_km(), "spreading_factor": c.spreading_factor, "sound_speed_mps": c.sound_speed(),
        "links": rows,
    });
    println!("{}", serde_json::to_string_pretty(&out).expect("json"));
}

/// The modem on one line, then one line per range.
fn print_table(c: &ChannelConfig, bytes: usize, rows: &[serde_json::Value]) {
    println!(
        "modem {} ({:?}), {} kHz ± {} kHz, SL {} dB re µPa, {} bit/s, {} bytes; absorption {:.3} dB/km, k = {}, noise {:.1} dB re µPa² in band",
        c.modem, c.modulation, c.carrier_khz, c.bandwidth_khz / 2.0, c.source_level_db, c.bitrate_bps, bytes, c.absorption_db_per_km(), c.spreading_factor, c.band_noise_db()
    );
    println!(
        "{:>9} {:>8} {:>8} {:>9} {:>10} {:>8} {:>9} {:>9}",
        "range m", "TL dB", "SNR dB", "Eb/N0 dB", "BER", "PER", "airtime s", "delay s"
    );
    for r in rows {
        println!(
            "{:>9.0} {:>8.1} {:>8.1} {:>9.1} {:>10.2e} {:>8.4} {:>9.3} {:>9.3}",
            r["range_m"].as_f64().unwrap_or(0.0),
            r["transmission_loss_db"].as_f64().unwrap_or(0.0),
            r["snr_db"].as_f64().unwrap_or(0.0),
            r["ebn0_db"].as_f64().unwrap_or(0.0),
            r["ber"].as_f64().unwrap_or(0.0),
            r["per"].as_f64().unwrap_or(0.0),
            r["airtime_s"].as_f64().unwrap_or(0.0),
            r["propagation_delay_s"].as_f64().unwrap_or(0.0)
        );
    }
}
