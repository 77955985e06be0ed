//! Issue 24: hostile or mistaken input that used to hang, exhaust memory or fill the disk is
//! refused at once (exit 2, located, short), and a full disk is an error that names the file.

mod common;

use common::{unique_out, TestDir, SHOAL};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn shipped(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios")
        .join(name)
}

/// `shoal ARGS`, killed if it has not ended within `limit` (the old behaviour hung).
fn shoal_within(args: &[&std::ffi::OsStr], limit: Duration) -> Output {
    let mut child = Command::new(SHOAL)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("shoal {args:?} did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_fifo_a_device_or_a_huge_file_as_the_scenario_is_refused_without_waiting() {
    let d = TestDir::new("safety-files");
    let fifo = d.0.join("scenario.toml");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: mkfifo on a path of our own.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    let huge = d.0.join("huge.toml");
    let f = std::fs::File::create(&huge).unwrap();
    f.set_len(17 << 20).unwrap();
    for (file, says) in [
        (fifo.as_path(), "not a regular file"),
        (Path::new("/dev/zero"), "not a regular file"),
        (huge.as_path(), "larger than 16 MiB"),
    ] {
        for cmd in ["check", "run"] {
            let o = shoal_within(&[cmd.as_ref(), file.as_os_str()], Duration::from_secs(20));
            assert_eq!(
                o.status.code(),
                Some(2),
                "{cmd} {}: {}",
                file.display(),
                stderr(&o)
            );
            let e = stderr(&o);
            assert!(
                e.contains(&format!("{}: cannot read: {says}", file.display())),
                "{e}"
            );
        }
    }
}

/// `shoal check scenarios/two-lines.toml --set SET`, within 10 s.
fn check_two_lines_with(set: &str) -> Output {
    let two = shipped("two-lines.toml");
    shoal_within(
        &[
            "check".as_ref(),
            two.as_os_str(),
            "--set".as_ref(),
            set.as_ref(),
        ],
        Duration::from_secs(10),
    )
}

#[test]
fn a_huge_dotted_set_key_is_refused_at_once_and_not_echoed_in_full() {
    let key = vec!["a"; 12_000].join(".");
    let set = format!("{key}=1");
    let o = check_two_lines_with(&set);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("a key has at most 16 dotted parts"), "{e}");
    assert!(
        e.len() < 600,
        "the key is not echoed in full: {} bytes",
        e.len()
    );
    // A 300-digit number is shortened too.
    let digits = "9".repeat(300);
    let set = format!("channel.loss={digits}");
    let o = check_two_lines_with(&set);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).len() < 600, "{}", stderr(&o));
}

#[test]
fn a_tick_typo_is_refused_and_a_huge_run_needs_allow_large() {
    let two = shipped("two-lines.toml");
    let o = shoal_within(
        &[
            "check".as_ref(),
            two.as_os_str(),
            "--set".as_ref(),
            "sim.tick_s=1e-9".as_ref(),
        ],
        Duration::from_secs(10),
    );
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("sim.tick_s: 1e-9 s gives 6.000e11 ticks") && e.contains("at most 1e9 ticks"),
        "{e}"
    );
    // shoal check states the size; a normal scenario is well within the limits.
    let o = shoal_within(
        &["check".as_ref(), two.as_os_str()],
        Duration::from_secs(10),
    );
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("expected size: 6000 ticks, outputs about 4."),
        "{out}"
    );
    // A month at a 10 ms tick: 2.6e8 ticks, about 230 GB of traces. check warns, run refuses
    // before it makes a folder, and --allow-large is the way past (not run here).
    let long = [
        "--set",
        "sim.tick_s=0.01",
        "--set",
        "sim.duration_s=2592000",
    ];
    let mut args: Vec<&std::ffi::OsStr> = vec!["check".as_ref(), two.as_os_str()];
    args.extend(long.iter().map(|a| std::ffi::OsStr::new(*a)));
    let o = shoal_within(&args, Duration::from_secs(10));
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("warning: this run would be large: outputs about"),
        "{out}"
    );
    let dir = unique_out("safety-large");
    args[0] = "run".as_ref();
    args.extend(["--out".as_ref(), dir.as_os_str()]);
    let o = shoal_within(&args, Duration::from_secs(10));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("or give --allow-large"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.exists(), "nothing was made");
    // A sweep of such fleets is refused before it makes its folder, the same way.
    let sweep_out = unique_out("safety-large-sweep");
    let ring = shipped("thesis/fig4-05-parallel-lines.toml");
    let mut args: Vec<&std::ffi::OsStr> = vec!["sweep".as_ref(), ring.as_os_str()];
    args.extend(long.iter().map(|a| std::ffi::OsStr::new(*a)));
    args.extend(
        [
            "--kc",
            "0.2",
            "--seeds",
            "1",
            "--vary",
            "coordination.policy.type=event",
            "--out",
        ]
        .iter()
        .map(|a| std::ffi::OsStr::new(*a)),
    );
    args.push(sweep_out.as_os_str());
    let o = shoal_within(&args, Duration::from_secs(20));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("or give --allow-large"),
        "{}",
        stderr(&o)
    );
    assert!(!sweep_out.exists(), "nothing was made");
}

/// A full disk (a 256 kB tmpfs: needs root to mount, which CI has): every mode ends with an
/// error that names the file, no panic, and summary.json is never left cut or empty.
#[test]
fn a_full_disk_is_an_error_naming_the_file() {
    // SAFETY: geteuid cannot fail.
    if unsafe { libc::geteuid() } != 0 {
        assert!(
            std::env::var("CI").is_err(),
            "CI runs as root: this test must run there"
        );
        eprintln!("skipped: mounting a small tmpfs needs root");
        return;
    }
    let d = TestDir::new("safety-full");
    let mnt = d.0.join("disk");
    std::fs::create_dir_all(&mnt).unwrap();
    let ok = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=256k", "tmpfs"])
        .arg(&mnt)
        .status()
        .unwrap();
    assert!(ok.success(), "mount tmpfs");
    struct Unmount(PathBuf);
    impl Drop for Unmount {
        fn drop(&mut self) {
            let _ = Command::new("umount").arg(&self.0).status();
        }
    }
    let _unmount = Unmount(mnt.clone());
    for mode in [&[][..], &["--in-process"][..]] {
        let out = mnt.join(if mode.is_empty() { "multi" } else { "inproc" });
        let o = Command::new(SHOAL)
            .arg("run")
            .arg(shipped("two-lines.toml"))
            .args(["-q", "--out"])
            .arg(&out)
            .args(mode)
            .output()
            .unwrap();
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{mode:?}: {e}");
        assert!(!e.contains("panicked"), "{e}");
        assert!(e.contains("No space left on device"), "{e}");
        for line in e.lines().filter(|l| l.contains("No space left")) {
            assert!(
                line.contains(".csv: ")
                    || line.contains(".f64: ")
                    || line.contains(".svg: ")
                    || line.contains(".json: ")
                    || line.contains(".html: ")
                    || line.contains(".bin: "),
                "names its file: {line}"
            );
        }
        // summary.json is whole, or absent (the run stopped at the first file it could not
        // write, named above): never cut or empty.
        let summary = out.join("summary.json");
        if let Ok(text) = std::fs::read_to_string(&summary) {
            serde_json::from_str::<serde_json::Value>(&text).expect("a whole summary.json");
        }
        let left: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .flatten()
            .map(|f| f.file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp-"))
            .collect();
        assert!(left.is_empty(), "temporary files left: {left:?}");
        let _ = std::fs::remove_dir_all(&out);
    }
}
