//! /dev/shm shared between users (issue 24, item 9): each user's runs keep every iceoryx2 file
//! in their own root, `/dev/shm/shoal-iox2-<uid>` (mode 0700); two users' fleets run at once;
//! a root folder that is another user's, a symbolic link, or open to others is refused with
//! exit 2 before anything starts.
//!
//! A second user is needed: as root (CI), the test makes `shoaltest2` if it is missing and
//! runs its fleet with `setpriv`. Not root: the tests say why they skip, except under CI=true,
//! where they must run.

mod common;

use common::{test_dir, SHOAL};
use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::Mutex;

const USER: &str = "shoaltest2";

/// The tests that change the second user's root folder take turns.
static SECOND_USER_ROOT: Mutex<()> = Mutex::new(());

/// The second user's uid and gid, made if missing; None (with the reason printed) when this
/// test cannot be root. Under CI it must be.
fn second_user() -> Option<(u32, u32)> {
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        let why = "not root: a second user's fleet needs root to make the user and run as it";
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "{why}, and CI=true: this test must run"
        );
        eprintln!("skipped: {why}");
        return None;
    }
    let id = |flag: &str| -> Option<u32> {
        let o = Command::new("id").args([flag, USER]).output().ok()?;
        String::from_utf8_lossy(&o.stdout).trim().parse().ok()
    };
    if id("-u").is_none() {
        let o = Command::new("useradd").args(["-M", USER]).output().unwrap();
        assert!(
            o.status.success() || id("-u").is_some(),
            "useradd -M {USER}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    Some((id("-u").unwrap(), id("-g").unwrap()))
}

fn root_of(uid: u32) -> PathBuf {
    PathBuf::from(format!("/dev/shm/shoal-iox2-{uid}"))
}

/// Two vehicles and a target, `duration` s at tick 0.1 s.
fn scenario(dir: &Path, duration: f64) -> PathBuf {
    let mut s = format!(
        "name = \"shm\"\nseed = 1\n[sim]\nduration_s = {duration:?}\ntick_s = 0.1\n[channel]\ncollisions = false\n"
    );
    for i in 0..2 {
        let y = 40.0 * i as f64;
        s += &format!("[[vehicle]]\nname = \"v{i}\"\nposition_m = [0.0, {:?}]\nspeed_mps = 0.5\npath = {{ type = \"line\", start_m = [0.0, {y:?}], end_m = [100.0, {y:?}] }}\nbroadcast_period_s = 1.0\n", y + 2.0);
    }
    s += "[[target]]\nname = \"target\"\nposition_m = [300.0, 50.0]\nvelocity_mps = [0.05, 0.05]\nbroadcast_period_s = 1.0\n";
    let p = dir.join("s.toml");
    std::fs::write(&p, s).unwrap();
    p
}

/// `shoal run` of `file` into `out`, as `user` (uid, gid) when given.
fn shoal_run(user: Option<(u32, u32)>, file: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = match user {
        Some((uid, gid)) => {
            let mut c = Command::new("setpriv");
            c.arg(format!("--reuid={uid}"))
                .arg(format!("--regid={gid}"))
                .arg("--clear-groups")
                .arg(SHOAL);
            c
        }
        None => Command::new(SHOAL),
    };
    c.arg("run")
        .arg(file)
        .arg("--out")
        .arg(out)
        .args(["-q", "--no-plots"])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

/// A folder the second user may write (its outputs), in a test folder of ours.
fn folder_for(dir: &Path, name: &str, (uid, gid): (u32, u32)) -> PathBuf {
    let d = dir.join(name);
    std::fs::create_dir_all(&d).unwrap();
    std::os::unix::fs::chown(&d, Some(uid), Some(gid)).unwrap();
    d
}

/// Entries of /dev/shm itself that a run with launcher `pid` made.
fn shm_files_of(pid: u32) -> Vec<String> {
    let tag = format!("iox2_shoal_{pid}_");
    std::fs::read_dir("/dev/shm")
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(&tag))
        .collect()
}

#[test]
fn two_users_fleets_run_at_once_each_in_a_root_of_its_own() {
    let Some(second) = second_user() else { return };
    let _turn = SECOND_USER_ROOT.lock().unwrap_or_else(|e| e.into_inner());
    let d = test_dir("shm-two-users");
    std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o755)).unwrap();
    let file = scenario(&d, 20.0);
    let theirs = folder_for(&d, "theirs", second);
    // Whatever a test before left as the second user's root goes (as a new user would find).
    let _ = std::fs::remove_dir_all(root_of(second.0));
    // Paced, so that both fleets run at the same time for a while (2 s each).
    let mut a = shoal_run(None, &file, &d.join("ours"), &["--realtime=10"])
        .spawn()
        .unwrap();
    let mut b = shoal_run(Some(second), &file, &theirs.join("run"), &["--realtime=10"])
        .spawn()
        .unwrap();
    // While they run: nothing of either run directly in /dev/shm, each root its user's, 0700.
    std::thread::sleep(std::time::Duration::from_millis(1200));
    // setpriv executes shoal in its own process: b's pid is the second launcher's.
    let pid_b = b.id();
    for pid in [a.id(), pid_b] {
        assert_eq!(
            shm_files_of(pid),
            Vec::<String>::new(),
            "files of launcher {pid} in /dev/shm"
        );
    }
    for (uid, who) in [(0, "root"), (second.0, USER)] {
        let md = std::fs::symlink_metadata(root_of(uid)).unwrap();
        assert!(md.is_dir(), "{who}'s root");
        assert_eq!(md.uid(), uid, "{who}'s root is theirs");
        assert_eq!(md.mode() & 0o777, 0o700, "{who}'s root is 0700");
    }
    // The second user cannot look into root's runs.
    let peek = Command::new("setpriv")
        .arg(format!("--reuid={}", second.0))
        .arg(format!("--regid={}", second.1))
        .args(["--clear-groups", "ls", &root_of(0).display().to_string()])
        .output()
        .unwrap();
    assert!(
        !peek.status.success(),
        "{USER} could list root's iceoryx2 root"
    );
    let (oa, ob) = (a.wait().unwrap(), b.wait().unwrap());
    let err = |c: &mut std::process::Child| {
        let mut s = String::new();
        use std::io::Read;
        c.stderr.take().unwrap().read_to_string(&mut s).unwrap();
        s
    };
    let (ea, eb) = (err(&mut a), err(&mut b));
    assert!(oa.success(), "root's fleet: {ea}");
    assert!(ob.success(), "{USER}'s fleet: {eb}");
    for out in [d.join("ours"), theirs.join("run")] {
        assert!(out.join("summary.json").is_file(), "{}", out.display());
    }
    // Each run removed its own root.
    for uid in [0, second.0] {
        let left: Vec<_> = std::fs::read_dir(root_of(uid))
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .filter(|n| {
                let n = n.to_string_lossy();
                n.starts_with(&format!("{}_", a.id())) || n.starts_with(&format!("{pid_b}_"))
            })
            .collect();
        assert!(
            left.is_empty(),
            "left in {}: {left:?}",
            root_of(uid).display()
        );
    }
}

/// The second user's run, with its root folder made by `make` beforehand: must be refused.
fn refused_with(make: impl FnOnce(&Path, (u32, u32)) -> Option<PathBuf>, expect: &str) {
    let Some(second) = second_user() else { return };
    let _turn = SECOND_USER_ROOT.lock().unwrap_or_else(|e| e.into_inner());
    let d = test_dir(&format!(
        "shm-refused-{}",
        expect.split_whitespace().next().unwrap()
    ));
    std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o755)).unwrap();
    let file = scenario(&d, 1.0);
    let theirs = folder_for(&d, "theirs", second);
    let root = root_of(second.0);
    let _ = std::fs::remove_file(&root);
    let _ = std::fs::remove_dir_all(&root);
    let extra = make(&root, second);
    let o: Output = shoal_run(Some(second), &file, &theirs.join("run"), &[])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    let _ = std::fs::remove_file(&root);
    let _ = std::fs::remove_dir_all(&root);
    if let Some(x) = extra {
        let _ = std::fs::remove_dir_all(x);
    }
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&root.display().to_string()) && err.contains(expect),
        "{err}"
    );
    assert!(err.contains("refused"), "{err}");
    // Refused before anything started: no run folder.
    assert!(!theirs.join("run").exists(), "a run folder was made");
}

#[test]
fn a_root_folder_made_by_another_user_is_refused() {
    refused_with(
        |root, _| {
            // Root made it first (0700 even): the second user must not use it.
            std::fs::create_dir(root).unwrap();
            std::fs::set_permissions(root, std::fs::Permissions::from_mode(0o700)).unwrap();
            None
        },
        "belongs to uid 0",
    );
}

#[test]
fn a_symlinked_root_folder_is_refused() {
    refused_with(
        |root, (uid, gid)| {
            // A link to a folder the victim owns (so only the link gives it away).
            let target = PathBuf::from(format!("{}-target", root.display()));
            let _ = std::fs::remove_dir_all(&target);
            std::fs::create_dir(&target).unwrap();
            std::os::unix::fs::chown(&target, Some(uid), Some(gid)).unwrap();
            std::fs::set_permissions(&target, std::fs::Permissions::from_mode(0o700)).unwrap();
            std::os::unix::fs::symlink(&target, root).unwrap();
            Some(target)
        },
        "symbolic link",
    );
}

#[test]
fn a_root_folder_open_to_others_is_refused() {
    refused_with(
        |root, (uid, gid)| {
            std::fs::create_dir(root).unwrap();
            std::os::unix::fs::chown(root, Some(uid), Some(gid)).unwrap();
            std::fs::set_permissions(root, std::fs::Permissions::from_mode(0o777)).unwrap();
            None
        },
        "mode 0777",
    );
}

/// An external node's services are iceoryx2's `ipc::Service` (every language's bindings open
/// them): their shared memory lies directly in /dev/shm, under the run's prefix. All of it is
/// private to the user, iceoryx2's node counter too (it makes that one writable by all), and
/// the root handed to the external process is in the user's own folder. No second user needed.
#[test]
fn an_external_nodes_shared_memory_in_dev_shm_is_private() {
    let d = test_dir("shm-external");
    let seen = d.join("seen.txt");
    // The external "process" looks at the run's files, then fails (the run goes on without it).
    let look = format!(
        "echo \"root $SHOAL_IOX2_ROOT\" > {0}; for f in /dev/shm/\"$SHOAL_IOX2_PREFIX\"*; do stat -c '%a %n' \"$f\" >> {0}; done; exit 1",
        seen.display()
    );
    let file = d.join("s.toml");
    std::fs::write(
        &file,
        format!(
            "name = \"ext\"\nseed = 1\n[sim]\nduration_s = 1.0\ntick_s = 0.1\n[[vehicle]]\nname = \"v1\"\nposition_m = [0.0, 0.0]\npath = {{ type = \"line\", start_m = [0.0, 0.0], end_m = [100.0, 0.0] }}\n[[vehicle]]\nname = \"x\"\nposition_m = [0.0, 10.0]\npath = {{ type = \"line\", start_m = [0.0, 10.0], end_m = [100.0, 10.0] }}\nexternal = {{ kind = \"controller\", command = [\"sh\", \"-c\", {look:?}], timeout_s = 10.0 }}\n"
        ),
    )
    .unwrap();
    let o = shoal_run(None, &file, &d.join("run"), &[])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(3),
        "the external node fails, the run goes on: {err}"
    );
    let seen = std::fs::read_to_string(&seen).unwrap();
    // SAFETY: geteuid has no preconditions.
    let uid = unsafe { libc::geteuid() };
    let root = seen.lines().next().unwrap();
    assert!(
        root.starts_with(&format!("root /dev/shm/shoal-iox2-{uid}/")),
        "{seen}"
    );
    let files: Vec<&str> = seen.lines().skip(1).collect();
    assert!(
        files.iter().any(|l| l.ends_with(".global_mgmt")),
        "iceoryx2's node counter: {seen}"
    );
    for l in &files {
        assert!(l.starts_with("600 "), "not private: {l}\n{seen}");
    }
}
