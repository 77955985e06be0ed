//! Shoal's side of an external node (docs/protocol.md): a [`NodeLogic`] whose decisions come
//! from another process over the fixed little-endian frames of `shoal_external::protocol`.
//!
//! It runs inside the node's own `shoal __node` process, under the node runner like any
//! vehicle or target: the runner counts, encodes (the airtime is charged for the encoded
//! size of each message, as for every node), adds stack faults and records the trace. Per
//! tick it sends the external process one `Tick` (for a controller: the measurements of the
//! body Shoal simulates, with the scenario's navigation noise) and waits for its `Reply`.
//!
//! A step cannot fail in [`NodeLogic`]: when the external process breaks the protocol, dies,
//! or does not answer, the node process prints a located sentence and exits (exit code 1;
//! the run then ends with exit 3, "a node died", and the others finish), as a node that
//! crashes would.

use crate::exit;
use crate::transport::RunIpc;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use shoal_agents::config::{ModelConfig, TargetConfig, VehicleConfig, WorldConfig};
use shoal_agents::dynamics::{self, Dynamics, InnerLoopCommand};
use shoal_agents::message::Message;
use shoal_agents::node::{NodeLogic, Received, Truth};
use shoal_agents::record::{
    ControlEffort, CrossTrackBand, Mission, Record, TargetMission, TargetRecord, VehicleMission,
    VehicleRecord,
};
use shoal_external::protocol::{self as proto, FrameKind, NodeKind};
use shoal_external::services::{self, Ports, Side};
use std::process::Child;
use std::time::{Duration, Instant};

/// How long the Shoal side blocks before it checks that the external process lives.
const LIVENESS_CHECK: Duration = Duration::from_millis(200);

/// What the node is in the scenario.
#[derive(Debug, Clone)]
pub enum Role {
    Vehicle(VehicleConfig),
    Target(TargetConfig),
}

/// Everything the Shoal side of external node `index` needs.
pub struct ExternalSetup {
    pub ipc: RunIpc,
    pub index: usize,
    pub name: String,
    pub nodes: usize,
    pub kind: NodeKind,
    pub role: Role,
    pub world: WorldConfig,
    pub tick_s: f64,
    pub total_ticks: u64,
    pub seed: u64,
    pub substeps: u32,
    pub final_window_from_s: f64,
    /// How long to wait for the hello, and for each reply.
    pub hello_timeout: Duration,
    /// The node's `min_payload_bytes`: the runner pads every message to it, so a message is
    /// charged at least this many bytes, and promises are judged on the charged size.
    pub min_payload_bytes: usize,
}

/// The iceoryx2 link to the external process, and the process if Shoal started it.
struct Link {
    _node: iceoryx2::prelude::Node<iceoryx2::prelude::ipc::Service>,
    ports: Ports,
    config: iceoryx2::prelude::Config,
    index: u32,
    name: String,
    child: Option<Child>,
    connected: bool,
}

impl Link {
    fn fail(&mut self, message: &str, code: i32) -> ! {
        eprintln!("shoal node {}: external node: {message}; ending", self.name);
        let f = proto::frame(FrameKind::Error, self.index, message.as_bytes());
        let _ = self.ports.send(&f);
        self.reap(Duration::from_millis(500));
        // Unwind, not exit: the node process flushes what it recorded (exit::EndProcess).
        std::panic::resume_unwind(Box::new(exit::EndProcess(code)))
    }

    /// Wait up to `grace` for the child to end, then kill it.
    fn reap(&mut self, grace: Duration) {
        if let Some(c) = &mut self.child {
            let end = Instant::now() + grace;
            while Instant::now() < end {
                if let Ok(Some(_)) = c.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    /// The next frame from the external process, waiting with liveness checks: the child's
    /// exit, the external iceoryx2 node's death (once it said hello), signals, `timeout` of
    /// wall time in which this process ran (a `StallClock`: a run suspended by Ctrl-Z does not
    /// take its external node for late on resume).
    fn next_frame(&mut self, timeout: Option<Duration>, waiting_for: &str) -> Vec<u8> {
        let mut clock = crate::liveness::StallClock::new(timeout);
        loop {
            match self.ports.receive() {
                Ok(Some(bytes)) => return bytes,
                Ok(None) => {}
                Err(e) => self.fail(&e, exit::FAILURE),
            }
            let fired = match self.ports.wait(LIVENESS_CHECK) {
                Ok(f) => f,
                Err(e) => self.fail(&e, exit::FAILURE),
            };
            if let Some(w) = crate::transport::signalled() {
                let code = if w == crate::transport::Wake::Terminate {
                    exit::SIGTERM
                } else {
                    exit::SIGINT
                };
                self.fail("stopped by a signal", code);
            }
            if fired {
                continue;
            }
            if let Some(c) = &mut self.child {
                if let Ok(Some(status)) = c.try_wait() {
                    self.child = None;
                    self.fail(
                        &format!(
                            "its process ended ({status}) while Shoal waited for {waiting_for}"
                        ),
                        exit::FAILURE,
                    );
                }
            }
            if self.connected
                && !services::node_alive(&self.config, &services::external_node_name(self.index))
            {
                self.fail(
                    &format!("its iceoryx2 node is gone while Shoal waited for {waiting_for}"),
                    exit::FAILURE,
                );
            }
            if clock.expired() {
                let s = timeout.map_or(0.0, |t| t.as_secs_f64());
                self.fail(
                    &format!("{waiting_for} did not come within {s} s (external.timeout_s)"),
                    exit::FAILURE,
                );
            }
        }
    }
}

/// The running statistics of an external vehicle, for its mission summary.
#[derive(Debug, Clone, Default)]
struct Stats {
    final_xte: Vec<f64>,
    max_abs_xte: f64,
    tau_u_integral: f64,
    tau_r_integral: f64,
    final_surge_mps: f64,
}

/// The promises of the latest reply.
#[derive(Debug, Clone, Copy)]
struct Promise {
    quiet_until: u64,
    despite_receptions: bool,
    min_packet_bytes: u32,
}

/// A vehicle or target decided by an external process.
pub struct ExternalLogic {
    link: Link,
    setup: ExternalSetup,
    /// The body Shoal simulates (controller kind).
    body: Option<Box<dyn Dynamics>>,
    noise: ChaCha8Rng,
    position_noise_m: f64,
    velocity_noise_mps: f64,
    /// The true state now (position, velocity over ground, heading).
    truth: (Truth, f64),
    current_now_mps: [f64; 2],
    promise: Promise,
    heard_since_promise: bool,
    /// The promises last handed to the emulator (at a window's end), which it relies on until
    /// they run out: a later reply may not take them back, so sends are checked against them
    /// too. Cells, since the runner reads the promises through `&self`.
    told: std::cell::Cell<Promise>,
    heard_since_told: std::cell::Cell<bool>,
    stats: Stats,
}

impl ExternalLogic {
    /// Open the link's services (before the external process is started or attaches).
    pub fn open(setup: ExternalSetup) -> Result<Self, String> {
        let config = services::config(&setup.ipc.prefix, &setup.ipc.root)?;
        let i = setup.index as u32;
        let node = setup
            .ipc
            .create_node(&shoal_external::shoal_side_node_name(i))?;
        // iceoryx2 makes this service type's node counter in /dev/shm writable by all.
        crate::transport::make_shm_private(&setup.ipc.prefix)?;
        let ports = Ports::open(&node, i, Side::Shoal)?;
        let (body, pos_noise, vel_noise, position, velocity, heading) = match &setup.role {
            Role::Vehicle(v) => {
                let heading = v.heading_deg.to_radians();
                let vel = [
                    v.initial_speed_mps * heading.cos(),
                    v.initial_speed_mps * heading.sin(),
                ];
                let body = (setup.kind == NodeKind::Controller).then(|| dynamics::build(v));
                (
                    body,
                    v.position_noise_m,
                    v.velocity_noise_mps,
                    v.position_m,
                    vel,
                    heading,
                )
            }
            Role::Target(t) => (
                None,
                0.0,
                0.0,
                t.position_m,
                t.velocity_mps,
                t.velocity_mps[1].atan2(t.velocity_mps[0]),
            ),
        };
        let mut noise = ChaCha8Rng::seed_from_u64(setup.seed);
        noise.set_stream(shoal_agents::vehicle::noise_rng_stream(setup.index));
        Ok(Self {
            link: Link {
                _node: node,
                ports,
                config,
                index: i,
                name: setup.name.clone(),
                child: None,
                connected: false,
            },
            body,
            noise,
            position_noise_m: pos_noise,
            velocity_noise_mps: vel_noise,
            truth: (
                Truth {
                    position_m: position,
                    velocity_mps: velocity,
                },
                heading,
            ),
            current_now_mps: [0.0; 2],
            promise: Promise {
                quiet_until: 0,
                despite_receptions: false,
                min_packet_bytes: 1,
            },
            heard_since_promise: false,
            told: std::cell::Cell::new(Promise {
                quiet_until: 0,
                despite_receptions: false,
                min_packet_bytes: 1,
            }),
            heard_since_told: std::cell::Cell::new(false),
            stats: Stats::default(),
            setup,
        })
    }

    /// The process Shoal started for this node: watched while waiting, stopped at the end.
    pub fn set_child(&mut self, child: Child) {
        self.link.child = Some(child);
    }

    /// Hello (version and kind checked), then the welcome.
    fn connect(&mut self) {
        let timeout = self.setup.hello_timeout;
        let bytes = self.link.next_frame(Some(timeout), "its hello");
        let (h, body) = match proto::parse_frame(&bytes) {
            Ok(x) => x,
            Err(e) => self
                .link
                .fail(&format!("malformed hello: {e}"), exit::FAILURE),
        };
        if let Err(e) = proto::check_version(h.version, "the external node") {
            self.link.fail(&e.0, exit::FAILURE);
        }
        self.check_index(h.node, "its hello");
        if h.kind != FrameKind::Hello {
            self.link.fail(
                &format!("its first frame is {:?}, not a hello", h.kind),
                exit::FAILURE,
            );
        }
        let kind = match proto::decode_hello(body) {
            Ok(k) => k,
            Err(e) => self
                .link
                .fail(&format!("malformed hello: {e}"), exit::FAILURE),
        };
        if kind != self.setup.kind {
            self.link.fail(
                &format!(
                    "it says it is a {} node, the scenario says {}",
                    kind.name(),
                    self.setup.kind.name()
                ),
                exit::FAILURE,
            );
        }
        self.link.connected = true;
        let (role, speed, model) = match &self.setup.role {
            Role::Vehicle(v) => (
                1,
                v.speed_mps,
                match (&self.body, &v.model) {
                    (None, _) => 0,
                    (Some(_), ModelConfig::Medusa(_)) => 1,
                    (Some(_), ModelConfig::Unicycle(_)) => 2,
                },
            ),
            Role::Target(t) => (2, t.nominal_speed_mps(), 0),
        };
        let w = proto::Welcome {
            index: self.link.index,
            nodes: self.setup.nodes as u32,
            role,
            kind: self.setup.kind,
            tick_s: self.setup.tick_s,
            total_ticks: self.setup.total_ticks,
            seed: self.setup.seed,
            position_m: self.truth.0.position_m,
            heading_rad: self.truth.1,
            speed_mps: speed,
            model,
        };
        let f = proto::frame(
            FrameKind::Welcome,
            self.link.index,
            &proto::encode_welcome(&w),
        );
        if let Err(e) = self.link.ports.send(&f) {
            self.link.fail(&e, exit::FAILURE);
        }
    }

    fn noisy(&mut self, x: [f64; 2], sigma: f64) -> [f64; 2] {
        shoal_agents::vehicle::with_noise(&mut self.noise, x, sigma)
    }

    /// The tick's measurements of the simulated body (zero for a full node).
    fn measure(&mut self) -> proto::Measurement {
        let Some(b) = &self.body else {
            return proto::Measurement::default();
        };
        let (p, v, psi, bv) = (
            b.position_m(),
            b.water_velocity_mps(),
            b.heading_rad(),
            b.body_velocity(),
        );
        let (pn, vn) = (self.position_noise_m, self.velocity_noise_mps);
        proto::Measurement {
            position_m: self.noisy(p, pn),
            water_velocity_mps: self.noisy(v, vn),
            heading_rad: psi,
            surge_mps: bv.surge_mps,
            sway_mps: bv.sway_mps,
            yaw_rate_rad_s: bv.yaw_rate_rad_s,
        }
    }

    /// A frame from the external process must carry its own node's index in its header.
    fn check_index(&mut self, node: u32, what: &str) {
        if node != self.link.index {
            let other = if (node as usize) < self.setup.nodes {
                "another node's"
            } else {
                "no node's"
            };
            self.link.fail(
                &format!(
                    "{what} names node index {node} in its header ({other}), not its own {}",
                    self.link.index
                ),
                exit::FAILURE,
            );
        }
    }

    /// Send the tick, read the reply; anything malformed ends the node with its reason.
    fn exchange(&mut self, tick: &proto::Tick) -> proto::Reply {
        let f = proto::frame(FrameKind::Tick, self.link.index, &proto::encode_tick(tick));
        if let Err(e) = self.link.ports.send(&f) {
            self.link.fail(&e, exit::FAILURE);
        }
        let what = format!("its reply to tick {}", tick.tick);
        let timeout = self.setup.hello_timeout;
        let bytes = self.link.next_frame(Some(timeout), &what);
        let (h, body) = match proto::parse_frame(&bytes) {
            Ok(x) => x,
            Err(e) => self.link.fail(
                &format!("malformed frame for tick {}: {e}", tick.tick),
                exit::FAILURE,
            ),
        };
        if h.kind == FrameKind::Error {
            let text = proto::decode_error_text(body);
            self.link
                .fail(&format!("it reported an error: {text}"), exit::FAILURE);
        }
        if let Err(e) = proto::check_version(h.version, "the external node") {
            self.link.fail(&e.0, exit::FAILURE);
        }
        self.check_index(h.node, &format!("its reply to tick {}", tick.tick));
        if h.kind != FrameKind::Reply {
            self.link.fail(
                &format!(
                    "a {:?} frame came where the reply to tick {} belongs",
                    h.kind, tick.tick
                ),
                exit::FAILURE,
            );
        }
        let reply = match proto::decode_reply(body) {
            Ok(r) => r,
            Err(e) => self.link.fail(
                &format!("malformed reply to tick {}: {e}", tick.tick),
                exit::FAILURE,
            ),
        };
        if let Err(e) = proto::check_reply(&reply) {
            self.link.fail(&format!("implausible {e}"), exit::FAILURE);
        }
        if reply.tick != tick.tick {
            self.link.fail(
                &format!("its reply is for tick {}, not {}", reply.tick, tick.tick),
                exit::FAILURE,
            );
        }
        reply
    }

    /// The reply's messages keep the previous promises, and its own become the next ones.
    fn check_promises(&mut self, tick: u64, reply: &proto::Reply) {
        let p = self.promise;
        if !reply.messages.is_empty()
            && tick < p.quiet_until
            && (p.despite_receptions || !self.heard_since_promise)
        {
            self.link.fail(
                &format!(
                    "it sends at tick {tick} after promising quiet until tick {}",
                    p.quiet_until
                ),
                exit::FAILURE,
            );
        }
        // The promise the emulator was given may outlast the reply that made it.
        let told = self.told.get();
        if !reply.messages.is_empty()
            && tick < told.quiet_until
            && (told.despite_receptions || !self.heard_since_told.get())
        {
            self.link.fail(
                &format!(
                    "it sends at tick {tick}, but a reply before promised quiet until tick {} (a later reply may not take a promise back: Shoal had relied on it)",
                    told.quiet_until
                ),
                exit::FAILURE,
            );
        }
        let min_bytes = p.min_packet_bytes.max(told.min_packet_bytes);
        if let Some(m) = reply
            .messages
            .iter()
            .find(|m| m.airtime_bytes().max(self.setup.min_payload_bytes) < min_bytes as usize)
        {
            self.link.fail(
                &format!(
                    "it sends a {}-byte message after promising none under {} bytes",
                    m.airtime_bytes().max(self.setup.min_payload_bytes),
                    min_bytes
                ),
                exit::FAILURE,
            );
        }
        self.promise = Promise {
            quiet_until: reply.quiet_until,
            despite_receptions: reply.quiet_despite_receptions,
            min_packet_bytes: reply.min_packet_bytes.max(1),
        };
        self.heard_since_promise = false;
    }

    /// A controller's command to the simulated body: its inner loops, then the physics.
    fn drive(&mut self, command: proto::Command, t_s: f64) -> (InnerLoopCommand, (f64, f64)) {
        let cmd = match command {
            proto::Command::HeadingSpeed {
                heading_rad,
                speed_mps,
            } => InnerLoopCommand {
                heading_ref_rad: heading_rad,
                speed_ref_mps: speed_mps,
                direct: None,
            },
            proto::Command::SurgeYawRate {
                surge_mps,
                yaw_rate_rad_s,
            } => {
                let unicycle = matches!(&self.setup.role, Role::Vehicle(v) if v.model.is_unicycle());
                if !unicycle {
                    self.link.fail(
                        "it commands surge and yaw rate (code 2), which only model.type = \"unicycle\" takes",
                        exit::FAILURE,
                    );
                }
                InnerLoopCommand {
                    heading_ref_rad: f64::NAN,
                    speed_ref_mps: surge_mps,
                    direct: Some((surge_mps, yaw_rate_rad_s)),
                }
            }
            proto::Command::ThrustTorque { surge_n, yaw_nm } => {
                return self.drive_effort(surge_n, yaw_nm, t_s);
            }
            proto::Command::Truth { .. } => self.link.fail(
                "a controller node answered a true state (code 3); it commands its body (codes 1, 2, 4)",
                exit::FAILURE,
            ),
        };
        let body = self.body.as_mut().expect("a controller has a body");
        let effort = body.command(&cmd);
        self.physics(effort, t_s);
        (cmd, effort)
    }

    /// A controller's thrust and torque (code 4), held over the tick, then the physics.
    fn drive_effort(
        &mut self,
        surge_n: f64,
        yaw_nm: f64,
        t_s: f64,
    ) -> (InnerLoopCommand, (f64, f64)) {
        let body = self.body.as_mut().expect("a controller has a body");
        let Some(effort) = body.command_effort(surge_n, yaw_nm) else {
            self.link.fail(
                "it commands thrust and torque (code 4), which only model.type = \"medusa\" takes",
                exit::FAILURE,
            );
        };
        self.physics(effort, t_s);
        let nan = f64::NAN;
        let cmd = InnerLoopCommand {
            heading_ref_rad: nan,
            speed_ref_mps: nan,
            direct: None,
        };
        (cmd, effort)
    }

    /// The tick's physics with the actuator command held, and the effort's integrals.
    fn physics(&mut self, effort: (f64, f64), t_s: f64) {
        let dt = self.setup.tick_s;
        let current = self.setup.world.current_at(t_s);
        let body = self.body.as_mut().expect("a controller has a body");
        self.stats.tau_u_integral += effort.0.abs() * dt;
        self.stats.tau_r_integral += effort.1.abs() * dt;
        let h = dt / self.setup.substeps.max(1) as f64;
        for _ in 0..self.setup.substeps.max(1) {
            body.integrate(current, h);
        }
        let v = body.water_velocity_mps();
        self.truth = (
            Truth {
                position_m: body.position_m(),
                velocity_mps: [v[0] + current[0], v[1] + current[1]],
            },
            body.heading_rad(),
        );
        self.stats.final_surge_mps = body.body_velocity().surge_mps;
    }
}

/// Between Shoal's message and the protocol's (the same fields).
fn to_protocol(m: &Message) -> proto::Message {
    match *m {
        Message::State {
            stamp_s,
            x_m,
            y_m,
            heading_rad,
            speed_mps,
        } => proto::Message::State {
            stamp_s,
            x_m,
            y_m,
            heading_rad,
            speed_mps,
        },
        Message::Coordination {
            stamp_s,
            gamma,
            gamma_rate,
        } => proto::Message::Coordination {
            stamp_s,
            gamma,
            gamma_rate,
        },
        Message::Exosystem { stamp_s, phi_rad } => proto::Message::Exosystem { stamp_s, phi_rad },
        Message::CrossTrack { stamp_s, error_m } => proto::Message::CrossTrack { stamp_s, error_m },
        Message::FormationError { stamp_s, error_m } => {
            proto::Message::FormationError { stamp_s, error_m }
        }
    }
}

fn from_protocol(m: &proto::Message) -> Message {
    match *m {
        proto::Message::State {
            stamp_s,
            x_m,
            y_m,
            heading_rad,
            speed_mps,
        } => Message::State {
            stamp_s,
            x_m,
            y_m,
            heading_rad,
            speed_mps,
        },
        proto::Message::Coordination {
            stamp_s,
            gamma,
            gamma_rate,
        } => Message::Coordination {
            stamp_s,
            gamma,
            gamma_rate,
        },
        proto::Message::Exosystem { stamp_s, phi_rad } => Message::Exosystem { stamp_s, phi_rad },
        proto::Message::CrossTrack { stamp_s, error_m } => Message::CrossTrack { stamp_s, error_m },
        proto::Message::FormationError { stamp_s, error_m } => {
            Message::FormationError { stamp_s, error_m }
        }
    }
}

impl NodeLogic for ExternalLogic {
    fn step(
        &mut self,
        tick: u64,
        t_s: f64,
        inbox: &[Received],
        outbox: &mut Vec<Message>,
    ) -> Record {
        if !self.link.connected {
            self.connect();
        }
        if !inbox.is_empty() {
            self.heard_since_promise = true;
            self.heard_since_told.set(true);
        }
        let current_mps = self.setup.world.current_at(t_s);
        self.current_now_mps = current_mps;
        let (before, heading_before) = self.truth;
        let measurement = self.measure();
        let body_velocity = self.body.as_ref().map(|b| b.body_velocity());
        let t = proto::Tick {
            tick,
            t_s,
            measurement,
            inbox: inbox
                .iter()
                .map(|r| proto::Inbound {
                    src: r.src,
                    seq: r.seq,
                    t_tx: r.t_tx,
                    t_rx: r.t_rx,
                    message: to_protocol(&r.message),
                })
                .collect(),
        };
        let reply = self.exchange(&t);
        self.check_promises(tick, &reply);
        outbox.extend(reply.messages.iter().map(from_protocol));
        let rep = reply.report;
        if rep.cross_track_error_m.is_finite() {
            let x = rep.cross_track_error_m;
            self.stats.max_abs_xte = self.stats.max_abs_xte.max(x.abs());
            if t_s >= self.setup.final_window_from_s {
                self.stats.final_xte.push(x);
            }
        }
        let nan = f64::NAN;
        let (cmd, effort) = match (self.setup.kind, reply.command) {
            (NodeKind::Controller, c) => {
                let (cmd, effort) = self.drive(c, t_s);
                (Some(cmd), effort)
            }
            (
                NodeKind::Full,
                proto::Command::Truth {
                    position_m,
                    velocity_mps,
                    heading_rad,
                },
            ) => {
                if let Err(e) = proto::check_jump(
                    (before.position_m, before.velocity_mps),
                    (position_m, velocity_mps),
                    self.setup.tick_s,
                ) {
                    self.link.fail(
                        &format!("implausible reply of tick {tick}: {e}"),
                        exit::FAILURE,
                    );
                }
                self.truth = (
                    Truth {
                        position_m,
                        velocity_mps,
                    },
                    heading_rad,
                );
                self.stats.final_surge_mps = velocity_mps[0].hypot(velocity_mps[1]);
                (None, (nan, nan))
            }
            (NodeKind::Full, _) => self.link.fail(
                "a full node answered a command (codes 1, 2, 4); it reports its true state (code 3)",
                exit::FAILURE,
            ),
        };
        match &self.setup.role {
            Role::Vehicle(_) => Record::Vehicle(VehicleRecord {
                t_s,
                x_m: before.position_m[0],
                y_m: before.position_m[1],
                heading_rad: heading_before,
                surge_mps: body_velocity
                    .map_or(before.velocity_mps[0].hypot(before.velocity_mps[1]), |b| {
                        b.surge_mps
                    }),
                sway_mps: body_velocity.map_or(nan, |b| b.sway_mps),
                yaw_rate_rad_s: body_velocity.map_or(nan, |b| b.yaw_rate_rad_s),
                heading_ref_rad: cmd.map_or(nan, |c| c.heading_ref_rad),
                speed_ref_mps: cmd.map_or(nan, |c| c.speed_ref_mps),
                cross_track_error_m: rep.cross_track_error_m,
                along_track_m: rep.along_track_m,
                tau_u_n: effort.0,
                tau_r_nm: effort.1,
                current_est_x_mps: nan,
                current_est_y_mps: nan,
                current_x_mps: current_mps[0],
                current_y_mps: current_mps[1],
                gamma: rep.gamma,
                gamma_hat_self: nan,
                zeta_hat: nan,
                v_c: rep.v_c,
                target_est_x_m: nan,
                target_est_y_m: nan,
                frame_x_m: nan,
                frame_y_m: nan,
            }),
            Role::Target(_) => Record::Target(TargetRecord {
                t_s,
                x_m: before.position_m[0],
                y_m: before.position_m[1],
                heading_rad: heading_before,
                speed_mps: before.velocity_mps[0].hypot(before.velocity_mps[1]),
                frame_heading_rad: nan,
                formation_error_m: nan,
            }),
        }
    }

    fn truth(&self) -> Truth {
        self.truth.0
    }

    fn trace_columns(&self) -> &'static [&'static str] {
        match self.setup.role {
            Role::Vehicle(_) => VehicleRecord::COLUMNS,
            Role::Target(_) => TargetRecord::COLUMNS,
        }
    }

    fn mission_summary(&self) -> Mission {
        let (truth, heading) = self.truth;
        match &self.setup.role {
            Role::Vehicle(_) => {
                let x = &self.stats.final_xte;
                let (min, max, rms) = if x.is_empty() {
                    (None, None, None)
                } else {
                    (
                        x.iter().copied().reduce(f64::min),
                        x.iter().copied().reduce(f64::max),
                        Some((x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()),
                    )
                };
                Mission::Vehicle(VehicleMission {
                    cross_track_error_m: CrossTrackBand {
                        final_window_from_s: self.setup.final_window_from_s,
                        min,
                        max,
                        rms,
                        max_abs_whole_run: self.stats.max_abs_xte,
                    },
                    current_estimate_mps: [f64::NAN; 2],
                    control_effort: ControlEffort {
                        tau_u_abs_integral_n_s: self.stats.tau_u_integral,
                        tau_r_abs_integral_nm_s: self.stats.tau_r_integral,
                    },
                    heading_servo: self.body.as_ref().and_then(|b| b.servo_gains()),
                    final_position_m: truth.position_m,
                    final_heading_rad: heading,
                    final_surge_mps: self.stats.final_surge_mps,
                    tracking: None,
                })
            }
            Role::Target(t) => Mission::Target(TargetMission {
                final_position_m: truth.position_m,
                nominal_speed_mps: t.nominal_speed_mps(),
                final_speed_mps: truth.velocity_mps[0].hypot(truth.velocity_mps[1]),
                algorithm1: None,
            }),
        }
    }

    fn quiet_until(&self, next_tick: u64) -> u64 {
        let quiet_until = self.promise.quiet_until.max(next_tick);
        self.told.set(Promise {
            quiet_until,
            ..self.promise
        });
        self.heard_since_told.set(false);
        quiet_until
    }

    fn quiet_despite_receptions(&self) -> bool {
        self.promise.despite_receptions
    }

    fn min_packet_bytes(&self) -> usize {
        self.promise.min_packet_bytes.max(1) as usize
    }
}

impl Drop for ExternalLogic {
    /// The run is over (or the node is stopping): tell the external process, let it end.
    fn drop(&mut self) {
        if self.link.connected {
            let f = proto::frame(FrameKind::Stop, self.link.index, &[]);
            let _ = self.link.ports.send(&f);
        }
        self.link.reap(Duration::from_secs(2));
    }
}

#[cfg(test)]
mod world_tests {
    #[test]
    fn the_protocol_world_is_the_scenarios() {
        assert_eq!(
            shoal_external::protocol::WORLD_HALF_EXTENT_M,
            shoal_agents::config::WORLD_HALF_EXTENT_M
        );
    }
}
