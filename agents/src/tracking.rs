//! Cooperative moving-path following (thesis ch. 6) and what a tracker knows of its target:
//! the path frame {P} attached to the target, the virtual frame {VP} (6.9)–(6.12), the global
//! guidance law, the approach strategy of section 6.5 and Algorithm 1 (section 6.6.5).
//! Pure: no IPC, no clock.

use serde::{Deserialize, Serialize};
use shoal_base::{check_range, FieldError};

/// Rotation of a 2-D vector by `angle` (R(angle)·v).
pub fn rotate(angle_rad: f64, v: [f64; 2]) -> [f64; 2] {
    let (s, c) = angle_rad.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// A moving, rotating frame: {P} on the target or the virtual {VP}.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Frame {
    /// Origin in {U}, m.
    pub origin_m: [f64; 2],
    /// Orientation of the frame's x axis in {U}, rad.
    pub heading_rad: f64,
    /// Velocity of the origin in {U}, m/s.
    pub velocity_mps: [f64; 2],
    /// Angular velocity omega about the vertical, rad/s.
    pub rate_rad_s: f64,
}

impl Frame {
    /// A point of {U} in the frame's coordinates: R^T (p − o), the inverse of (6.4).
    pub fn to_local(&self, p_m: [f64; 2]) -> [f64; 2] {
        rotate(
            -self.heading_rad,
            [p_m[0] - self.origin_m[0], p_m[1] - self.origin_m[1]],
        )
    }
    /// A point of the frame in {U}: (6.4).
    pub fn to_inertial(&self, p_local_m: [f64; 2]) -> [f64; 2] {
        let r = rotate(self.heading_rad, p_local_m);
        [self.origin_m[0] + r[0], self.origin_m[1] + r[1]]
    }
    /// Move the frame on by `dt` at its velocity and rate.
    pub fn advance(&mut self, dt: f64) {
        self.origin_m[0] += self.velocity_mps[0] * dt;
        self.origin_m[1] += self.velocity_mps[1] * dt;
        self.heading_rad += self.rate_rad_s * dt;
    }
}

/// The global guidance law (6.9) (and (6.7) for {P} itself): the velocity over ground a
/// vehicle at `p_local_m` in `frame` must have, for the local guidance law's velocity
/// `v_local_mps` in the frame, minus the current estimate so that the result is the velocity
/// through the water to steer:
/// ^U v = v_VP + R·(omega × ^VP p) + R·^VP v − v̂_c.
pub fn moving_path_velocity(
    frame: &Frame,
    p_local_m: [f64; 2],
    v_local_mps: [f64; 2],
    current_estimate_mps: [f64; 2],
) -> [f64; 2] {
    // omega × p for a rotation about z: omega·[−p_y, p_x].
    let spin = [
        -frame.rate_rad_s * p_local_m[1],
        frame.rate_rad_s * p_local_m[0],
    ];
    let carried = rotate(
        frame.heading_rad,
        [spin[0] + v_local_mps[0], spin[1] + v_local_mps[1]],
    );
    [
        frame.velocity_mps[0] + carried[0] - current_estimate_mps[0],
        frame.velocity_mps[1] + carried[1] - current_estimate_mps[1],
    ]
}

/// (6.11)–(6.12): the virtual frame moves at the target's velocity plus a bounded correction
/// towards it, v_VP = v_P + K·tanh(p_P − p_VP) (per component), so {VP} → {P}.
pub fn virtual_frame_velocity(
    target_origin_m: [f64; 2],
    target_velocity_mps: [f64; 2],
    virtual_origin_m: [f64; 2],
    gain_mps: f64,
) -> [f64; 2] {
    [
        target_velocity_mps[0] + gain_mps * (target_origin_m[0] - virtual_origin_m[0]).tanh(),
        target_velocity_mps[1] + gain_mps * (target_origin_m[1] - virtual_origin_m[1]).tanh(),
    ]
}

/// A desired velocity as the heading and surge references of the inner loops (a vehicle
/// without sway moves along its heading).
pub fn heading_and_speed(v_mps: [f64; 2]) -> (f64, f64) {
    (v_mps[1].atan2(v_mps[0]), v_mps[0].hypot(v_mps[1]))
}

/// What a tracker knows of its target: the newest report, dead-reckoned over its age.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TargetTrack {
    pub heard: bool,
    pub stamp_s: f64,
    pub position_m: [f64; 2],
    pub velocity_mps: [f64; 2],
    /// Reports used (newer than the one held).
    pub reports: u64,
}

impl TargetTrack {
    /// A report (position, course, speed at `stamp_s`); an older one than held is ignored.
    pub fn report(&mut self, stamp_s: f64, position_m: [f64; 2], velocity_mps: [f64; 2]) {
        if self.heard && stamp_s < self.stamp_s {
            return;
        }
        *self = Self {
            heard: true,
            stamp_s,
            position_m,
            velocity_mps,
            reports: self.reports + 1,
        };
    }
    /// Position and velocity at `t_s`: propagated at the reported velocity over the report's
    /// age when `propagate`, otherwise the last report as it was.
    pub fn at(&self, t_s: f64, propagate: bool) -> ([f64; 2], [f64; 2]) {
        let age = if propagate { t_s - self.stamp_s } else { 0.0 };
        (
            [
                self.position_m[0] + self.velocity_mps[0] * age,
                self.position_m[1] + self.velocity_mps[1] * age,
            ],
            self.velocity_mps,
        )
    }
}

/// Algorithm 1 (section 6.6.5): the target's speed controller, with hysteresis. On each
/// report of the formation cross-track error (6.13): inside (threshold1, threshold2) the speed
/// drops by the decrease rate (cumulative); once lowered it is held until the error falls
/// below `reset_below_m`, then the nominal speed returns; never below `min_speed_mps`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct SpeedAdjustConfig {
    /// Fraction removed per report (thesis: 0.10).
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 1.0)))]
    pub decrease_rate: f64,
    /// Threshold1 and Threshold2 of Algorithm 1, m (thesis: 1.2 and 2.0).
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 1e6)))]
    pub threshold1_m: f64,
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 1e6)))]
    pub threshold2_m: f64,
    /// Threshold3: the lowest speed, m/s (thesis: 0.05).
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 20.0)))]
    pub min_speed_mps: f64,
    /// The hysteresis: the nominal speed returns below this error, m (thesis: 0.65).
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 1e6)))]
    pub reset_below_m: f64,
}

impl SpeedAdjustConfig {
    pub fn validate(&self, p: &str) -> Vec<FieldError> {
        let mut e = Vec::new();
        check_range(
            &mut e,
            &format!("{p}.decrease_rate"),
            self.decrease_rate,
            0.0,
            1.0,
            true,
        );
        check_range(
            &mut e,
            &format!("{p}.threshold1_m"),
            self.threshold1_m,
            0.0,
            1e6,
            false,
        );
        check_range(
            &mut e,
            &format!("{p}.threshold2_m"),
            self.threshold2_m,
            self.threshold1_m,
            1e6,
            true,
        );
        check_range(
            &mut e,
            &format!("{p}.min_speed_mps"),
            self.min_speed_mps,
            0.0,
            20.0,
            false,
        );
        check_range(
            &mut e,
            &format!("{p}.reset_below_m"),
            self.reset_below_m,
            0.0,
            1e6,
            false,
        );
        e
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedAdjust {
    pub cfg: SpeedAdjustConfig,
    /// The speed is lowered and held until the error falls below the reset threshold.
    pub engaged: bool,
}

impl SpeedAdjust {
    pub fn new(cfg: SpeedAdjustConfig) -> Self {
        Self {
            cfg,
            engaged: false,
        }
    }
    /// The new speed after one report of `formation_error_m`.
    pub fn on_report(&mut self, formation_error_m: f64, speed_mps: f64, nominal_mps: f64) -> f64 {
        let c = &self.cfg;
        let e = formation_error_m;
        let speed = if e > c.threshold1_m && e < c.threshold2_m {
            self.engaged = true;
            speed_mps * (1.0 - c.decrease_rate)
        } else if self.engaged && e >= c.reset_below_m {
            speed_mps
        } else {
            self.engaged = false;
            nominal_mps
        };
        speed.max(c.min_speed_mps.min(nominal_mps))
    }
}

/// The formation cross-track error (6.13): the largest |e_i| among the trackers.
pub fn formation_cross_track_error(errors_m: &[f64]) -> f64 {
    errors_m.iter().fold(0.0, |m, e| m.max(e.abs()))
}

/// How the trackers steer (guidance law "cmpf" or "encircle").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct TrackingConfig {
    /// The node whose state defines the path frame {P} (a `[[target]]` or a vehicle).
    pub target: String,
    /// The thesis' assumption: trackers read the target's true state every tick (outside the
    /// acoustic channel; one-tick synchronisation windows unless the target's motion depends
    /// on nothing it receives: ARCHITECTURE.md). Otherwise they know it only
    /// from the state messages it broadcasts.
    #[serde(default)]
    pub ideal: bool,
    /// Dead-reckon the target's last report over its age at the reported velocity.
    #[serde(default = "yes")]
    pub propagate_target: bool,
    /// K of (6.12): bound of the virtual frame's correction speed, m/s (thesis: 0.05).
    #[serde(default = "default_frame_gain")]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 10.0)))]
    pub frame_gain_mps: f64,
    /// Follow the virtual frame {VP} (6.9); false: the path frame {P} itself (6.7).
    #[serde(default = "yes")]
    pub virtual_frame: bool,
    /// Section 6.5: while the formation centre is farther than this from the target, go
    /// straight to it; {VP} starts at the formation centre when it comes closer, m. 0: start
    /// {VP} at once at the initial formation centre (Fig. 6.4).
    #[serde(default)]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 1e6)))]
    pub approach_threshold_m: f64,
    /// Speed of the straight approach, m/s.
    #[serde(default = "default_approach_speed")]
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 5.0)))]
    pub approach_speed_mps: f64,
    /// Algorithm 1: every tracker reports its cross-track error to the leader at this
    /// interval, and the leader relays the formation error (6.13) to the target, s (chosen:
    /// 10 s; 0 = no reports).
    #[serde(default)]
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 86_400.0)))]
    pub report_interval_s: f64,
    /// The leading (relaying) tracker; absent: the first vehicle.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub leader: Option<String>,
    /// Chapter 5 (guidance law "encircle"): its law and parameters.
    #[serde(default)]
    pub encircle: crate::encircle::EncircleConfig,
}

fn yes() -> bool {
    true
}
fn default_frame_gain() -> f64 {
    0.05
}
fn default_approach_speed() -> f64 {
    0.6
}

impl TrackingConfig {
    pub fn validate(&self, names: &[String]) -> Vec<FieldError> {
        let mut e = Vec::new();
        if !names.contains(&self.target) {
            e.push(FieldError::new(
                "tracking.target",
                format!("unknown node {:?}; nodes are {names:?}", self.target),
            ));
        }
        if let Some(l) = &self.leader {
            if !names.contains(l) {
                e.push(FieldError::new(
                    "tracking.leader",
                    format!("unknown node {l:?}; nodes are {names:?}"),
                ));
            }
        }
        check_range(
            &mut e,
            "tracking.frame_gain_mps",
            self.frame_gain_mps,
            0.0,
            10.0,
            false,
        );
        check_range(
            &mut e,
            "tracking.approach_threshold_m",
            self.approach_threshold_m,
            0.0,
            1e6,
            false,
        );
        check_range(
            &mut e,
            "tracking.approach_speed_mps",
            self.approach_speed_mps,
            0.0,
            5.0,
            true,
        );
        check_range(
            &mut e,
            "tracking.report_interval_s",
            self.report_interval_s,
            0.0,
            86_400.0,
            false,
        );
        e.extend(self.encircle.validate("tracking.encircle"));
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_round_trip_and_the_law_adds_the_frame_motion() {
        let f = Frame {
            origin_m: [3.0, -2.0],
            heading_rad: 0.7,
            velocity_mps: [0.05, 0.05],
            rate_rad_s: 0.02,
        };
        let p = [1.5, 4.0];
        let back = f.to_inertial(f.to_local(p));
        assert!((back[0] - p[0]).abs() < 1e-12 && (back[1] - p[1]).abs() < 1e-12);
        // A point fixed in the frame moves at v_P + R(omega × p): compare with a finite
        // difference of (6.4).
        let local = [5.0, 0.0];
        let v = moving_path_velocity(&f, local, [0.0; 2], [0.0; 2]);
        let mut g = f;
        g.advance(1e-6);
        let (a, b) = (f.to_inertial(local), g.to_inertial(local));
        for k in 0..2 {
            assert!(((b[k] - a[k]) / 1e-6 - v[k]).abs() < 1e-6, "{v:?}");
        }
        // The current estimate is taken off: the water-relative velocity to steer.
        let w = moving_path_velocity(&f, local, [0.0; 2], [0.1, -0.2]);
        assert!((w[0] - (v[0] - 0.1)).abs() < 1e-15 && (w[1] - (v[1] + 0.2)).abs() < 1e-15);
    }

    #[test]
    fn the_virtual_frame_converges_to_the_target_at_a_bounded_speed() {
        let (mut vp, mut tgt) = ([0.0, 0.0], [30.0, -10.0]);
        let v_t = [0.05, 0.05];
        for _ in 0..20_000 {
            let v = virtual_frame_velocity(tgt, v_t, vp, 0.05);
            assert!((v[0] - v_t[0]).abs() <= 0.05 + 1e-12 && (v[1] - v_t[1]).abs() <= 0.05 + 1e-12);
            for k in 0..2 {
                vp[k] += v[k] * 0.1;
                tgt[k] += v_t[k] * 0.1;
            }
        }
        assert!((vp[0] - tgt[0]).hypot(vp[1] - tgt[1]) < 1e-3);
    }

    #[test]
    fn algorithm_1_lowers_holds_and_restores_the_speed() {
        let mut a = SpeedAdjust::new(SpeedAdjustConfig {
            decrease_rate: 0.1,
            threshold1_m: 1.2,
            threshold2_m: 2.0,
            min_speed_mps: 0.05,
            reset_below_m: 0.65,
        });
        let nominal = 0.0707;
        // Approach: large errors do not slow the target.
        assert_eq!(a.on_report(5.0, nominal, nominal), nominal);
        let mut s = nominal;
        s = a.on_report(1.5, s, nominal);
        assert!((s - 0.9 * nominal).abs() < 1e-12);
        s = a.on_report(1.5, s, nominal);
        assert!((s - 0.81 * nominal).abs() < 1e-12);
        for _ in 0..100 {
            s = a.on_report(1.9, s, nominal);
        }
        assert_eq!(s, 0.05, "never below Threshold3");
        // Hysteresis: held between the reset threshold and Threshold1.
        assert_eq!(a.on_report(1.0, s, nominal), 0.05);
        assert_eq!(a.on_report(0.7, s, nominal), 0.05);
        assert_eq!(a.on_report(0.6, s, nominal), nominal);
        assert!(!a.engaged);
        assert_eq!(formation_cross_track_error(&[0.2, -1.3, 0.9]), 1.3);
    }

    #[test]
    fn a_track_is_dead_reckoned_and_ignores_old_reports() {
        let mut t = TargetTrack::default();
        t.report(10.0, [1.0, 2.0], [0.1, 0.0]);
        t.report(8.0, [0.0, 0.0], [0.0, 0.0]);
        assert_eq!(t.reports, 1);
        let (p, _) = t.at(15.0, true);
        assert!((p[0] - 1.5).abs() < 1e-12 && p[1] == 2.0);
        assert_eq!(t.at(15.0, false).0, [1.0, 2.0]);
    }
}
