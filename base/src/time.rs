//! The one conversion from a tick to its time, shared by the nodes and the channel so that
//! both stamp a tick with the same double.

/// The time of tick `tick`, s. When the tick is 1/n s for an integer n (every shipped tick:
/// 0.01, 0.05, 0.1, 0.5, 1 s) it is `tick / n`, the double nearest tick·tick_s: tick 227 of
/// 0.1 s is 22.7, where `227.0 * 0.1` rounds twice (0.1 is not a double) and gives
/// 22.700000000000003. Any other tick: `tick * tick_s`.
pub fn tick_time_s(tick: u64, tick_s: f64) -> f64 {
    let per_s = (1.0 / tick_s).round();
    if per_s >= 1.0 && 1.0 / per_s == tick_s {
        tick as f64 / per_s
    } else {
        tick as f64 * tick_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_times_are_the_nearest_double() {
        assert_eq!(227.0 * 0.1, 22.700000000000003);
        assert_eq!(tick_time_s(227, 0.1), 22.7);
        assert_eq!(tick_time_s(3, 0.1), 0.3);
        assert_eq!(tick_time_s(7, 0.01), 0.07);
        // Every tick of an hour at 0.1 s prints as its decimal tenths.
        for k in 0..36_000u64 {
            let shown = format!("{}", tick_time_s(k, 0.1));
            let want = format!("{}.{}", k / 10, k % 10);
            let want = want.strip_suffix(".0").unwrap_or(&want);
            assert_eq!(shown, want, "tick {k}");
        }
        // Ticks that are not 1/n s, and ticks of several seconds, multiply.
        assert_eq!(tick_time_s(10, 0.3), 10.0 * 0.3);
        assert_eq!(tick_time_s(5, 2.0), 10.0);
        assert_eq!(tick_time_s(0, 0.1), 0.0);
    }
}
