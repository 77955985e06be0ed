//! P. Maurya's guidance law (3.22), with its integral term and anti-windup.

use super::{GuidanceLaw, Tangent};

/// Which speed u the law divides by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SpeedSource {
    /// The vehicle's surge, at least half the path's speed (section 3.5).
    Surge,
    /// The speed ordered along the path this tick ([`Tangent::ordered_speed_mps`]): in a
    /// moving path's frame the vehicle moves at the local speed v_d (4.21), (6.8).
    Ordered,
}

/// P. Maurya's guidance law (3.22) on the tangent line at the projection (section 3.5):
/// psi_d = chi_p + asin(sat(−(k1·e + k2·∫e)/u)), k1 = 2·zeta·omega_n, k2 = omega_n² (3.21).
/// The integral stops growing while the law is saturated (anti-windup).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Maurya {
    pub k1: f64,
    pub k2: f64,
    pub integral_m_s: f64,
    pub speed: SpeedSource,
}

impl Maurya {
    /// The law of (3.21) for natural frequency `omega_n_rad_s` and damping `zeta`, dividing by
    /// the vehicle's surge.
    pub fn new(omega_n_rad_s: f64, zeta: f64) -> Self {
        Self {
            k1: 2.0 * omega_n_rad_s * zeta,
            k2: omega_n_rad_s * omega_n_rad_s,
            integral_m_s: 0.0,
            speed: SpeedSource::Surge,
        }
    }

    /// The same law dividing by `speed`.
    pub fn with_speed(self, speed: SpeedSource) -> Self {
        Self { speed, ..self }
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

impl GuidanceLaw for Maurya {
    fn course(&mut self, t: &Tangent, speed_mps: f64, dt: f64) -> f64 {
        let u = match self.speed {
            SpeedSource::Surge => speed_mps.max(t.speed_mps * 0.5),
            SpeedSource::Ordered => t.ordered_speed_mps,
        };
        self.heading(t.course_rad, t.cross_track_error_m, u, dt)
    }

    /// The integral means nothing on another path.
    fn reset(&mut self) {
        self.integral_m_s = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn first_step_is_the_proportional_and_integral_terms_of_3_22() {
        // omega_n = 0.1, zeta = 0.5: k1 = 0.1, k2 = 0.01. e = 1 m for 1 s at 0.5 m/s:
        // asin(−(0.1 + 0.01)/0.5) on top of the tangent's angle.
        let mut m = Maurya::new(0.1, 0.5);
        let t = Tangent {
            course_rad: 0.3,
            cross_track_error_m: 1.0,
            speed_mps: 0.5,
            ordered_speed_mps: 0.5,
        };
        let psi = m.course(&t, 0.5, 1.0);
        assert!((psi - (0.3 + (-0.22f64).asin())).abs() < 1e-12, "{psi}");
        assert!((m.integral_m_s - 1.0).abs() < 1e-15);
        m.reset();
        assert_eq!(m.integral_m_s, 0.0);
        // The speed divided by: the surge, but at least half the path's speed...
        let slow = Maurya::new(0.1, 0.5).course(&t, 0.1, 1.0);
        assert!((slow - (0.3 + (-0.44f64).asin())).abs() < 1e-12, "{slow}");
        // ... or the ordered speed whatever the surge (moving-path following).
        let mut p = Maurya::new(0.1, 0.5).with_speed(SpeedSource::Ordered);
        assert!((p.course(&t, 3.0, 1.0) - psi).abs() < 1e-15);
        let mut slower = Maurya::new(0.1, 0.5).with_speed(SpeedSource::Ordered);
        let at_v_d = slower.course(&t.ordered_at(0.25), 3.0, 1.0);
        assert!(
            (at_v_d - (0.3 + (-0.44f64).asin())).abs() < 1e-12,
            "{at_v_d}"
        );
    }
}
