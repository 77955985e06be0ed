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

/// P. Maurya's guidance law (3.22) on the tangent line at the projection (section 3.5):
/// psi_d = chi_p + asin(sat(−(k1·e + k2·∫e)/u)), k1 = 2·zeta·omega_n, k2 = omega_n² (3.21).
/// The integral stops growing while the law is saturated (anti-windup).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Maurya {
    pub k1: f64,
    pub k2: f64,
    pub integral_m_s: f64,
}

impl Maurya {
    pub fn new(omega_n_rad_s: f64, zeta: f64) -> Self {
        Self {
            k1: 2.0 * omega_n_rad_s * zeta,
            k2: omega_n_rad_s * omega_n_rad_s,
            integral_m_s: 0.0,
        }
    }

    /// Heading reference for cross-track error `e` (m) on a tangent of angle `course_rad`, at
    /// surge `u` (m/s); advances the integral by `dt` s.
    pub fn heading(&mut self, course_rad: f64, e: f64, u: f64, dt: f64) -> f64 {
        let u = u.max(0.05);
        let unsat = -(self.k1 * e + self.k2 * (self.integral_m_s + e * dt)) / u;
        // Conditional integration: integrate unless that would push deeper into saturation.
        if unsat.abs() < 1.0 || unsat.signum() == e.signum() {
            self.integral_m_s += e * dt;
        }
        let x = (-(self.k1 * e + self.k2 * self.integral_m_s) / u).clamp(-1.0, 1.0);
        course_rad + x.asin()
    }
}

/// Current compensation, derived from (3.26)–(3.29): the water-relative heading psi whose total
/// velocity u·[cos psi, sin psi] + v_c points along the desired course chi_d. The component
/// of the total velocity normal to chi_d must vanish: u·sin(psi − chi_d) + v_perp = 0 with
/// v_perp = −sin(chi_d)·v_cx + cos(chi_d)·v_cy, so psi_d = chi_d − asin(v_perp / u).
/// (The printed (3.28)–(3.29) mixes the components and signs; this is the consistent form.)
pub fn compensate_current(course_rad: f64, current_mps: [f64; 2], u: f64) -> f64 {
    let v_perp = -course_rad.sin() * current_mps[0] + course_rad.cos() * current_mps[1];
    course_rad - (v_perp / u.max(0.05)).clamp(-1.0, 1.0).asin()
}

#[cfg(test)]
mod law_tests {
    use super::*;

    #[test]
    fn compensation_aligns_the_total_velocity_with_the_course() {
        for (chi, c) in [(0.0, [0.0, 0.2]), (1.0, [-0.1, 0.15]), (-2.5, [0.3, -0.1])] {
            let u = 0.6;
            let psi = compensate_current(chi, c, u);
            let v = [u * psi.cos() + c[0], u * psi.sin() + c[1]];
            let normal = -chi.sin() * v[0] + chi.cos() * v[1];
            assert!(normal.abs() < 1e-12, "normal component {normal}");
            assert!(
                chi.cos() * v[0] + chi.sin() * v[1] > 0.0,
                "and it moves forward"
            );
        }
    }

    #[test]
    fn maurya_integral_holds_under_saturation_and_cancels_a_bias() {
        let mut m = Maurya::new(0.1, 0.7);
        // Far off the path the law saturates and the integral does not wind up.
        for _ in 0..1000 {
            m.heading(0.0, 50.0, 0.5, 0.1);
        }
        assert!(
            m.k2 * m.integral_m_s.abs() < 0.5,
            "integral {}",
            m.integral_m_s
        );
        // Kinematic closed loop e' = u·sin(psi − chi) + v_cy with a cross current: e → 0.
        let mut m = Maurya::new(0.1, 0.7);
        let (mut e, u, vcy) = (3.0, 0.5, 0.1);
        for _ in 0..20_000 {
            let psi = m.heading(0.0, e, u, 0.05);
            e += 0.05 * (u * psi.sin() + vcy);
        }
        assert!(e.abs() < 1e-3, "e = {e}");
    }
}
