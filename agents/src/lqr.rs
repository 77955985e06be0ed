//! Heading LQR: the linear model (3.4), Bryson's rule (3.7)–(3.9), the algebraic Riccati
//! equation (3.12) solved in code, and the servo (3.13). No gain is hard-coded.

use crate::dynamics::params::MedusaParams;
use nalgebra::{Matrix3, Matrix6, SMatrix, Vector3};

/// Bryson normalisation of (3.7)–(3.9): the largest acceptable heading error, yaw rate, sway
/// speed and yaw moment. Q = diag(1/psi_max², 1/r_max², 1/v_max²) (the positive-definite
/// reading of (3.8)); R = 1/tau_max as (3.9) prints it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrysonLimits {
    pub psi_max_rad: f64,
    pub r_max_rad_s: f64,
    pub v_max_mps: f64,
    pub tau_max_nm: f64,
}

/// The linear heading model (3.4) about surge `u0` (the thesis linearises at u0 = 1 m/s).
/// State [psi, r, v], input tau_r.
pub fn heading_model(p: &MedusaParams, u0_mps: f64) -> (Matrix3<f64>, Vector3<f64>) {
    let a = Matrix3::new(
        0.0,
        1.0,
        0.0,
        0.0,
        p.n_r / p.m_r(),
        p.m_uv() * u0_mps / p.m_r(),
        0.0,
        -p.m_u() * u0_mps / p.m_v(),
        p.y_v / p.m_v(),
    );
    let b = Vector3::new(0.0, 1.0 / p.m_r(), 0.0);
    (a, b)
}

/// Q and R of Bryson's rule.
pub fn bryson(l: &BrysonLimits) -> (Matrix3<f64>, f64) {
    let q = Matrix3::from_diagonal(&Vector3::new(
        1.0 / l.psi_max_rad.powi(2),
        1.0 / l.r_max_rad_s.powi(2),
        1.0 / l.v_max_mps.powi(2),
    ));
    (q, 1.0 / l.tau_max_nm)
}

/// Residual of (3.12): A^T P + P A − P B R^-1 B^T P + Q.
pub fn riccati_residual(
    a: &Matrix3<f64>,
    b: &Vector3<f64>,
    q: &Matrix3<f64>,
    r: f64,
    p: &Matrix3<f64>,
) -> Matrix3<f64> {
    a.transpose() * p + p * a - p * b * b.transpose() * p / r + q
}

/// Solve (3.12) through the stable invariant subspace of the Hamiltonian
/// H = [A, −B R^-1 B^T; −Q, −A^T], found with the matrix sign function (scaled Newton
/// iteration): with W = sign(H), [W12; W22 + I] P = −[W11 + I; W21].
pub fn care_sign_function(
    a: &Matrix3<f64>,
    b: &Vector3<f64>,
    q: &Matrix3<f64>,
    r: f64,
) -> Option<Matrix3<f64>> {
    let g = b * b.transpose() / r;
    let mut h = Matrix6::zeros();
    h.fixed_view_mut::<3, 3>(0, 0).copy_from(a);
    h.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-g));
    h.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-q));
    h.fixed_view_mut::<3, 3>(3, 3).copy_from(&(-a.transpose()));
    let mut z = h;
    for _ in 0..100 {
        let inv = z.try_inverse()?;
        let c = z.determinant().abs().powf(-1.0 / 6.0);
        let next = (z * c + inv / c) * 0.5;
        let change = (next - z).norm() / next.norm();
        z = next;
        if change < 1e-14 {
            break;
        }
    }
    let w11 = z.fixed_view::<3, 3>(0, 0).into_owned();
    let w12 = z.fixed_view::<3, 3>(0, 3).into_owned();
    let w21 = z.fixed_view::<3, 3>(3, 0).into_owned();
    let w22 = z.fixed_view::<3, 3>(3, 3).into_owned();
    let mut m = SMatrix::<f64, 6, 3>::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&w12);
    m.fixed_view_mut::<3, 3>(3, 0)
        .copy_from(&(w22 + Matrix3::identity()));
    let mut n = SMatrix::<f64, 6, 3>::zeros();
    n.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(-(w11 + Matrix3::identity())));
    n.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-w21));
    let p = m.svd(true, true).solve(&n, 1e-15).ok()?;
    Some((p + p.transpose()) * 0.5)
}

/// Solve A_c^T P + P A_c = −S (Kronecker form, 9×9).
fn lyapunov(ac: &Matrix3<f64>, s: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let i3 = Matrix3::<f64>::identity();
    let act = ac.transpose();
    let mut k = SMatrix::<f64, 9, 9>::zeros();
    // vec(A^T P) = (I ⊗ A^T) vec(P); vec(P A) = (A^T ⊗ I) vec(P) (column-major vec).
    for i in 0..3 {
        for j in 0..3 {
            for r in 0..3 {
                for c in 0..3 {
                    k[(3 * j + i, 3 * c + r)] +=
                        i3[(j, c)] * act[(i, r)] + act[(j, c)] * i3[(i, r)];
                }
            }
        }
    }
    let rhs = SMatrix::<f64, 9, 1>::from_iterator((-s).iter().copied());
    let x = k.lu().solve(&rhs)?;
    Some(Matrix3::from_iterator(x.iter().copied()))
}

/// A second, independent solution of (3.12): integrate the Riccati differential equation
/// P' = A^T P + P A − P G P + Q from P = 0 towards its steady state (which is the
/// stabilising solution), then polish with Newton–Kleinman iterations.
pub fn care_newton_kleinman(
    a: &Matrix3<f64>,
    b: &Vector3<f64>,
    q: &Matrix3<f64>,
    r: f64,
) -> Option<Matrix3<f64>> {
    let f = |p: &Matrix3<f64>| riccati_residual(a, b, q, r, p);
    let mut p = Matrix3::zeros();
    let h = 0.01;
    for _ in 0..2_000_000 {
        let k1 = f(&p);
        let k2 = f(&(p + k1 * (h / 2.0)));
        let k3 = f(&(p + k2 * (h / 2.0)));
        let k4 = f(&(p + k3 * h));
        p += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        if k1.norm() < 1e-6 * (1.0 + p.norm()) {
            break;
        }
    }
    for _ in 0..50 {
        let k = b.transpose() * p / r;
        let ac = a - b * k;
        let next = lyapunov(&ac, &(q + k.transpose() * k * r))?;
        let done = (next - p).norm() < 1e-15 * (1.0 + p.norm());
        p = (next + next.transpose()) * 0.5;
        if done {
            break;
        }
    }
    Some(p)
}

/// The heading servo (3.13): tau_r = −kp·(psi − psi_ref) − kd·r, from the LQR gain
/// K = R^-1 B^T P = [kp, kd, k_sway]; the sway term is dropped (sway is not measured).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingServo {
    pub kp: f64,
    pub kd: f64,
    /// The LQR's sway gain, kept for reference.
    pub k_sway: f64,
}

impl HeadingServo {
    pub fn design(p: &MedusaParams, limits: &BrysonLimits, u0_mps: f64) -> Option<Self> {
        let (a, b) = heading_model(p, u0_mps);
        let (q, r) = bryson(limits);
        let pm = care_sign_function(&a, &b, &q, r)?;
        let k = b.transpose() * pm / r;
        Some(Self {
            kp: k[0],
            kd: k[1],
            k_sway: k[2],
        })
    }

    /// Yaw moment for a heading error (rad, wrapped) and yaw rate (rad/s).
    pub fn torque(&self, heading_error_rad: f64, yaw_rate_rad_s: f64) -> f64 {
        -self.kp * heading_error_rad - self.kd * yaw_rate_rad_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn thesis_limits() -> BrysonLimits {
        BrysonLimits {
            psi_max_rad: 80f64.to_radians(),
            r_max_rad_s: 2.0,
            v_max_mps: 1.0,
            tau_max_nm: 5.0,
        }
    }
    fn fast_limits() -> BrysonLimits {
        BrysonLimits {
            psi_max_rad: 10f64.to_radians(),
            r_max_rad_s: 0.2,
            v_max_mps: 0.1,
            tau_max_nm: 5.0,
        }
    }

    #[test]
    fn riccati_is_solved_two_ways_that_agree() {
        let p = MedusaParams::default();
        for l in [thesis_limits(), fast_limits()] {
            let (a, b) = heading_model(&p, 1.0);
            let (q, r) = bryson(&l);
            let ps = care_sign_function(&a, &b, &q, r).unwrap();
            let pn = care_newton_kleinman(&a, &b, &q, r).unwrap();
            assert!(
                riccati_residual(&a, &b, &q, r, &ps).norm() < 1e-9,
                "{}",
                riccati_residual(&a, &b, &q, r, &ps).norm()
            );
            assert!(riccati_residual(&a, &b, &q, r, &pn).norm() < 1e-9);
            let (ks, kn) = (b.transpose() * ps / r, b.transpose() * pn / r);
            assert!((ks - kn).norm() < 1e-6, "{ks} vs {kn}");
            // P is positive definite and the closed loop is stable.
            assert!(ps.symmetric_eigenvalues().iter().all(|e| *e > 0.0));
            let ac = a - b * ks;
            assert!(ac.complex_eigenvalues().iter().all(|e| e.re < 0.0), "{ac}");
        }
    }

    #[test]
    fn presets_give_the_reproduction_gains() {
        let p = MedusaParams::default();
        let slow = HeadingServo::design(&p, &thesis_limits(), 1.0).unwrap();
        assert!(
            (slow.kp - 1.60).abs() < 0.01
                && (slow.kd - 7.08).abs() < 0.01
                && (slow.k_sway + 5.02).abs() < 0.01,
            "{slow:?}"
        );
        let fast = HeadingServo::design(&p, &fast_limits(), 1.0).unwrap();
        assert!(
            (fast.kp - 12.8).abs() < 0.1 && (fast.kd - 19.7).abs() < 0.1,
            "{fast:?}"
        );
    }
}
