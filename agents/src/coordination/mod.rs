//! Cooperative path following, thesis chapter 4 and section 6.6.6: the communication graph's
//! normalised Laplacian (4.14)–(4.18), coordination laws ((4.10) saturated, (4.22) tanh), the
//! discrete-time estimators of the neighbours' path parameters (4.26)–(4.28), and the
//! communication (trigger) policies, and a vehicle's [`Coordinator`] that runs them. All pure.
//!
//! To add a policy: implement [`TriggerPolicy`], add a variant (and its parameter struct) to
//! [`PolicyConfig`] and one arm to [`make_policy`]; select it with `policy = { type = "name" }`.

mod config;
pub mod coordinator;

pub use config::{
    make_policy, ContinuousConfig, CoordinationConfig, DecayingConfig, EstimatorRate, EventConfig,
    LawConfig, PeriodicConfig, PolicyConfig, SaturatedConfig, TanhConfig,
};
pub use coordinator::{CoordinationSetup, Coordinator, GammaMap, GammaTrack};

/// Is the undirected graph `adj` connected? (Consensus needs it.)
pub fn connected(adj: &[Vec<bool>]) -> bool {
    let n = adj.len();
    if n == 0 {
        return true;
    }
    let mut seen = vec![false; n];
    let mut stack = vec![0];
    seen[0] = true;
    while let Some(i) = stack.pop() {
        for j in 0..n {
            if adj[i][j] && !seen[j] {
                seen[j] = true;
                stack.push(j);
            }
        }
    }
    seen.into_iter().all(|s| s)
}

/// Normalised Laplacian L_D = D^-1 (D − A), (4.18); rows of isolated nodes are zero.
pub fn normalized_laplacian(adj: &[Vec<bool>]) -> Vec<Vec<f64>> {
    let n = adj.len();
    (0..n)
        .map(|i| {
            let deg = adj[i].iter().filter(|x| **x).count() as f64;
            (0..n)
                .map(|j| {
                    if deg == 0.0 {
                        0.0
                    } else if i == j {
                        1.0
                    } else if adj[i][j] {
                        -1.0 / deg
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect()
}

/// Coordination error of vehicle i, (4.20)/(4.27): the mean over its neighbours of
/// gamma_i − gamma_j, each difference taken to the nearest lap where the path is closed
/// (`lap`: gamma units per lap, 0 on an open path), since there gamma and gamma + lap are the
/// same place: a vehicle 60° behind closes 60°, not 300°.
pub fn coordination_error(own_gamma: f64, neighbour_gammas: &[f64], lap: f64) -> f64 {
    if neighbour_gammas.is_empty() {
        0.0
    } else {
        neighbour_gammas
            .iter()
            .map(|g| nearest_lap(own_gamma - g, lap))
            .sum::<f64>()
            / neighbour_gammas.len() as f64
    }
}

/// A difference of gammas taken to the nearest lap, in [−lap/2, lap/2] (unchanged if `lap` is 0).
pub fn nearest_lap(difference: f64, lap: f64) -> f64 {
    if lap > 0.0 {
        difference - lap * (difference / lap).round()
    } else {
        difference
    }
}

/// A coordination law: the speed correction v_c (gamma units/s) for a coordination error.
pub trait CoordinationLaw {
    fn correction(&self, coordination_error: f64) -> f64;
}

/// (4.22)–(4.23): v_c = −k_e·tanh(zeta).
pub struct TanhLaw {
    pub k_e: f64,
}
impl CoordinationLaw for TanhLaw {
    fn correction(&self, zeta: f64) -> f64 {
        -self.k_e * zeta.tanh()
    }
}

/// (4.10) with saturation: v_c = −sat(K_c·zeta, ±limit). For two vehicles zeta = gamma_1 − gamma_2
/// and the error decays as e^(−2·K_c·t) while unsaturated, (4.13).
pub struct SaturatedLaw {
    pub k_c: f64,
    pub limit: f64,
}
impl CoordinationLaw for SaturatedLaw {
    fn correction(&self, zeta: f64) -> f64 {
        (-self.k_c * zeta).clamp(-self.limit, self.limit)
    }
}

/// When a vehicle broadcasts its coordination state.
pub trait TriggerPolicy {
    /// At time `t_s`, with own estimation error |gamma − gamma_hat| and `silence_s` since the
    /// last broadcast: broadcast now?
    fn fire(&mut self, tick: u64, t_s: f64, estimation_error: f64, silence_s: f64) -> bool;
    /// The earliest tick at or after `next_tick` at which `fire` could say yes, if the policy
    /// knows it without the vehicle's state (periodic); otherwise `next_tick`.
    fn quiet_until(&self, next_tick: u64) -> u64 {
        next_tick
    }
}

/// Broadcast at every tick ("continuous" communications, section 4.4).
pub struct Continuous;
impl TriggerPolicy for Continuous {
    fn fire(&mut self, _: u64, _: f64, _: f64, _: f64) -> bool {
        true
    }
}

/// Broadcast every `period_ticks`, from `phase_ticks`.
pub struct PeriodicPolicy(pub crate::node::Periodic);
impl TriggerPolicy for PeriodicPolicy {
    fn fire(&mut self, tick: u64, _: f64, _: f64, _: f64) -> bool {
        self.0.fires(tick)
    }
    fn quiet_until(&self, next_tick: u64) -> u64 {
        self.0.next_fire(next_tick)
    }
}

/// (6.14): broadcast when |gamma − gamma_hat| >= k_c.
pub struct EventTriggered {
    pub k_c: f64,
}
impl TriggerPolicy for EventTriggered {
    fn fire(&mut self, _: u64, _: f64, err: f64, _: f64) -> bool {
        err >= self.k_c
    }
}

/// The decaying threshold of DSOR's MEDUSA software: |gamma − gamma_hat| > c0 + c1·e^(−alpha·t).
pub struct DecayingThreshold {
    pub c0: f64,
    pub c1: f64,
    pub alpha: f64,
}
impl TriggerPolicy for DecayingThreshold {
    fn fire(&mut self, _: u64, t_s: f64, err: f64, _: f64) -> bool {
        err > self.c0 + self.c1 * (-self.alpha * t_s).exp()
    }
}

/// Any policy, plus a heartbeat: broadcast anyway after `max_silence_s` without one, each
/// silence longer by its seeded [`Jitter`] draw (the k-th after the k-th broadcast), so that
/// vehicles with the same heartbeat do not lock in phase.
pub struct WithHeartbeat {
    pub inner: Box<dyn TriggerPolicy>,
    pub max_silence_s: f64,
    pub jitter: crate::node::Jitter,
    pub tick_s: f64,
    /// Broadcasts so far (every `fire` that says yes is one).
    broadcasts: u64,
    /// How late the next heartbeat is, s: the draw for `broadcasts`, made once per broadcast
    /// rather than every tick.
    late_s: f64,
}
impl WithHeartbeat {
    pub fn new(
        inner: Box<dyn TriggerPolicy>,
        max_silence_s: f64,
        jitter: crate::node::Jitter,
        tick_s: f64,
    ) -> Self {
        Self {
            inner,
            max_silence_s,
            jitter,
            tick_s,
            broadcasts: 0,
            late_s: shoal_base::tick_time_s(jitter.delay_ticks(0), tick_s),
        }
    }
}
impl TriggerPolicy for WithHeartbeat {
    fn fire(&mut self, tick: u64, t_s: f64, err: f64, silence_s: f64) -> bool {
        let fire = self.inner.fire(tick, t_s, err, silence_s)
            || silence_s >= self.max_silence_s + self.late_s - 1e-9;
        if fire {
            self.broadcasts += 1;
            self.late_s =
                shoal_base::tick_time_s(self.jitter.delay_ticks(self.broadcasts), self.tick_s);
        }
        fire
    }
}

/// One vehicle's estimate of one vehicle's path parameter (4.26), reset on news.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Estimate {
    pub gamma: f64,
    pub rate: f64,
    pub heard: bool,
}

impl Estimate {
    /// Reset from news: gamma at `stamp_s` with `rate`; propagated to `now_s` if `timestamps`.
    pub fn reset(&mut self, gamma: f64, rate: f64, stamp_s: f64, now_s: f64, timestamps: bool) {
        self.gamma = if timestamps {
            gamma + rate * (now_s - stamp_s)
        } else {
            gamma
        };
        self.rate = rate;
        self.heard = true;
    }
    /// One step of (4.26) with the agreed rate.
    pub fn predict(&mut self, dt: f64) {
        if self.heard {
            self.gamma += self.rate * dt;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ring(n: usize) -> Vec<Vec<bool>> {
        (0..n)
            .map(|i| {
                (0..n)
                    .map(|j| j != i && ((i + 1) % n == j || (j + 1) % n == i))
                    .collect()
            })
            .collect()
    }

    #[test]
    fn laplacian_rows_sum_to_zero_and_connectivity_is_detected() {
        let l = normalized_laplacian(&ring(5));
        for row in &l {
            assert!(row.iter().sum::<f64>().abs() < 1e-12);
        }
        assert!(connected(&ring(5)));
        let mut cut = ring(4);
        for (a, b) in [(0, 1), (2, 3)] {
            cut[a][b] = false;
            cut[b][a] = false;
        }
        assert!(!connected(&cut));
    }

    #[test]
    fn two_vehicles_converge_at_rate_two_k_c_while_unsaturated() {
        // (4.10)–(4.13) with continuous communication: e' = −2 K_c e.
        let law = SaturatedLaw {
            k_c: 0.1,
            limit: 10.0,
        };
        let (mut g1, mut g2, dt, v_r) = (5.0, 0.0, 0.001, 0.5);
        let e0: f64 = g1 - g2;
        for _ in 0..10_000 {
            let (v1, v2) = (v_r + law.correction(g1 - g2), v_r + law.correction(g2 - g1));
            g1 += v1 * dt;
            g2 += v2 * dt;
        }
        let expected = e0 * (-2.0 * 0.1 * 10.0f64).exp();
        assert!(
            ((g1 - g2) - expected).abs() < 1e-3 * e0,
            "{} vs {expected}",
            g1 - g2
        );
        // Saturated, the error falls linearly at 2·limit.
        let law = SaturatedLaw {
            k_c: 0.1,
            limit: 0.05,
        };
        let (mut g1, mut g2) = (5.0, 0.0);
        for _ in 0..1000 {
            let (v1, v2) = (v_r + law.correction(g1 - g2), v_r + law.correction(g2 - g1));
            g1 += v1 * 0.01;
            g2 += v2 * 0.01;
        }
        assert!(((g1 - g2) - (5.0 - 2.0 * 0.05 * 10.0)).abs() < 1e-9);
    }

    #[test]
    fn n_vehicles_reach_consensus_on_connected_graphs() {
        let complete = |n: usize| -> Vec<Vec<bool>> {
            (0..n).map(|i| (0..n).map(|j| i != j).collect()).collect()
        };
        let line = |n: usize| -> Vec<Vec<bool>> {
            (0..n)
                .map(|i| (0..n).map(|j| i.abs_diff(j) == 1).collect())
                .collect()
        };
        for adj in [ring(6), complete(5), line(5)] {
            let n = adj.len();
            let law = TanhLaw { k_e: 0.2 };
            let mut g: Vec<f64> = (0..n).map(|i| (i as f64 * 1.7) % 3.0).collect();
            for _ in 0..20_000 {
                let z: Vec<f64> = (0..n)
                    .map(|i| {
                        coordination_error(
                            g[i],
                            &(0..n)
                                .filter(|&j| adj[i][j])
                                .map(|j| g[j])
                                .collect::<Vec<_>>(),
                            0.0,
                        )
                    })
                    .collect();
                for i in 0..n {
                    g[i] += (0.1 + law.correction(z[i])) * 0.01;
                }
            }
            let spread = g.iter().cloned().fold(f64::MIN, f64::max)
                - g.iter().cloned().fold(f64::MAX, f64::min);
            assert!(spread < 1e-3, "spread {spread} on {adj:?}");
        }
    }

    #[test]
    fn gamma_differences_are_taken_to_the_nearest_lap_on_closed_paths() {
        use std::f64::consts::PI;
        // Fig. 4.6: a vehicle 60° behind its neighbour, whose gamma reads 5π/3 ahead.
        let z = coordination_error(5.0 * PI / 3.0, &[0.0], 2.0 * PI);
        assert!((z + PI / 3.0).abs() < 1e-12, "{z}");
        // Laps apart is no error at all; an open path is not wrapped.
        assert!(coordination_error(4.0 * PI + 0.1, &[0.0], 2.0 * PI).abs() - 0.1 < 1e-12);
        assert_eq!(coordination_error(5.0, &[1.0, 2.0], 0.0), 3.5);
        // The mean of the wrapped differences, each to its own nearest lap.
        let z = coordination_error(0.1, &[2.0 * PI - 0.1, 0.3], 2.0 * PI);
        assert!((z - 0.0).abs() < 1e-12, "{z}");
    }

    #[test]
    fn policies_fire_as_specified() {
        let c = CoordinationConfig {
            policy: PolicyConfig::Event(EventConfig {
                k_c: 0.2,
                max_silence_s: 5.0,
            }),
            ..Default::default()
        };
        let mut p = make_policy(&c, 0.0, 0.1, crate::node::Jitter::default());
        assert!(!p.fire(0, 0.0, 0.1, 1.0) && p.fire(0, 0.0, 0.25, 1.0));
        assert!(p.fire(0, 0.0, 0.0, 5.0), "heartbeat");
        let mut d = DecayingThreshold {
            c0: 0.001,
            c1: 5.0,
            alpha: 1.0,
        };
        assert!(!d.fire(0, 0.0, 1.0, 0.0) && d.fire(0, 10.0, 0.01, 0.0));
        let mut e = Estimate::default();
        e.reset(1.0, 0.5, 2.0, 3.0, true);
        assert!((e.gamma - 1.5).abs() < 1e-12);
        e.predict(0.1);
        assert!((e.gamma - 1.55).abs() < 1e-12);
    }
}
