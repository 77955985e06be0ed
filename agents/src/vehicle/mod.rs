//! A vehicle node, composed of parts: navigation measurements and the complementary filter
//! (3.25), a guidance law ([`crate::guidance`]: LOS (3.15), P. Maurya (3.22), ILOS; on the
//! tangent line for curved paths), a [`Coordinator`] (ch. 4), a [`Tracker`] (ch. 5, 6),
//! current compensation, and a vehicle model ([`crate::dynamics`]: MEDUSA (2.13)–(2.15) with
//! its LQR heading servo (3.13) and speed law (3.14), or the unicycle (5.1)), with the
//! scenario's malfunctions. A tick is the pipeline of [`NodeLogic::step`]. It broadcasts its
//! state periodically (the cooperation issue replaces this with coordination messages).

mod stats;
mod steering;

pub use crate::coordination::CoordinationSetup;
pub use stats::{BandStats, RunStats};

use crate::config::{FaultConfig, FaultKind, VehicleConfig, WorldConfig};
use crate::coordination::{Coordinator, GammaMap};
use crate::dynamics::{self, Dynamics, InnerLoopCommand};
use crate::estimator::CurrentFilter;
use crate::guidance::{make_law, GuidanceLaw};
use crate::message::{
    Message, COORDINATION_MESSAGE_BYTES, SHORT_MESSAGE_BYTES, STATE_MESSAGE_BYTES,
};
use crate::node::{state_jitter_stream, Jitter, NodeLogic, OracleState, Periodic, Received, Truth};
use crate::path::{Path, Projection};
use crate::record::{Mission, Record, VehicleMission, VehicleRecord};
use crate::tracker::{Tracker, TrackingSetup};
use crate::tracking::Frame;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use steering::Guidance;

/// Seed stream for a vehicle's navigation noise (node i uses 1000 + i; the runner's own
/// generator is 100 + i).
pub fn noise_rng_stream(index: usize) -> u64 {
    1000 + index as u64
}

/// How a vehicle's path length maps to its gamma (4.5)–(4.6), over the laps of a closed path
/// (`path`: the vehicle's path as built from `cfg`).
pub fn gamma_map(cfg: &VehicleConfig, path: Option<&Path>) -> GammaMap {
    let closed = matches!(path, Some(Path::Circle { .. }) | Some(Path::Ellipse { .. }));
    GammaMap {
        scale_m: cfg.gamma_scale_m(),
        offset: cfg.gamma_offset,
        lap_m: if closed {
            path.map_or(0.0, |p| p.length_m())
        } else {
            0.0
        },
    }
}

/// A measurement of `x` with Gaussian noise of standard deviation `sigma` on each component
/// (GPS-like position, DVL-like velocity), drawn from `rng`; exact when `sigma` is 0. The one
/// noise model of every simulated body, Shoal's vehicles and external controllers' alike.
pub fn with_noise(rng: &mut ChaCha8Rng, x: [f64; 2], sigma: f64) -> [f64; 2] {
    if sigma <= 0.0 {
        return x;
    }
    let n = Normal::new(0.0, sigma).expect("sigma is positive");
    [x[0] + n.sample(rng), x[1] + n.sample(rng)]
}

pub struct Vehicle {
    cfg: VehicleConfig,
    world: WorldConfig,
    faults: Vec<FaultConfig>,
    path: Option<Path>,
    body: Box<dyn Dynamics>,
    filter: CurrentFilter,
    /// The path-following law (none with the guidance laws "reference" and "encircle").
    law: Option<Box<dyn GuidanceLaw>>,
    substeps: u32,
    tick_s: f64,
    broadcast: Periodic,
    stats: RunStats,
    hint_nav: usize,
    hint_true: usize,
    rng: ChaCha8Rng,
    current_now_mps: [f64; 2],
    coop: Option<Coordinator>,
    tracker: Option<Tracker>,
}

/// Where a vehicle sits in its run.
#[derive(Debug, Clone)]
pub struct RunSetup {
    /// Node index (seeds its noise stream).
    pub index: usize,
    pub seed: u64,
    pub tick_s: f64,
    /// RK4 steps per tick.
    pub substeps: u32,
    /// Start of the window over which the steady-state band is taken, s.
    pub final_window_from_s: f64,
    pub coordination: Option<CoordinationSetup>,
    /// A tracker's mission (guidance law "cmpf" or "encircle").
    pub tracking: Option<TrackingSetup>,
}

impl Vehicle {
    pub fn new(
        cfg: &VehicleConfig,
        world: &WorldConfig,
        faults: Vec<FaultConfig>,
        run: RunSetup,
    ) -> Self {
        let path = cfg.path.as_ref().map(|p| p.build(cfg.speed_mps));
        let map = gamma_map(cfg, path.as_ref());
        let mut rng = ChaCha8Rng::seed_from_u64(run.seed);
        rng.set_stream(noise_rng_stream(run.index));
        Self {
            tracker: run
                .tracking
                .map(|t| Tracker::new(t, cfg.heading_deg.to_radians())),
            path,
            coop: run
                .coordination
                .map(|c| Coordinator::new(c, map, run.tick_s)),
            filter: CurrentFilter::new(cfg.filter_k3, cfg.filter_k4, cfg.position_m),
            law: make_law(cfg),
            body: dynamics::build(cfg),
            substeps: run.substeps.max(1),
            tick_s: run.tick_s,
            broadcast: Periodic::from_seconds(
                cfg.state_period_s(),
                cfg.broadcast_phase_s.unwrap_or(0.0),
                run.tick_s,
            )
            .with_jitter(Jitter::from_seconds(
                cfg.broadcast_jitter_s,
                run.tick_s,
                run.seed,
                state_jitter_stream(run.index),
            )),
            stats: RunStats::new(run.final_window_from_s),
            hint_nav: 0,
            hint_true: 0,
            rng,
            current_now_mps: world.current_at(0.0),
            cfg: cfg.clone(),
            world: world.clone(),
            faults,
        }
    }

    fn noisy(&mut self, x: [f64; 2], sigma: f64) -> [f64; 2] {
        with_noise(&mut self.rng, x, sigma)
    }

    fn fault(&self, kind: FaultKind, t: f64) -> Option<&FaultConfig> {
        self.faults.iter().find(|f| f.kind == kind && f.active(t))
    }

    /// The cross-track error of the true position, m (for the figures, not for control); in
    /// moving-path following, to the path in the frame followed.
    pub fn true_projection(&mut self, frame: Option<&Frame>) -> Option<Projection> {
        let position = self.body.position_m();
        let p = frame.map_or(position, |f| f.to_local(position));
        let pr = self.path.as_ref()?.project(p, self.hint_true);
        self.hint_true = pr.segment;
        Some(pr)
    }

    /// News of the target and the fellow trackers; news of the neighbours resets our
    /// estimates of them (4.26), (6.6.6).
    fn hear(&mut self, inbox: &[Received], t_s: f64) {
        if let Some(tr) = &mut self.tracker {
            tr.hear(inbox);
        }
        if let Some(c) = &mut self.coop {
            for r in inbox {
                c.hear(r, t_s);
            }
        }
    }

    /// Navigation: the measured position and water-relative velocity, then the filter (3.25).
    fn navigate(&mut self, dt: f64) -> [f64; 2] {
        let p_m = self.noisy(self.body.position_m(), self.cfg.position_noise_m);
        let v_m = self.noisy(self.body.water_velocity_mps(), self.cfg.velocity_noise_mps);
        self.filter.update(p_m, v_m, dt);
        p_m
    }

    /// Coordination on the tick's projection sets the speed reference (4.21); its broadcast.
    fn coordinate(&mut self, tick: u64, t_s: f64, g: &mut Guidance) -> Option<Message> {
        let (c, pr) = (self.coop.as_mut()?, g.nav?);
        let (speed, packet) = c.step(tick, t_s, &pr);
        g.speed_ref = speed;
        packet
    }

    /// A tracker's traffic, and chapter 5's direct command (5.8) whose surge becomes the
    /// speed reference.
    fn track(
        &mut self,
        clock: (u64, f64, f64),
        p_m: [f64; 2],
        g: &mut Guidance,
    ) -> (Option<(f64, f64)>, Vec<Message>) {
        let psi = self.body.heading_rad();
        let Some(tr) = &mut self.tracker else {
            return (None, Vec::new());
        };
        let (direct, packets) = tr.after_guidance(clock, p_m, psi, g.tracker_error());
        if let Some((u, _)) = direct {
            g.speed_ref = u;
        }
        (direct, packets)
    }

    /// A compass-like fault turns the whole velocity command (for moving-path following,
    /// the thesis' Fig. 6.14 malfunction, the guidance carried into {U} wrongly rotated).
    fn heading_offset(&self, t_s: f64) -> f64 {
        self.fault(FaultKind::HeadingOffset, t_s)
            .and_then(|f| f.offset_deg)
            .map_or(0.0, f64::to_radians)
    }

    /// The true cross-track error for the figures (in the frame a tracker follows), counted
    /// in the run's statistics.
    fn truth_on_path(&mut self, t_s: f64, frame: Option<Frame>) -> Option<Projection> {
        let truth = if self.cfg.guidance.is_cmpf() {
            frame.and_then(|f| self.true_projection(Some(&f)))
        } else {
            self.true_projection(None)
        };
        if let Some(pr) = truth {
            self.stats.add_cross_track(t_s, pr.cross_track_error_m);
        }
        truth
    }

    /// The tick's record: the state and commands at `t_s`.
    fn record(&self, t_s: f64, tick: &Tick, truth: Option<Projection>) -> VehicleRecord {
        let p = self.body.position_m();
        let b = self.body.body_velocity();
        let coop = self.coop.as_ref();
        let tracked = self.tracker.as_ref().and_then(|t| t.target_estimate(t_s));
        let frame = tick.guidance.frame;
        VehicleRecord {
            t_s,
            x_m: p[0],
            y_m: p[1],
            heading_rad: tick.heading_rad,
            surge_mps: b.surge_mps,
            sway_mps: b.sway_mps,
            yaw_rate_rad_s: b.yaw_rate_rad_s,
            heading_ref_rad: tick.command.heading_ref_rad,
            speed_ref_mps: tick.command.speed_ref_mps,
            cross_track_error_m: truth.map_or(f64::NAN, |p| p.cross_track_error_m),
            along_track_m: truth.map_or(f64::NAN, |p| p.along_m),
            tau_u_n: tick.effort.0,
            tau_r_nm: tick.effort.1,
            current_est_x_mps: self.filter.current_mps[0],
            current_est_y_mps: self.filter.current_mps[1],
            current_x_mps: tick.current_mps[0],
            current_y_mps: tick.current_mps[1],
            gamma: coop.map_or(f64::NAN, |c| c.gamma()),
            gamma_hat_self: coop.map_or(f64::NAN, |c| c.gamma_hat_self()),
            zeta_hat: coop.map_or(f64::NAN, |c| c.zeta_hat()),
            v_c: coop.map_or(f64::NAN, |c| c.v_c()),
            target_est_x_m: tracked.map_or(f64::NAN, |t| t[0]),
            target_est_y_m: tracked.map_or(f64::NAN, |t| t[1]),
            frame_x_m: frame.map_or(f64::NAN, |f| f.origin_m[0]),
            frame_y_m: frame.map_or(f64::NAN, |f| f.origin_m[1]),
        }
    }

    /// The periodic state broadcast (the measured position, the heading at the tick's start
    /// and the surge after the inner loops).
    fn say(&self, tick: u64, t_s: f64, p_m: [f64; 2], psi: f64, outbox: &mut Vec<Message>) {
        if self.broadcast.fires(tick) {
            outbox.push(Message::State {
                stamp_s: t_s,
                x_m: p_m[0],
                y_m: p_m[1],
                heading_rad: psi,
                speed_mps: self.body.body_velocity().surge_mps,
            });
        }
    }

    /// To the next tick: the tracker's frame and the coordination estimates (4.26) move on,
    /// and the physics is integrated with the current held over the tick.
    fn advance(&mut self, dt: f64, current_mps: [f64; 2]) {
        if let Some(tr) = &mut self.tracker {
            tr.advance(dt);
        }
        if let Some(c) = &mut self.coop {
            c.predict(dt);
        }
        let h = dt / self.substeps as f64;
        for _ in 0..self.substeps {
            self.body.integrate(current_mps, h);
        }
    }
}

/// What a tick decided, for its record.
struct Tick {
    guidance: Guidance,
    /// Heading at the start of the tick, rad.
    heading_rad: f64,
    command: InnerLoopCommand,
    /// Surge force (N) and yaw moment (N·m) commanded.
    effort: (f64, f64),
    current_mps: [f64; 2],
}

impl NodeLogic for Vehicle {
    fn step(
        &mut self,
        tick: u64,
        t_s: f64,
        inbox: &[Received],
        outbox: &mut Vec<Message>,
    ) -> Record {
        self.hear(inbox, t_s);
        let dt = self.tick_s;
        let current_mps = self.world.current_at(t_s);
        self.current_now_mps = current_mps;
        let p_m = self.navigate(dt);
        // One projection of the measured position; on it the coordination orders the speed
        // along the path (4.21), then the guidance law steers at that speed (section 6.6);
        // both are carried into the water.
        let mut g = self.project(t_s, p_m);
        let coordination_packet = self.coordinate(tick, t_s, &mut g);
        self.steer(t_s, dt, p_m, &mut g);
        self.carry_into_water(t_s, &mut g);
        let (direct, tracker_packets) = self.track((tick, t_s, dt), p_m, &mut g);
        // Inner loops.
        let command = InnerLoopCommand {
            heading_ref_rad: g.course_ref + self.heading_offset(t_s),
            speed_ref_mps: g.speed_ref,
            direct,
        };
        let heading_rad = self.body.heading_rad();
        let effort = self.body.command(&command);
        self.stats.add_effort(effort.0, effort.1, dt);
        let truth = self.truth_on_path(t_s, g.frame);
        let this = Tick {
            guidance: g,
            heading_rad,
            command,
            effort,
            current_mps,
        };
        let record = self.record(t_s, &this, truth);
        self.say(tick, t_s, p_m, heading_rad, outbox);
        outbox.extend(coordination_packet);
        outbox.extend(tracker_packets);
        self.advance(dt, current_mps);
        Record::Vehicle(record)
    }

    fn truth(&self) -> Truth {
        let current = self.current_now_mps;
        let v = self.body.water_velocity_mps();
        Truth {
            position_m: self.body.position_m(),
            velocity_mps: [v[0] + current[0], v[1] + current[1]],
        }
    }

    fn trace_columns(&self) -> &'static [&'static str] {
        VehicleRecord::COLUMNS
    }

    fn oracle(&mut self, states: &[OracleState]) {
        if let Some(tr) = &mut self.tracker {
            tr.on_oracle(states);
        }
    }

    fn min_packet_bytes(&self) -> usize {
        // Its messages have fixed sizes (fixed-width floats).
        if self.tracker.is_some() {
            SHORT_MESSAGE_BYTES
        } else if self.coop.is_some() {
            COORDINATION_MESSAGE_BYTES.min(STATE_MESSAGE_BYTES)
        } else {
            STATE_MESSAGE_BYTES
        }
    }

    fn quiet_despite_receptions(&self) -> bool {
        // Its sends are its periodic State broadcasts, its trigger policy's decisions (on its
        // own gamma and estimate of itself, which receptions do not touch, and a policy without
        // a schedule promises nothing), and a tracker's periodic reports and exchanges.
        true
    }

    fn quiet_until(&self, next_tick: u64) -> u64 {
        // State broadcasts are periodic; coordination broadcasts as its policy says.
        let state = self.broadcast.next_fire(next_tick);
        let own = match &self.tracker {
            Some(t) => state.min(t.next_send(next_tick)),
            None => state,
        };
        match &self.coop {
            Some(c) => own.min(c.quiet_until(next_tick)),
            None => own,
        }
    }

    fn mission_summary(&self) -> Mission {
        Mission::Vehicle(VehicleMission {
            cross_track_error_m: self.stats.cross_track_band(),
            current_estimate_mps: self.filter.current_mps,
            control_effort: self.stats.control_effort(),
            heading_servo: self.body.servo_gains(),
            final_position_m: self.body.position_m(),
            final_heading_rad: self.body.heading_rad(),
            final_surge_mps: self.body.body_velocity().surge_mps,
            tracking: self.tracker.as_ref().map(|t| t.mission()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{CirclePath, PathConfig};

    fn unicycle_on_circle(compensate: bool, current: [f64; 2]) -> (f64, f64) {
        let text = r#"
            name = "u"
            model = { type = "unicycle" }
            guidance = { law = "maurya" }
            position_m = [12.0, 0.0]
            heading_deg = 90.0
            speed_mps = 0.5
            broadcast_period_s = 0.0
        "#;
        let mut cfg: VehicleConfig = toml::from_str(text).unwrap();
        cfg.current_compensation = compensate;
        cfg.path = Some(PathConfig::Circle(CirclePath {
            center_m: [0.0, 0.0],
            radius_m: 10.0,
            clockwise: false,
            speeds_mps: None,
        }));
        let world = WorldConfig {
            current_mps: current,
            ..Default::default()
        };
        let run = RunSetup {
            index: 0,
            seed: 1,
            tick_s: 0.1,
            substeps: 10,
            final_window_from_s: 400.0,
            coordination: None,
            tracking: None,
        };
        let mut v = Vehicle::new(&cfg, &world, vec![], run);
        let mut out = Vec::new();
        for k in 0..6000 {
            v.step(k, k as f64 * 0.1, &[], &mut out);
        }
        (v.stats.band.min, v.stats.band.max)
    }

    #[test]
    fn unicycle_follows_a_circle_and_compensation_helps_in_a_current() {
        let (lo, hi) = unicycle_on_circle(false, [0.0; 2]);
        assert!(lo.abs() < 0.05 && hi.abs() < 0.05, "[{lo}, {hi}]");
        let (lo, hi) = unicycle_on_circle(false, [0.1, 0.0]);
        let (clo, chi) = unicycle_on_circle(true, [0.1, 0.0]);
        assert!(
            chi - clo < 0.5 * (hi - lo),
            "compensated band [{clo}, {chi}] vs [{lo}, {hi}]"
        );
    }
}
