//! The target node: moves at constant velocity over ground or along its own path (a kinematic
//! point: lines, lawn-mower patterns), carries the path frame {P} (rotating at omega_P,
//! section 6.3), broadcasts its state periodically, and with Algorithm 1 (section 6.6.5)
//! lowers its speed on the formation error reports it receives.

use crate::config::TargetConfig;
use crate::message::{Message, STATE_MESSAGE_BYTES};
use crate::node::{state_jitter_stream, Jitter, NodeLogic, Periodic, Received, Truth};
use crate::path::Path;
use crate::record::{Algorithm1Mission, Mission, Record, TargetMission, TargetRecord};
use crate::tracking::SpeedAdjust;

/// Gain pulling a path-following target back onto its path, 1/s (keeps the kinematic point
/// on arcs, where moving along the tangent drifts outwards).
const PATH_HOLD_PER_S: f64 = 1.0;

pub struct Target {
    position_m: [f64; 2],
    /// Velocity at the nominal speed (constant-velocity targets).
    nominal_velocity_mps: [f64; 2],
    velocity_mps: [f64; 2],
    nominal_speed_mps: f64,
    speed_mps: f64,
    path: Option<Path>,
    hint: usize,
    frame_heading0_rad: f64,
    frame_rate_rad_s: f64,
    tick_s: f64,
    broadcast: Periodic,
    adjust: Option<SpeedAdjust>,
    reports_received: u64,
    /// The lowest speed Algorithm 1 brought it to, m/s.
    lowest_speed_mps: f64,
    last_formation_error_m: f64,
}

impl Target {
    /// `seed` and `index` (the node's) draw its broadcast jitter, if it has any.
    pub fn new(cfg: &TargetConfig, tick_s: f64, seed: u64, index: usize) -> Self {
        let nominal = cfg.nominal_speed_mps();
        let mut t = Self {
            position_m: cfg.position_m,
            nominal_velocity_mps: cfg.velocity_mps,
            velocity_mps: cfg.velocity_mps,
            nominal_speed_mps: nominal,
            speed_mps: nominal,
            path: cfg.path.as_ref().map(|p| p.build(nominal)),
            hint: 0,
            frame_heading0_rad: cfg.frame_heading_deg.to_radians(),
            frame_rate_rad_s: cfg.frame_rate_rad_s,
            tick_s,
            broadcast: Periodic::from_seconds(
                cfg.broadcast_period_s,
                cfg.broadcast_phase_s.unwrap_or(0.0),
                tick_s,
            )
            .with_jitter(Jitter::from_seconds(
                cfg.broadcast_jitter_s,
                tick_s,
                seed,
                state_jitter_stream(index),
            )),
            adjust: cfg.speed_adjust.map(SpeedAdjust::new),
            reports_received: 0,
            lowest_speed_mps: nominal,
            last_formation_error_m: f64::NAN,
        };
        t.velocity_mps = t.velocity_now();
        t
    }

    fn velocity_now(&mut self) -> [f64; 2] {
        match &self.path {
            Some(path) => {
                let pr = path.project(self.position_m, self.hint);
                self.hint = pr.segment;
                // The path's speed profile scaled by Algorithm 1's factor.
                let v = pr.speed_mps * self.speed_mps / self.nominal_speed_mps.max(1e-9);
                let (s, c) = pr.course_rad.sin_cos();
                let hold = -PATH_HOLD_PER_S * pr.cross_track_error_m;
                [v * c - hold * s, v * s + hold * c]
            }
            None => {
                let k = if self.nominal_speed_mps > 0.0 {
                    self.speed_mps / self.nominal_speed_mps
                } else {
                    0.0
                };
                [
                    self.nominal_velocity_mps[0] * k,
                    self.nominal_velocity_mps[1] * k,
                ]
            }
        }
    }
    fn heading(&self) -> f64 {
        self.velocity_mps[1].atan2(self.velocity_mps[0])
    }
    fn speed(&self) -> f64 {
        self.velocity_mps[0].hypot(self.velocity_mps[1])
    }
}

impl NodeLogic for Target {
    fn step(
        &mut self,
        tick: u64,
        t_s: f64,
        inbox: &[Received],
        outbox: &mut Vec<Message>,
    ) -> Record {
        for r in inbox {
            if let (Some(a), Message::FormationError { error_m, .. }) =
                (&mut self.adjust, &r.message)
            {
                // Algorithm 1, once per report.
                self.speed_mps = a.on_report(*error_m, self.speed_mps, self.nominal_speed_mps);
                self.reports_received += 1;
                self.lowest_speed_mps = self.lowest_speed_mps.min(self.speed_mps);
                self.last_formation_error_m = *error_m;
            }
        }
        self.velocity_mps = self.velocity_now();
        let record = TargetRecord {
            t_s,
            x_m: self.position_m[0],
            y_m: self.position_m[1],
            heading_rad: self.heading(),
            speed_mps: self.speed(),
            frame_heading_rad: self.frame_heading0_rad + self.frame_rate_rad_s * t_s,
            formation_error_m: self.last_formation_error_m,
        };
        if self.broadcast.fires(tick) {
            outbox.push(Message::State {
                stamp_s: t_s,
                x_m: self.position_m[0],
                y_m: self.position_m[1],
                heading_rad: self.heading(),
                speed_mps: self.speed(),
            });
        }
        for i in 0..2 {
            self.position_m[i] += self.velocity_mps[i] * self.tick_s;
        }
        Record::Target(record)
    }
    fn truth(&self) -> Truth {
        Truth {
            position_m: self.position_m,
            velocity_mps: self.velocity_mps,
        }
    }
    fn trace_columns(&self) -> &'static [&'static str] {
        TargetRecord::COLUMNS
    }
    fn min_packet_bytes(&self) -> usize {
        // Its only message has a fixed size (fixed-width floats).
        STATE_MESSAGE_BYTES
    }
    fn quiet_until(&self, next_tick: u64) -> u64 {
        self.broadcast.next_fire(next_tick)
    }
    fn quiet_despite_receptions(&self) -> bool {
        // It only broadcasts its State periodically; a formation error slows it, no more.
        true
    }
    fn mission_summary(&self) -> Mission {
        Mission::Target(TargetMission {
            final_position_m: self.position_m,
            nominal_speed_mps: self.nominal_speed_mps,
            final_speed_mps: self.speed_mps,
            algorithm1: self.adjust.map(|_| Algorithm1Mission {
                formation_error_reports: self.reports_received,
                lowest_speed_mps: self.lowest_speed_mps,
            }),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{LawnmowerPath, PathConfig};
    use crate::tracking::SpeedAdjustConfig;

    fn target(path: Option<PathConfig>, adjust: Option<SpeedAdjustConfig>) -> Target {
        let cfg = TargetConfig {
            name: "t".into(),
            position_m: [0.0, 0.0],
            velocity_mps: [0.05, 0.05],
            broadcast_period_s: 0.0,
            broadcast_phase_s: None,
            broadcast_jitter_s: 0.0,
            speed_mps: path.as_ref().map(|_| 0.5),
            path,
            frame_rate_rad_s: 0.0,
            frame_heading_deg: 0.0,
            speed_adjust: adjust,
            external: None,
            min_payload_bytes: 0,
        };
        Target::new(&cfg, 0.1, 1, 0)
    }

    #[test]
    fn a_target_on_a_lawn_mower_stays_on_it_at_its_speed() {
        let path = PathConfig::Lawnmower(LawnmowerPath {
            origin_m: [0.0, 0.0],
            heading_deg: 0.0,
            leg_length_m: 50.0,
            spacing_m: 10.0,
            legs: 3,
            turn_left: true,
            speeds_mps: None,
        });
        let shape = path.build(0.5);
        let mut t = target(Some(path), None);
        let mut out = Vec::new();
        let mut worst: f64 = 0.0;
        for k in 0..2000 {
            t.step(k, k as f64 * 0.1, &[], &mut out);
            let pr = shape.project(t.position_m, 0);
            worst = worst.max(pr.cross_track_error_m.abs());
            assert!((t.speed() - 0.5).abs() < 0.02, "speed {}", t.speed());
        }
        assert!(worst < 0.05, "off the path by {worst} m");
        // 200 s at 0.5 m/s: past the first leg and the first turn (50 + 5π m).
        assert!(t.position_m[1] > 5.0, "{:?}", t.position_m);
    }

    #[test]
    fn formation_error_reports_slow_the_target_by_algorithm_1() {
        let adjust = SpeedAdjustConfig {
            decrease_rate: 0.1,
            threshold1_m: 1.2,
            threshold2_m: 2.0,
            min_speed_mps: 0.05,
            reset_below_m: 0.65,
        };
        let mut t = target(None, Some(adjust));
        let report = |e: f64| Received {
            src: 1,
            seq: 0,
            t_tx: 0.0,
            t_rx: 0.0,
            message: Message::FormationError {
                stamp_s: 0.0,
                error_m: e,
            },
        };
        let mut out = Vec::new();
        let v0 = t.speed();
        t.step(0, 0.0, &[report(1.5)], &mut out);
        assert!((t.speed() - 0.9 * v0).abs() < 1e-12);
        // Along its constant course.
        assert!((t.velocity_mps[0] - t.velocity_mps[1]).abs() < 1e-15);
        t.step(1, 0.1, &[report(0.5)], &mut out);
        assert!((t.speed() - v0).abs() < 1e-12);
    }
}
