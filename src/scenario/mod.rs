//! Scenario files: loading, command-line overrides, validation with located errors, and the
//! resolved form every process of a run reads.

mod load;
mod model;
mod validate;

#[cfg(test)]
mod fuzz;

// Every public item keeps its `crate::scenario::X` path, those no other module names yet too.
pub use load::{load, load_str, read_scenario, shorten, Loaded, Override};
pub use model::{NodeRef, Scenario};

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
name = "t"
[sim]
duration_s = 10.0

[[vehicle]]
name = "a"
position_m = [0.0, 0.0]
path = { type = "line", start_m = [0.0, 0.0], end_m = [10.0, 0.0] }
speed_mps = 0.5

[[vehicle]]
name = "b"
position_m = [0.0, 5.0]
path = { type = "line", start_m = [0.0, 5.0], end_m = [10.0, 5.0] }
"#;

    fn o(k: &str, v: &str) -> Override {
        Override {
            key: k.into(),
            value: v.into(),
            origin: format!("--set {k}={v}"),
        }
    }

    #[test]
    fn errors_point_at_the_users_line_whatever_the_preset_and_overrides_add() {
        // The preset and the overrides insert lines into [channel] above the vehicle: the
        // error is still told at line 12 of the file as written.
        let text = "name = \"loc\"\n[sim]\nduration_s = 10.0\n[channel]\nmodem = \"whoi_fsk\"\n\n[[vehicle]]\nname = \"a\"\nposition_m = [0.0, 0.0]\npath = { type = \"line\", start_m = [0.0, 0.0], end_m = [10.0, 0.0] }\nbroadcast_period_s = 0.0\nspeed_mps = 7.0\n";
        let sets = [o("channel.loss", "0.1"), o("channel.jitter_s", "0.2")];
        let e = load_str("x.toml", text, &sets).unwrap_err().0;
        assert!(
            e.starts_with("x.toml:12:1: vehicle[0].speed_mps: 7 is out of range"),
            "{e}"
        );
        let unknown = text.replace("speed_mps = 7.0", "speed_mps = 0.5\nbogus = 1");
        let e = load_str("x.toml", &unknown, &sets).unwrap_err().0;
        assert!(e.starts_with("x.toml:13:1: unknown field `bogus`"), "{e}");
    }

    #[test]
    fn the_preset_label_is_only_for_what_the_preset_wrote() {
        // An inline channel table: the preset rewrites its line, but `loss` is the user's.
        let text = format!("channel = {{ modem = \"whoi_psk\", loss = 2.0 }}\n{GOOD}");
        let e = load_str("x.toml", &text, &[]).unwrap_err().0;
        assert!(!e.contains("preset"), "{e}");
        assert!(
            e.starts_with("x.toml:1:") && e.contains("channel.loss: 2 is out of range"),
            "{e}"
        );
    }

    #[test]
    fn loads_resolves_and_round_trips() {
        let l = load_str(
            "x.toml",
            GOOD,
            &[o("channel.loss", "0.25"), o("vehicle.1.speed_mps", "0.7")],
        )
        .unwrap();
        assert_eq!(l.scenario.channel.loss, 0.25);
        assert_eq!(l.scenario.vehicles[1].speed_mps, 0.7);
        assert_eq!(l.scenario.vehicles[1].broadcast_phase_s, Some(0.5));
        let again = load_str("r.toml", &l.resolved_toml, &[]).unwrap();
        assert_eq!(again.scenario, l.scenario);
        assert_eq!(again.resolved_toml, l.resolved_toml);
    }

    #[test]
    fn modem_preset_fills_gaps_the_file_and_command_line_override() {
        let text = GOOD.replace(
            "[sim]",
            "[channel]\nmodem = \"whoi_fsk\"\nsource_level_db = 170.0\n[sim]",
        );
        let l = load_str("x.toml", &text, &[o("channel.max_payload_bytes", "20")]).unwrap();
        let c = &l.scenario.channel;
        assert_eq!(c.bitrate_bps, 80.0, "from the preset");
        assert_eq!(c.source_level_db, 170.0, "the file wins over the preset");
        assert_eq!(c.max_payload_bytes, 20, "the command line wins over both");
        assert!(l.resolved_toml.contains("bitrate_bps = 80.0"));
        let e = load_str(
            "x.toml",
            &GOOD.replace("[sim]", "[channel]\nmodem = \"acme\"\n[sim]"),
            &[],
        )
        .unwrap_err()
        .0;
        assert!(e.contains("channel.modem: unknown modem \"acme\""), "{e}");
    }

    #[test]
    fn errors_name_file_line_field_and_range() {
        let bad = GOOD.replace("speed_mps = 0.5", "speed_mps = 7.0");
        let e = load_str("x.toml", &bad, &[]).unwrap_err().0;
        assert!(
            e.starts_with("x.toml:10:1: vehicle[0].speed_mps: 7 is out of range: allowed [0, 3]"),
            "{e}"
        );
        let e = load_str("x.toml", &GOOD.replace("[sim]", "[sim]\nspeed = 1"), &[])
            .unwrap_err()
            .0;
        assert!(
            e.starts_with("x.toml:4:1:") && e.contains("unknown field `speed`"),
            "{e}"
        );
        let e = load_str("x.toml", "name = \n", &[]).unwrap_err().0;
        assert!(e.starts_with("x.toml:1:8: TOML syntax error"), "{e}");
        let e = load_str("x.toml", GOOD, &[o("channel.loss", "1.5")])
            .unwrap_err()
            .0;
        assert!(
            e.starts_with(
                "--set channel.loss=1.5: channel.loss: 1.5 is out of range: allowed [0, 1]"
            ),
            "{e}"
        );
        let e = load_str("x.toml", &GOOD.replace("name = \"b\"", "name = \"a\""), &[])
            .unwrap_err()
            .0;
        assert!(e.contains("vehicle[1].name: \"a\" is used twice"), "{e}");
        let e = load_str("x.toml", GOOD, &[o("vehicle.5.speed_mps", "1")])
            .unwrap_err()
            .0;
        assert!(e.contains("index 5 is out of range"), "{e}");
    }

    #[test]
    fn a_scenario_name_is_one_plain_path_component() {
        let first = "name = \"t\"";
        for bad in ["../victim", "a/b", "..", ".hidden", "-rf", "", "x y", "é"] {
            let text = GOOD.replacen(first, &format!("name = {bad:?}"), 1);
            let e = load_str("x.toml", &text, &[]).unwrap_err().0;
            assert!(
                e.starts_with("x.toml:2:") && e.contains("a scenario name is 1 to 64 of"),
                "{bad:?}: {e}"
            );
        }
        let long = GOOD.replacen(first, &format!("name = {:?}", "n".repeat(65)), 1);
        assert!(load_str("x.toml", &long, &[]).is_err());
        let e = load_str("x.toml", GOOD, &[o("name", "\"../../x\"")])
            .unwrap_err()
            .0;
        assert!(e.starts_with("--set name="), "{e}");
        for good in ["fig6-16.kc0.3", "ring_5", "a", &"n".repeat(64)] {
            let text = GOOD.replacen(first, &format!("name = {good:?}"), 1);
            assert!(load_str("x.toml", &text, &[]).is_ok(), "{good:?}");
        }
    }

    /// GOOD with the first vehicle's `speed_mps` line (line 10) replaced by `line`.
    fn with(line: &str) -> String {
        GOOD.replace("speed_mps = 0.5", line)
    }

    fn error(text: &str, overrides: &[Override]) -> String {
        load_str("x.toml", text, overrides).unwrap_err().0
    }

    #[test]
    fn a_misspelt_key_gets_a_did_you_mean() {
        let e = error(
            &with("guidance = { law = \"maurya\", omega_n_rad_z = 0.1 }"),
            &[],
        );
        assert!(
            e.starts_with("x.toml:10:30: unknown field `omega_n_rad_z`")
                && e.ends_with("; did you mean `omega_n_rad_s`?"),
            "{e}"
        );
    }

    #[test]
    fn a_key_that_does_not_apply_is_an_error_at_its_key() {
        let e = error(
            &with("guidance = { law = \"maurya\", lookahead_m = 3.0 }"),
            &[],
        );
        assert_eq!(
            e,
            "x.toml:10:30: unknown field `lookahead_m`, expected `omega_n_rad_s` or `zeta`"
        );
        let e = error(
            &with("model = { type = \"medusa\", max_speed_mps = 2.0 }"),
            &[],
        );
        assert!(
            e.starts_with(
                "x.toml:10:28: unknown field `max_speed_mps`, expected one of `heading_loop`"
            ),
            "{e}"
        );
        // Dotted keys: the line of the key itself.
        let e = error(
            &with("guidance.law = \"cmpf\"\nguidance.local.law = \"maurya\"\nguidance.local.lookahead_m = 3.0"),
            &[],
        );
        assert!(
            e.starts_with("x.toml:12:16: unknown field `lookahead_m`"),
            "{e}"
        );
    }

    #[test]
    fn unknown_laws_missing_path_fields_and_old_spellings_read_well() {
        let e = error(&with("guidance = { law = \"pid\" }"), &[]);
        assert!(
            e.starts_with("x.toml:10:20: unknown variant `pid`, expected one of `los`, `ilos`, `maurya`, `reference`, `cmpf`, `encircle`"),
            "{e}"
        );
        let circle = "path = { type = \"circle\", center_m = [0.0, 0.0] }";
        let e = error(
            &GOOD.replace(
                "path = { type = \"line\", start_m = [0.0, 0.0], end_m = [10.0, 0.0] }",
                circle,
            ),
            &[],
        );
        assert_eq!(e, "x.toml:9:8: missing field `radius_m`");
        let e = error(&with("model = \"unicycle\""), &[]);
        assert!(
            e.ends_with("invalid type: string \"unicycle\", expected a table tagged by `type`, e.g. { type = \"medusa\" }"),
            "{e}"
        );
    }

    #[test]
    fn set_reaches_into_inline_and_dotted_tables() {
        let maurya = with("guidance = { law = \"maurya\", zeta = 0.8 }");
        let l = load_str(
            "x.toml",
            &maurya,
            &[o("vehicle.0.guidance.omega_n_rad_s", "0.1")],
        )
        .unwrap();
        let want = shoal_agents::config::MauryaConfig {
            omega_n_rad_s: 0.1,
            zeta: 0.8,
        };
        use shoal_agents::config::GuidanceConfig;
        assert_eq!(
            l.scenario.vehicles[0].guidance,
            GuidanceConfig::Maurya(want)
        );
        let dotted = with("guidance.law = \"cmpf\"\nguidance.local.law = \"maurya\"");
        let e = error(
            &dotted,
            &[o("vehicle.0.guidance.local.omega_n_rad_s", "20")],
        );
        assert!(
            e.starts_with("--set vehicle.0.guidance.local.omega_n_rad_s=20: vehicle[0].guidance.local.omega_n_rad_s: 20 is out of range"),
            "{e}"
        );
        // A whole table replaced; then a key of the old law no longer applies.
        let l = load_str(
            "x.toml",
            &maurya,
            &[o(
                "vehicle.0.guidance",
                "{ law = \"los\", lookahead_m = 3.0 }",
            )],
        )
        .unwrap();
        assert_eq!(
            l.scenario.vehicles[0].guidance,
            GuidanceConfig::Los(shoal_agents::config::LosConfig { lookahead_m: 3.0 })
        );
        let e = error(&maurya, &[o("vehicle.0.guidance.law", "\"los\"")]);
        assert!(
            e.contains("unknown field `zeta`, expected `lookahead_m`"),
            "{e}"
        );
    }

    #[test]
    fn the_mac_is_a_table_of_its_own_keys_and_presets_still_fill_the_channel() {
        use shoal_channel::config::{Mac, TdmaConfig};
        let tdma =
            "[channel]\nmodem = \"whoi_fsk\"\nmac = { type = \"tdma\", slot_s = 8.0 }\n[sim]";
        let l = load_str(
            "x.toml",
            &GOOD.replace("[sim]", tdma),
            &[o("channel.mac.order", "[\"b\"]")],
        )
        .unwrap();
        let want = TdmaConfig {
            slot_s: 8.0,
            guard_s: 0.3,
            order: vec!["b".into()],
        };
        assert_eq!(l.scenario.channel.mac, Mac::Tdma(want));
        assert_eq!(l.scenario.channel.bitrate_bps, 80.0, "the preset");
        let e = error(
            &GOOD.replace("[sim]", &tdma.replace("slot_s", "backoff_s")),
            &[],
        );
        assert!(
            e.starts_with("x.toml:5:24: unknown field `backoff_s`, expected one of `slot_s`, `guard_s`, `order`"),
            "{e}"
        );
        // A replaced table's error names the override that replaced it.
        let e = error(
            GOOD,
            &[o("channel.mac", "{ type = \"tdma\", order = [\"q\"] }")],
        );
        assert!(
            e.starts_with("--set channel.mac={ type = \"tdma\", order = [\"q\"] }: channel.mac.order[0]: unknown node \"q\""),
            "{e}"
        );
    }

    #[test]
    fn values_that_do_not_parse_are_told_at_the_override_that_wrote_them() {
        // Type errors of values an override wrote (no line of the file holds them) name the
        // override, as range errors do.
        let e = error(GOOD, &[o("vehicle.1.speed_mps", "true")]);
        assert!(
            e.starts_with("--set vehicle.1.speed_mps=true: invalid type: boolean"),
            "{e}"
        );
        let e = error(GOOD, &[o("channel.loss", "abc")]);
        assert!(
            e.starts_with("--set channel.loss=abc: invalid type: string"),
            "{e}"
        );
        let e = error(GOOD, &[o("channel.mac.type", "foo")]);
        assert!(
            e.starts_with("--set channel.mac.type=foo: unknown variant `foo`"),
            "{e}"
        );
    }

    #[test]
    fn seeds_cover_the_whole_u64_range_and_round_trip() {
        let big = u64::MAX.to_string();
        let l = load_str("x.toml", GOOD, &[o("seed", &big)]).unwrap();
        assert_eq!(l.scenario.seed, u64::MAX);
        // TOML integers are i64: the resolved file writes it as a string, and reads it back.
        assert!(
            l.resolved_toml.contains(&format!("seed = \"{big}\"")),
            "{}",
            l.resolved_toml
        );
        let again = load_str("r.toml", &l.resolved_toml, &[]).unwrap();
        assert_eq!(again.scenario.seed, u64::MAX);
        let small = load_str("x.toml", GOOD, &[o("seed", "7")]).unwrap();
        assert!(small.resolved_toml.contains("seed = 7\n"));
        let e = error(GOOD, &[o("seed", "-1")]);
        assert!(e.starts_with("--set seed=-1: invalid value: integer `-1`, expected a seed in 0..=18446744073709551615"), "{e}");
        let e = error(&with("seed = 18446744073709551615"), &[]);
        assert!(e.contains("quoted"), "{e}");
    }
}
