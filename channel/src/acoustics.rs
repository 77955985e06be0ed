//! Underwater acoustics, pure formulas: sound speed (Mackenzie 1981), absorption (Thorp;
//! Francois–Garrison 1982), transmission loss, ambient noise (Urick/Wenz: turbulence, shipping,
//! wind, thermal), SNR and bit/packet error of BPSK and non-coherent FSK. Frequencies in kHz,
//! levels in dB (re 1 µPa, re 1 µPa²/Hz for spectra), distances in m.

/// Mackenzie (1981): c(T °C, S ppt, D m) in m/s.
pub fn mackenzie_sound_speed(t: f64, s: f64, d: f64) -> f64 {
    1448.96 + 4.591 * t - 5.304e-2 * t * t
        + 2.374e-4 * t.powi(3)
        + 1.340 * (s - 35.0)
        + 1.630e-2 * d
        + 1.675e-7 * d * d
        - 1.025e-2 * t * (s - 35.0)
        - 7.139e-13 * t * d.powi(3)
}

/// Thorp's absorption, dB/km, f in kHz.
pub fn thorp_db_per_km(f: f64) -> f64 {
    let f2 = f * f;
    if f >= 0.4 {
        0.11 * f2 / (1.0 + f2) + 44.0 * f2 / (4100.0 + f2) + 2.75e-4 * f2 + 0.003
    } else {
        0.002 + 0.11 * f2 / (1.0 + f2) + 0.011 * f2
    }
}

/// Francois–Garrison (1982) absorption, dB/km: boric acid, magnesium sulphate and pure water,
/// for temperature T (°C), salinity S (ppt), depth D (m), pH, f in kHz.
pub fn francois_garrison_db_per_km(f: f64, t: f64, s: f64, d: f64, ph: f64) -> f64 {
    let c = 1412.0 + 3.21 * t + 1.19 * s + 0.0167 * d;
    let theta = 273.0 + t;
    let f2 = f * f;
    // Boric acid.
    let a1 = 8.86 / c * 10f64.powf(0.78 * ph - 5.0);
    let f1 = 2.8 * (s / 35.0).sqrt() * 10f64.powf(4.0 - 1245.0 / theta);
    // Magnesium sulphate.
    let a2 = 21.44 * s / c * (1.0 + 0.025 * t);
    let p2 = 1.0 - 1.37e-4 * d + 6.2e-9 * d * d;
    let f2r = 8.17 * 10f64.powf(8.0 - 1990.0 / theta) / (1.0 + 0.0018 * (s - 35.0));
    // Pure water.
    let p3 = 1.0 - 3.83e-5 * d + 4.9e-10 * d * d;
    let a3 = if t <= 20.0 {
        4.937e-4 - 2.59e-5 * t + 9.11e-7 * t * t - 1.50e-8 * t.powi(3)
    } else {
        3.964e-4 - 1.146e-5 * t + 1.45e-7 * t * t - 6.5e-10 * t.powi(3)
    };
    a1 * f1 * f2 / (f1 * f1 + f2) + a2 * p2 * f2r * f2 / (f2r * f2r + f2) + a3 * p3 * f2
}

/// Transmission loss, dB: k·10·log10(d) + d/1000·alpha (k = 1 cylindrical, 1.5 practical,
/// 2 spherical). Distances below 1 m count as 1 m (the source level's reference).
pub fn transmission_loss_db(d_m: f64, spreading_k: f64, alpha_db_per_km: f64) -> f64 {
    let d = d_m.max(1.0);
    spreading_k * 10.0 * d.log10() + d / 1000.0 * alpha_db_per_km
}

/// Noise spectrum levels, dB re µPa²/Hz, at f kHz: (turbulence, shipping, wind, thermal).
/// `shipping` in [0, 1], `wind_mps` in m/s.
pub fn noise_terms_db(f: f64, shipping: f64, wind_mps: f64) -> [f64; 4] {
    let lf = f.log10();
    [
        17.0 - 30.0 * lf,
        40.0 + 20.0 * (shipping - 0.5) + 26.0 * lf - 60.0 * (f + 0.03).log10(),
        50.0 + 7.5 * wind_mps.sqrt() + 20.0 * lf - 40.0 * (f + 0.4).log10(),
        -15.0 + 20.0 * lf,
    ]
}

/// The four terms summed as powers, dB re µPa²/Hz.
pub fn noise_psd_db(f: f64, shipping: f64, wind_mps: f64) -> f64 {
    10.0 * noise_terms_db(f, shipping, wind_mps)
        .iter()
        .map(|n| 10f64.powf(n / 10.0))
        .sum::<f64>()
        .log10()
}

/// Noise power over the band [fc − B/2, fc + B/2] kHz, dB re µPa² (Simpson over 64 panels).
pub fn band_noise_db(fc: f64, bandwidth: f64, shipping: f64, wind_mps: f64) -> f64 {
    let (a, b) = ((fc - bandwidth / 2.0).max(0.01), fc + bandwidth / 2.0);
    let n = 64;
    let h = (b - a) / n as f64;
    let p = |f: f64| 10f64.powf(noise_psd_db(f, shipping, wind_mps) / 10.0);
    let mut s = p(a) + p(b);
    for i in 1..n {
        s += p(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    // h in kHz, the spectrum per Hz.
    10.0 * (s * h / 3.0 * 1000.0).log10()
}

/// Bit error rate of coherent BPSK at Eb/N0 (linear): ½·erfc(√(Eb/N0)).
pub fn ber_bpsk(ebn0: f64) -> f64 {
    0.5 * libm::erfc(ebn0.max(0.0).sqrt())
}

/// Bit error rate of non-coherent binary FSK at Eb/N0 (linear): ½·e^(−Eb/(2·N0)).
pub fn ber_fsk(ebn0: f64) -> f64 {
    0.5 * (-ebn0.max(0.0) / 2.0).exp()
}

/// Eb/N0 (linear) from SNR (dB) over bandwidth B (kHz) at bit rate R (bit/s).
pub fn ebn0_from_snr(snr_db: f64, bandwidth_khz: f64, bitrate_bps: f64) -> f64 {
    10f64.powf(snr_db / 10.0) * bandwidth_khz * 1000.0 / bitrate_bps
}

/// Packet error rate from the bit error rate: 1 − (1 − BER)^bits.
pub fn per_from_ber(ber: f64, bits: f64) -> f64 {
    1.0 - (1.0 - ber.clamp(0.0, 1.0)).powf(bits)
}

/// PER from a measured SNR→PER table (sorted by SNR), interpolated linearly, clamped.
pub fn per_from_table(table: &[[f64; 2]], snr_db: f64) -> f64 {
    match table {
        [] => 0.0,
        [only] => only[1],
        _ => {
            if snr_db <= table[0][0] {
                return table[0][1];
            }
            for w in table.windows(2) {
                if snr_db <= w[1][0] {
                    let f = (snr_db - w[0][0]) / (w[1][0] - w[0][0]);
                    return w[0][1] + f * (w[1][1] - w[0][1]);
                }
            }
            table[table.len() - 1][1]
        }
        .clamp(0.0, 1.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn thorp_matches_hand_computed_values() {
        // 0.11 f²/(1+f²) + 44 f²/(4100+f²) + 2.75e-4 f² + 0.003, by hand:
        assert!(close(
            thorp_db_per_km(1.0),
            0.055 + 44.0 / 4101.0 + 2.75e-4 + 0.003,
            1e-12
        ));
        assert!(close(thorp_db_per_km(1.0), 0.069004, 1e-6));
        assert!(close(thorp_db_per_km(10.0), 1.187030, 1e-6));
        assert!(close(thorp_db_per_km(25.0), 6.104805, 1e-6));
        // The constant is 0.003 (not 0.0003): it dominates at 0.4 kHz's neighbourhood from below.
        assert!(close(
            thorp_db_per_km(0.1),
            0.002 + 0.11 * 0.01 / 1.01 + 0.011 * 0.01,
            1e-12
        ));
    }

    #[test]
    fn francois_garrison_is_close_to_thorp_in_thorps_conditions() {
        // Thorp fits T ≈ 4 °C, about 1 km deep; FG should be within ~30 % at 10–25 kHz.
        for f in [10.0, 25.0] {
            let fg = francois_garrison_db_per_km(f, 4.0, 35.0, 1000.0, 8.0);
            let th = thorp_db_per_km(f);
            assert!((fg / th - 1.0).abs() < 0.3, "f {f}: FG {fg} vs Thorp {th}");
        }
        // Warmer water absorbs less at these frequencies (MgSO4 relaxation moves up).
        assert!(
            francois_garrison_db_per_km(25.0, 20.0, 35.0, 10.0, 8.0)
                < francois_garrison_db_per_km(25.0, 4.0, 35.0, 10.0, 8.0)
        );
    }

    #[test]
    fn transmission_loss_at_100_m_and_1_km() {
        let a = thorp_db_per_km(10.0);
        for (k, at100, at1k) in [(1.0, 20.0, 30.0), (1.5, 30.0, 45.0), (2.0, 40.0, 60.0)] {
            assert!(close(
                transmission_loss_db(100.0, k, a),
                at100 + 0.1 * a,
                1e-9
            ));
            assert!(close(transmission_loss_db(1000.0, k, a), at1k + a, 1e-9));
        }
    }

    #[test]
    fn noise_terms_match_the_formulas() {
        let [t, s, w, th] = noise_terms_db(10.0, 0.5, 0.0);
        assert!(close(t, -13.0, 1e-12));
        assert!(close(s, 66.0 - 60.0 * 10.03f64.log10(), 1e-12) && close(s, 5.9218, 1e-3));
        assert!(close(w, 70.0 - 40.0 * 10.4f64.log10(), 1e-12) && close(w, 29.3187, 1e-3));
        assert!(close(th, 5.0, 1e-12));
        let [t, s, w, th] = noise_terms_db(1.0, 1.0, 9.0);
        assert!(close(t, 17.0, 1e-12) && close(th, -15.0, 1e-12));
        assert!(close(s, 50.0 - 60.0 * 1.03f64.log10(), 1e-12));
        assert!(close(w, 50.0 + 22.5 - 40.0 * 1.4f64.log10(), 1e-12));
        // Wind raises the noise (a parameter that does something).
        assert!(band_noise_db(25.0, 5.0, 0.5, 10.0) > band_noise_db(25.0, 5.0, 0.5, 0.0) + 3.0);
        // A flat spectrum over 1 kHz adds 30 dB.
        let psd = noise_psd_db(10.0, 0.5, 5.0);
        assert!((band_noise_db(10.0, 0.01, 0.5, 5.0) - (psd + 10.0)).abs() < 0.01);
    }

    #[test]
    fn mackenzie_at_a_few_points() {
        // Hand-evaluated from the formula; nominal 1500 m/s, never 343 (air).
        assert!(close(
            mackenzie_sound_speed(10.0, 35.0, 100.0),
            1448.96 + 45.91 - 5.304 + 0.2374 + 1.63 + 0.001675 - 7.139e-6,
            1e-9
        ));
        assert!(close(mackenzie_sound_speed(0.0, 35.0, 0.0), 1448.96, 1e-12));
        assert!(close(
            mackenzie_sound_speed(25.0, 35.0, 0.0),
            1534.294375,
            1e-9
        ));
        let c = mackenzie_sound_speed(4.0, 34.0, 1000.0);
        assert!(c > 1450.0 && c < 1550.0);
    }

    #[test]
    fn error_rates_behave() {
        assert!(close(ber_bpsk(0.0), 0.5, 1e-12) && close(ber_fsk(0.0), 0.5, 1e-12));
        // BPSK at Eb/N0 = 9.6 dB is the textbook 1e-5.
        assert!((ber_bpsk(10f64.powf(0.96)) / 1e-5 - 1.0).abs() < 0.1);
        assert!(ber_fsk(10.0) > ber_bpsk(10.0));
        assert!(
            close(per_from_ber(0.5, 1.0), 0.5, 1e-12)
                && close(per_from_ber(0.0, 1000.0), 0.0, 1e-12)
        );
        let t = [[0.0, 1.0], [10.0, 0.1], [20.0, 0.0]];
        assert!(
            close(per_from_table(&t, 5.0), 0.55, 1e-12)
                && close(per_from_table(&t, -3.0), 1.0, 1e-12)
                && close(per_from_table(&t, 30.0), 0.0, 1e-12)
        );
    }
}
