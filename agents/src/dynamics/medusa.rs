//! The MEDUSA 3-DOF model: kinematics (2.13) with the ocean current of (3.23), dynamics
//! (2.14)–(2.15) with the parameters of Table 2.2, integrated with the fixed-step
//! [`rk4`]; its inner loops are the speed law (3.14) and the LQR heading servo (3.13), with
//! the thrusters' clamps.

use super::{rk4, BodyVelocity, Dynamics, InnerLoopCommand};
use crate::config::{MedusaConfig, VehicleConfig};
use crate::guidance::wrap_angle;
use crate::lqr::{BrysonLimits, HeadingServo};
use crate::record::ServoGains;

pub use super::params::MedusaParams;

/// Position (m), heading (rad) and water-relative body velocities u, v (m/s), r (rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MedusaState {
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
    pub surge_mps: f64,
    pub sway_mps: f64,
    pub yaw_rate_rad_s: f64,
}

/// Thruster common mode (surge force, N) and differential mode (yaw moment, N·m).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Thrust {
    pub surge_n: f64,
    pub yaw_nm: f64,
}

/// Time derivative of the state: (2.13) plus the current (3.23), and (2.14).
pub fn dynamics(
    p: &MedusaParams,
    s: &MedusaState,
    tau: &Thrust,
    current_mps: [f64; 2],
) -> [f64; 6] {
    let (u, v, r, psi) = (s.surge_mps, s.sway_mps, s.yaw_rate_rad_s, s.heading_rad);
    let (c, sn) = (psi.cos(), psi.sin());
    [
        u * c - v * sn + current_mps[0],
        u * sn + v * c + current_mps[1],
        r,
        (tau.surge_n + p.m_v() * v * r - p.d_u(u) * u) / p.m_u(),
        (-p.m_u() * u * r - p.d_v(v) * v) / p.m_v(),
        (tau.yaw_nm + p.m_uv() * u * v - p.d_r(r) * r) / p.m_r(),
    ]
}

impl MedusaState {
    /// As the state vector [x, y, psi, u, v, r] the derivative of [`dynamics`] is ordered by.
    pub fn to_array(&self) -> [f64; 6] {
        [
            self.x_m,
            self.y_m,
            self.heading_rad,
            self.surge_mps,
            self.sway_mps,
            self.yaw_rate_rad_s,
        ]
    }
    pub fn from_array(x: &[f64; 6]) -> Self {
        Self {
            x_m: x[0],
            y_m: x[1],
            heading_rad: x[2],
            surge_mps: x[3],
            sway_mps: x[4],
            yaw_rate_rad_s: x[5],
        }
    }
}

/// One RK4 step of `dt` s with the thrust held.
pub fn step_rk4(
    p: &MedusaParams,
    s: &MedusaState,
    tau: &Thrust,
    current_mps: [f64; 2],
    dt: f64,
) -> MedusaState {
    let x = rk4(&s.to_array(), dt, |x| {
        dynamics(p, &MedusaState::from_array(x), tau, current_mps)
    });
    MedusaState::from_array(&x)
}

/// Velocity over ground, m/s.
pub fn ground_velocity(s: &MedusaState, current_mps: [f64; 2]) -> [f64; 2] {
    let (c, sn) = (s.heading_rad.cos(), s.heading_rad.sin());
    [
        s.surge_mps * c - s.sway_mps * sn + current_mps[0],
        s.surge_mps * sn + s.sway_mps * c + current_mps[1],
    ]
}

/// Speed law (3.14): the surge force that holds u* in steady state, tau_u = u*·d_u(u*).
pub fn speed_law(p: &MedusaParams, desired_surge_mps: f64) -> f64 {
    desired_surge_mps * p.d_u(desired_surge_mps)
}

/// A MEDUSA with its inner loops, at its state.
pub struct Medusa {
    pub params: MedusaParams,
    pub state: MedusaState,
    pub servo: HeadingServo,
    /// The actuator command held over the tick.
    pub thrust: Thrust,
    max_surge_force_n: f64,
    max_yaw_moment_nm: f64,
}

impl Medusa {
    /// At the configuration's initial pose and surge, with the heading LQR designed for its
    /// normalisation (3.7)–(3.9) about its linearisation speed.
    pub fn new(cfg: &VehicleConfig, m: &MedusaConfig) -> Self {
        let params = MedusaParams::default();
        let (psi_max_deg, r_max_rad_s, v_max_mps, tau_max_nm) = m.limits();
        let limits = BrysonLimits {
            psi_max_rad: psi_max_deg.to_radians(),
            r_max_rad_s,
            v_max_mps,
            tau_max_nm,
        };
        // Validation keeps the limits positive, so (A, B) stabilisable and Q > 0.
        let servo = HeadingServo::design(&params, &limits, m.linearization_surge_mps)
            .expect("the heading LQR has a stabilising solution for positive limits");
        Self {
            params,
            state: MedusaState {
                x_m: cfg.position_m[0],
                y_m: cfg.position_m[1],
                heading_rad: cfg.heading_deg.to_radians(),
                surge_mps: cfg.initial_speed_mps,
                ..Default::default()
            },
            servo,
            thrust: Thrust::default(),
            max_surge_force_n: m.max_surge_force_n,
            max_yaw_moment_nm: m.max_yaw_moment_nm,
        }
    }
}

impl Dynamics for Medusa {
    fn position_m(&self) -> [f64; 2] {
        [self.state.x_m, self.state.y_m]
    }
    fn heading_rad(&self) -> f64 {
        self.state.heading_rad
    }
    fn water_velocity_mps(&self) -> [f64; 2] {
        ground_velocity(&self.state, [0.0; 2])
    }
    fn body_velocity(&self) -> BodyVelocity {
        BodyVelocity {
            surge_mps: self.state.surge_mps,
            sway_mps: self.state.sway_mps,
            yaw_rate_rad_s: self.state.yaw_rate_rad_s,
        }
    }
    /// Speed law (3.14) and heading servo (3.13), each clamped to its thruster mode.
    fn command(&mut self, cmd: &InnerLoopCommand) -> (f64, f64) {
        let (max_u, max_r) = (self.max_surge_force_n, self.max_yaw_moment_nm);
        self.thrust.surge_n = speed_law(&self.params, cmd.speed_ref_mps).clamp(-max_u, max_u);
        self.thrust.yaw_nm = self
            .servo
            .torque(
                wrap_angle(self.state.heading_rad - cmd.heading_ref_rad),
                self.state.yaw_rate_rad_s,
            )
            .clamp(-max_r, max_r);
        (self.thrust.surge_n, self.thrust.yaw_nm)
    }
    fn command_effort(&mut self, surge_n: f64, yaw_nm: f64) -> Option<(f64, f64)> {
        let (max_u, max_r) = (self.max_surge_force_n, self.max_yaw_moment_nm);
        self.thrust.surge_n = surge_n.clamp(-max_u, max_u);
        self.thrust.yaw_nm = yaw_nm.clamp(-max_r, max_r);
        Some((self.thrust.surge_n, self.thrust.yaw_nm))
    }
    fn integrate(&mut self, current_mps: [f64; 2], h: f64) {
        self.state = step_rk4(&self.params, &self.state, &self.thrust, current_mps, h);
    }
    fn servo_gains(&self) -> Option<ServoGains> {
        Some(ServoGains {
            kp: self.servo.kp,
            kd: self.servo.kd,
            k_sway: self.servo.k_sway,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speed_law_reaches_the_desired_speed() {
        let p = MedusaParams::default();
        let mut s = MedusaState::default();
        for target in [0.3, 0.6, 1.0] {
            let tau = Thrust {
                surge_n: speed_law(&p, target),
                yaw_nm: 0.0,
            };
            for _ in 0..4000 {
                s = step_rk4(&p, &s, &tau, [0.0; 2], 0.01);
            }
            assert!(
                (s.surge_mps - target).abs() < 1e-6,
                "{} vs {target}",
                s.surge_mps
            );
        }
        // Table 2.2: at 1 m/s the drag is 0.2 + 25 = 25.2 N.
        assert!((speed_law(&p, 1.0) - 25.2).abs() < 1e-12);
    }

    #[test]
    fn current_adds_to_the_ground_velocity() {
        let p = MedusaParams::default();
        let s = MedusaState {
            surge_mps: 0.5,
            ..Default::default()
        };
        let d = dynamics(&p, &s, &Thrust::default(), [0.1, -0.2]);
        assert!((d[0] - 0.6).abs() < 1e-12 && (d[1] + 0.2).abs() < 1e-12);
    }
}
