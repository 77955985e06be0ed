//! A vehicle node. Until the controllers of chapters 3–4 land: a unicycle (5.1) following a
//! straight line with LOS (3.15) and a proportional yaw-rate command, broadcasting its state
//! periodically.

use crate::config::VehicleConfig;
use crate::guidance::{los_heading, wrap_angle, Line};
use crate::node::{NodeLogic, Periodic, Received, Truth};
use crate::unicycle::{ground_velocity, step_rk4, UnicycleInput, UnicycleLimits, UnicycleState};
use shoal_channel::wire::{self, Message, STATE_MESSAGE_BYTES};
use std::fmt::Write;

/// Running statistics of the cross-track error over the final window of the mission.
#[derive(Debug, Clone, Default)]
pub struct BandStats {
    pub min: f64,
    pub max: f64,
    pub sum_sq: f64,
    pub n: u64,
}

impl BandStats {
    pub fn add(&mut self, e: f64) {
        if self.n == 0 {
            self.min = e;
            self.max = e;
        }
        self.min = self.min.min(e);
        self.max = self.max.max(e);
        self.sum_sq += e * e;
        self.n += 1;
    }
    pub fn rms(&self) -> Option<f64> {
        (self.n > 0).then(|| (self.sum_sq / self.n as f64).sqrt())
    }
}

pub struct Vehicle {
    cfg: VehicleConfig,
    line: Line,
    limits: UnicycleLimits,
    state: UnicycleState,
    input: UnicycleInput,
    substeps: u32,
    tick_s: f64,
    broadcast: Periodic,
    final_window_from_s: f64,
    band: BandStats,
    /// Newest state heard from each neighbour: (src, stamp).
    heard: Vec<(u32, f64)>,
}

impl Vehicle {
    /// `final_window_from_s`: start of the window over which the steady-state band is taken.
    pub fn new(cfg: &VehicleConfig, tick_s: f64, substeps: u32, final_window_from_s: f64) -> Self {
        let line = Line {
            start_m: cfg.path.start_m,
            end_m: cfg.path.end_m,
        };
        Self {
            line,
            limits: UnicycleLimits {
                max_speed_mps: cfg.max_speed_mps,
                max_yaw_rate_rad_s: cfg.max_yaw_rate_rad_s,
            },
            state: UnicycleState {
                x_m: cfg.position_m[0],
                y_m: cfg.position_m[1],
                heading_rad: cfg.heading_deg.to_radians(),
            },
            input: UnicycleInput {
                speed_mps: 0.0,
                yaw_rate_rad_s: 0.0,
            },
            substeps: substeps.max(1),
            tick_s,
            broadcast: Periodic::from_seconds(
                cfg.broadcast_period_s,
                cfg.broadcast_phase_s.unwrap_or(0.0),
                tick_s,
            ),
            final_window_from_s,
            band: BandStats::default(),
            heard: Vec::new(),
            cfg: cfg.clone(),
        }
    }

    fn position(&self) -> [f64; 2] {
        [self.state.x_m, self.state.y_m]
    }
}

impl NodeLogic for Vehicle {
    fn step(&mut self, tick: u64, t_s: f64, inbox: &[Received], outbox: &mut Vec<Vec<u8>>) {
        for r in inbox {
            match r.message {
                Message::State { stamp_s, .. } => {
                    match self.heard.iter_mut().find(|(s, _)| *s == r.src) {
                        Some(h) => h.1 = h.1.max(stamp_s),
                        None => self.heard.push((r.src, stamp_s)),
                    }
                }
            }
        }
        let e = self.line.cross_track_error(self.position());
        if t_s >= self.final_window_from_s {
            self.band.add(e);
        }
        let psi_d = los_heading(&self.line, self.position(), self.cfg.lookahead_m);
        let r_cmd = self.cfg.heading_gain_per_s * wrap_angle(psi_d - self.state.heading_rad);
        self.input = self.limits.saturate(UnicycleInput {
            speed_mps: self.cfg.speed_mps,
            yaw_rate_rad_s: r_cmd,
        });
        if self.broadcast.fires(tick) {
            outbox.push(wire::encode(&Message::State {
                stamp_s: t_s,
                x_m: self.state.x_m,
                y_m: self.state.y_m,
                heading_rad: self.state.heading_rad,
                speed_mps: self.input.speed_mps,
            }));
        }
        let h = self.tick_s / self.substeps as f64;
        for _ in 0..self.substeps {
            self.state = step_rk4(&self.state, &self.input, [0.0, 0.0], h);
        }
    }

    fn truth(&self) -> Truth {
        Truth {
            position_m: self.position(),
            velocity_mps: ground_velocity(&self.state, &self.input, [0.0, 0.0]),
        }
    }

    fn trace_header(&self) -> &'static str {
        "t_s,x_m,y_m,heading_rad,speed_mps,yaw_rate_rad_s,cross_track_error_m,along_track_m"
    }

    fn trace_row(&self, t_s: f64, out: &mut String) {
        let p = self.position();
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{}",
            t_s,
            p[0],
            p[1],
            self.state.heading_rad,
            self.input.speed_mps,
            self.input.yaw_rate_rad_s,
            self.line.cross_track_error(p),
            self.line.along_track(p)
        );
    }

    fn min_packet_bytes(&self) -> usize {
        // Its only message has a fixed size (fixed-width floats).
        STATE_MESSAGE_BYTES
    }
    fn quiet_until(&self, next_tick: u64) -> u64 {
        // Periodic broadcasts only: nothing received changes when the next one goes out.
        self.broadcast.next_fire(next_tick)
    }

    fn mission_summary(&self) -> serde_json::Value {
        serde_json::json!({
            "cross_track_error_m": {
                "final_window_from_s": self.final_window_from_s,
                "min": (self.band.n > 0).then_some(self.band.min),
                "max": (self.band.n > 0).then_some(self.band.max),
                "rms": self.band.rms(),
            },
            "final_position_m": self.position(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::PathConfig;

    #[test]
    fn los_unicycle_converges_to_the_line() {
        let cfg: VehicleConfig = VehicleConfig {
            name: "v".into(),
            model: Default::default(),
            position_m: [0.0, 10.0],
            heading_deg: 0.0,
            speed_mps: 0.5,
            max_speed_mps: 1.5,
            max_yaw_rate_rad_s: 0.5,
            heading_gain_per_s: 1.0,
            lookahead_m: 8.0,
            path: PathConfig {
                start_m: [0.0, 0.0],
                end_m: [100.0, 0.0],
            },
            broadcast_period_s: 0.0,
            broadcast_phase_s: None,
        };
        let mut v = Vehicle::new(&cfg, 0.1, 10, 200.0);
        let mut out = Vec::new();
        for k in 0..3000 {
            v.step(k, k as f64 * 0.1, &[], &mut out);
        }
        assert!(out.is_empty());
        assert!(
            v.band.n > 0 && v.band.max.abs() < 0.01 && v.band.min.abs() < 0.01,
            "{:?}",
            v.band
        );
    }
}
