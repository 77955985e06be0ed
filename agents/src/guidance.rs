//! Guidance laws as small pure functions.

/// Wrap an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut x = a % two_pi;
    if x <= -std::f64::consts::PI {
        x += two_pi;
    } else if x > std::f64::consts::PI {
        x -= two_pi;
    }
    x
}

/// A straight line from `start_m` towards `end_m`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    pub start_m: [f64; 2],
    pub end_m: [f64; 2],
}

impl Line {
    /// Path angle chi_p, (3.15a).
    pub fn course_rad(&self) -> f64 {
        (self.end_m[1] - self.start_m[1]).atan2(self.end_m[0] - self.start_m[0])
    }

    /// Signed cross-track error e, (3.15b): positive to the left of the direction of travel.
    pub fn cross_track_error(&self, p: [f64; 2]) -> f64 {
        let chi = self.course_rad();
        -chi.sin() * (p[0] - self.start_m[0]) + chi.cos() * (p[1] - self.start_m[1])
    }

    /// Distance travelled along the line by the projection of `p`, m.
    pub fn along_track(&self, p: [f64; 2]) -> f64 {
        let chi = self.course_rad();
        chi.cos() * (p[0] - self.start_m[0]) + chi.sin() * (p[1] - self.start_m[1])
    }
}

/// LOS heading reference, (3.15c): psi_d = atan(−e / d_LOS) + chi_p.
pub fn los_heading(line: &Line, p: [f64; 2], lookahead_m: f64) -> f64 {
    (-line.cross_track_error(p) / lookahead_m).atan() + line.course_rad()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cross_track_sign_and_los_point_back_to_the_line() {
        let l = Line {
            start_m: [0.0, 0.0],
            end_m: [10.0, 0.0],
        };
        assert_eq!(l.cross_track_error([3.0, 2.0]), 2.0);
        assert_eq!(l.along_track([3.0, 2.0]), 3.0);
        // Left of the line: steer right (negative), by atan(2/8).
        assert!((los_heading(&l, [3.0, 2.0], 8.0) + (0.25f64).atan()).abs() < 1e-12);
        let diag = Line {
            start_m: [0.0, 0.0],
            end_m: [1.0, 1.0],
        };
        assert!((diag.cross_track_error([0.0, 1.0]) - 0.5f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn wrap_angle_is_in_range() {
        for k in -20..20 {
            let a = k as f64 * 0.7;
            let w = wrap_angle(a);
            assert!(w > -std::f64::consts::PI && w <= std::f64::consts::PI);
            assert!(
                ((a - w) / (2.0 * std::f64::consts::PI)).fract().abs() < 1e-9
                    || ((a - w) / (2.0 * std::f64::consts::PI)).fract().abs() > 1.0 - 1e-9
            );
        }
    }
}
