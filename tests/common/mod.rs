//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

pub const SHOAL: &str = env!("CARGO_BIN_EXE_shoal");

/// A fresh output folder, unique per process and call (tests run in parallel and share
/// scenarios).
pub fn unique_out(tag: &str) -> PathBuf {
    static RUNS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let n = RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let out = std::env::temp_dir().join(format!("shoal-{tag}-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    out
}

/// A shipped scenario of `scenarios/thesis/`.
pub fn thesis_scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenarios/thesis")
        .join(format!("{name}.toml"))
}

/// `shoal run` of a thesis scenario into a fresh folder, which must succeed; the folder,
/// removed when the test is done with it (even when the test fails).
pub fn run_thesis(scenario: &str, extra: &[&str]) -> TestDir {
    let out = TestDir(unique_out(scenario));
    let o = Command::new(SHOAL)
        .arg("run")
        .arg(thesis_scenario(scenario))
        .arg("-q")
        .arg("--out")
        .arg(&out.0)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{scenario}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

pub fn read_summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}

/// The rows of a run's `links.csv`, each by its column names.
pub fn read_links(out: &Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let text = std::fs::read_to_string(out.join("links.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|l| {
            let cells: Vec<&str> = l.split(',').collect();
            assert_eq!(cells.len(), header.len(), "{l}");
            header
                .iter()
                .zip(cells)
                .map(|(h, c)| (h.to_string(), c.to_string()))
                .collect()
        })
        .collect()
}

/// The row of `links.csv` of the link `src` → `dst`.
pub fn link(out: &Path, src: &str, dst: &str) -> std::collections::BTreeMap<String, String> {
    read_links(out)
        .into_iter()
        .find(|r| r["src"] == src && r["dst"] == dst)
        .unwrap_or_else(|| panic!("no row {src} -> {dst} in links.csv"))
}

/// A test's own folder, removed when the test ends (even when it fails).
pub struct TestDir(pub PathBuf);

impl TestDir {
    pub fn new(name: &str) -> Self {
        let d = std::env::temp_dir().join(format!("shoal-test-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        TestDir(d)
    }
}

impl std::ops::Deref for TestDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<std::ffi::OsStr> for TestDir {
    fn as_ref(&self) -> &std::ffi::OsStr {
        self.0.as_os_str()
    }
}

impl AsRef<Path> for TestDir {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for TestDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A fresh, empty [`TestDir`] unique to this process and call.
pub fn test_dir(tag: &str) -> TestDir {
    let d = unique_out(tag);
    std::fs::create_dir_all(&d).unwrap();
    TestDir(d)
}
