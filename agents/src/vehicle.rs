//! A vehicle node: navigation measurements, the complementary filter (3.25), guidance (LOS
//! (3.15) or P. Maurya (3.22), on the tangent line for curved paths), current compensation,
//! the inner loops (LQR heading servo (3.13) and speed law (3.14)) and the vehicle model
//! (MEDUSA (2.13)–(2.15) or unicycle (5.1)), with the scenario's malfunctions. It broadcasts
//! its state periodically (the cooperation issue replaces this with coordination messages).

use crate::config::{
    FaultConfig, FaultKind, GuidanceKind, VehicleConfig, VehicleModel, WorldConfig,
};
use crate::coordination::{
    make_policy, CoordinationConfig, CoordinationLaw, Estimate, EstimatorRate, TriggerPolicy,
};
use crate::estimator::CurrentFilter;
use crate::guidance::{compensate_current, wrap_angle, Maurya};
use crate::lqr::{BrysonLimits, HeadingServo};
use crate::medusa::{self, MedusaParams, MedusaState, Thrust};
use crate::message::{
    Message, COORDINATION_MESSAGE_BYTES, SHORT_MESSAGE_BYTES, STATE_MESSAGE_BYTES,
};
use crate::node::{NodeLogic, OracleState, Periodic, Received, Truth};
use crate::path::{Path, Projection};
use crate::record::{
    ControlEffort, CrossTrackBand, Mission, Record, ServoGains, TrackerMission, VehicleMission,
    VehicleRecord,
};
use crate::tracker::{Guide, Tracker, TrackingSetup};
use crate::tracking::{self, Frame};
use crate::unicycle::{self, UnicycleInput, UnicycleLimits, UnicycleState};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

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

enum Body {
    Medusa {
        params: MedusaParams,
        state: MedusaState,
        servo: HeadingServo,
        thrust: Thrust,
    },
    Unicycle {
        state: UnicycleState,
        limits: UnicycleLimits,
        input: UnicycleInput,
    },
}

/// Seed stream for a vehicle's navigation noise (node i uses 1000 + i; the runner's own
/// generator is 100 + i).
pub fn noise_rng_stream(index: usize) -> u64 {
    1000 + index as u64
}

/// What the guidance stage hands the rest of a tick.
struct Guidance {
    /// The frame a tracker follows ({VP}), if it is following one.
    frame: Option<Frame>,
    /// The measured position in that frame (in {U} otherwise), m.
    local_p: [f64; 2],
    /// The tick's projection on the path, if there is one to follow.
    nav: Option<Projection>,
    course_ref: f64,
    speed_ref: f64,
}

pub struct Vehicle {
    cfg: VehicleConfig,
    world: WorldConfig,
    faults: Vec<FaultConfig>,
    path: Option<Path>,
    body: Body,
    filter: CurrentFilter,
    maurya: Maurya,
    substeps: u32,
    tick_s: f64,
    broadcast: Periodic,
    final_window_from_s: f64,
    band: BandStats,
    hint_nav: usize,
    hint_true: usize,
    rng: ChaCha8Rng,
    effort_surge_n_s: f64,
    effort_yaw_nm_s: f64,
    max_abs_cross_track_m: f64,
    current_now_mps: [f64; 2],
    coop: Option<Coop>,
    tracker: Option<Tracker>,
}

/// The vehicle's part in a coordinated mission.
#[derive(Debug, Clone)]
pub struct CoordinationSetup {
    pub config: CoordinationConfig,
    /// Node indices of its neighbours in the communication graph (vehicles only).
    pub neighbours: Vec<u32>,
    /// Phase of a periodic policy and time of the first broadcast, s.
    pub phase_s: f64,
}

struct Coop {
    cfg: CoordinationConfig,
    law: Box<dyn CoordinationLaw>,
    policy: Box<dyn TriggerPolicy>,
    own: Estimate,
    others: Vec<(u32, Estimate)>,
    scale_m: f64,
    offset: f64,
    last_along_m: Option<f64>,
    laps: f64,
    lap_m: f64,
    last_broadcast_s: f64,
    /// No broadcast before this: vehicle i of N starts at i·period_s/N, so that a fleet that
    /// starts together does not talk at once (and collide) forever.
    first_broadcast_s: f64,
    gamma: f64,
    zeta_hat: f64,
    v_c: f64,
}

impl Coop {
    /// A neighbour's coordination message resets our estimate of it (4.26), (6.6.6).
    fn hear(&mut self, r: &Received, t_s: f64) {
        if let Message::Coordination {
            stamp_s,
            gamma,
            gamma_rate,
        } = r.message
        {
            let rate = match self.cfg.estimator_rate {
                EstimatorRate::Nominal => self.cfg.v_r,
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
    fn step(&mut self, tick: u64, t_s: f64, pr: &Projection) -> (f64, Option<Message>) {
        let mut packet = None;
        // gamma from the navigation projection, unwrapped over laps of closed paths.
        let along = pr.along_m;
        if let Some(last) = self.last_along_m {
            if self.lap_m > 0.0 && along - last < -self.lap_m / 2.0 {
                self.laps += 1.0;
            } else if self.lap_m > 0.0 && along - last > self.lap_m / 2.0 {
                self.laps -= 1.0;
            }
        }
        self.last_along_m = Some(along);
        self.gamma = (along + self.laps * self.lap_m) / self.scale_m + self.offset;
        // (4.27)–(4.28) on the estimates of the neighbours heard so far.
        let heard: Vec<f64> = self
            .others
            .iter()
            .filter(|(_, e)| e.heard)
            .map(|(_, e)| e.gamma)
            .collect();
        self.zeta_hat = crate::coordination::coordination_error(self.gamma, &heard);
        self.v_c = self.law.correction(self.zeta_hat);
        let rate = self.cfg.v_r + self.v_c;
        let speed_ref = (self.scale_m * rate).max(0.0);
        // (6.14) and friends: broadcast, and reset our own estimate as the neighbours will.
        let err = if self.own.heard {
            (self.gamma - self.own.gamma).abs()
        } else {
            f64::INFINITY
        };
        if t_s >= self.first_broadcast_s - 1e-9
            && self
                .policy
                .fire(tick, t_s, err, t_s - self.last_broadcast_s)
        {
            let own_rate = match self.cfg.estimator_rate {
                EstimatorRate::Nominal => self.cfg.v_r,
                EstimatorRate::Reported => rate,
            };
            self.own.reset(self.gamma, own_rate, t_s, t_s, false);
            self.last_broadcast_s = t_s;
            packet = Some(Message::Coordination {
                stamp_s: t_s,
                gamma: self.gamma,
                gamma_rate: rate,
            });
        }
        (speed_ref, packet)
    }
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
    /// A tracker's mission (guidance = "cmpf" or "encircle").
    pub tracking: Option<TrackingSetup>,
}

impl Vehicle {
    pub fn new(
        cfg: &VehicleConfig,
        world: &WorldConfig,
        faults: Vec<FaultConfig>,
        run: RunSetup,
    ) -> Self {
        let RunSetup {
            index,
            seed,
            tick_s,
            substeps,
            final_window_from_s,
            coordination,
            tracking,
        } = run;
        let path = (!matches!(
            cfg.guidance,
            GuidanceKind::Reference | GuidanceKind::Encircle
        ))
        .then(|| cfg.path.build(cfg.speed_mps));
        let closed = matches!(path, Some(Path::Circle { .. }) | Some(Path::Ellipse { .. }));
        let lap_m = if closed {
            path.as_ref().map_or(0.0, |p| p.length_m())
        } else {
            0.0
        };
        let coop = coordination.map(|c| Coop {
            law: c.config.law(),
            policy: make_policy(&c.config, c.phase_s, tick_s),
            own: Estimate::default(),
            others: c
                .neighbours
                .iter()
                .map(|j| (*j, Estimate::default()))
                .collect(),
            scale_m: cfg.gamma_scale_m(),
            offset: cfg.gamma_offset,
            last_along_m: None,
            laps: 0.0,
            lap_m,
            last_broadcast_s: f64::NEG_INFINITY,
            first_broadcast_s: c.phase_s,
            gamma: 0.0,
            zeta_hat: 0.0,
            v_c: 0.0,
            cfg: c.config,
        });
        let psi0 = cfg.heading_deg.to_radians();
        let body = match cfg.model {
            VehicleModel::Medusa => {
                let params = MedusaParams::default();
                let (psi_max, r_max, v_max, tau_max) = cfg.heading_loop.limits();
                let limits = BrysonLimits {
                    psi_max_rad: cfg.psi_max_deg.unwrap_or(psi_max).to_radians(),
                    r_max_rad_s: cfg.r_max_rad_s.unwrap_or(r_max),
                    v_max_mps: cfg.v_max_mps.unwrap_or(v_max),
                    tau_max_nm: cfg.tau_max_nm.unwrap_or(tau_max),
                };
                // Validation keeps the limits positive, so (A, B) stabilisable and Q > 0.
                let servo = HeadingServo::design(&params, &limits, cfg.linearization_surge_mps)
                    .expect("the heading LQR has a stabilising solution for positive limits");
                Body::Medusa {
                    params,
                    state: MedusaState {
                        x_m: cfg.position_m[0],
                        y_m: cfg.position_m[1],
                        heading_rad: psi0,
                        surge_mps: cfg.initial_speed_mps,
                        ..Default::default()
                    },
                    servo,
                    thrust: Thrust::default(),
                }
            }
            VehicleModel::Unicycle => Body::Unicycle {
                state: UnicycleState {
                    x_m: cfg.position_m[0],
                    y_m: cfg.position_m[1],
                    heading_rad: psi0,
                },
                limits: UnicycleLimits {
                    max_speed_mps: cfg.max_speed_mps,
                    max_yaw_rate_rad_s: cfg.max_yaw_rate_rad_s,
                },
                input: UnicycleInput {
                    speed_mps: cfg.initial_speed_mps,
                    yaw_rate_rad_s: 0.0,
                },
            },
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(noise_rng_stream(index));
        Self {
            tracker: tracking.map(|t| Tracker::new(t, psi0)),
            path,
            coop,
            filter: CurrentFilter::new(cfg.filter_k3, cfg.filter_k4, cfg.position_m),
            maurya: Maurya::new(cfg.maurya_omega_n_rad_s, cfg.maurya_zeta),
            body,
            substeps: substeps.max(1),
            tick_s,
            broadcast: Periodic::from_seconds(
                cfg.broadcast_period_s,
                cfg.broadcast_phase_s.unwrap_or(0.0),
                tick_s,
            ),
            final_window_from_s,
            band: BandStats::default(),
            hint_nav: 0,
            hint_true: 0,
            rng,
            effort_surge_n_s: 0.0,
            effort_yaw_nm_s: 0.0,
            max_abs_cross_track_m: 0.0,
            current_now_mps: world.current_at(0.0),
            cfg: cfg.clone(),
            world: world.clone(),
            faults,
        }
    }

    fn position(&self) -> [f64; 2] {
        match &self.body {
            Body::Medusa { state, .. } => [state.x_m, state.y_m],
            Body::Unicycle { state, .. } => [state.x_m, state.y_m],
        }
    }
    fn heading(&self) -> f64 {
        match &self.body {
            Body::Medusa { state, .. } => state.heading_rad,
            Body::Unicycle { state, .. } => state.heading_rad,
        }
    }
    /// Water-relative velocity in the inertial frame (what a DVL with a compass gives), m/s.
    fn water_velocity(&self) -> [f64; 2] {
        match &self.body {
            Body::Medusa { state, .. } => medusa::ground_velocity(state, [0.0; 2]),
            Body::Unicycle { state, input, .. } => {
                unicycle::ground_velocity(state, input, [0.0; 2])
            }
        }
    }
    fn surge(&self) -> f64 {
        match &self.body {
            Body::Medusa { state, .. } => state.surge_mps,
            Body::Unicycle { input, .. } => input.speed_mps,
        }
    }

    fn noisy(&mut self, x: [f64; 2], sigma: f64) -> [f64; 2] {
        if sigma <= 0.0 {
            return x;
        }
        let n = Normal::new(0.0, sigma).expect("sigma is positive");
        [
            x[0] + n.sample(&mut self.rng),
            x[1] + n.sample(&mut self.rng),
        ]
    }

    fn schedule(s: &[[f64; 2]], t: f64) -> Option<f64> {
        s.iter().take_while(|e| e[0] <= t).last().map(|e| e[1])
    }

    fn fault(&self, kind: FaultKind, t: f64) -> Option<&FaultConfig> {
        self.faults.iter().find(|f| f.kind == kind && f.active(t))
    }

    /// The cross-track error of the true position, m (for the figures, not for control); in
    /// moving-path following, to the path in the frame followed.
    pub fn true_projection(&mut self, frame: Option<&Frame>) -> Option<Projection> {
        let p = frame.map_or(self.position(), |f| f.to_local(self.position()));
        let pr = self.path.as_ref()?.project(p, self.hint_true);
        self.hint_true = pr.segment;
        Some(pr)
    }

    /// Guidance at `t_s` from the measured position `p_m`: what the vehicle steers by (a
    /// tracker's frame, if any), the one projection of the tick (also the source of gamma)
    /// and the course and speed references before coordination and compensation.
    fn guidance(&mut self, t_s: f64, dt: f64, p_m: [f64; 2]) -> Guidance {
        // A tracker (ch. 6) steers by the target's frame: positions are taken in it.
        let guide = match (&mut self.tracker, self.cfg.guidance) {
            (Some(tr), GuidanceKind::Cmpf) => {
                let g = tr.guide(t_s, p_m);
                if tr.started_s == Some(t_s) {
                    // The approach's integral means nothing on the moving path.
                    self.maurya.integral_m_s = 0.0;
                }
                Some(g)
            }
            _ => None,
        };
        let frame = match guide {
            Some(Guide::MovingPath(f)) => Some(f),
            _ => None,
        };
        let local_p = frame.map_or(p_m, |f| f.to_local(p_m));
        let nav = match (self.cfg.guidance, guide) {
            (GuidanceKind::Cmpf, g) if !matches!(g, Some(Guide::MovingPath(_))) => None,
            _ => self
                .path
                .as_ref()
                .map(|path| path.project(local_p, self.hint_nav)),
        };
        let (course_ref, speed_ref) = match (nav, self.cfg.guidance) {
            (Some(pr), g) => {
                self.hint_nav = pr.segment;
                let e = pr.cross_track_error_m;
                let course = match g {
                    GuidanceKind::Maurya => self.maurya.heading(
                        pr.course_rad,
                        e,
                        self.surge().max(pr.speed_mps * 0.5),
                        dt,
                    ),
                    // In the path's frame the vehicle moves at the local speed (6.8).
                    GuidanceKind::Cmpf => self.maurya.heading(pr.course_rad, e, pr.speed_mps, dt),
                    _ => (-e / self.cfg.lookahead_m).atan() + pr.course_rad,
                };
                (course, pr.speed_mps)
            }
            (None, GuidanceKind::Cmpf) => match guide {
                Some(Guide::Approach { from_m, to_m }) => {
                    // Section 6.5: path following along the line from the formation centre
                    // to the target.
                    let line = crate::guidance::Line {
                        start_m: from_m,
                        end_m: to_m,
                    };
                    let speed = self
                        .tracker
                        .as_ref()
                        .map_or(0.0, |t| t.setup.config.approach_speed_mps);
                    let course = self.maurya.heading(
                        line.course_rad(),
                        line.cross_track_error(p_m),
                        speed,
                        dt,
                    );
                    (course, speed)
                }
                _ => (self.heading(), 0.0),
            },
            (None, GuidanceKind::Encircle) => (self.heading(), 0.0),
            (None, _) => (
                Self::schedule(&self.cfg.heading_schedule_deg, t_s)
                    .map_or(self.cfg.heading_deg.to_radians(), f64::to_radians),
                Self::schedule(&self.cfg.speed_schedule_mps, t_s).unwrap_or(self.cfg.speed_mps),
            ),
        };
        Guidance {
            frame,
            local_p,
            nav,
            course_ref,
            speed_ref,
        }
    }
}

impl NodeLogic for Vehicle {
    fn step(
        &mut self,
        tick: u64,
        t_s: f64,
        inbox: &[Received],
        outbox: &mut Vec<Message>,
    ) -> Record {
        if let Some(tr) = &mut self.tracker {
            for r in inbox {
                tr.on_message(r.src, &r.message);
            }
        }
        // News of the neighbours resets our estimates of them (4.26), (6.6.6).
        if let Some(c) = &mut self.coop {
            for r in inbox {
                c.hear(r, t_s);
            }
        }
        let dt = self.tick_s;
        let current = self.world.current_at(t_s);
        self.current_now_mps = current;
        // Navigation: measured position and water-relative velocity, then the filter (3.25).
        let p_m = self.noisy(self.position(), self.cfg.position_noise_m);
        let v_m = self.noisy(self.water_velocity(), self.cfg.velocity_noise_mps);
        self.filter.update(p_m, v_m, dt);

        // Guidance: course and speed references from one projection of the measured position.
        let Guidance {
            frame,
            local_p,
            nav,
            mut course_ref,
            mut speed_ref,
        } = self.guidance(t_s, dt, p_m);
        let mut coordination_packet = None;
        if let (Some(c), Some(pr)) = (&mut self.coop, nav) {
            let (speed, packet) = c.step(tick, t_s, &pr);
            speed_ref = speed;
            coordination_packet = packet;
        }
        let forced_speed = self
            .fault(FaultKind::ForcedSpeed, t_s)
            .and_then(|f| f.speed_mps);
        let heading_offset = self
            .fault(FaultKind::HeadingOffset, t_s)
            .and_then(|f| f.offset_deg)
            .map_or(0.0, f64::to_radians);
        if let (Some(f), Some(_)) = (frame, nav) {
            // (6.9): the local law's velocity carried by the frame, less the current estimate
            // (6.7), is the velocity through the water to steer.
            let v_local = [speed_ref * course_ref.cos(), speed_ref * course_ref.sin()];
            let current_estimate = if self.cfg.current_compensation {
                self.filter.current_mps
            } else {
                [0.0; 2]
            };
            let v = tracking::moving_path_velocity(&f, local_p, v_local, current_estimate);
            (course_ref, speed_ref) = tracking::heading_and_speed(v);
            speed_ref = forced_speed.unwrap_or(speed_ref);
        } else {
            speed_ref = forced_speed.unwrap_or(speed_ref);
            if self.cfg.current_compensation {
                course_ref = compensate_current(
                    course_ref,
                    self.filter.current_mps,
                    speed_ref.max(self.surge()),
                );
            }
        }
        // Chapter 5: (5.8) commands surge and yaw rate directly.
        let mut direct_command = None;
        let mut tracker_packets = Vec::new();
        let psi_now = self.heading();
        if let Some(tr) = &mut self.tracker {
            if self.cfg.guidance == GuidanceKind::Encircle {
                let (cmd, packet) = tr.encircle(tick, t_s, p_m, psi_now, dt);
                direct_command = Some(cmd.unwrap_or((0.0, 0.0)));
                tracker_packets.extend(packet);
                if let Some((u, _)) = direct_command {
                    speed_ref = u;
                }
            }
            let own_error = nav
                .filter(|_| frame.is_some())
                .map(|pr| pr.cross_track_error_m);
            tracker_packets.extend(tr.reports(tick, t_s, own_error));
        }
        // A compass-like fault: the whole velocity command turns (for moving-path following,
        // the thesis' Fig. 6.14 malfunction, the guidance carried into {U} wrongly rotated).
        course_ref += heading_offset;
        let heading_ref = course_ref;

        // Inner loops.
        let psi = self.heading();
        let (tau_u, tau_r) = match &mut self.body {
            Body::Medusa {
                params,
                state,
                servo,
                thrust,
            } => {
                let max_u = self.cfg.max_surge_force_n;
                let max_r = self.cfg.max_yaw_moment_nm;
                thrust.surge_n = medusa::speed_law(params, speed_ref).clamp(-max_u, max_u);
                thrust.yaw_nm = servo
                    .torque(wrap_angle(psi - heading_ref), state.yaw_rate_rad_s)
                    .clamp(-max_r, max_r);
                (thrust.surge_n, thrust.yaw_nm)
            }
            Body::Unicycle { limits, input, .. } => {
                let (speed_mps, yaw_rate_rad_s) = direct_command.unwrap_or((
                    speed_ref,
                    self.cfg.heading_gain_per_s * wrap_angle(heading_ref - psi),
                ));
                *input = limits.saturate(UnicycleInput {
                    speed_mps,
                    yaw_rate_rad_s,
                });
                (0.0, 0.0)
            }
        };
        self.effort_surge_n_s += tau_u.abs() * dt;
        self.effort_yaw_nm_s += tau_r.abs() * dt;

        let truth = if self.cfg.guidance == GuidanceKind::Cmpf {
            frame.and_then(|f| self.true_projection(Some(&f)))
        } else {
            self.true_projection(None)
        };
        let e_true = truth.map(|p| p.cross_track_error_m);
        if let Some(e) = e_true {
            if t_s >= self.final_window_from_s {
                self.band.add(e);
            }
            self.max_abs_cross_track_m = self.max_abs_cross_track_m.max(e.abs());
        }
        let p = self.position();
        let tracked = self
            .tracker
            .as_ref()
            .filter(|t| t.target.heard)
            .map(|t| t.target.at(t_s, t.setup.config.propagate_target).0);
        let (u, v, r) = match &self.body {
            Body::Medusa { state, .. } => (state.surge_mps, state.sway_mps, state.yaw_rate_rad_s),
            Body::Unicycle { input, .. } => (input.speed_mps, 0.0, input.yaw_rate_rad_s),
        };
        let record = VehicleRecord {
            t_s,
            x_m: p[0],
            y_m: p[1],
            heading_rad: psi,
            surge_mps: u,
            sway_mps: v,
            yaw_rate_rad_s: r,
            heading_ref_rad: heading_ref,
            speed_ref_mps: speed_ref,
            cross_track_error_m: e_true.unwrap_or(f64::NAN),
            along_track_m: truth.map_or(f64::NAN, |p| p.along_m),
            tau_u_n: tau_u,
            tau_r_nm: tau_r,
            current_est_x_mps: self.filter.current_mps[0],
            current_est_y_mps: self.filter.current_mps[1],
            current_x_mps: current[0],
            current_y_mps: current[1],
            gamma: self.coop.as_ref().map_or(f64::NAN, |c| c.gamma),
            gamma_hat_self: self.coop.as_ref().map_or(f64::NAN, |c| c.own.gamma),
            zeta_hat: self.coop.as_ref().map_or(f64::NAN, |c| c.zeta_hat),
            v_c: self.coop.as_ref().map_or(f64::NAN, |c| c.v_c),
            target_est_x_m: tracked.map_or(f64::NAN, |t| t[0]),
            target_est_y_m: tracked.map_or(f64::NAN, |t| t[1]),
            frame_x_m: frame.map_or(f64::NAN, |f| f.origin_m[0]),
            frame_y_m: frame.map_or(f64::NAN, |f| f.origin_m[1]),
        };

        if self.broadcast.fires(tick) {
            outbox.push(Message::State {
                stamp_s: t_s,
                x_m: p_m[0],
                y_m: p_m[1],
                heading_rad: psi,
                speed_mps: u,
            });
        }

        outbox.extend(coordination_packet);
        outbox.extend(tracker_packets);
        if let Some(tr) = &mut self.tracker {
            tr.advance(dt);
        }
        // (4.26): every estimate moves on at its agreed rate until the next news.
        if let Some(c) = &mut self.coop {
            c.own.predict(dt);
            for (_, e) in &mut c.others {
                e.predict(dt);
            }
        }

        // Physics to the next tick, the current held over the tick.
        let h = dt / self.substeps as f64;
        for _ in 0..self.substeps {
            match &mut self.body {
                Body::Medusa {
                    params,
                    state,
                    thrust,
                    ..
                } => *state = medusa::step_rk4(params, state, thrust, current, h),
                Body::Unicycle { state, input, .. } => {
                    *state = unicycle::step_rk4(state, input, current, h)
                }
            }
        }
        Record::Vehicle(record)
    }

    fn truth(&self) -> Truth {
        let current = self.current_now_mps;
        let v = self.water_velocity();
        Truth {
            position_m: self.position(),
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
            Some(c) => own.min(c.policy.quiet_until(next_tick)),
            None => own,
        }
    }

    fn mission_summary(&self) -> Mission {
        let heading_servo = match &self.body {
            Body::Medusa { servo, .. } => Some(ServoGains {
                kp: servo.kp,
                kd: servo.kd,
                k_sway: servo.k_sway,
            }),
            Body::Unicycle { .. } => None,
        };
        let band = (self.band.n > 0).then_some(&self.band);
        Mission::Vehicle(VehicleMission {
            cross_track_error_m: CrossTrackBand {
                final_window_from_s: self.final_window_from_s,
                min: band.map(|b| b.min),
                max: band.map(|b| b.max),
                rms: self.band.rms(),
                max_abs_whole_run: self.max_abs_cross_track_m,
            },
            current_estimate_mps: self.filter.current_mps,
            control_effort: ControlEffort {
                tau_u_abs_integral_n_s: self.effort_surge_n_s,
                tau_r_abs_integral_nm_s: self.effort_yaw_nm_s,
            },
            heading_servo,
            final_position_m: self.position(),
            final_heading_rad: self.heading(),
            final_surge_mps: self.surge(),
            tracking: self.tracker.as_ref().map(|t| TrackerMission {
                moving_path_from_s: t.started_s,
                target_reports_used: t.target.reports,
                algorithm1_reports_sent: t.reports_sent,
                last_formation_error_m: t.formation_error_m,
            }),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{PathConfig, PathKind};

    fn unicycle_on_circle(compensate: bool, current: [f64; 2]) -> (f64, f64) {
        let text = r#"
            name = "u"
            model = "unicycle"
            guidance = "maurya"
            position_m = [12.0, 0.0]
            heading_deg = 90.0
            speed_mps = 0.5
            broadcast_period_s = 0.0
        "#;
        let mut cfg: VehicleConfig = toml::from_str(text).unwrap();
        cfg.current_compensation = compensate;
        cfg.path = PathConfig {
            kind: PathKind::Circle,
            center_m: Some([0.0, 0.0]),
            radius_m: Some(10.0),
            ..Default::default()
        };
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
        (v.band.min, v.band.max)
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
