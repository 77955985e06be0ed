//! Issue 24, items 4 to 7: the live view is for its user only (loopback, a per-run token,
//! Host and Origin checked, every number bounded), a busy port is bad input found before
//! anything starts, a slow pace neither blinds the watchdog nor deafens the run to signals, a
//! suspended run (Ctrl-Z, SIGSTOP of the launcher) resumes instead of being killed as stalled,
//! and SIGHUP ends a run or a sweep as SIGTERM does, with its outputs and nothing left behind.

mod common;

use common::{test_dir, thesis_scenario, SHOAL};
use serde_json::Value;
use std::io::{BufRead, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Two vehicles and a target (as tests/stall.rs); `stall` is `sim.stall_timeout_s`, `period`
/// every broadcast's (0: none, so windows are long).
fn scenario(dir: &Path, duration: f64, stall: f64, period: f64) -> PathBuf {
    let mut s = format!(
        "name = \"safety\"\nseed = 1\n[sim]\nduration_s = {duration:?}\ntick_s = 0.1\nstall_timeout_s = {stall:?}\n[channel]\ncollisions = false\n"
    );
    for i in 0..2 {
        let y = 40.0 * i as f64;
        s += &format!("[[vehicle]]\nname = \"v{i}\"\nposition_m = [0.0, {:?}]\nspeed_mps = 0.5\npath = {{ type = \"line\", start_m = [0.0, {y:?}], end_m = [100.0, {y:?}] }}\nbroadcast_period_s = {period:?}\n", y + 2.0);
    }
    s += &format!("[[target]]\nname = \"target\"\nposition_m = [300.0, 50.0]\nvelocity_mps = [0.05, 0.05]\nbroadcast_period_s = {period:?}\n");
    let p = dir.join("s.toml");
    std::fs::write(&p, s).unwrap();
    p
}

/// A run in a process group of its own (as a shell's job), killed with its group if the
/// test fails before it ends.
struct Run(Child);

impl std::ops::Deref for Run {
    type Target = Child;
    fn deref(&self) -> &Child {
        &self.0
    }
}

impl std::ops::DerefMut for Run {
    fn deref_mut(&mut self) -> &mut Child {
        &mut self.0
    }
}

impl Drop for Run {
    fn drop(&mut self) {
        if self.0.try_wait().ok().flatten().is_none() {
            signal(-(self.0.id() as i32), libc::SIGKILL);
            let _ = self.0.wait();
        }
    }
}

/// `shoal run FILE --out OUT ARGS` in a process group of its own (as a shell's job).
/// The child starts with SIGHUP at its default, whatever this test inherited: under `nohup`
/// (a CI started that way) it is ignored, and Shoal then rightly keeps ignoring it.
fn sighup_default(cmd: &mut Command) {
    use std::os::unix::process::CommandExt;
    // SAFETY: between fork and exec only signal(2), async-signal-safe, runs.
    unsafe {
        cmd.pre_exec(|| {
            libc::signal(libc::SIGHUP, libc::SIG_DFL);
            Ok(())
        });
    }
}

fn spawn(file: &Path, out: &Path, args: &[&str], stdout: Stdio) -> Run {
    let mut cmd = Command::new(SHOAL);
    cmd.arg("run")
        .arg(file)
        .arg("--out")
        .arg(out)
        .args(args)
        .stdout(stdout)
        .stderr(Stdio::piped());
    std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
    sighup_default(&mut cmd);
    Run(cmd.spawn().unwrap())
}

fn signal(pid: i32, sig: i32) {
    // SAFETY: signalling a process (or the process group) of this test's own run.
    unsafe { libc::kill(pid, sig) };
}

/// The launcher's children, once there are `n`.
fn children(pid: u32, n: usize) -> Vec<u32> {
    let t0 = Instant::now();
    loop {
        let c: Vec<u32> = std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children"))
            .unwrap_or_default()
            .split_whitespace()
            .filter_map(|x| x.parse().ok())
            .collect();
        if c.len() >= n || t0.elapsed() > Duration::from_secs(10) {
            return c;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn cmdline(pid: u32) -> String {
    std::fs::read_to_string(format!("/proc/{pid}/cmdline"))
        .unwrap_or_default()
        .replace('\0', " ")
}

/// The state letter of a process (R, S, T, ...), or None once it is gone.
fn state(pid: u32) -> Option<char> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    stat.rsplit(')').next()?.trim().chars().next()
}

/// Wait for the run to end (at most `limit`): exit code, stderr, how long it took.
fn finish(child: &mut Child, limit: Duration) -> (Option<i32>, String, Duration) {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if let Some(s) = child.try_wait().unwrap() {
            let mut err = String::new();
            child
                .stderr
                .as_mut()
                .unwrap()
                .read_to_string(&mut err)
                .unwrap();
            return (s.code(), err, t0.elapsed());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    signal(-(child.id() as i32), libc::SIGKILL);
    panic!("the run did not end within {limit:?}");
}

fn json(out: &Path, file: &str) -> Value {
    let p = out.join(file);
    serde_json::from_str(
        &std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display())),
    )
    .unwrap()
}

/// No process of the run is left, no lock, nothing in /dev/shm or its iceoryx2 root.
fn assert_nothing_left(out: &Path, kids: &[u32]) {
    for k in kids {
        assert!(state(*k).is_none(), "child {k} outlived the run");
    }
    assert!(!out.join(".shoal.lock").exists(), "stale lock");
    let p = json(out, "processes.json");
    let prefix = p["iceoryx2_prefix"].as_str().unwrap();
    let left: Vec<String> = std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with(prefix))
        .collect();
    assert!(left.is_empty(), "left in /dev/shm: {left:?}");
    assert!(!Path::new(p["iceoryx2_root"].as_str().unwrap()).exists());
}

/// A run that finished its mission with every node.
fn assert_whole(out: &Path, ticks: u64) {
    let s = json(out, "summary.json");
    assert_eq!(s["completed"], true, "{s}");
    assert_eq!(s["dead_nodes"], serde_json::json!([]));
    for n in ["v0", "v1", "target"] {
        assert_eq!(s["nodes"][n]["process"], "finished", "{n}");
        assert_eq!(s["nodes"][n]["ticks"], ticks, "{n} ran the whole mission");
    }
}

// ---- The live view (items 4 and 5) ----

/// A run with `--view --port 0`, its page's address read from its stdout.
struct Live {
    run: Run,
    port: u16,
    token: String,
}

fn start_live(file: &Path, out: &Path, args: &[&str]) -> Live {
    let mut all = vec!["--view", "--port", "0", "-q"];
    all.extend_from_slice(args);
    let mut run = spawn(file, out, &all, Stdio::piped());
    let mut lines = std::io::BufReader::new(run.stdout.take().unwrap()).lines();
    let url = loop {
        let l = lines
            .next()
            .expect("the run printed its live view's address")
            .unwrap();
        if let Some(u) = l.strip_prefix("live view: ") {
            break u.to_string();
        }
    };
    // Keep reading stdout (nothing more is expected) so that the run never blocks on it.
    std::thread::spawn(move || for _ in lines {});
    let rest = url.strip_prefix("http://127.0.0.1:").expect(&url);
    let (port, token) = rest.split_once("/?token=").expect(&url);
    Live {
        run,
        port: port.parse().unwrap(),
        token: token.to_string(),
    }
}

/// Send `req` raw to 127.0.0.1:`port`; the status code and the whole answer.
fn ask(port: u16, req: &str) -> (u16, String) {
    let mut c = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
    c.write_all(req.as_bytes()).unwrap();
    let mut s = String::new();
    let _ = c.read_to_string(&mut s);
    let code = s
        .split_whitespace()
        .nth(1)
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    (code, s)
}

fn get(port: u16, target: &str, host: &str) -> (u16, String) {
    ask(
        port,
        &format!("GET {target} HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"),
    )
}

fn post(port: u16, target: &str, origin: Option<&str>, body: &str) -> (u16, String) {
    let origin = origin.map_or(String::new(), |o| format!("Origin: {o}\r\n"));
    ask(
        port,
        &format!(
            "POST {target} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n{origin}Content-Type: text/plain\r\nContent-Length: {}\r\n\r\n{body}",
            body.len()
        ),
    )
}

/// This machine's address on its default route, if it has one other than loopback.
fn non_loopback_address() -> Option<std::net::IpAddr> {
    let s = std::net::UdpSocket::bind("0.0.0.0:0").ok()?;
    s.connect("192.0.2.1:9").ok()?; // TEST-NET-1: nothing is sent
    let ip = s.local_addr().ok()?.ip();
    (!ip.is_loopback() && !ip.is_unspecified()).then_some(ip)
}

#[test]
fn the_live_view_answers_only_its_token_its_host_and_its_origin_and_bounds_the_pace() {
    let d = test_dir("safety-view");
    let f = scenario(&d, 600.0, 30.0, 4.0);
    let out = d.join("out");
    let live = start_live(&f, &out, &["--realtime=5"]);
    let (port, token) = (live.port, live.token.clone());
    assert!(
        token.len() == 32 && token.chars().all(|c| c.is_ascii_hexdigit()),
        "128 random bits: {token}"
    );
    let host = format!("127.0.0.1:{port}");
    let with = |path: &str| format!("{path}?token={token}");
    // The token opens the page and its data, by either loopback name.
    let (code, page) = get(port, &with("/"), &host);
    assert_eq!(code, 200, "{page}");
    assert!(
        page.contains(&format!("const TOKEN = \"{token}\"")),
        "the page's requests carry it"
    );
    assert!(
        page.contains("X-Frame-Options: DENY") && page.contains("Referrer-Policy: no-referrer")
    );
    let (code, state) = get(port, &with("/state"), &format!("localhost:{port}"));
    assert_eq!(code, 200, "{state}");
    assert!(state.contains("\"amber_s\""), "{state}");
    // Without it, with a wrong one or one cut short: 403, for every path.
    for target in [
        "/",
        "/state",
        "/trails",
        "/nope",
        "/state?token=",
        "/state?token=0123",
    ] {
        let (code, body) = get(port, target, &host);
        assert_eq!(code, 403, "{target}: {body}");
        assert!(body.contains("token"), "{body}");
    }
    let wrong = format!("/state?token={}", "0".repeat(32));
    assert_eq!(get(port, &wrong, &host).0, 403);
    let (code, _) = post(port, "/speed", None, "f=5");
    assert_eq!(code, 403, "a pace change needs the token too");
    // DNS rebinding: another name in Host, or no port, or no Host at all. Another port with
    // a loopback name is a tunnel's (ssh -L 9000:127.0.0.1:PORT): served.
    let tunnel = format!("localhost:{}", port.wrapping_add(1));
    assert_eq!(get(port, &with("/state"), &tunnel).0, 200, "{tunnel}");
    for h in [
        format!("evil.example:{port}"),
        format!("127.0.0.1.evil.example:{port}"),
        "127.0.0.1".to_string(),
    ] {
        let (code, body) = get(port, &with("/state"), &h);
        assert_eq!(code, 403, "Host {h}: {body}");
        assert!(body.contains("Host"), "{body}");
    }
    let (code, _) = ask(port, &format!("GET {} HTTP/1.0\r\n\r\n", with("/state")));
    assert_eq!(code, 403, "no Host");
    // Another site's page posting a pace: refused by its Origin, even with the token.
    let speed = with("/speed");
    for o in [
        "http://evil.example",
        "null",
        &format!("http://evil.example:{port}"),
        &format!("https://127.0.0.1:{port}"),
    ] {
        let (code, body) = post(port, &speed, Some(o), "f=5");
        assert_eq!(code, 403, "Origin {o}: {body}");
    }
    // Every pace out of [0.01, 10000] (or not a number) is 400, with the range; the emulator
    // never sees it (f=1e-300 crashed it, f=1e-9 froze the fleet).
    let same = format!("http://127.0.0.1:{port}");
    for f in [
        "1e-300", "1e-9", "0.009", "0", "-1", "10001", "inf", "NaN", "abc", "",
    ] {
        let (code, body) = post(port, &speed, Some(&same), &format!("f={f}"));
        assert_eq!(code, 400, "f={f}: {body}");
        assert!(body.contains("[0.01, 10000]"), "{body}");
    }
    for f in ["0.01", "50", "10000"] {
        let (code, body) = post(port, &speed, Some(&same), &format!("f={f}"));
        assert_eq!(code, 200, "f={f}: {body}");
    }
    assert_eq!(
        post(port, &speed, None, "f=20").0,
        200,
        "a client without Origin (curl)"
    );
    // Loopback only: not reachable on the machine's other address.
    if let Some(ip) = non_loopback_address() {
        assert!(
            std::net::TcpStream::connect_timeout(&(ip, port).into(), Duration::from_secs(1))
                .is_err(),
            "reachable on {ip}"
        );
    }
    // A client that sends its request a byte at a time holds the server at most its
    // deadline (2 s): others are served after it, and the run's end is not held up.
    let slow = std::thread::spawn(move || {
        let mut c = std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
        let t0 = std::time::Instant::now();
        for b in b"GET /state HTTP/1.1\r\nHost: 127.0.0.1\r\nX: "
            .iter()
            .cycle()
            .take(40)
        {
            if c.write_all(&[*b]).is_err() {
                break;
            }
            std::thread::sleep(Duration::from_millis(300));
        }
        t0.elapsed()
    });
    std::thread::sleep(Duration::from_millis(200));
    let t0 = std::time::Instant::now();
    assert_eq!(get(port, &with("/state"), &host).0, 200);
    assert!(
        t0.elapsed() < Duration::from_secs(4),
        "waited {:?}",
        t0.elapsed()
    );
    assert!(
        slow.join().unwrap() < Duration::from_secs(6),
        "the slow client was cut off"
    );
    std::thread::sleep(Duration::from_millis(500));
    let mut run = live.run;
    assert!(
        run.try_wait().unwrap().is_none(),
        "the run survived every request"
    );
    signal(run.id() as i32, libc::SIGTERM);
    let (code, err, _) = finish(&mut run, Duration::from_secs(20));
    assert_eq!(code, Some(143), "{err}");
    let p = json(&out, "processes.json");
    assert_eq!(p["processes"][0]["name"], "emulator");
    assert_eq!(
        p["processes"][0]["exit_code"], 143,
        "the emulator ended by the signal, not a crash"
    );
    // Each run has its own token.
    let out2 = d.join("out2");
    let mut second = start_live(&f, &out2, &["--realtime=5"]);
    assert_ne!(second.token, token);
    signal(second.run.id() as i32, libc::SIGTERM);
    finish(&mut second.run, Duration::from_secs(20));
}

#[test]
fn a_pace_out_of_range_on_the_command_line_is_bad_input_in_both_modes() {
    let d = test_dir("safety-realtime");
    let f = scenario(&d, 5.0, 30.0, 4.0);
    for mode in [&[][..], &["--in-process"][..]] {
        for x in ["1e-300", "0.001", "0", "-2", "1e5", "inf", "NaN"] {
            let out = d.join(format!("out-{x}-{}", mode.len()));
            let o = Command::new(SHOAL)
                .arg("run")
                .arg(&f)
                .arg(format!("--realtime={x}"))
                .args(mode)
                .arg("--out")
                .arg(&out)
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "--realtime={x} {mode:?}: {err}");
            assert!(
                err.contains("--realtime") && err.contains("allowed [0.01, 10000] times real time"),
                "{err}"
            );
            assert!(!out.exists(), "nothing is written");
        }
    }
}

#[test]
fn a_busy_port_is_bad_input_before_anything_starts() {
    let d = test_dir("safety-port");
    let f = scenario(&d, 5.0, 30.0, 4.0);
    let busy = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let port = busy.local_addr().unwrap().port().to_string();
    let out = d.join("out");
    let t0 = Instant::now();
    let o = Command::new(SHOAL)
        .arg("run")
        .arg(&f)
        .args(["--view", "--port", &port, "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!("--port {port}"))
            && err.contains("in use")
            && err.contains("--port 0"),
        "{err}"
    );
    assert!(!out.exists(), "no folder");
    assert!(t0.elapsed() < Duration::from_secs(5), "refused at once");
    // No process of the run: none has the folder on its command line.
    let mine = out.display().to_string();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        if let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() {
            assert!(!cmdline(pid).contains(&mine), "process {pid} left");
        }
    }
}

#[test]
fn a_slow_pace_still_reports_hears_signals_and_can_be_undone_from_the_page() {
    let d = test_dir("safety-slow");
    // No broadcasts: windows of 64 ticks, 6.4 s of simulated time, 640 s of wall time at
    // 0.01x: each a single long pacing wait.
    let f = scenario(&d, 12.8, 1.0, 0.0);
    // A frozen emulator inside such a wait is still found stalled within the timeout.
    let out = d.join("stopped");
    let mut run = spawn(&f, &out, &["-q", "--realtime=0.01"], Stdio::null());
    let kids = children(run.id(), 4);
    std::thread::sleep(Duration::from_millis(2000));
    let emulator = *kids
        .iter()
        .find(|p| cmdline(**p).contains("__emulator"))
        .unwrap();
    signal(emulator as i32, libc::SIGSTOP);
    let (code, err, took) = finish(&mut run, Duration::from_secs(30));
    assert_eq!(code, Some(5), "{err}");
    assert!(err.contains("emulator") && err.contains("stalled"), "{err}");
    assert!(
        took < Duration::from_secs(6),
        "found in {took:?}, not after the 640 s wait"
    );
    assert_nothing_left(&out, &kids);
    // SIGTERM in such a wait ends the run at once, the emulator writing its outputs (it was
    // SIGKILLed after the grace before).
    let out = d.join("term");
    let mut run = spawn(&f, &out, &["-q", "--realtime=0.01"], Stdio::null());
    let kids = children(run.id(), 4);
    std::thread::sleep(Duration::from_millis(2000));
    signal(run.id() as i32, libc::SIGTERM);
    let (code, err, took) = finish(&mut run, Duration::from_secs(30));
    assert_eq!(code, Some(143), "{err}");
    assert!(took < Duration::from_secs(5), "{took:?}");
    let p = json(&out, "processes.json");
    assert_eq!(p["processes"][0]["exit_code"], 143, "{p}");
    let s = json(&out, "summary.json");
    assert!(
        s["sync_windows"].as_u64().is_some_and(|w| w >= 1),
        "the emulator wrote its part: {s}"
    );
    assert_nothing_left(&out, &kids);
    // In one process too.
    let out = d.join("inprocess");
    let mut run = spawn(
        &f,
        &out,
        &["-q", "--realtime=0.01", "--in-process"],
        Stdio::null(),
    );
    std::thread::sleep(Duration::from_millis(1500));
    signal(run.id() as i32, libc::SIGTERM);
    let (code, err, took) = finish(&mut run, Duration::from_secs(30));
    assert_eq!(code, Some(143), "{err}");
    assert!(took < Duration::from_secs(5), "{took:?}");
    assert!(out.join("summary.json").exists());
    // From the page: 0.01x, then 10000x in the middle of the first 640 s wait: done at once.
    let out = d.join("page");
    let live = start_live(&f, &out, &["--realtime=0.01"]);
    std::thread::sleep(Duration::from_millis(1500));
    let speed = format!("/speed?token={}", live.token);
    assert_eq!(post(live.port, &speed, None, "f=10000").0, 200);
    let mut run = live.run;
    let (code, err, took) = finish(&mut run, Duration::from_secs(30));
    assert_eq!(code, Some(0), "{err}");
    assert!(
        took < Duration::from_secs(10),
        "the new pace applied at once: {took:?}"
    );
    assert_whole(&out, 128);
}

// ---- Suspension (item 6) ----

/// Three times the 1 s stall timeout.
const SUSPEND: Duration = Duration::from_secs(3);

#[test]
fn ctrl_z_or_sigstop_of_the_job_for_longer_than_the_stall_timeout_then_fg_finishes_the_run() {
    let d = test_dir("safety-tstp");
    // 300 s at 20x: 15 s of wall time, with broadcasts.
    let f = scenario(&d, 300.0, 1.0, 4.0);
    let out = d.join("out");
    let mut run = spawn(&f, &out, &["-q", "--realtime=20"], Stdio::null());
    let kids = children(run.id(), 4);
    std::thread::sleep(Duration::from_millis(2000));
    let group = -(run.id() as i32);
    // SIGTSTP is what the terminal sends the job on Ctrl-Z; SIGSTOP cannot be caught.
    for sig in [libc::SIGTSTP, libc::SIGSTOP] {
        signal(group, sig);
        std::thread::sleep(Duration::from_millis(300));
        // The whole run is suspended, not only the launcher (the fleet ran on unwatched).
        for p in kids.iter().chain([&run.id()]) {
            assert_eq!(state(*p), Some('T'), "{}", cmdline(*p));
        }
        std::thread::sleep(SUSPEND);
        signal(group, libc::SIGCONT); // fg
        std::thread::sleep(Duration::from_millis(1000));
    }
    let (code, err, _) = finish(&mut run, Duration::from_secs(60));
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("stalled"), "{err}");
    assert_whole(&out, 3000);
    assert_nothing_left(&out, &kids);
}

#[test]
fn a_launcher_stopped_for_longer_than_the_stall_timeout_does_not_kill_its_emulator() {
    let d = test_dir("safety-stop");
    let f = scenario(&d, 300.0, 1.0, 4.0);
    let out = d.join("out");
    let mut run = spawn(&f, &out, &["-q", "--realtime=20"], Stdio::null());
    let kids = children(run.id(), 4);
    std::thread::sleep(Duration::from_millis(2000));
    // Three times: before, the launcher lost the race about one time in three to its own
    // reader of the emulator's lines.
    for _ in 0..3 {
        signal(run.id() as i32, libc::SIGSTOP);
        std::thread::sleep(SUSPEND);
        assert!(
            kids.iter().all(|p| state(*p) != Some('T')),
            "only the launcher was stopped"
        );
        signal(run.id() as i32, libc::SIGCONT);
        std::thread::sleep(Duration::from_millis(300));
    }
    let (code, err, _) = finish(&mut run, Duration::from_secs(60));
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("stalled"), "{err}");
    assert_whole(&out, 3000);
    assert_nothing_left(&out, &kids);
}

// ---- SIGHUP (item 7) ----

/// A pseudo-terminal: the run's stdout and stderr, as in a terminal, then hung up.
fn pty() -> (std::fs::File, std::fs::File) {
    use std::os::fd::FromRawFd;
    let (mut master, mut slave) = (0, 0);
    // SAFETY: openpty writes two new descriptors; no name, termios or size is given.
    let r = unsafe {
        libc::openpty(
            &mut master,
            &mut slave,
            std::ptr::null_mut(),
            std::ptr::null(),
            std::ptr::null(),
        )
    };
    assert_eq!(r, 0, "openpty: {}", std::io::Error::last_os_error());
    // SAFETY: both descriptors were just opened and are ours alone.
    unsafe {
        (
            std::fs::File::from_raw_fd(master),
            std::fs::File::from_raw_fd(slave),
        )
    }
}

#[test]
fn sighup_ends_a_run_as_sigterm_does_even_with_its_terminal_gone() {
    let d = test_dir("safety-hup");
    let f = scenario(&d, 600.0, 30.0, 4.0);
    // To the launcher only, and to the whole job (as a closing terminal does).
    for group in [false, true] {
        let out = d.join(format!("out-{group}"));
        let mut run = spawn(&f, &out, &["-q", "--realtime=10"], Stdio::null());
        let kids = children(run.id(), 4);
        std::thread::sleep(Duration::from_millis(1500));
        let to = if group {
            -(run.id() as i32)
        } else {
            run.id() as i32
        };
        signal(to, libc::SIGHUP);
        let (code, err, _) = finish(&mut run, Duration::from_secs(20));
        assert_eq!(code, Some(129), "group {group}: {err}");
        assert!(err.contains("interrupted (SIGHUP)"), "{err}");
        let s = json(&out, "summary.json");
        assert_eq!(s["completed"], false);
        assert_eq!(
            s["dead_nodes"],
            serde_json::json!([]),
            "the run's end is no death"
        );
        for n in ["v0", "v1", "target"] {
            assert_eq!(s["nodes"][n]["process"], "finished", "{n}");
        }
        assert!(out.join("fig-trajectories.svg").exists() && out.join("replay.html").exists());
        assert_nothing_left(&out, &kids);
    }
    // A real hang-up: stdout and stderr on a terminal (a progress line, the table at the
    // end), the terminal closed, then SIGHUP to the job. Writes to it fail (EIO), which
    // must not end the run before its summary.
    for in_process in [false, true] {
        let out = d.join(format!("tty-{in_process}"));
        let (master, slave) = pty();
        let mut cmd = Command::new(SHOAL);
        cmd.arg("run")
            .arg(&f)
            .arg("--out")
            .arg(&out)
            .arg("--realtime=10")
            .stdin(Stdio::null())
            .stdout(slave.try_clone().unwrap())
            .stderr(slave);
        if in_process {
            cmd.arg("--in-process");
        }
        std::os::unix::process::CommandExt::process_group(&mut cmd, 0);
        sighup_default(&mut cmd);
        let mut run = Run(cmd.spawn().unwrap());
        drop(cmd); // our copies of the terminal's slave end
        let kids = if in_process {
            vec![]
        } else {
            children(run.id(), 4)
        };
        // Read the terminal a while (as a terminal shows it), then close it.
        let reader = std::thread::spawn(move || {
            let mut m = master;
            let mut buf = [0u8; 4096];
            let t0 = Instant::now();
            let mut seen = Vec::new();
            while t0.elapsed() < Duration::from_millis(1500) {
                match m.read(&mut buf) {
                    Ok(n) if n > 0 => seen.extend_from_slice(&buf[..n]),
                    _ => break,
                }
            }
            String::from_utf8_lossy(&seen).into_owned()
        });
        let shown = reader.join().unwrap();
        assert!(
            shown.contains("real time"),
            "a progress line on the terminal: {shown:?}"
        );
        signal(-(run.id() as i32), libc::SIGHUP);
        let t0 = Instant::now();
        let status = loop {
            if let Some(s) = run.try_wait().unwrap() {
                break s;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(20),
                "the run did not end"
            );
            std::thread::sleep(Duration::from_millis(20));
        };
        assert_eq!(
            status.code(),
            Some(129),
            "in process {in_process}: {status}"
        );
        let s = json(&out, "summary.json");
        assert_eq!(s["completed"], false);
        assert!(out.join("processes.json").exists());
        assert!(!out.join(".shoal.lock").exists(), "stale lock");
        if !in_process {
            assert_nothing_left(&out, &kids);
        }
    }
}

#[test]
fn a_sweep_stopped_by_a_signal_says_what_it_kept_and_resumes() {
    let d = test_dir("safety-sweep");
    for (sig, code, name) in [(libc::SIGINT, 130, "SIGINT"), (libc::SIGHUP, 129, "SIGHUP")] {
        let out = d.join(format!("sweep-{name}"));
        // Three fleets, one at a time, of about 1.5 s each.
        let args = |extra: &[&str]| {
            let mut c = Command::new(SHOAL);
            c.arg("sweep")
                .arg(thesis_scenario("fig4-ring-5-lines"))
                .args(["--kc", "0.2,0.3,0.4", "--set", "sim.duration_s=8000"])
                .args(["--in-process", "--jobs", "1", "--out"])
                .arg(&out)
                .args(extra)
                .stdout(Stdio::piped())
                .stderr(Stdio::piped());
            std::os::unix::process::CommandExt::process_group(&mut c, 0);
            sighup_default(&mut c);
            c
        };
        let mut sweep = Run(args(&[]).spawn().unwrap());
        let first = out.join("runs/p0000/s1/done.json");
        let t0 = Instant::now();
        while !first.exists() {
            assert!(t0.elapsed() < Duration::from_secs(60), "no fleet finished");
            std::thread::sleep(Duration::from_millis(20));
        }
        std::thread::sleep(Duration::from_millis(200));
        signal(sweep.id() as i32, sig);
        let (got, err, took) = finish(&mut sweep, Duration::from_secs(20));
        assert_eq!(got, Some(code), "{err}");
        assert!(took < Duration::from_secs(5), "stopped at once: {took:?}");
        assert!(
            err.contains(&format!("interrupted by {name}"))
                && err.contains("of 3 fleets are done and kept in")
                && err.contains("done.json"),
            "{err}"
        );
        let resume = err
            .lines()
            .find(|l| l.trim_start().starts_with("shoal sweep"))
            .unwrap_or_else(|| panic!("no command to resume: {err}"))
            .trim()
            .to_string();
        assert!(resume.ends_with("--resume"), "{resume}");
        assert!(!out.join(".shoal.lock").exists(), "stale lock");
        // The fleet the signal stopped is not done; its `shoal run` is gone.
        assert!(!out.join("runs/p0002/s1/done.json").exists());
        // The printed command resumes it (the same arguments; only the executable's path
        // differs here).
        let again = Command::new(SHOAL)
            .args(resume.split_whitespace().skip(1))
            .output()
            .unwrap();
        let err2 = String::from_utf8_lossy(&again.stderr);
        assert!(again.status.success(), "{err2}");
        assert!(
            err2.contains("resuming:") && err2.contains("of 3 fleets already done"),
            "{err2}"
        );
        assert!(out.join("sweep.md").exists());
    }
}
