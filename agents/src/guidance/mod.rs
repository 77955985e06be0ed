//! Guidance: the laws that turn the tick's projection on the path into a course reference,
//! behind one trait, [`GuidanceLaw`], and the geometry they share.
//!
//! To add a law: one new file implementing [`GuidanceLaw`], one variant of
//! [`crate::config::GuidanceConfig`] (with its parameters) and one arm of [`make_law`].

pub mod ilos;
pub mod los;
pub mod maurya;

pub use ilos::Ilos;
pub use los::Los;
pub use maurya::{Maurya, SpeedSource};

use crate::config::{GuidanceConfig, LocalLaw, VehicleConfig};
use crate::path::Projection;

/// The tangent line at the tick's projection on the path, as a guidance law sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tangent {
    /// Path angle chi_p of the tangent, rad (3.15a).
    pub course_rad: f64,
    /// Signed cross-track error e, m, positive to the left (3.15b).
    pub cross_track_error_m: f64,
    /// The path's speed there, m/s.
    pub speed_mps: f64,
    /// The speed the vehicle is ordered to move at along the path this tick, m/s: the
    /// coordination's local speed v_d = R (v_r + v_c) (4.21) where it coordinates, else the
    /// path's speed.
    pub ordered_speed_mps: f64,
}

impl From<&Projection> for Tangent {
    fn from(p: &Projection) -> Self {
        Self {
            course_rad: p.course_rad,
            cross_track_error_m: p.cross_track_error_m,
            speed_mps: p.speed_mps,
            ordered_speed_mps: p.speed_mps,
        }
    }
}

impl Tangent {
    /// The same tangent with the speed ordered along it this tick.
    pub fn ordered_at(self, ordered_speed_mps: f64) -> Self {
        Self {
            ordered_speed_mps,
            ..self
        }
    }
}

/// A path-following guidance law.
pub trait GuidanceLaw {
    /// The course reference chi_d, rad, on `tangent` for a vehicle at `speed_mps` (its
    /// surge); advances the law's own state (an integral) by `dt` s.
    fn course(&mut self, tangent: &Tangent, speed_mps: f64, dt: f64) -> f64;
    /// Forget the law's own state, when the path followed changes (default: no state).
    fn reset(&mut self) {}
}

/// The law a vehicle configuration asks for (`None`: it follows no path).
pub fn make_law(cfg: &VehicleConfig) -> Option<Box<dyn GuidanceLaw>> {
    match &cfg.guidance {
        GuidanceConfig::Los(l) => Some(Box::new(Los {
            lookahead_m: l.lookahead_m,
        })),
        GuidanceConfig::Ilos(l) => Some(Box::new(Ilos::new(l.lookahead_m, l.sigma))),
        GuidanceConfig::Maurya(m) => Some(Box::new(Maurya::new(m.omega_n_rad_s, m.zeta))),
        GuidanceConfig::Cmpf(c) => Some(local_law(&c.local)),
        GuidanceConfig::Reference(_) | GuidanceConfig::Encircle(_) => None,
    }
}

/// A tracker's law in its moving frame {VP} and on its approach line: P. Maurya's dividing
/// by the ordered speed (section 6.6: in {VP} the vehicle's velocity has the magnitude v_d of
/// (4.21), and (3.16)–(3.19) close only with u the speed it moves at along the line), or LOS,
/// which needs no speed.
fn local_law(local: &LocalLaw) -> Box<dyn GuidanceLaw> {
    match local {
        LocalLaw::Maurya(m) => {
            Box::new(Maurya::new(m.omega_n_rad_s, m.zeta).with_speed(SpeedSource::Ordered))
        }
        LocalLaw::Los(l) => Box::new(Los {
            lookahead_m: l.lookahead_m,
        }),
    }
}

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
}

#[cfg(test)]
mod make_law_tests {
    use super::*;

    fn law(guidance: &str) -> Box<dyn GuidanceLaw> {
        let text = format!("name = \"v\"\nposition_m = [0.0, 0.0]\nguidance = {guidance}");
        make_law(&toml::from_str(&text).unwrap()).expect("a path-following law")
    }

    #[test]
    fn a_trackers_local_law_is_the_one_configured() {
        let t = Tangent {
            course_rad: 0.3,
            cross_track_error_m: 2.0,
            speed_mps: 0.4,
            ordered_speed_mps: 0.4,
        };
        // LOS: atan(−e/d) on the tangent, whatever the speeds.
        let mut los = law("{ law = \"cmpf\", local = { law = \"los\", lookahead_m = 4.0 } }");
        assert_eq!(los.course(&t, 3.0, 0.1), 0.3 + (-0.5f64).atan());
        assert_eq!(
            los.course(&t, 3.0, 0.1),
            law("{ law = \"los\", lookahead_m = 4.0 }").course(&t, 3.0, 0.1)
        );
        // The default: P. Maurya's law dividing by the ordered speed, not the surge.
        let mut maurya = law("{ law = \"cmpf\" }");
        let mut by_path = Maurya::new(0.09, 0.7).with_speed(SpeedSource::Ordered);
        assert_eq!(maurya.course(&t, 3.0, 0.1), by_path.course(&t, 3.0, 0.1));
        let mut own = law(
            "{ law = \"cmpf\", local = { law = \"maurya\", omega_n_rad_s = 0.12, zeta = 0.5 } }",
        );
        let mut want = Maurya::new(0.12, 0.5).with_speed(SpeedSource::Ordered);
        assert_eq!(own.course(&t, 3.0, 0.1), want.course(&t, 3.0, 0.1));
    }
}
