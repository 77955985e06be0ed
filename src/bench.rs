//! `shoal bench`: placeholder replaced below.
#[derive(clap::Args)]
pub struct BenchArgs {}
pub fn run(_a: &BenchArgs) -> i32 {
    1
}
