//! The complementary filter (3.25) that estimates the ocean current from position (DGPS-like)
//! and water-relative velocity (DVL-like) measurements, discretised with the control period.

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CurrentFilter {
    pub k3: f64,
    pub k4: f64,
    pub position_m: [f64; 2],
    pub current_mps: [f64; 2],
}

impl CurrentFilter {
    /// Estimates start at the first position measurement and zero current, as in Fig. 3.9.
    pub fn new(k3: f64, k4: f64, first_position_m: [f64; 2]) -> Self {
        Self {
            k3,
            k4,
            position_m: first_position_m,
            current_mps: [0.0; 2],
        }
    }

    /// One step of `dt` s with measured position `p_m` and inertial-frame water velocity `v_m`:
    /// p̂' = k3·(p_m − p̂) + v_m + v̂_c,  v̂_c' = k4·(p_m − p̂).
    pub fn update(&mut self, p_m: [f64; 2], v_m: [f64; 2], dt: f64) {
        for i in 0..2 {
            let innovation = p_m[i] - self.position_m[i];
            self.position_m[i] += dt * (self.k3 * innovation + v_m[i] + self.current_mps[i]);
            self.current_mps[i] += dt * self.k4 * innovation;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimate_converges_to_the_true_current() {
        let (vc, vw) = ([0.15, -0.1], [0.5, 0.2]);
        let mut p = [0.0, 0.0];
        let mut f = CurrentFilter::new(2.0, 0.2, p);
        for _ in 0..3000 {
            for i in 0..2 {
                p[i] += 0.1 * (vw[i] + vc[i]);
            }
            f.update(p, vw, 0.1);
        }
        assert!(
            (f.current_mps[0] - vc[0]).abs() < 1e-3 && (f.current_mps[1] - vc[1]).abs() < 1e-3,
            "{:?}",
            f.current_mps
        );
    }
}
