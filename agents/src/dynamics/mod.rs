//! Vehicle models behind one trait, [`Dynamics`]: a model exposes its state, turns the inner
//! loop's command into its actuator command, and integrates its equations of motion
//! `dynamics(state, input, current) -> derivative` with the one fixed-step [`rk4`] below (as
//! Fossen's PythonVehicleSimulator gives each vehicle its `dynamics(state, input, dt)`).
//!
//! To add a vehicle model: one new file with its `dynamics` function and a struct
//! implementing [`Dynamics`], one variant of [`crate::config::ModelConfig`] (with its parameters) and one arm of
//! [`build`].

pub mod medusa;
pub mod params;
pub mod unicycle;

use crate::config::{ModelConfig, VehicleConfig};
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
    /// Hold this actuator command (surge force N, yaw moment N·m, clamped to the model's
    /// thruster limits) over the next tick instead of the inner loops' (an external
    /// controller's thrust and torque); returns what is held. None: the model has no force
    /// inputs (a kinematic model).
    fn command_effort(&mut self, _surge_n: f64, _yaw_nm: f64) -> Option<(f64, f64)> {
        None
    }
    /// One RK4 step of `h` s with the actuator command and the current held.
    fn integrate(&mut self, current_mps: [f64; 2], h: f64);
    /// The heading servo's gains, if the model has one.
    fn servo_gains(&self) -> Option<ServoGains> {
        None
    }
}

/// The model a vehicle configuration asks for, at its initial state.
pub fn build(cfg: &VehicleConfig) -> Box<dyn Dynamics> {
    match &cfg.model {
        ModelConfig::Medusa(m) => Box::new(medusa::Medusa::new(cfg, m)),
        ModelConfig::Unicycle(u) => Box::new(unicycle::Unicycle::new(cfg, u)),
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

    fn config(model: &str) -> VehicleConfig {
        toml::from_str(&format!(
            "name = \"v\"\nmodel = {{ type = \"{model}\" }}\nposition_m = [1.0, 2.0]\nheading_deg = 90.0"
        ))
        .unwrap()
    }

    #[test]
    fn models_take_the_inner_loop_command_through_one_trait() {
        let cmd = InnerLoopCommand {
            heading_ref_rad: 0.0,
            speed_ref_mps: 10.0,
            direct: None,
        };
        // MEDUSA: the speed law (3.14) asks for 10·(0.2 + 25·10) N, clamped to 40 N; 90° of
        // heading error at rest asks the servo (3.13) for −kp·π/2 (within 5 N·m).
        let mut m = build(&config("medusa"));
        assert_eq!(m.position_m(), [1.0, 2.0]);
        let kp = m.servo_gains().unwrap().kp;
        let (tau_u, tau_r) = m.command(&cmd);
        assert_eq!(tau_u, 40.0);
        assert_eq!(tau_r, (-kp * std::f64::consts::FRAC_PI_2).clamp(-5.0, 5.0));
        assert!(tau_r < 0.0, "turn right, towards the reference");
        // The unicycle: the surge saturates at 1.5 m/s, the yaw rate 1/s·(−π/2) at −0.5 rad/s;
        // a direct command (5.8) replaces both.
        let mut u = build(&config("unicycle"));
        assert_eq!(u.command(&cmd), (0.0, 0.0));
        let b = u.body_velocity();
        assert_eq!((b.surge_mps, b.yaw_rate_rad_s), (1.5, -0.5));
        u.command(&InnerLoopCommand {
            direct: Some((0.3, 0.1)),
            ..cmd
        });
        assert_eq!(u.body_velocity().surge_mps, 0.3);
        // One step at 0.3 m/s north with a 0.1 m/s current east.
        u.integrate([0.1, 0.0], 1.0);
        let p = u.position_m();
        assert!(
            (p[1] - 2.0 - 0.3 * (0.1f64.sin() / 0.1)).abs() < 1e-4,
            "{p:?}"
        );
        assert!(u.servo_gains().is_none());
    }
}
