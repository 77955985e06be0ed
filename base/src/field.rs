//! Located configuration errors: a dotted key path (e.g. `channel.loss`) and what is wrong,
//! with the allowed range. The binary adds file, line and column.

/// A value out of its allowed range, located by its dotted key path (e.g. `channel.loss`).
#[derive(Debug, Clone, PartialEq)]
pub struct FieldError {
    pub path: String,
    pub message: String,
}

impl FieldError {
    pub fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            message: message.into(),
        }
    }
}

/// Push an error unless `lo <(=) value <= hi` (finite, or +inf when `hi` is +inf): the one
/// range check of every scenario field.
pub fn check_range(
    errors: &mut Vec<FieldError>,
    path: &str,
    value: f64,
    lo: f64,
    hi: f64,
    lo_open: bool,
) {
    let ok = value.is_finite() || (hi.is_infinite() && value == f64::INFINITY);
    let ok = ok && if lo_open { value > lo } else { value >= lo } && value <= hi;
    if !ok {
        let lb = if lo_open { "(" } else { "[" };
        errors.push(FieldError::new(
            path,
            format!(
                "{} is out of range: allowed {lb}{lo}, {hi}]",
                short_number(value)
            ),
        ));
    }
}

/// A number as an error message echoes it: as Rust writes it when that is short, else in
/// scientific notation (1e300, not its 301 digits).
pub fn short_number(v: f64) -> String {
    let plain = v.to_string();
    if plain.len() <= 24 {
        plain
    } else {
        format!("{v:e}")
    }
}

/// Push an error unless both components are finite.
pub fn check_finite2(errors: &mut Vec<FieldError>, path: &str, value: [f64; 2]) {
    if !value.iter().all(|x| x.is_finite()) {
        errors.push(FieldError::new(path, "must be two finite numbers"));
    }
}

/// Push an error if a positive period is shorter than one tick of `tick_s` (it would round to
/// no tick and never fire). 0 means "never" and passes.
pub fn check_tick(errors: &mut Vec<FieldError>, path: &str, period_s: f64, tick_s: f64) {
    if period_s > 0.0 && period_s < tick_s - 1e-9 {
        errors.push(FieldError::new(
            path,
            format!("{period_s} s is shorter than one tick of {tick_s} s: it would never fire"),
        ));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_name_the_bound_that_failed() {
        let mut e = Vec::new();
        check_range(&mut e, "a", 0.5, 0.0, 1.0, false);
        check_range(&mut e, "b", 0.0, 0.0, 1.0, true);
        check_range(&mut e, "c", f64::NAN, 0.0, 1.0, false);
        check_range(&mut e, "d", f64::INFINITY, 0.0, f64::INFINITY, false);
        let paths: Vec<&str> = e.iter().map(|x| x.path.as_str()).collect();
        assert_eq!(paths, ["b", "c"]);
        assert_eq!(e[0].message, "0 is out of range: allowed (0, 1]");
        check_finite2(&mut e, "p", [1.0, f64::INFINITY]);
        assert_eq!(e[2].message, "must be two finite numbers");
        let mut e = Vec::new();
        check_tick(&mut e, "p", 0.05, 0.1);
        check_tick(&mut e, "q", 0.0, 0.1);
        check_tick(&mut e, "r", 0.1, 0.1);
        assert_eq!(e.len(), 1);
        assert!(e[0].message.contains("shorter than one tick of 0.1 s"));
    }

    #[test]
    fn a_huge_number_is_echoed_short() {
        let mut e = Vec::new();
        check_range(&mut e, "a", 1e300, 0.0, 1.0, false);
        assert_eq!(e[0].message, "1e300 is out of range: allowed [0, 1]");
        assert_eq!(short_number(-2.5e40), "-2.5e40");
        assert_eq!(short_number(0.125), "0.125");
        assert_eq!(short_number(123456.0), "123456");
    }
}
