//! Cooperative target tracking by trajectory tracking (thesis ch. 5, after L. Arranz): each
//! tracker runs an exosystem, a virtual unicycle (5.3) steered onto a circle about the origin
//! by a circular control law with a repulsive potential (5.4) that spreads the virtual vehicles
//! uniformly, and tracks the relative position it generates with (5.8). The trigonometric
//! alternative (5.19)–(5.20) replaces the exosystem. Pure: no IPC, no clock.

use serde::{Deserialize, Serialize};
use shoal_base::{check_range, FieldError};
use std::f64::consts::PI;

/// Which reference generator a tracker runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "lowercase")]
pub enum ReferenceKind {
    /// The decentralised exosystem (5.3)–(5.4); its heading phi travels through the channel.
    #[default]
    Exosystem,
    /// Positions on the circle by trigonometry (5.19)–(5.20): no communication.
    Trigonometric,
}

/// Phase of tracker i of N in (5.20).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "lowercase")]
pub enum PhaseConvention {
    /// (i−1)·2π/N: uniform for every N.
    #[default]
    Uniform,
    /// The printed 2(i−1)·2π/N: uniform only for odd N (and in another order), stacked for even.
    Thesis,
}

/// `[tracking.encircle]`: chapter 5's parameters. Values the thesis does not give are
/// marked chosen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields, default)]
pub struct EncircleConfig {
    pub reference: ReferenceKind,
    /// Radius R of the circle about the target, m (thesis: 5 in ch. 6; chosen 5 here too).
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 1e5)))]
    pub radius_m: f64,
    /// Angular velocity omega_0 of the circular motion, rad/s; its sign sets the direction
    /// (positive: counter-clockwise). Chosen: 0.1 (0.5 m/s on R = 5 m).
    #[cfg_attr(feature = "schema", schemars(range(min = -10.0, max = 10.0)))]
    pub omega0_rad_s: f64,
    /// delta of (5.6): the tracked point lies delta ahead of the vehicle, m (thesis: 0.2).
    #[cfg_attr(feature = "schema", schemars(extend("exclusiveMinimum" = 0.0), range(max = 100.0)))]
    pub delta_m: f64,
    /// Diagonal of K in (5.8), 1/s (thesis: 2 and 8).
    pub gain_per_s: [f64; 2],
    /// The circular law's gain k of (5.4), written dimensionless: the law uses
    /// k = kappa / (omega_0·R)², the unit-speed form of Sepulchre's beacon control. Chosen: 0.5
    /// (faster to the circle than 1 or more, which overshoot with the potential).
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 1000.0)))]
    pub circle_gain: f64,
    /// k_u of the potential (5.4), rad/s. Chosen: 0.05.
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 100.0)))]
    pub potential_gain_rad_s: f64,
    /// Section 5.5: use the vehicles' own headings in the potential instead of the virtual
    /// vehicles' (not backed by analysis, as the thesis says).
    pub heading_feedback: bool,
    pub phase: PhaseConvention,
    /// Period of each tracker's broadcast of phi, s (chosen: 1).
    #[cfg_attr(feature = "schema", schemars(range(min = 0.0, max = 86_400.0)))]
    pub exchange_period_s: f64,
}

impl Default for EncircleConfig {
    fn default() -> Self {
        Self {
            reference: ReferenceKind::Exosystem,
            radius_m: 5.0,
            omega0_rad_s: 0.1,
            delta_m: 0.2,
            gain_per_s: [8.0, 8.0],
            circle_gain: 0.5,
            potential_gain_rad_s: 0.05,
            heading_feedback: false,
            phase: PhaseConvention::Uniform,
            exchange_period_s: 1.0,
        }
    }
}

impl EncircleConfig {
    pub fn validate(&self, p: &str) -> Vec<FieldError> {
        let mut e = Vec::new();
        check_range(
            &mut e,
            &format!("{p}.radius_m"),
            self.radius_m,
            0.0,
            1e5,
            true,
        );
        check_range(
            &mut e,
            &format!("{p}.omega0_rad_s"),
            self.omega0_rad_s.abs(),
            0.0,
            10.0,
            true,
        );
        check_range(
            &mut e,
            &format!("{p}.delta_m"),
            self.delta_m,
            0.0,
            100.0,
            true,
        );
        for (k, g) in self.gain_per_s.iter().enumerate() {
            check_range(
                &mut e,
                &format!("{p}.gain_per_s.{k}"),
                *g,
                0.0,
                1000.0,
                true,
            );
        }
        check_range(
            &mut e,
            &format!("{p}.circle_gain"),
            self.circle_gain,
            0.0,
            1000.0,
            false,
        );
        check_range(
            &mut e,
            &format!("{p}.potential_gain_rad_s"),
            self.potential_gain_rad_s,
            0.0,
            100.0,
            false,
        );
        check_range(
            &mut e,
            &format!("{p}.exchange_period_s"),
            self.exchange_period_s,
            0.0,
            86_400.0,
            false,
        );
        e
    }
    /// Speed of the circular motion |omega_0|·R, m/s.
    pub fn speed_mps(&self) -> f64 {
        self.omega0_rad_s.abs() * self.radius_m
    }
}

/// The repulsive term of (5.4): +(k_u/|N_i|)·Σ_j Σ_{m=1}^{⌊N/2⌋} sin(m(phi_i − phi_j))/m.
/// (The text subtracts ∂U/∂phi with this sum as the gradient, which for k_u > 0 pulls the
/// headings together; the repulsion it describes, and Sepulchre's splay-state result, need
/// the opposite sign. Tested: three trackers end 2π/3 apart.)
pub fn potential_repulsion(phi_i: f64, neighbours: &[f64], fleet_size: usize, k_u: f64) -> f64 {
    if neighbours.is_empty() {
        return 0.0;
    }
    let harmonics = (fleet_size / 2).max(1);
    let sum: f64 = neighbours
        .iter()
        .map(|phi_j| {
            (1..=harmonics)
                .map(|m| (m as f64 * (phi_i - phi_j)).sin() / m as f64)
                .sum::<f64>()
        })
        .sum();
    k_u * sum / neighbours.len() as f64
}

/// The virtual vehicle of (5.3): relative position p* and heading phi.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Exosystem {
    pub p_star_m: [f64; 2],
    pub phi_rad: f64,
}

impl Exosystem {
    /// ṗ* = |omega_0|·R·[cos phi, sin phi] (5.3).
    pub fn velocity(&self, cfg: &EncircleConfig) -> [f64; 2] {
        let v = cfg.speed_mps();
        [v * self.phi_rad.cos(), v * self.phi_rad.sin()]
    }
    /// The circular law (5.4): omega_0·(1 + k·⟨ṗ*, p*⟩) + repulsion, with `repulsion` from
    /// [`potential_repulsion`].
    pub fn turn_rate(&self, cfg: &EncircleConfig, repulsion: f64) -> f64 {
        let v = self.velocity(cfg);
        let k = cfg.circle_gain / (cfg.speed_mps() * cfg.speed_mps()).max(1e-9);
        let radial = v[0] * self.p_star_m[0] + v[1] * self.p_star_m[1];
        cfg.omega0_rad_s * (1.0 + k * radial) + repulsion
    }
    /// Integrate (5.3) over `dt` at turn rate `r_hat` (exact for a constant rate).
    pub fn advance(&mut self, cfg: &EncircleConfig, r_hat: f64, dt: f64) {
        let v = cfg.speed_mps();
        let (phi0, phi1) = (self.phi_rad, self.phi_rad + r_hat * dt);
        let (dx, dy) = if (r_hat * dt).abs() < 1e-9 {
            (v * dt * phi0.cos(), v * dt * phi0.sin())
        } else {
            (
                v / r_hat * (phi1.sin() - phi0.sin()),
                -v / r_hat * (phi1.cos() - phi0.cos()),
            )
        };
        self.p_star_m[0] += dx;
        self.p_star_m[1] += dy;
        self.phi_rad = phi1;
    }
}

/// (5.20) with the chosen phase convention: p*_i(t) and its derivative, tracker `index` of
/// `fleet_size` (0-based: i − 1).
pub fn trigonometric_reference(
    cfg: &EncircleConfig,
    t_s: f64,
    index: usize,
    fleet_size: usize,
) -> ([f64; 2], [f64; 2]) {
    let slot = 2.0 * PI * index as f64 / fleet_size.max(1) as f64;
    let phase = match cfg.phase {
        PhaseConvention::Uniform => slot,
        PhaseConvention::Thesis => 2.0 * slot,
    };
    let (w, r) = (cfg.omega0_rad_s, cfg.radius_m);
    let a = w * t_s + phase;
    (
        [r * a.cos(), r * a.sin()],
        [-r * w * a.sin(), r * w * a.cos()],
    )
}

/// The tracking law (5.8): [u, r] = Δ⁻¹·(R(psi)ᵀ·ṗ* − K·(e − δ)), with the error (5.2)
/// e = R(psi)ᵀ·((p − c) − p*) and δ = [−delta, 0] (5.6), so e − δ is the error of the point
/// delta ahead of the vehicle. `relative_m` is p − c. Returns (surge m/s, yaw rate rad/s).
pub fn tracking_law(
    cfg: &EncircleConfig,
    heading_rad: f64,
    relative_m: [f64; 2],
    p_star_m: [f64; 2],
    p_star_rate_mps: [f64; 2],
) -> (f64, f64) {
    let (s, c) = heading_rad.sin_cos();
    let body = |v: [f64; 2]| [c * v[0] + s * v[1], -s * v[0] + c * v[1]];
    let e = body([relative_m[0] - p_star_m[0], relative_m[1] - p_star_m[1]]);
    let eps = [e[0] + cfg.delta_m, e[1]];
    let ff = body(p_star_rate_mps);
    let u = ff[0] - cfg.gain_per_s[0] * eps[0];
    let r = (ff[1] - cfg.gain_per_s[1] * eps[1]) / cfg.delta_m;
    (u, r)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wrap(a: f64) -> f64 {
        crate::guidance::wrap_angle(a)
    }

    #[test]
    fn three_exosystems_reach_the_circle_spread_uniformly() {
        let cfg = EncircleConfig::default();
        let mut ex = [0.0, 0.3, 0.5].map(|phi| Exosystem {
            p_star_m: [0.0; 2],
            phi_rad: phi,
        });
        let dt = 0.05;
        for _ in 0..40_000 {
            let phis: Vec<f64> = ex.iter().map(|e| e.phi_rad).collect();
            let rates: Vec<f64> = (0..3)
                .map(|i| {
                    let others: Vec<f64> = (0..3).filter(|&j| j != i).map(|j| phis[j]).collect();
                    let rep = potential_repulsion(phis[i], &others, 3, cfg.potential_gain_rad_s);
                    ex[i].turn_rate(&cfg, rep)
                })
                .collect();
            for i in 0..3 {
                ex[i].advance(&cfg, rates[i], dt);
            }
        }
        for e in &ex {
            let r = e.p_star_m[0].hypot(e.p_star_m[1]);
            assert!((r - cfg.radius_m).abs() < 0.01, "radius {r}");
        }
        let mut gaps: Vec<f64> = (0..3)
            .map(|i| wrap(ex[(i + 1) % 3].phi_rad - ex[i].phi_rad).abs())
            .collect();
        gaps.sort_by(f64::total_cmp);
        for g in gaps {
            assert!((g - 2.0 * PI / 3.0).abs() < 0.01, "gap {g}");
        }
    }

    #[test]
    fn the_thesis_phase_stacks_even_fleets_and_the_uniform_one_does_not() {
        let mut cfg = EncircleConfig::default();
        let angle = |cfg: &EncircleConfig, i| {
            let (p, _) = trigonometric_reference(cfg, 0.0, i, 4);
            p[1].atan2(p[0])
        };
        cfg.phase = PhaseConvention::Thesis;
        assert!(
            wrap(angle(&cfg, 0) - angle(&cfg, 2)).abs() < 1e-9,
            "stacked"
        );
        cfg.phase = PhaseConvention::Uniform;
        for i in 0..4 {
            let d = wrap(angle(&cfg, (i + 1) % 4) - angle(&cfg, i));
            assert!((d - PI / 2.0).abs() < 1e-9);
        }
    }

    #[test]
    fn a_unicycle_tracks_a_moving_reference_within_the_epsilon_bound() {
        // (5.9)–(5.10): distance to the target ends in [R − delta − eps, R + delta + eps] with
        // eps = |ċ| / lambda_min(K).
        let cfg = EncircleConfig {
            gain_per_s: [2.0, 2.0],
            ..Default::default()
        };
        let vt: [f64; 2] = [0.05, 0.05];
        let eps = f64::hypot(vt[0], vt[1]) / 2.0;
        let (mut p, mut psi, mut c) = ([8.0, -3.0], 1.0f64, [0.0, 0.0]);
        let dt = 0.01;
        let mut worst: f64 = 0.0;
        for k in 0..60_000 {
            let t = k as f64 * dt;
            let (ps, pd) = trigonometric_reference(&cfg, t, 0, 1);
            let (u, r) = tracking_law(&cfg, psi, [p[0] - c[0], p[1] - c[1]], ps, pd);
            p[0] += u * psi.cos() * dt;
            p[1] += u * psi.sin() * dt;
            psi += r * dt;
            c[0] += vt[0] * dt;
            c[1] += vt[1] * dt;
            if t > 300.0 {
                let d = (p[0] - c[0]).hypot(p[1] - c[1]);
                worst = worst.max((d - cfg.radius_m).abs());
            }
        }
        assert!(
            worst <= cfg.delta_m + eps,
            "{worst} > {}",
            cfg.delta_m + eps
        );
    }
}
