//! Pacing a run to the wall clock (`--realtime`, the live view's pace buttons): the one rule
//! both execution modes use.

use std::time::{Duration, Instant};

/// Simulated time `sim_anchor_s` was due at wall time `wall_anchor`, at `factor` times real
/// time (None: as fast as the machine allows).
#[derive(Debug, Clone, Copy)]
pub struct Pacer {
    wall_anchor: Instant,
    sim_anchor_s: f64,
    factor: Option<f64>,
}

impl Pacer {
    pub fn new(factor: Option<f64>) -> Self {
        Self {
            wall_anchor: Instant::now(),
            sim_anchor_s: 0.0,
            factor,
        }
    }
    /// The pace now (None: unpaced).
    pub fn factor(&self) -> Option<f64> {
        self.factor
    }
    /// Change the pace from simulated time `t_now_s` on.
    pub fn retime(&mut self, t_now_s: f64, factor: f64) {
        *self = Self {
            wall_anchor: Instant::now(),
            sim_anchor_s: t_now_s,
            factor: Some(factor),
        };
    }
    /// How long [`Pacer::wait_until`] would sleep now for simulated time `t_s` (zero unpaced).
    pub fn due_in(&self, t_s: f64) -> Duration {
        match self.factor {
            Some(f) => Duration::from_secs_f64(((t_s - self.sim_anchor_s) / f).max(0.0))
                .saturating_sub(self.wall_anchor.elapsed()),
            None => Duration::ZERO,
        }
    }
    /// Sleep until simulated time `t_s` is due.
    pub fn wait_until(&self, t_s: f64) {
        let wait = self.due_in(t_s);
        if !wait.is_zero() {
            std::thread::sleep(wait);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_paced_run_waits_for_its_time_and_an_unpaced_one_does_not() {
        let start = Instant::now();
        Pacer::new(None).wait_until(1e6);
        assert!(start.elapsed() < Duration::from_millis(100));
        let p = Pacer::new(Some(100.0));
        p.wait_until(2.0); // 2 s of simulated time at 100x: 20 ms
        assert!(start.elapsed() >= Duration::from_millis(20));
    }
}
