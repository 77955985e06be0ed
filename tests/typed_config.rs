//! Inputs the typed [coordination], [[fault]] and [[channel.outage]] tables refuse: each is
//! a located error (file:line:col) from `shoal check`, exit 2.

mod common;

use common::{unique_out, SHOAL};
use std::process::Command;

const BASE: &str = r#"name = "typed"
[sim]
duration_s = 20.0
tick_s = 0.1

[[vehicle]]
name = "v1"
position_m = [0.0, 0.0]
path = { type = "line", start_m = [0.0, 0.0], end_m = [100.0, 0.0] }

[[vehicle]]
name = "v2"
position_m = [0.0, 10.0]
path = { type = "line", start_m = [0.0, 10.0], end_m = [100.0, 10.0] }

[[target]]
name = "t"
position_m = [20.0, 5.0]
"#;

fn check(tag: &str, extra: &str) -> (Option<i32>, String) {
    let d = unique_out(&format!("typed-{tag}"));
    std::fs::create_dir_all(&d).unwrap();
    let f = d.join(format!("{tag}.toml"));
    std::fs::write(&f, format!("{BASE}{extra}")).unwrap();
    let o = Command::new(SHOAL).arg("check").arg(&f).output().unwrap();
    let _ = std::fs::remove_dir_all(&d);
    (o.status.code(), String::from_utf8_lossy(&o.stderr).into())
}

#[test]
fn the_typed_tables_refuse_what_they_used_to_ignore_with_located_errors() {
    let fault = "[[fault]]\nnode = \"v1\"\nfrom_s = 1.0\nto_s = 2.0\n";
    for (tag, extra, needle) in [
        ("valid", "[coordination]\npolicy = { type = \"event\", k_c = 0.3, max_silence_s = 30.0 }\nlaw = { type = \"saturated\", k_c_gain = 0.1, saturation = 0.3 }\n", ""),
        (
            "kc-periodic",
            "[coordination]\npolicy = { type = \"periodic\", period_s = 2.0, k_c = 0.3 }\n",
            "unknown field `k_c`",
        ),
        (
            "saturation-tanh",
            "[coordination]\nlaw = { type = \"tanh\", saturation = 0.3 }\n",
            "unknown field `saturation`",
        ),
        (
            "flat-law",
            "[coordination]\nlaw = \"tanh\"\nk_e = 0.2\n",
            "invalid type: string \"tanh\", expected internally tagged enum LawConfig",
        ),
        (
            "period-below-tick",
            "[coordination]\npolicy = { type = \"periodic\", period_s = 0.05 }\n",
            "coordination.policy.period_s: 0.05 s is shorter than one tick of 0.1 s",
        ),
        (
            "report-below-tick",
            "[tracking]\ntarget = \"t\"\nreport_interval_s = 0.01\n",
            "",
        ),
        (
            "forced-speed-without-speed",
            &format!("{fault}kind = \"forced_speed\"\n"),
            "missing field `speed_mps`",
        ),
        (
            "heading-offset-without-offset",
            &format!("{fault}kind = \"heading_offset\"\n"),
            "missing field `offset_deg`",
        ),
        (
            "vehicle-fault-on-target",
            "[[fault]]\nnode = \"t\"\nfrom_s = 1.0\nto_s = 2.0\nkind = \"forced_speed\"\nspeed_mps = 0.2\n",
            "fault[0].node: \"t\" is a target: a forced_speed fault needs a vehicle",
        ),
        (
            "garbage-below-tick",
            &format!("{fault}kind = \"garbage_packets\"\nperiod_s = 0.01\n"),
            "shorter than one tick of 0.1 s",
        ),
        (
            "outage-both",
            "[[channel.outage]]\nnode = \"v1\"\nlink = [\"v1\", \"v2\"]\nfrom_s = 1.0\nto_s = 2.0\n",
            "an outage names exactly one of `node` or `link`",
        ),
    ] {
        let (code, err) = check(tag, extra);
        if tag == "valid" {
            assert_eq!(code, Some(0), "{tag}: {err}");
            continue;
        }
        if tag == "report-below-tick" {
            // No tracker: the tracking table is refused anyway; the period is still checked.
            assert_eq!(code, Some(2), "{tag}: {err}");
            assert!(err.contains("tracking.report_interval_s"), "{tag}: {err}");
            continue;
        }
        assert_eq!(code, Some(2), "{tag}: {err}");
        assert!(err.contains(needle), "{tag}: {err}");
        assert!(
            err.contains(&format!("{tag}.toml:")),
            "{tag}: the message names the file and line: {err}"
        );
    }
}
