//! The command line's helpers: hints, completions, did-you-mean, compare.

mod common;

use common::{run_thesis, unique_out, SHOAL};
use std::process::Command;

fn shoal(args: &[&str]) -> std::process::Output {
    Command::new(SHOAL).args(args).output().unwrap()
}

#[test]
fn a_detached_realtime_factor_is_refused_with_the_form_that_works() {
    let o = shoal(&["run", "scenarios/two-lines.toml", "--realtime", "10"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--realtime=10"), "{err}");
}

#[test]
fn completions_cover_every_subcommand() {
    let o = shoal(&["completions", "bash"]);
    assert!(o.status.success());
    let script = String::from_utf8_lossy(&o.stdout);
    for cmd in ["run", "sweep", "plot", "compare", "completions"] {
        assert!(script.contains(cmd), "{cmd}");
    }
}

#[test]
fn a_misspelt_key_on_the_command_line_gets_a_did_you_mean() {
    let o = shoal(&[
        "check",
        "scenarios/two-lines.toml",
        "--set",
        "channel.bitrate_bp=80",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--set channel.bitrate_bp=80") && err.contains("did you mean `bitrate_bps`?"),
        "{err}"
    );
}

#[test]
fn compare_lists_the_metrics_that_differ_and_draws_both_runs() {
    let a = run_thesis("fig4-ring-5-lines", &["--in-process", "--duration", "30"]);
    let b = run_thesis(
        "fig4-ring-5-lines",
        &["--in-process", "--duration", "30", "--loss", "0.5"],
    );
    let fig = unique_out("compare").with_extension("svg");
    let o = Command::new(SHOAL)
        .arg("compare")
        .arg(&a)
        .arg(&b)
        .arg("--figure")
        .arg(&fig)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("totals.delivered"), "{table}");
    assert!(!table.contains("provenance"), "{table}");
    let svg = std::fs::read_to_string(&fig).unwrap();
    assert!(svg.contains("v1 (A)") && svg.contains("v1 (B)"));
    // Against itself nothing differs.
    let o = Command::new(SHOAL)
        .arg("compare")
        .arg(&a)
        .arg(&a)
        .arg("--figure")
        .arg(&fig)
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains("no metric differs"));
    for p in [&a, &b] {
        let _ = std::fs::remove_dir_all(p);
    }
    let _ = std::fs::remove_file(fig);
}

#[test]
fn a_paced_run_shows_its_progress_on_stderr_in_both_modes() {
    for mode in [None, Some("--in-process")] {
        let out = unique_out("progress");
        let mut args = vec![
            "run",
            "scenarios/two-lines.toml",
            "--realtime=100",
            "--no-plots",
        ];
        args.extend(["--duration", "250", "--out", out.to_str().unwrap()]);
        args.extend(mode);
        let o = shoal(&args);
        let _ = std::fs::remove_dir_all(&out);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let err = String::from_utf8_lossy(&o.stderr);
        // Redrawn in place about once a second of wall time: 2.5 s at 100x.
        let lines: Vec<&str> = err
            .split('\r')
            .filter(|l| l.contains("x real time"))
            .collect();
        assert!(lines.len() >= 2, "{mode:?}: {err:?}");
        assert!(lines.iter().any(|l| l.contains("of 250.0 s")), "{err:?}");
        // Quiet runs stay quiet.
        let o = shoal(&[&args[..], &["-q", "--force"]].concat());
        let _ = std::fs::remove_dir_all(&out);
        assert!(!String::from_utf8_lossy(&o.stderr).contains("real time"));
    }
}
