//! A vehicle's part in cooperative path following (ch. 4, section 6.6.6): its path parameter
//! gamma, its estimates of its neighbours' (4.26), the coordination error (4.27) and
//! correction (4.28), its speed reference (4.21), and when it broadcasts.

use super::{
    coordination_error, make_policy, CoordinationConfig, CoordinationLaw, Estimate, EstimatorRate,
    TriggerPolicy,
};
use crate::message::Message;
use crate::node::Received;
use crate::path::Projection;

/// The vehicle's part in a coordinated mission.
#[derive(Debug, Clone)]
pub struct CoordinationSetup {
    pub config: CoordinationConfig,
    /// Node indices of its neighbours in the communication graph (vehicles only).
    pub neighbours: Vec<u32>,
    /// Phase of a periodic policy and time of the first broadcast, s.
    pub phase_s: f64,
    /// Seed and stream of its timing jitter (`timing_jitter_s`).
    pub jitter_seed: u64,
    pub jitter_stream: u64,
}

/// How a vehicle's path length maps to gamma.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GammaMap {
    /// Metres of path per unit of gamma (4.5)–(4.6).
    pub scale_m: f64,
    /// Formation offset added to gamma, gamma units.
    pub offset: f64,
    /// Length of a closed path, over whose laps gamma is unwrapped, m (0: an open path).
    pub lap_m: f64,
}

impl GammaMap {
    /// gamma units per lap of a closed path (0 on an open one).
    pub fn lap(&self) -> f64 {
        if self.lap_m > 0.0 {
            self.lap_m / self.scale_m
        } else {
            0.0
        }
    }
}

/// gamma (4.5)–(4.6) from successive projections' along-path lengths, unwrapped over the laps
/// of a closed path: the coordinator's from the navigation projection, the report's from the
/// true one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GammaTrack {
    map: GammaMap,
    last_along_m: Option<f64>,
    laps: f64,
}

impl GammaTrack {
    pub fn new(map: GammaMap) -> Self {
        Self {
            map,
            last_along_m: None,
            laps: 0.0,
        }
    }

    /// gamma at along-path length `along` (m); a lap is counted when `along` jumps by more
    /// than half a lap.
    pub fn gamma(&mut self, along: f64) -> f64 {
        let lap_m = self.map.lap_m;
        if let Some(last) = self.last_along_m {
            if lap_m > 0.0 && along - last < -lap_m / 2.0 {
                self.laps += 1.0;
            } else if lap_m > 0.0 && along - last > lap_m / 2.0 {
                self.laps -= 1.0;
            }
        }
        self.last_along_m = Some(along);
        (along + self.laps * lap_m) / self.map.scale_m + self.map.offset
    }
}

pub struct Coordinator {
    cfg: CoordinationConfig,
    law: Box<dyn CoordinationLaw>,
    policy: Box<dyn TriggerPolicy>,
    own: Estimate,
    others: Vec<(u32, Estimate)>,
    map: GammaMap,
    track: GammaTrack,
    last_broadcast_s: f64,
    /// No broadcast before this: vehicle i of N starts at i·first_broadcast_spread_s/N, so that a fleet that
    /// starts together does not talk at once (and collide) forever.
    first_broadcast_s: f64,
    gamma: f64,
    zeta_hat: f64,
    v_c: f64,
}

impl Coordinator {
    pub fn new(setup: CoordinationSetup, map: GammaMap, tick_s: f64) -> Self {
        Self {
            law: setup.config.law(),
            policy: make_policy(
                &setup.config,
                setup.phase_s,
                tick_s,
                crate::node::Jitter::from_seconds(
                    setup.config.timing_jitter_s,
                    tick_s,
                    setup.jitter_seed,
                    setup.jitter_stream,
                ),
            ),
            own: Estimate::default(),
            others: setup
                .neighbours
                .iter()
                .map(|j| (*j, Estimate::default()))
                .collect(),
            map,
            track: GammaTrack::new(map),
            last_broadcast_s: f64::NEG_INFINITY,
            first_broadcast_s: setup.phase_s,
            gamma: 0.0,
            zeta_hat: 0.0,
            v_c: 0.0,
            cfg: setup.config,
        }
    }

    /// A neighbour's coordination message resets our estimate of it (4.26), (6.6.6).
    pub fn hear(&mut self, r: &Received, t_s: f64) {
        if let Message::Coordination {
            stamp_s,
            gamma,
            gamma_rate,
        } = r.message
        {
            let rate = match self.cfg.estimator_rate {
                EstimatorRate::Nominal | EstimatorRate::Coupled => self.cfg.v_r,
                EstimatorRate::Reported => gamma_rate,
            };
            if let Some((_, e)) = self.others.iter_mut().find(|(j, _)| *j == r.src) {
                e.reset(gamma, rate, stamp_s, t_s, self.cfg.timestamps);
            }
        }
    }

    /// One tick of the coordination (ch. 4, 6.6.6) on the tick's projection `pr`: gamma, the
    /// estimated coordination error (4.27) and correction (4.28), the speed reference
    /// scale·(v_r + v_c) (4.21), and the broadcast the trigger policy asks for (resetting the
    /// sender's own estimate, as its neighbours will).
    pub fn step(&mut self, tick: u64, t_s: f64, pr: &Projection) -> (f64, Option<Message>) {
        self.gamma = self.track.gamma(pr.along_m);
        // (4.27)–(4.28) on the estimates of the neighbours heard so far (to the nearest lap).
        let heard: Vec<f64> = self
            .others
            .iter()
            .filter(|(_, e)| e.heard)
            .map(|(_, e)| e.gamma)
            .collect();
        self.zeta_hat = coordination_error(self.gamma, &heard, self.map.lap());
        self.v_c = self.law.correction(self.zeta_hat);
        let rate = self.cfg.v_r + self.v_c;
        let speed_ref = (self.map.scale_m * rate).max(0.0);
        (speed_ref, self.broadcast(tick, t_s, rate))
    }

    /// (6.14) and friends: broadcast, and reset our own estimate as the neighbours will.
    fn broadcast(&mut self, tick: u64, t_s: f64, rate: f64) -> Option<Message> {
        let err = if self.own.heard {
            (self.gamma - self.own.gamma).abs()
        } else {
            f64::INFINITY
        };
        if !(t_s >= self.first_broadcast_s - 1e-9
            && self
                .policy
                .fire(tick, t_s, err, t_s - self.last_broadcast_s))
        {
            return None;
        }
        let own_rate = match self.cfg.estimator_rate {
            EstimatorRate::Nominal | EstimatorRate::Coupled => self.cfg.v_r,
            EstimatorRate::Reported => rate,
        };
        self.own.reset(self.gamma, own_rate, t_s, t_s, false);
        self.last_broadcast_s = t_s;
        Some(Message::Coordination {
            stamp_s: t_s,
            gamma: self.gamma,
            gamma_rate: rate,
        })
    }

    /// (4.26): every estimate moves on at its agreed rate until the next news.
    pub fn predict(&mut self, dt: f64) {
        if self.cfg.estimator_rate == EstimatorRate::Coupled {
            self.couple_rates();
        }
        self.own.predict(dt);
        for (_, e) in &mut self.others {
            e.predict(dt);
        }
    }

    /// (4.26) on the estimates: each one's rate is v_r plus the coordination law's
    /// correction on its difference from the mean of the other estimates held (own included).
    fn couple_rates(&mut self) {
        let lap = self.map.lap();
        let mut all: Vec<f64> = vec![self.own.gamma];
        all.extend(
            self.others
                .iter()
                .filter(|(_, e)| e.heard)
                .map(|(_, e)| e.gamma),
        );
        if !self.own.heard || all.len() < 2 {
            return;
        }
        let rate = |g: f64, k: usize| {
            let rest: Vec<f64> = all
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != k)
                .map(|(_, x)| *x)
                .collect();
            self.cfg.v_r + self.law.correction(coordination_error(g, &rest, lap))
        };
        self.own.rate = rate(self.own.gamma, 0);
        let mut k = 1;
        let rates: Vec<Option<f64>> = self
            .others
            .iter()
            .map(|(_, e)| {
                e.heard.then(|| {
                    let r = rate(e.gamma, k);
                    k += 1;
                    r
                })
            })
            .collect();
        for ((_, e), r) in self.others.iter_mut().zip(rates) {
            if let Some(r) = r {
                e.rate = r;
            }
        }
    }

    /// The earliest tick at or after `next_tick` at which it may broadcast.
    pub fn quiet_until(&self, next_tick: u64) -> u64 {
        self.policy.quiet_until(next_tick)
    }

    /// Own path parameter gamma.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }
    /// The estimate of itself its neighbours share (from its last broadcast).
    pub fn gamma_hat_self(&self) -> f64 {
        self.own.gamma
    }
    /// The estimated coordination error (4.27).
    pub fn zeta_hat(&self) -> f64 {
        self.zeta_hat
    }
    /// The speed correction v_c (4.28), gamma units/s.
    pub fn v_c(&self) -> f64 {
        self.v_c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::coordination::{ContinuousConfig, PolicyConfig};

    fn projection(along_m: f64) -> Projection {
        Projection {
            point_m: [0.0; 2],
            course_rad: 0.0,
            curvature_per_m: 0.0,
            along_m,
            cross_track_error_m: 0.0,
            speed_mps: 0.5,
            segment: 0,
        }
    }

    #[test]
    fn the_vehicle_ahead_slows_down_differences_wrap_and_gamma_unwraps_over_laps() {
        let setup = CoordinationSetup {
            config: CoordinationConfig {
                policy: PolicyConfig::Continuous(ContinuousConfig {}),
                ..Default::default()
            },
            neighbours: vec![1],
            phase_s: 0.0,
            jitter_seed: 1,
            jitter_stream: 4000,
        };
        let map = GammaMap {
            scale_m: 10.0,
            offset: 0.0,
            lap_m: 100.0,
        };
        let heard = |c: &mut Coordinator| {
            c.hear(
                &Received {
                    src: 1,
                    seq: 0,
                    t_tx: 0.0,
                    t_rx: 0.0,
                    message: Message::Coordination {
                        stamp_s: 0.0,
                        gamma: 0.0,
                        gamma_rate: 0.5,
                    },
                },
                0.0,
            )
        };
        let mut c = Coordinator::new(setup.clone(), map, 0.1);
        heard(&mut c);
        let (speed, _) = c.step(0, 0.0, &projection(25.0));
        // gamma = 2.5 ahead of 0: v_c = −0.2·tanh(2.5), speed 10·(0.5 + v_c).
        assert!((c.gamma() - 2.5).abs() < 1e-12);
        assert!((speed - 10.0 * (0.5 - 0.2 * 2.5f64.tanh())).abs() < 1e-12);
        assert!((c.zeta_hat() - 2.5).abs() < 1e-12);
        // gamma = 9.5 on a lap of 10 is 0.5 behind, not 9.5 ahead: it speeds up.
        let mut c = Coordinator::new(setup, map, 0.1);
        heard(&mut c);
        let (speed, packet) = c.step(0, 0.0, &projection(95.0));
        assert!((c.zeta_hat() + 0.5).abs() < 1e-12, "{}", c.zeta_hat());
        assert!((speed - 10.0 * (0.5 + 0.2 * 0.5f64.tanh())).abs() < 1e-12);
        assert!(matches!(packet, Some(Message::Coordination { .. })));
        assert_eq!(c.gamma_hat_self(), 9.5);
        // Past the end of the lap: along-path 2 m is gamma 10.2, not 0.2.
        c.step(1, 0.1, &projection(2.0));
        assert!((c.gamma() - 10.2).abs() < 1e-12);
        // Its own estimate, reset by that broadcast, moves on at v_r.
        c.predict(1.0);
        assert!((c.gamma_hat_self() - 10.7).abs() < 1e-12);
    }

    #[test]
    fn the_coupled_estimator_applies_the_law_to_the_estimates_as_4_26_prints() {
        let setup = CoordinationSetup {
            config: CoordinationConfig {
                policy: PolicyConfig::Continuous(ContinuousConfig {}),
                estimator_rate: EstimatorRate::Coupled,
                ..Default::default()
            },
            neighbours: vec![1],
            phase_s: 0.0,
            jitter_seed: 1,
            jitter_stream: 4000,
        };
        let map = GammaMap {
            scale_m: 1.0,
            offset: 0.0,
            lap_m: 0.0,
        };
        let mut c = Coordinator::new(setup, map, 0.1);
        c.hear(
            &Received {
                src: 1,
                seq: 0,
                t_tx: 0.0,
                t_rx: 0.0,
                message: Message::Coordination {
                    stamp_s: 0.0,
                    gamma: 0.0,
                    gamma_rate: 0.5,
                },
            },
            0.0,
        );
        // It broadcasts gamma = 1 (its own estimate reset there); then one step of (4.26):
        // its own estimate at v_r − k_e·tanh(1 − 0), its neighbour's at v_r − k_e·tanh(0 − 1).
        c.step(0, 0.0, &projection(1.0));
        c.predict(0.1);
        let (v_r, k_e) = (0.5, 0.2);
        let own = 1.0 + (v_r - k_e * 1.0f64.tanh()) * 0.1;
        assert!(
            (c.gamma_hat_self() - own).abs() < 1e-12,
            "{}",
            c.gamma_hat_self()
        );
        let theirs = c.others[0].1.gamma;
        assert!(
            (theirs - (v_r + k_e * 1.0f64.tanh()) * 0.1).abs() < 1e-12,
            "{theirs}"
        );
    }
}
