//! The MEDUSA's hydrodynamic parameters (Table 2.2) and the mass and damping terms of (2.15)
//! built from them: what both the model ([`super::medusa`]) and the LQR heading design
//! ([`crate::lqr`]) read, so that the design depends on the parameters and not on the model.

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
