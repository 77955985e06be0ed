//! Line-of-sight guidance, (3.15c).

use super::{GuidanceLaw, Tangent};

/// LOS on the tangent line at the projection: psi_d = chi_p + atan(−e / d_LOS) (3.15c), a
/// point `lookahead_m` ahead along the tangent. A constant cross current leaves a steady
/// offset e = d_LOS·tan(asin(v_c⊥/u)) unless compensated (section 3.6; or see ILOS).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Los {
    /// The look-ahead distance d_LOS, m.
    pub lookahead_m: f64,
}

impl GuidanceLaw for Los {
    fn course(&mut self, t: &Tangent, _speed_mps: f64, _dt: f64) -> f64 {
        (-t.cross_track_error_m / self.lookahead_m).atan() + t.course_rad
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn course(lookahead_m: f64, course_rad: f64, e: f64) -> f64 {
        Los { lookahead_m }.course(
            &Tangent {
                course_rad,
                cross_track_error_m: e,
                speed_mps: 0.5,
                ordered_speed_mps: 0.5,
            },
            0.5,
            0.1,
        )
    }

    #[test]
    fn los_steers_back_by_atan_of_error_over_lookahead() {
        // Left of the line by 2 m with d_LOS = 8 m: steer right by atan(2/8) = 14.036°.
        assert_eq!(course(8.0, 0.0, 2.0), (-0.25f64).atan());
        assert!((course(8.0, 0.0, 2.0) + 0.244_978_663_126_864_1).abs() < 1e-15);
        // d_LOS = 3 m (Fig. 3.5): 3 m off, 45° back towards the line, on top of the tangent.
        assert!((course(3.0, 1.0, -3.0) - (1.0 + std::f64::consts::FRAC_PI_4)).abs() < 1e-15);
        // On the line: the tangent's angle, whatever the look-ahead.
        assert_eq!(course(5.0, -2.0, 0.0), -2.0);
        // A shorter look-ahead turns harder.
        assert!(course(4.0, 0.0, 2.0) < course(8.0, 0.0, 2.0));
    }
}
