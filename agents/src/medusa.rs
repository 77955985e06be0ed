//! The MEDUSA 3-DOF model: kinematics (2.13) with the ocean current of (3.23), dynamics
//! (2.14)–(2.15) with the parameters of Table 2.2, integrated with fixed-step RK4.

/// Hydrodynamic parameters, Table 2.2, with m = 17 kg and I_z = 1 kg·m².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MedusaParams {
    pub mass_kg: f64,
    pub inertia_z_kg_m2: f64,
    pub x_udot: f64,
    pub y_vdot: f64,
    pub n_rdot: f64,
    /// Linear damping X_u, Y_v, N_r.
    pub x_u: f64,
    pub y_v: f64,
    pub n_r: f64,
    /// Quadratic damping X_u|u|, Y_v|v|, N_r|r|.
    pub x_uu: f64,
    pub y_vv: f64,
    pub n_rr: f64,
}

impl Default for MedusaParams {
    /// Table 2.2 as printed (Y_v|v| = +0.01 kg/m, negligible either sign).
    fn default() -> Self {
        Self {
            mass_kg: 17.0,
            inertia_z_kg_m2: 1.0,
            x_udot: -20.0,
            y_vdot: -30.0,
            n_rdot: -8.69,
            x_u: -0.2,
            y_v: -50.0,
            n_r: -4.14,
            x_uu: -25.0,
            y_vv: 0.01,
            n_rr: -6.23,
        }
    }
}

impl MedusaParams {
    /// m_u, m_v, m_r, m_uv of (2.15).
    pub fn m_u(&self) -> f64 {
        self.mass_kg - self.x_udot
    }
    pub fn m_v(&self) -> f64 {
        self.mass_kg - self.y_vdot
    }
    pub fn m_r(&self) -> f64 {
        self.inertia_z_kg_m2 - self.n_rdot
    }
    pub fn m_uv(&self) -> f64 {
        self.m_u() - self.m_v()
    }
    /// d_u, d_v, d_r of (2.15).
    pub fn d_u(&self, u: f64) -> f64 {
        -self.x_u - self.x_uu * u.abs()
    }
    pub fn d_v(&self, v: f64) -> f64 {
        -self.y_v - self.y_vv * v.abs()
    }
    pub fn d_r(&self, r: f64) -> f64 {
        -self.n_r - self.n_rr * r.abs()
    }
}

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

fn add(s: &MedusaState, d: &[f64; 6], h: f64) -> MedusaState {
    MedusaState {
        x_m: s.x_m + h * d[0],
        y_m: s.y_m + h * d[1],
        heading_rad: s.heading_rad + h * d[2],
        surge_mps: s.surge_mps + h * d[3],
        sway_mps: s.sway_mps + h * d[4],
        yaw_rate_rad_s: s.yaw_rate_rad_s + h * d[5],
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
    let k1 = dynamics(p, s, tau, current_mps);
    let k2 = dynamics(p, &add(s, &k1, dt / 2.0), tau, current_mps);
    let k3 = dynamics(p, &add(s, &k2, dt / 2.0), tau, current_mps);
    let k4 = dynamics(p, &add(s, &k3, dt), tau, current_mps);
    let d: [f64; 6] = std::array::from_fn(|i| (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) / 6.0);
    add(s, &d, dt)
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
