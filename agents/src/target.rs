//! The target node: constant velocity over ground, broadcasting its state periodically.
//! (The target issue adds paths, a rotating path frame and Algorithm 1.)

use crate::config::TargetConfig;
use crate::node::{push_csv_row, NodeLogic, Periodic, Received, Truth};
use shoal_channel::wire::{self, Message, STATE_MESSAGE_BYTES};

pub struct Target {
    position_m: [f64; 2],
    velocity_mps: [f64; 2],
    tick_s: f64,
    broadcast: Periodic,
}

impl Target {
    pub fn new(cfg: &TargetConfig, tick_s: f64) -> Self {
        Self {
            position_m: cfg.position_m,
            velocity_mps: cfg.velocity_mps,
            tick_s,
            broadcast: Periodic::from_seconds(
                cfg.broadcast_period_s,
                cfg.broadcast_phase_s.unwrap_or(0.0),
                tick_s,
            ),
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
        _inbox: &[Received],
        outbox: &mut Vec<Vec<u8>>,
        trace: &mut String,
    ) {
        push_csv_row(
            trace,
            &[
                t_s,
                self.position_m[0],
                self.position_m[1],
                self.heading(),
                self.speed(),
            ],
        );
        if self.broadcast.fires(tick) {
            outbox.push(wire::encode(&Message::State {
                stamp_s: t_s,
                x_m: self.position_m[0],
                y_m: self.position_m[1],
                heading_rad: self.heading(),
                speed_mps: self.speed(),
            }));
        }
        for i in 0..2 {
            self.position_m[i] += self.velocity_mps[i] * self.tick_s;
        }
    }
    fn truth(&self) -> Truth {
        Truth {
            position_m: self.position_m,
            velocity_mps: self.velocity_mps,
        }
    }
    fn trace_header(&self) -> &'static str {
        "t_s,x_m,y_m,heading_rad,speed_mps"
    }
    fn min_packet_bytes(&self) -> usize {
        // Its only message has a fixed size (fixed-width floats).
        STATE_MESSAGE_BYTES
    }
    fn quiet_until(&self, next_tick: u64) -> u64 {
        self.broadcast.next_fire(next_tick)
    }
    fn mission_summary(&self) -> serde_json::Value {
        serde_json::json!({ "final_position_m": self.position_m })
    }
}
