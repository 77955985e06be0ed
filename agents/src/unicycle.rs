//! Unicycle kinematics, thesis (5.1): p' = R(psi)·[u, 0]^T (+ current), psi' = r.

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

/// One fixed RK4 step of `dt` s with the input held constant.
pub fn step_rk4(
    s: &UnicycleState,
    u: &UnicycleInput,
    current_mps: [f64; 2],
    dt: f64,
) -> UnicycleState {
    let add = |s: &UnicycleState, d: &[f64; 3], h: f64| UnicycleState {
        x_m: s.x_m + h * d[0],
        y_m: s.y_m + h * d[1],
        heading_rad: s.heading_rad + h * d[2],
    };
    let k1 = dynamics(s, u, current_mps);
    let k2 = dynamics(&add(s, &k1, dt / 2.0), u, current_mps);
    let k3 = dynamics(&add(s, &k2, dt / 2.0), u, current_mps);
    let k4 = dynamics(&add(s, &k3, dt), u, current_mps);
    let d: [f64; 3] = std::array::from_fn(|i| (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) / 6.0);
    add(s, &d, dt)
}

/// Velocity over ground, m/s.
pub fn ground_velocity(s: &UnicycleState, u: &UnicycleInput, current_mps: [f64; 2]) -> [f64; 2] {
    let d = dynamics(s, u, current_mps);
    [d[0], d[1]]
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
