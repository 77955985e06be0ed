//! The replay page in a real browser: Debian's Chromium, headless. `.ci/run` installs it; on a
//! machine without it these tests fail under CI=true and are reported as skipped otherwise.

use std::path::{Path, PathBuf};
use std::process::Command;

const SHOAL: &str = env!("CARGO_BIN_EXE_shoal");

fn chromium() -> Option<PathBuf> {
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .iter()
        .map(PathBuf::from)
        .find(|p| p.exists())
}

/// Load `url` headless, let its scripts run for `budget_ms` of virtual time; the DOM and the
/// browser's log.
fn load(browser: &Path, url: &str, budget_ms: u32) -> (String, String) {
    let profile = std::env::temp_dir().join(format!(
        "shoal-chromium-{}-{}",
        std::process::id(),
        budget_ms
    ));
    let _ = std::fs::remove_dir_all(&profile);
    let o = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--no-first-run",
        ])
        .args([
            "--disable-component-update",
            "--disable-sync",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--virtual-time-budget={budget_ms}"))
        .arg("--dump-dom")
        .arg(url)
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&profile);
    (
        String::from_utf8_lossy(&o.stdout).into(),
        String::from_utf8_lossy(&o.stderr).into(),
    )
}

#[test]
fn the_replay_page_loads_from_file_draws_and_logs_no_javascript_error() {
    let Some(browser) = chromium() else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install chromium (see .ci/run)"
        );
        eprintln!("skipped: no chromium on this machine");
        return;
    };
    let out = std::env::temp_dir().join(format!("shoal-replay-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let file =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/thesis/fig4-ring-5-lines.toml");
    let o = Command::new(SHOAL)
        .arg("run")
        .arg(&file)
        .args(["--in-process", "-q", "--duration", "120", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = std::fs::read_to_string(out.join("replay.html")).unwrap();
    assert!(
        !page.contains("http://") && !page.contains("https://") && !page.contains("src="),
        "self-contained"
    );
    let url = format!("file://{}", out.join("replay.html").display());
    let (dom, log) = load(&browser, &url, 3000);
    assert!(!log.contains("Uncaught"), "JavaScript error: {log}");
    let t: f64 = dom
        .split("data-t=\"")
        .nth(1)
        .and_then(|r| r.split('"').next())
        .and_then(|x| x.parse().ok())
        .expect("the page ran and reported its time");
    assert!(t > 0.0, "the replay plays: t = {t}");
    assert!(dom.contains("transmissions so far"), "counters drawn");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_browser_check_catches_a_javascript_error() {
    let Some(browser) = chromium() else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install chromium (see .ci/run)"
        );
        return;
    };
    let bad = std::env::temp_dir().join(format!("shoal-bad-{}.html", std::process::id()));
    std::fs::write(
        &bad,
        "<html><body><script>notAFunction();</script></body></html>",
    )
    .unwrap();
    let (_, log) = load(&browser, &format!("file://{}", bad.display()), 500);
    assert!(log.contains("Uncaught"), "{log}");
    let _ = std::fs::remove_file(bad);
}
