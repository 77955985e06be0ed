//! Vehicle models behind one trait, [`Dynamics`]: a model exposes its state, turns the inner
//! loop's command into its actuator command, and integrates its equations of motion
//! `dynamics(state, input, current) -> derivative` with the one fixed-step [`rk4`] below (as
//! Fossen's PythonVehicleSimulator gives each vehicle its `dynamics(state, input, dt)`).
//!
//! To add a vehicle model: one new file with its `dynamics` function and a struct
//! implementing [`Dynamics`], one variant of [`crate::config::VehicleModel`] and one arm of
//! [`build`].

pub mod medusa;
pub mod unicycle;

use crate::config::{VehicleConfig, VehicleModel};
use crate::record::ServoGains;

/// What the inner loops are asked to hold this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InnerLoopCommand {
    /// Heading reference psi_d, rad.
    pub heading_ref_rad: f64,
    /// Surge reference u*, m/s.
    pub speed_ref_mps: f64,
    /// Chapter 5's law (5.8) commands (surge m/s, yaw rate rad/s) directly; only a model
    /// with those inputs (the unicycle) reads it.
    pub direct: Option<(f64, f64)>,
}

/// Water-relative body velocities: surge u, sway v (m/s), yaw rate r (rad/s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyVelocity {
    pub surge_mps: f64,
    pub sway_mps: f64,
    pub yaw_rate_rad_s: f64,
}

/// A vehicle model: its state, its actuators, its equations of motion.
pub trait Dynamics {
    /// Position in {U}, m.
    fn position_m(&self) -> [f64; 2];
    /// Heading psi, rad.
    fn heading_rad(&self) -> f64;
    /// Water-relative velocity in the inertial frame (what a DVL with a compass gives), m/s.
    fn water_velocity_mps(&self) -> [f64; 2];
    /// Surge, sway and yaw rate (for the unicycle, its held input).
    fn body_velocity(&self) -> BodyVelocity;
    /// The inner loops: turn `cmd` into the actuator command held over the next tick, and
    /// return the control effort (surge force N, yaw moment N·m; zero for a kinematic model).
    fn command(&mut self, cmd: &InnerLoopCommand) -> (f64, f64);
    /// One RK4 step of `h` s with the actuator command and the current held.
    fn integrate(&mut self, current_mps: [f64; 2], h: f64);
    /// The heading servo's gains, if the model has one.
    fn servo_gains(&self) -> Option<ServoGains> {
        None
    }
}

/// The model a vehicle configuration asks for, at its initial state.
pub fn build(cfg: &VehicleConfig) -> Box<dyn Dynamics> {
    match cfg.model {
        VehicleModel::Medusa => Box::new(medusa::Medusa::new(cfg)),
        VehicleModel::Unicycle => Box::new(unicycle::Unicycle::new(cfg)),
    }
}

/// One classical RK4 step of `h` for x' = f(x): k1 = f(x), k2 = f(x + h/2·k1),
/// k3 = f(x + h/2·k2), k4 = f(x + h·k3), x + h·(k1 + 2·k2 + 2·k3 + k4)/6 (the operations in
/// that order, component by component).
pub fn rk4<const N: usize>(x: &[f64; N], h: f64, f: impl Fn(&[f64; N]) -> [f64; N]) -> [f64; N] {
    let add = |x: &[f64; N], d: &[f64; N], h: f64| -> [f64; N] {
        std::array::from_fn(|i| x[i] + h * d[i])
    };
    let k1 = f(x);
    let k2 = f(&add(x, &k1, h / 2.0));
    let k3 = f(&add(x, &k2, h / 2.0));
    let k4 = f(&add(x, &k3, h));
    let d: [f64; N] = std::array::from_fn(|i| (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) / 6.0);
    add(x, &d, h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_is_exact_for_a_cubic_and_close_for_an_exponential() {
        // x' = 3t² as an autonomous system (t, x): RK4 integrates cubics exactly.
        let mut x = [0.0, 0.0];
        for _ in 0..10 {
            x = rk4(&x, 0.1, |x| [1.0, 3.0 * x[0] * x[0]]);
        }
        assert!((x[1] - 1.0).abs() < 1e-12, "{x:?}");
        let mut y = [1.0];
        for _ in 0..100 {
            y = rk4(&y, 0.01, |y| [-y[0]]);
        }
        assert!((y[0] - (-1.0f64).exp()).abs() < 1e-9);
    }
}
