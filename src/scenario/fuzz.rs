//! Fuzzing of the scenario loader and of `--set` (issue 24): a shipped scenario damaged line by
//! line (lines dropped, doubled, numbers replaced by extremes, strings by hostile names, keys
//! misspelt) and random overrides of real keys. Loading answers `Ok` or a located error
//! (starting with the file or the override), never a panic. A fixed seed (`PROPTEST_CASES`
//! runs more); a failure is kept by proptest under `proptest-regressions/`: commit that file.

use super::{load_str, Override};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

fn config() -> Config {
    Config {
        cases: std::env::var("PROPTEST_CASES")
            .ok()
            .and_then(|c| c.parse().ok())
            .unwrap_or(256),
        rng_seed: RngSeed::Fixed(0x50a1_f024),
        ..Config::default()
    }
}

const SHIPPED: [&str; 4] = [
    include_str!("../../scenarios/two-lines.toml"),
    include_str!("../../scenarios/thesis/fig4-ring-5-lines.toml"),
    include_str!("../../scenarios/thesis/fig6-15-algorithm1.toml"),
    include_str!("../../scenarios/thesis/fig6-16-event-triggered-kc015.toml"),
];

/// Values that break things: extremes, non-numbers, hostile strings, nesting.
const NASTY: [&str; 24] = [
    "0",
    "-0.0",
    "-1",
    "1e308",
    "-1e308",
    "1e-308",
    "nan",
    "inf",
    "-inf",
    "9223372036854775807",
    "-9223372036854775808",
    "4294967296",
    "\"\"",
    "\"../../x\"",
    "\"a/b\"",
    "\"\\u0000\"",
    "[]",
    "[[[[[[[[1]]]]]]]]",
    "{}",
    "{ type = \"line\" }",
    "true",
    "[1.0, nan]",
    "\"ΣΣΣ\"",
    "1979-05-27T07:32:00Z",
];

/// Keys to override: every key of the shipped files' shape, some wrong.
const KEYS: [&str; 16] = [
    "name",
    "seed",
    "sim.tick_s",
    "sim.duration_s",
    "sim.max_sync_window_ticks",
    "channel.loss",
    "channel.extra_delay_s",
    "channel.bitrate_bps",
    "channel.mac.type",
    "vehicle.0.speed_mps",
    "vehicle.0.position_m",
    "vehicle.0.path.radius_m",
    "vehicle.9.name",
    "coordination.policy.type",
    "coordination.policy.k_c",
    "target.0.speed_mps",
];

#[derive(Debug, Clone)]
enum Edit {
    Drop(prop::sample::Index),
    Double(prop::sample::Index),
    /// The line's value (after '=') replaced by a nasty one.
    Value(prop::sample::Index, usize),
    /// A letter of the line's key changed.
    Misspell(prop::sample::Index, u8),
    /// Bytes cut off the end of the file.
    Cut(prop::sample::Index),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        any::<prop::sample::Index>().prop_map(Edit::Drop),
        any::<prop::sample::Index>().prop_map(Edit::Double),
        (any::<prop::sample::Index>(), 0..NASTY.len()).prop_map(|(i, v)| Edit::Value(i, v)),
        (any::<prop::sample::Index>(), b'a'..=b'z').prop_map(|(i, c)| Edit::Misspell(i, c)),
        any::<prop::sample::Index>().prop_map(Edit::Cut),
    ]
}

fn apply(text: &str, edits: &[Edit]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    for e in edits {
        if lines.is_empty() {
            break;
        }
        match e {
            Edit::Drop(i) => {
                lines.remove(i.index(lines.len()));
            }
            Edit::Double(i) => {
                let k = i.index(lines.len());
                lines.insert(k, lines[k].clone());
            }
            Edit::Value(i, v) => {
                let k = i.index(lines.len());
                if let Some((key, _)) = lines[k].split_once('=') {
                    lines[k] = format!("{key}= {}", NASTY[*v]);
                }
            }
            Edit::Misspell(i, c) => {
                let k = i.index(lines.len());
                if let Some(p) = lines[k].find(|ch: char| ch.is_ascii_lowercase()) {
                    lines[k].replace_range(p..p + 1, &(*c as char).to_string());
                }
            }
            Edit::Cut(i) => {
                let mut all = lines.join("\n");
                let mut at = i.index(all.len() + 1);
                while !all.is_char_boundary(at) {
                    at -= 1;
                }
                all.truncate(at);
                lines = all.lines().map(str::to_string).collect();
            }
        }
    }
    lines.join("\n")
}

/// Loading `text` with `overrides`: a value or a located error, never a panic.
fn loads_or_locates(text: &str, overrides: &[Override]) -> Result<(), String> {
    match load_str("f.toml", text, overrides) {
        Ok(_) => Ok(()),
        Err(e) => {
            let located =
                e.0.starts_with("f.toml") || overrides.iter().any(|o| e.0.starts_with(&o.origin));
            if located {
                Ok(())
            } else {
                Err(format!("an error that names no place: {}", e.0))
            }
        }
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn a_damaged_scenario_loads_or_is_located(
        which in 0..SHIPPED.len(),
        edits in proptest::collection::vec(edit(), 1..6),
    ) {
        let text = apply(SHIPPED[which], &edits);
        prop_assert_eq!(loads_or_locates(&text, &[]), Ok(()));
    }

    #[test]
    fn random_overrides_load_or_are_located(
        which in 0..SHIPPED.len(),
        sets in proptest::collection::vec((0..KEYS.len(), 0..NASTY.len()), 1..4),
        noise in "[a-z0-9_.]{0,40}",
    ) {
        let mut overrides: Vec<Override> = sets
            .iter()
            .map(|&(k, v)| Override {
                key: KEYS[k].to_string(),
                value: NASTY[v].to_string(),
                origin: format!("--set {}={}", KEYS[k], NASTY[v]),
            })
            .collect();
        overrides.push(Override {
            key: noise.clone(),
            value: "1".into(),
            origin: format!("--set {noise}=1"),
        });
        prop_assert_eq!(loads_or_locates(SHIPPED[which], &overrides), Ok(()));
    }
}
