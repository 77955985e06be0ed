//! Unicycle kinematics, thesis (5.1): p' = R(psi)·[u, 0]^T (+ current), psi' = r, integrated
//! with the fixed-step [`rk4`]. Its inner loop is a saturated heading-error gain, or chapter
//! 5's direct (surge, yaw rate) command (5.8).

use super::{rk4, BodyVelocity, Dynamics, InnerLoopCommand};
use crate::config::{UnicycleConfig, VehicleConfig};
use crate::guidance::wrap_angle;

/// Pose of a unicycle: position in m, heading in rad (from the x axis, counter-clockwise).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnicycleState {
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
}

/// Commanded surge speed (m/s) and yaw rate (rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnicycleInput {
    pub speed_mps: f64,
    pub yaw_rate_rad_s: f64,
}

/// Limits of the simplified model: the thesis' "simplified model" vehicles cannot exceed these.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnicycleLimits {
    pub max_speed_mps: f64,
    pub max_yaw_rate_rad_s: f64,
}

impl UnicycleLimits {
    pub fn saturate(&self, u: UnicycleInput) -> UnicycleInput {
        UnicycleInput {
            speed_mps: u.speed_mps.clamp(0.0, self.max_speed_mps),
            yaw_rate_rad_s: u
                .yaw_rate_rad_s
                .clamp(-self.max_yaw_rate_rad_s, self.max_yaw_rate_rad_s),
        }
    }
}

/// Time derivative of the state, (5.1), with an ocean current `current_mps` added to p'.
pub fn dynamics(s: &UnicycleState, u: &UnicycleInput, current_mps: [f64; 2]) -> [f64; 3] {
    [
        u.speed_mps * s.heading_rad.cos() + current_mps[0],
        u.speed_mps * s.heading_rad.sin() + current_mps[1],
        u.yaw_rate_rad_s,
    ]
}

impl UnicycleState {
    /// As the state vector [x, y, psi] the derivative of [`dynamics`] is ordered by.
    pub fn to_array(&self) -> [f64; 3] {
        [self.x_m, self.y_m, self.heading_rad]
    }
    pub fn from_array(x: &[f64; 3]) -> Self {
        Self {
            x_m: x[0],
            y_m: x[1],
            heading_rad: x[2],
        }
    }
}

/// One fixed RK4 step of `dt` s with the input held constant.
pub fn step_rk4(
    s: &UnicycleState,
    u: &UnicycleInput,
    current_mps: [f64; 2],
    dt: f64,
) -> UnicycleState {
    let x = rk4(&s.to_array(), dt, |x| {
        dynamics(&UnicycleState::from_array(x), u, current_mps)
    });
    UnicycleState::from_array(&x)
}

/// Velocity over ground, m/s.
pub fn ground_velocity(s: &UnicycleState, u: &UnicycleInput, current_mps: [f64; 2]) -> [f64; 2] {
    let d = dynamics(s, u, current_mps);
    [d[0], d[1]]
}

/// The "simplified model" vehicle: pose, limits, and the input held over the tick.
pub struct Unicycle {
    pub state: UnicycleState,
    pub limits: UnicycleLimits,
    pub input: UnicycleInput,
    /// Yaw rate per radian of heading error, 1/s.
    heading_gain_per_s: f64,
}

impl Unicycle {
    pub fn new(cfg: &VehicleConfig, u: &UnicycleConfig) -> Self {
        Self {
            state: UnicycleState {
                x_m: cfg.position_m[0],
                y_m: cfg.position_m[1],
                heading_rad: cfg.heading_deg.to_radians(),
            },
            limits: UnicycleLimits {
                max_speed_mps: u.max_speed_mps,
                max_yaw_rate_rad_s: u.max_yaw_rate_rad_s,
            },
            input: UnicycleInput {
                speed_mps: cfg.initial_speed_mps,
                yaw_rate_rad_s: 0.0,
            },
            heading_gain_per_s: u.heading_gain_per_s,
        }
    }
}

impl Dynamics for Unicycle {
    fn position_m(&self) -> [f64; 2] {
        [self.state.x_m, self.state.y_m]
    }
    fn heading_rad(&self) -> f64 {
        self.state.heading_rad
    }
    fn water_velocity_mps(&self) -> [f64; 2] {
        ground_velocity(&self.state, &self.input, [0.0; 2])
    }
    fn body_velocity(&self) -> BodyVelocity {
        BodyVelocity {
            surge_mps: self.input.speed_mps,
            sway_mps: 0.0,
            yaw_rate_rad_s: self.input.yaw_rate_rad_s,
        }
    }
    /// The direct command of (5.8) if there is one, else the surge reference and a yaw rate
    /// proportional to the heading error; saturated either way.
    fn command(&mut self, cmd: &InnerLoopCommand) -> (f64, f64) {
        let (speed_mps, yaw_rate_rad_s) = cmd.direct.unwrap_or((
            cmd.speed_ref_mps,
            self.heading_gain_per_s * wrap_angle(cmd.heading_ref_rad - self.state.heading_rad),
        ));
        self.input = self.limits.saturate(UnicycleInput {
            speed_mps,
            yaw_rate_rad_s,
        });
        (0.0, 0.0)
    }
    fn integrate(&mut self, current_mps: [f64; 2], h: f64) {
        self.state = step_rk4(&self.state, &self.input, current_mps, h);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_turn_is_a_circle_of_radius_u_over_r() {
        let mut s = UnicycleState {
            x_m: 0.0,
            y_m: 0.0,
            heading_rad: 0.0,
        };
        let u = UnicycleInput {
            speed_mps: 0.5,
            yaw_rate_rad_s: 0.1,
        };
        let period = 2.0 * std::f64::consts::PI / 0.1;
        let n = 6283;
        for _ in 0..n {
            s = step_rk4(&s, &u, [0.0, 0.0], period / n as f64);
        }
        // Back at the start after one full turn; the centre is at (0, u/r = 5).
        assert!(s.x_m.abs() < 1e-6 && s.y_m.abs() < 1e-6, "{s:?}");
        let half = (0..n / 2).fold(
            UnicycleState {
                x_m: 0.0,
                y_m: 0.0,
                heading_rad: 0.0,
            },
            |s, _| step_rk4(&s, &u, [0.0, 0.0], period / n as f64),
        );
        assert!((half.y_m - 10.0).abs() < 1e-3);
    }

    #[test]
    fn limits_saturate() {
        let l = UnicycleLimits {
            max_speed_mps: 1.0,
            max_yaw_rate_rad_s: 0.2,
        };
        let u = l.saturate(UnicycleInput {
            speed_mps: 3.0,
            yaw_rate_rad_s: -1.0,
        });
        assert_eq!(
            u,
            UnicycleInput {
                speed_mps: 1.0,
                yaw_rate_rad_s: -0.2
            }
        );
    }
}
