//! Integral line of sight (ILOS), Børhaug, Pavlov and Pettersen, "Integral LOS control for
//! path following of underactuated marine surface vessels in the presence of constant ocean
//! currents", IEEE CDC 2008.
//!
//! Plain LOS (3.15c) in a constant cross current settles where the vehicle's crab angle
//! balances the current, at e = d_LOS·tan(asin(v_c⊥/u)) off the path. ILOS adds an integral
//! of the cross-track error inside the arctangent, so the look-ahead point moves upstream
//! until that offset is gone:
//!
//!   psi_d = chi_p − atan((e + sigma·y_int) / d_LOS),
//!   y_int' = d_LOS·e / (d_LOS² + (e + sigma·y_int)²).
//!
//! The integral grows slowly far from the path (the denominator), which is the law's
//! anti-windup. With e in m, y_int' is a pure number and y_int is in s, so sigma·y_int is in
//! m: sigma is the rate (m/s) at which the integral moves the look-ahead point (the scenario
//! field `guidance.sigma` keeps the paper's name). The paper's stability conditions bound it by
//! the vehicle's speed and the current: keep sigma well below the surge speed. At 0.5 m/s
//! with d_LOS = 8 m, 0.1 settles in about 600 s and 0.2 in about 200 s
//! (scenarios/ilos-cross-current.toml); larger corrects faster and overshoots more.

use super::{GuidanceLaw, Tangent};

/// The ILOS law and its integral state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ilos {
    /// The look-ahead distance d_LOS, m (the `lookahead_m` of LOS).
    pub lookahead_m: f64,
    /// Integral gain sigma (> 0).
    pub sigma: f64,
    /// The integral y_int, s.
    pub integral: f64,
}

impl Ilos {
    pub fn new(lookahead_m: f64, sigma: f64) -> Self {
        Self {
            lookahead_m,
            sigma,
            integral: 0.0,
        }
    }
}

impl GuidanceLaw for Ilos {
    /// The course reference from the integral so far; then the integral advances by `dt`
    /// (forward Euler).
    fn course(&mut self, t: &Tangent, _speed_mps: f64, dt: f64) -> f64 {
        let e = t.cross_track_error_m;
        let d = self.lookahead_m;
        let shifted = e + self.sigma * self.integral;
        self.integral += dt * d * e / (d * d + shifted * shifted);
        t.course_rad - (shifted / d).atan()
    }

    fn reset(&mut self) {
        self.integral = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::super::los::Los;
    use super::*;
    use crate::dynamics::unicycle::{step_rk4, UnicycleInput, UnicycleState};
    use crate::guidance::wrap_angle;

    #[test]
    fn without_integral_it_is_los_and_the_integral_follows_its_equation() {
        let t = Tangent {
            course_rad: 0.5,
            cross_track_error_m: 2.0,
            speed_mps: 0.5,
            ordered_speed_mps: 0.5,
        };
        let mut i = Ilos::new(8.0, 0.1);
        let los = Los { lookahead_m: 8.0 }.course(&t, 0.5, 0.1);
        assert_eq!(i.course(&t, 0.5, 0.1), 0.5 - (0.25f64).atan());
        assert!((i.course(&t, 0.5, 0.1) - los).abs() < 1e-3);
        // y_int' = 8·2 / (64 + 4) at first.
        let mut j = Ilos::new(8.0, 0.1);
        j.course(&t, 0.5, 0.1);
        assert!((j.integral - 0.1 * 16.0 / 68.0).abs() < 1e-15);
        // With the integral, the look-ahead point moves by sigma·y_int.
        j.integral = 20.0;
        let shifted = 0.5 - ((2.0 + 0.1 * 20.0) / 8.0f64).atan();
        let mut k = j;
        assert!((k.course(&t, 0.5, 0.1) - shifted).abs() < 1e-15);
        j.reset();
        assert_eq!(j.integral, 0.0);
    }

    /// Steady |e| (the largest over the last 500 s of 3000) of a unicycle at 0.5 m/s along
    /// the x axis in a 0.1 m/s cross current, steering by `law` with a saturated heading gain.
    fn steady_offset(law: &mut dyn GuidanceLaw) -> f64 {
        let (dt, u, current) = (0.1, 0.5, [0.0, 0.1]);
        let mut s = UnicycleState {
            x_m: 0.0,
            y_m: 5.0,
            heading_rad: 0.0,
        };
        let mut worst: f64 = 0.0;
        for k in 0..30_000 {
            let t = Tangent {
                course_rad: 0.0,
                cross_track_error_m: s.y_m,
                speed_mps: u,
                ordered_speed_mps: u,
            };
            let psi_d = law.course(&t, u, dt);
            let input = UnicycleInput {
                speed_mps: u,
                yaw_rate_rad_s: (1.0 * wrap_angle(psi_d - s.heading_rad)).clamp(-0.5, 0.5),
            };
            s = step_rk4(&s, &input, current, dt);
            if k >= 25_000 {
                worst = worst.max(s.y_m.abs());
            }
        }
        worst
    }

    #[test]
    fn ilos_removes_the_offset_a_cross_current_leaves_to_los() {
        let los = steady_offset(&mut Los { lookahead_m: 8.0 });
        let ilos = steady_offset(&mut Ilos::new(8.0, 0.1));
        // LOS settles d_LOS·tan(asin(0.1/0.5)) = 1.63 m downstream.
        let expected = 8.0 * (0.2f64).asin().tan();
        assert!(
            (los - expected).abs() < 0.01,
            "LOS offset {los} vs {expected}"
        );
        assert!(ilos < 0.01 * los, "ILOS offset {ilos} vs LOS {los}");
    }
}
