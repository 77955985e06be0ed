//! The replay page in a real browser: Debian's Chromium, headless. `.ci/run` installs it; on a
//! machine without it these tests fail under CI=true and are reported as skipped otherwise.

use std::path::{Path, PathBuf};
use std::process::Command;

const SHOAL: &str = env!("CARGO_BIN_EXE_shoal");

/// The browser, or None on a machine without it (which CI must not be).
fn browser_or_skip() -> Option<PathBuf> {
    let b = chromium();
    if b.is_none() {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must install chromium (see .ci/run)"
        );
        eprintln!("skipped: no chromium on this machine");
    }
    b
}

fn chromium() -> Option<PathBuf> {
    ["/usr/bin/chromium", "/usr/bin/chromium-browser"]
        .iter()
        .map(PathBuf::from)
        .find(|p| p.exists())
}

/// Load `url` headless, let its scripts run for `budget_ms` of virtual time; the DOM and the
/// browser's log.
fn load(browser: &Path, url: &str, budget_ms: u32) -> (String, String) {
    static LOADS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = LOADS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let profile = std::env::temp_dir().join(format!("shoal-chromium-{}-{n}", std::process::id()));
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
    replay_plays("fig4-ring-5-lines", "120");
}

#[test]
fn a_tracking_replay_draws_the_path_moving_with_its_target() {
    let Some(dom) = replay_plays("fig6-04-cmpf-unicycle", "60") else {
        return;
    };
    // The circle of R = 5 m is drawn about the target where it is at the page's time.
    let v: Vec<f64> = attr(&dom, "data-carried")
        .expect("a carried path is drawn")
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    let r = (v[0] - v[2]).hypot(v[1] - v[3]);
    assert!((r - 5.0).abs() < 0.01, "{v:?}");
    let t: f64 = attr(&dom, "data-t").unwrap().parse().unwrap();
    // The target starts at (0, 8) and moves at [0.05, 0.05] m/s.
    assert!(
        (v[2] - 0.05 * t).abs() < 0.05 && (v[3] - 8.0 - 0.05 * t).abs() < 0.05,
        "{v:?} at {t}"
    );
}

#[test]
fn the_replay_draws_axes_a_lost_packet_unlike_a_delivered_one_and_labels_apart() {
    let Some(dom) = replay_plays_with("fig4-ring-5-lines", "120", &["--loss", "0.4"]) else {
        return;
    };
    assert!(
        attr(&dom, "data-axis-ticks").is_some_and(|t| t.parse::<u32>().unwrap() > 2),
        "axes drawn"
    );
    // "outcome:marks drawn:mark" per outcome.
    let drawn = attr(&dom, "data-drawn").expect("outcomes drawn");
    let marks: Vec<Vec<&str>> = drawn.split(',').map(|m| m.split(':').collect()).collect();
    let mark_of = |o: &str| marks.iter().find(|m| m[0] == o).map(|m| m[2].to_string());
    assert_eq!(mark_of("delivered").as_deref(), Some("dot"), "{drawn}");
    assert_eq!(mark_of("loss").as_deref(), Some("cross"), "{drawn}");
    assert!(
        dom.contains("1/100 of its speed"),
        "the ring speed is stated"
    );
    // Node labels do not overlap.
    let boxes: Vec<Vec<f64>> = attr(&dom, "data-labels")
        .expect("labels")
        .split(';')
        .map(|b| b.split(' ').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(boxes.len(), 5);
    for (i, a) in boxes.iter().enumerate() {
        for b in &boxes[i + 1..] {
            let apart = a[0] + a[2] <= b[0] + 1.0
                || b[0] + b[2] <= a[0] + 1.0
                || a[1] + a[3] <= b[1] + 1.0
                || b[1] + b[3] <= a[1] + 1.0;
            assert!(apart, "labels overlap: {a:?} {b:?}");
        }
    }
}

/// Run `scenario`, load its replay page: the page's DOM once it has played (None: no browser).
fn replay_plays(scenario: &str, duration_s: &str) -> Option<String> {
    replay_plays_with(scenario, duration_s, &[])
}

fn replay_plays_with(scenario: &str, duration_s: &str, extra: &[&str]) -> Option<String> {
    let browser = browser_or_skip()?;
    let out = std::env::temp_dir().join(format!(
        "shoal-replay-{scenario}-{}-{}",
        std::process::id(),
        extra.len()
    ));
    let _ = std::fs::remove_dir_all(&out);
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios/thesis")
        .join(format!("{scenario}.toml"));
    let o = Command::new(SHOAL)
        .arg("run")
        .arg(&file)
        .args(["--in-process", "-q", "--duration", duration_s])
        .args(extra)
        .arg("--out")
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
    // A loaded machine may give the page few animation frames: try a few times.
    let mut last = (String::new(), 0.0);
    for budget in [3000, 6000, 12000] {
        let (dom, log) = load(&browser, &url, budget);
        assert!(!log.contains("Uncaught"), "JavaScript error: {log}");
        let t: f64 = attr(&dom, "data-t")
            .and_then(|x| x.parse().ok())
            .expect("the page ran and reported its time");
        last = (dom, t);
        if t > 0.0 {
            break;
        }
    }
    let (dom, t) = last;
    assert!(t > 0.0, "the replay plays: t = {t}");
    assert!(dom.contains("transmissions so far"), "counters drawn");
    let _ = std::fs::remove_dir_all(&out);
    Some(dom)
}

#[test]
fn the_browser_check_catches_a_javascript_error() {
    let Some(browser) = browser_or_skip() else {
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

fn attr(dom: &str, name: &str) -> Option<String> {
    dom.split(&format!("{name}=\""))
        .nth(1)
        .and_then(|r| r.split('"').next())
        .map(String::from)
}

/// Start `shoal run SCENARIO --view` on a free port with `extra` arguments, and wait until the
/// page is up and the fleet has run a little: the run, the page's URL (with the run's token,
/// as the run printed it), the output folder.
fn start_live(scenario: &str, extra: &[&str]) -> (std::process::Child, String, PathBuf) {
    use std::io::BufRead;
    static RUNS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let out =
        std::env::temp_dir().join(format!("shoal-live-{scenario}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios/thesis")
        .join(format!("{scenario}.toml"));
    let mut run = Command::new(SHOAL)
        .arg("run")
        .arg(&file)
        .args(["--view", "--port", "0", "-q"])
        .args(extra)
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = std::io::BufReader::new(run.stdout.take().unwrap()).lines();
    let url = loop {
        let l = lines.next().expect("the live view's address").unwrap();
        if let Some(u) = l.strip_prefix("live view: ") {
            break u.to_string();
        }
    };
    std::thread::spawn(move || for _ in lines {});
    std::thread::sleep(std::time::Duration::from_millis(1500));
    (run, url, out)
}

#[test]
fn the_live_view_shows_every_vehicle_moving_and_a_killed_node_turns_red() {
    let Some(browser) = browser_or_skip() else {
        return;
    };
    let (mut run, url, out) = start_live("fig4-ring-5-lines", &["--realtime=10"]);
    let (a, log_a) = load(&browser, &url, 1500);
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let (b, log_b) = load(&browser, &url, 1500);
    assert!(
        !log_a.contains("Uncaught") && !log_b.contains("Uncaught"),
        "JavaScript error: {log_a}{log_b}"
    );
    let (pa, pb) = (
        attr(&a, "data-positions").expect("page state"),
        attr(&b, "data-positions").expect("page state"),
    );
    let (pa, pb): (Vec<&str>, Vec<&str>) = (pa.split(';').collect(), pb.split(';').collect());
    assert_eq!(pa.len(), 5);
    for (x, y) in pa.iter().zip(&pb) {
        assert!(*x != "-" && x != y, "every vehicle moves: {x} then {y}");
    }
    assert!(
        a.contains("data-light=\"green\""),
        "vehicles hearing their neighbours are green"
    );
    // Kill v3's process: its light turns red.
    let kids: Vec<u32> = std::fs::read_to_string(format!("/proc/{0}/task/{0}/children", run.id()))
        .unwrap()
        .split_whitespace()
        .filter_map(|x| x.parse().ok())
        .collect();
    let victim = kids
        .iter()
        .find(|p| {
            std::fs::read_to_string(format!("/proc/{p}/cmdline"))
                .unwrap_or_default()
                .replace('\0', " ")
                .contains("--index 2 ")
        })
        .copied()
        .expect("v3's process");
    unsafe { libc::kill(victim as i32, libc::SIGKILL) };
    std::thread::sleep(std::time::Duration::from_millis(800));
    let (c, _) = load(&browser, &url, 1500);
    assert!(
        c.contains("data-node=\"v3\" data-light=\"red\""),
        "killed node is red: {c}"
    );
    assert!(c.contains("data-node=\"v1\" data-light=\"green\""));
    unsafe { libc::kill(run.id() as i32, libc::SIGTERM) };
    let _ = run.wait();
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_live_view_carries_a_trackers_path_with_its_target() {
    let Some(browser) = browser_or_skip() else {
        return;
    };
    let (mut run, url, out) = start_live(
        "fig6-04-cmpf-unicycle",
        &["--realtime=20", "--duration", "300"],
    );
    let (dom, log) = load(&browser, &url, 1500);
    unsafe { libc::kill(run.id() as i32, libc::SIGTERM) };
    let _ = run.wait();
    let _ = std::fs::remove_dir_all(&out);
    assert!(!log.contains("Uncaught"), "JavaScript error: {log}");
    let positions = attr(&dom, "data-positions").expect("page state");
    assert_eq!(
        positions.split(';').count(),
        4,
        "three trackers and the target"
    );
    let v: Vec<f64> = attr(&dom, "data-carried")
        .expect("a carried path is drawn")
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    // The R = 5 m circle about the target as the page last saw it.
    assert!(
        ((v[0] - v[2]).hypot(v[1] - v[3]) - 5.0).abs() < 0.01,
        "{v:?}"
    );
    let target = positions.split(';').nth(3).unwrap();
    assert_eq!(target, format!("{:.3},{:.3}", v[2], v[3]));
}

#[test]
fn a_live_link_light_turns_red_for_a_silent_neighbour_while_another_stays_green() {
    let Some(browser) = browser_or_skip() else {
        return;
    };
    // Continuous coordination over a clean channel: every link is fresh until v3 stops.
    let (mut run, url, out) = start_live(
        "fig6-04-cmpf-unicycle",
        &["--realtime=20", "--duration", "2000"],
    );
    let (before, _) = load(&browser, &url, 1500);
    assert!(
        before.contains("data-link=\"v1-from-v3\" data-light=\"green\""),
        "v1 hears v3 while it runs: {before}"
    );
    let kids: Vec<u32> = std::fs::read_to_string(format!("/proc/{0}/task/{0}/children", run.id()))
        .unwrap()
        .split_whitespace()
        .filter_map(|x| x.parse().ok())
        .collect();
    let victim = kids
        .iter()
        .find(|p| {
            std::fs::read_to_string(format!("/proc/{p}/cmdline"))
                .unwrap_or_default()
                .replace('\0', " ")
                .contains("--index 2 ")
        })
        .copied()
        .expect("v3's process");
    unsafe { libc::kill(victim as i32, libc::SIGKILL) };
    // Past the red threshold (30 s of mission here: 1.5 s at 20x), with margin.
    std::thread::sleep(std::time::Duration::from_millis(3000));
    let (after, log) = load(&browser, &url, 1500);
    unsafe { libc::kill(run.id() as i32, libc::SIGTERM) };
    let _ = run.wait();
    let _ = std::fs::remove_dir_all(&out);
    assert!(!log.contains("Uncaught"), "JavaScript error: {log}");
    assert!(
        after.contains("data-link=\"v1-from-v3\" data-light=\"red\""),
        "v1's link to the silent v3 is red: {after}"
    );
    assert!(
        after.contains("data-link=\"v1-from-v2\" data-light=\"green\""),
        "v1's link to v2 stays green: {after}"
    );
    assert!(
        after.contains("older than 10 s"),
        "the legend states the thresholds"
    );
    assert!(
        attr(&after, "data-axis-ticks").is_some_and(|t| t.parse::<u32>().unwrap() > 2),
        "axes drawn"
    );
}

#[test]
fn the_live_view_answers_unknown_paths_404_and_changes_state_only_by_post() {
    let (mut run, url, out) = start_live(
        "fig6-04-cmpf-unicycle",
        &["--realtime=5", "--duration", "600"],
    );
    let (port, token) = url
        .strip_prefix("http://127.0.0.1:")
        .and_then(|r| r.split_once("/?token="))
        .unwrap();
    let port: u16 = port.parse().unwrap();
    let ask = |req: &str| -> String {
        use std::io::{Read, Write};
        // The run's own Host, and its token on the request line.
        let (line, rest) = req.split_once(" HTTP/1.1\r\n").unwrap();
        let sep = if line.contains('?') { '&' } else { '?' };
        let req = format!("{line}{sep}token={token} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n{rest}");
        let mut c = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
        c.write_all(req.as_bytes()).unwrap();
        let mut s = String::new();
        let _ = c.read_to_string(&mut s);
        s
    };
    let status = |r: String| r.lines().next().unwrap_or("").to_string();
    assert_eq!(
        status(ask("GET /nope HTTP/1.1\r\n\r\n")),
        "HTTP/1.1 404 Not Found"
    );
    assert_eq!(
        status(ask("GET /speed?f=5 HTTP/1.1\r\n\r\n")),
        "HTTP/1.1 405 Method Not Allowed"
    );
    assert_eq!(
        status(ask(
            "POST /speed HTTP/1.1\r\nContent-Length: 5\r\n\r\nf=abc"
        )),
        "HTTP/1.1 400 Bad Request"
    );
    assert_eq!(
        status(ask("POST /speed HTTP/1.1\r\nContent-Length: 4\r\n\r\nf=50")),
        "HTTP/1.1 200 OK"
    );
    let state = ask("GET /state HTTP/1.1\r\n\r\n");
    assert!(state.contains("\"amber_s\""), "{state}");
    unsafe { libc::kill(run.id() as i32, libc::SIGTERM) };
    let _ = run.wait();
    let _ = std::fs::remove_dir_all(&out);
}
