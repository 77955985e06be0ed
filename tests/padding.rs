//! Payload padding (`min_payload_bytes`) and moored modems (a `[[target]]` with zero velocity):
//! the padded size is what the channel charges airtime for, padded packets decode, and a
//! moored node stays exactly where it was put.

mod common;
use common::{unique_out, SHOAL};
use std::process::Command;

/// Two moored modems 150 m apart at 1000 bit/s, no preamble or header: airtime is 8·bytes
/// ms, and sound takes 0.1 s from one to the other (1500 m/s). They speak 5 s apart, so that
/// no packet meets another.
fn scenario(pad_a: u32, pad_b: u32) -> String {
    format!(
        r#"name = "padding"
seed = 3
[sim]
duration_s = 60.0
tick_s = 0.1
[channel]
bitrate_bps = 1000.0
header_bits = 0
preamble_s = 0.0
processing_s = 0.0
extra_delay_s = 0.0
jitter_s = 0.0
sound_speed_model = "constant"
sound_speed_mps = 1500.0
max_range_m = 5000.0
[[target]]
name = "a"
position_m = [0.0, 0.0]
velocity_mps = [0.0, 0.0]
broadcast_period_s = 10.0
broadcast_phase_s = 0.0
min_payload_bytes = {pad_a}
[[target]]
name = "b"
position_m = [150.0, 0.0]
velocity_mps = [0.0, 0.0]
broadcast_period_s = 10.0
broadcast_phase_s = 5.0
min_payload_bytes = {pad_b}
"#
    )
}

struct Row {
    t_tx_s: f64,
    src: String,
    bytes: usize,
    t_rx_s: Option<f64>,
    outcome: String,
}

/// Run the scenario (in-process or not); the rows of packets.csv and the summary.
fn run(toml: &str, tag: &str, in_process: bool) -> (Vec<Row>, serde_json::Value, String) {
    let out = unique_out(tag);
    std::fs::create_dir_all(&out).unwrap();
    let file = out.with_extension("toml");
    std::fs::write(&file, toml).unwrap();
    let mut cmd = Command::new(SHOAL);
    cmd.arg("run")
        .arg(&file)
        .arg("-q")
        .arg("--no-plots")
        .arg("--force");
    cmd.arg("--out").arg(&out);
    if in_process {
        cmd.arg("--in-process");
    }
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("packets.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let rows = lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Row {
                t_tx_s: f[col("t_tx_s")].parse().unwrap(),
                src: f[col("src")].to_string(),
                bytes: f[col("bytes")].parse().unwrap(),
                t_rx_s: f[col("t_rx_s")].parse().ok(),
                outcome: f[col("outcome")].to_string(),
            }
        })
        .collect();
    let summary = common::read_summary(&out);
    let trace = std::fs::read_to_string(out.join("trace-a.csv")).unwrap();
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_file(&file);
    (rows, summary, trace)
}

#[test]
fn padding_sets_the_size_airtime_is_charged_for_and_padded_packets_decode() {
    let (plain, s0, _) = run(&scenario(0, 0), "pad0", true);
    let (padded, s1, _) = run(&scenario(200, 0), "pad200", true);
    for (rows, pad_a) in [(&plain, 0usize), (&padded, 200)] {
        assert_eq!(rows.len(), 12);
        for r in rows.iter() {
            // A State message encodes to 41 bytes; a's are padded to 200.
            let want = if r.src == "a" { pad_a.max(41) } else { 41 };
            assert_eq!(r.bytes, want, "{} at {}", r.src, r.t_tx_s);
            assert_eq!(r.outcome, "delivered", "{} at {}", r.src, r.t_tx_s);
            // Latency: sound 0.1 s, then the whole packet: 8 ms per byte at 1000 bit/s.
            let latency = r.t_rx_s.unwrap() - r.t_tx_s;
            let want_s = 0.1 + 8.0 * want as f64 / 1000.0;
            assert!(
                (latency - want_s).abs() < 1e-9,
                "{} bytes: latency {latency} s, expected {want_s} s",
                r.bytes
            );
        }
    }
    // Every padded packet decoded at the receiver: b heard all of a's broadcasts.
    for s in [&s0, &s1] {
        let b = &s["nodes"]["b"];
        assert_eq!(b["decode_errors"], 0, "{b}");
        assert_eq!(b["received"], s["nodes"]["a"]["broadcasts"], "{b}");
    }
    // Multi-process gives the same packets as in-process.
    let (mp, _, _) = run(&scenario(200, 0), "pad200mp", false);
    let key = |r: &Row| {
        (
            r.t_tx_s.to_bits(),
            r.src.clone(),
            r.bytes,
            r.t_rx_s.map(f64::to_bits),
        )
    };
    assert_eq!(
        mp.iter().map(key).collect::<Vec<_>>(),
        padded.iter().map(key).collect::<Vec<_>>()
    );
}

#[test]
fn a_moored_modem_stays_where_it_was_put() {
    let (rows, summary, trace) = run(&scenario(0, 0), "moored", true);
    let mut lines = trace.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let (x, y, v) = (
        head.iter().position(|h| *h == "x_m").unwrap(),
        head.iter().position(|h| *h == "y_m").unwrap(),
        head.iter().position(|h| *h == "speed_mps").unwrap(),
    );
    let mut n = 0;
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!((f[x], f[y], f[v]), ("0.0", "0.0", "0.0"), "{l}");
        n += 1;
    }
    assert_eq!(n, 600, "one row per tick");
    // It broadcasts on its own schedule: every 10 s from t = 0.
    let a: Vec<f64> = rows
        .iter()
        .filter(|r| r.src == "a")
        .map(|r| r.t_tx_s)
        .collect();
    assert_eq!(a, (0..6).map(|k| 10.0 * k as f64).collect::<Vec<_>>());
    assert_eq!(summary["nodes"]["a"]["mission"]["final_position_m"][0], 0.0);
}

#[test]
fn a_payload_longer_than_a_packet_is_refused_where_it_is_written() {
    let out = unique_out("padbad");
    std::fs::create_dir_all(&out).unwrap();
    let file = out.with_extension("toml");
    // Out of range: named by its path; not a whole number of bytes: by its line and column.
    for (pad, at, said) in [
        ("5000", "target[1].min_payload_bytes", "allowed 0 to 1024"),
        ("-1", ".toml:29:21", "-1"),
        ("2.5", ".toml:29:21", "2.5"),
    ] {
        let toml = scenario(0, 7).replace(
            "min_payload_bytes = 7",
            &format!("min_payload_bytes = {pad}"),
        );
        std::fs::write(&file, toml).unwrap();
        let o = Command::new(SHOAL)
            .arg("check")
            .arg(&file)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{pad}: {err}");
        assert!(err.contains(at), "{pad}: {err}");
        assert!(err.contains(said), "{pad}: {err}");
        assert!(!err.contains("panicked"), "{pad}: {err}");
    }
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_file(&file);
}

#[test]
fn shoal_check_counts_the_padded_size_in_the_load() {
    let out = unique_out("padcheck");
    std::fs::create_dir_all(&out).unwrap();
    let file = out.with_extension("toml");
    std::fs::write(&file, scenario(200, 0)).unwrap();
    let o = Command::new(SHOAL)
        .arg("check")
        .arg(&file)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}");
    let line = |node: &str| {
        text.lines()
            .find(|l| l.trim_start().starts_with(&format!("{node}:")))
            .unwrap_or_else(|| panic!("no line for {node}: {text}"))
            .to_string()
    };
    // 200 bytes at 1000 bit/s: 1.6 s on the air; b's 41 bytes unpadded.
    assert!(
        line("a").contains("state 200 B") && line("a").contains("1.60 s on the air"),
        "{text}"
    );
    assert!(line("b").contains("state 41 B"), "{text}");
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_file(&file);
}
