//! Pacing a run to the wall clock (`--realtime`, the live view's pace buttons): the one rule
//! both execution modes use, and the one range of pace factors every input is held to.

use std::time::{Duration, Instant};

/// The slowest pace a run may be given, times real time (`--realtime`, `POST /speed`).
pub const MIN_FACTOR: f64 = 0.01;
/// The fastest pace a run may be given, times real time.
pub const MAX_FACTOR: f64 = 10_000.0;

/// Is `f` a pace factor a run may be given: finite, in [`MIN_FACTOR`, `MAX_FACTOR`]?
pub fn factor_in_range(f: f64) -> bool {
    f.is_finite() && (MIN_FACTOR..=MAX_FACTOR).contains(&f)
}

/// The range of pace factors, for error messages.
pub fn factor_range() -> String {
    format!("allowed [{MIN_FACTOR}, {MAX_FACTOR}] times real time")
}

/// Pacing sleeps in slices no longer than this, so that a slow pace (0.01x paces a 6.4 s
/// window for 640 s) still hears signals, takes a new pace and tells the watchdog it lives.
pub const PACING_SLICE: Duration = Duration::from_millis(100);

/// A sleep that overran by more than this was a suspension of the process, not a late wake-up.
pub const SUSPENDED: Duration = Duration::from_secs(1);

/// Simulated time `sim_anchor_s` was due at wall time `wall_anchor`, at `factor` times real
/// time (None: as fast as the machine allows).
#[derive(Debug, Clone, Copy)]
pub struct Pacer {
    wall_anchor: Instant,
    sim_anchor_s: f64,
    factor: Option<f64>,
}

impl Pacer {
    /// A pacer at `factor` (held to the allowed range: callers check their input first).
    pub fn new(factor: Option<f64>) -> Self {
        Self {
            wall_anchor: Instant::now(),
            sim_anchor_s: 0.0,
            factor: factor.map(|f| f.clamp(MIN_FACTOR, MAX_FACTOR)),
        }
    }
    /// The pace now (None: unpaced).
    pub fn factor(&self) -> Option<f64> {
        self.factor
    }
    /// Change the pace from now on; the run has reached simulated time `t_now_s`. The new pace
    /// starts from where the old one had got to (a pace changed in the middle of a long wait
    /// takes effect at once), and never from ahead of the run.
    pub fn retime(&mut self, t_now_s: f64, factor: f64) {
        let reached = match self.factor {
            Some(f) => self.sim_anchor_s + self.wall_anchor.elapsed().as_secs_f64() * f,
            None => t_now_s,
        };
        *self = Self {
            wall_anchor: Instant::now(),
            sim_anchor_s: reached.min(t_now_s),
            factor: Some(factor.clamp(MIN_FACTOR, MAX_FACTOR)),
        };
    }
    /// Start counting again from simulated time `t_now_s` now (after the process was
    /// suspended: the run does not race to catch up on the time it was stopped).
    pub fn restart_at(&mut self, t_now_s: f64) {
        self.wall_anchor = Instant::now();
        self.sim_anchor_s = t_now_s;
    }
    /// How long [`Pacer::wait_until`] would sleep now for simulated time `t_s` (zero unpaced).
    pub fn due_in(&self, t_s: f64) -> Duration {
        match self.factor {
            Some(f) => Duration::try_from_secs_f64(((t_s - self.sim_anchor_s) / f).max(0.0))
                .unwrap_or(Duration::MAX)
                .saturating_sub(self.wall_anchor.elapsed()),
            None => Duration::ZERO,
        }
    }
    /// Sleep for `d`, part of a wait for a due time. Had the process been stopped meanwhile
    /// (Ctrl-Z, SIGSTOP: the sleep overran by more than [`SUSPENDED`]), the time it was
    /// stopped is not owed: the run goes on at its pace instead of racing to catch up.
    pub fn sleep(&mut self, d: Duration) {
        let t0 = Instant::now();
        std::thread::sleep(d);
        let over = t0.elapsed().saturating_sub(d);
        if over > SUSPENDED {
            self.wall_anchor += over;
        }
    }
    /// Sleep until simulated time `t_s` is due, in slices of at most [`PACING_SLICE`]; before
    /// each, `go_on(slice)` may stop the wait (false: a signal came).
    pub fn wait_until_or(&mut self, t_s: f64, mut go_on: impl FnMut(Duration) -> bool) -> bool {
        loop {
            let wait = self.due_in(t_s);
            if wait.is_zero() {
                return true;
            }
            let slice = wait.min(PACING_SLICE);
            if !go_on(slice) {
                return false;
            }
            self.sleep(slice);
        }
    }
    /// Sleep until simulated time `t_s` is due.
    pub fn wait_until(&mut self, t_s: f64) {
        self.wait_until_or(t_s, |_| true);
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
        let mut p = Pacer::new(Some(100.0));
        p.wait_until(2.0); // 2 s of simulated time at 100x: 20 ms
        assert!(start.elapsed() >= Duration::from_millis(20));
    }

    #[test]
    fn factors_out_of_range_are_refused_and_never_overflow_a_wait() {
        for f in [
            0.0,
            -1.0,
            1e-300,
            1e-9,
            0.009,
            10_001.0,
            f64::NAN,
            f64::INFINITY,
        ] {
            assert!(!factor_in_range(f), "{f}");
        }
        for f in [MIN_FACTOR, 1.0, MAX_FACTOR] {
            assert!(factor_in_range(f), "{f}");
        }
        // Held to the range, and a far time saturates instead of panicking.
        let p = Pacer::new(Some(1e-300));
        assert_eq!(p.factor(), Some(MIN_FACTOR));
        assert!(p.due_in(f64::MAX) > Duration::from_secs(1_000_000));
    }

    #[test]
    fn a_slow_wait_is_sliced_and_can_be_stopped_and_a_new_pace_applies_at_once() {
        let mut p = Pacer::new(Some(MIN_FACTOR));
        // 10 s of simulated time at 0.01x: 1000 s, stopped after three slices.
        let t0 = Instant::now();
        let mut slices = 0;
        let done = p.wait_until_or(10.0, |s| {
            assert!(s <= PACING_SLICE);
            slices += 1;
            slices <= 3
        });
        assert!(!done && slices == 4);
        assert!(t0.elapsed() < Duration::from_secs(2));
        // At 1000x, the rest of the 10 s (less than 10 ms) is due at once.
        p.retime(10.0, 1000.0);
        assert!(p.due_in(10.0) <= Duration::from_millis(10));
    }
}
