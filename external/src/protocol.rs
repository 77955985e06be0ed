//! The external node protocol: fixed little-endian frames, version [`PROTOCOL_VERSION`].
//! docs/protocol.md describes every byte; this module is its one Rust implementation (pure:
//! no I/O). Every frame is a 16-byte [`FrameHeader`] followed by its body.

/// The protocol version a node and Shoal must agree on at hello.
pub const PROTOCOL_VERSION: u16 = 1;
/// First four bytes of every frame.
pub const MAGIC: [u8; 4] = *b"SHXN";
/// Size of the frame header, bytes.
pub const HEADER_BYTES: usize = 16;
/// Size of one message in a frame, bytes.
pub const MESSAGE_BYTES: usize = 48;
/// Size of one inbox entry (delivery stamps and its message), bytes.
pub const INBOX_ENTRY_BYTES: usize = 24 + MESSAGE_BYTES;
/// Size of a welcome body, bytes.
pub const WELCOME_BYTES: usize = 80;
/// Size of a tick body without its inbox, bytes.
pub const TICK_FIXED_BYTES: usize = 88;
/// Size of a reply body without its messages, bytes.
pub const REPLY_FIXED_BYTES: usize = 128;
/// At most this many messages in one inbox or one reply.
pub const MAX_MESSAGES: u32 = 256;

/// What a frame is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u16)]
pub enum FrameKind {
    /// node → Shoal: the node's ports exist; its kind.
    Hello = 1,
    /// Shoal → node: the versions agree; who the node is.
    Welcome = 2,
    /// Shoal → node: one tick: its measurements and inbox.
    Tick = 3,
    /// node → Shoal: the tick's command or truth, messages and promises.
    Reply = 4,
    /// Shoal → node: the run is over; exit.
    Stop = 5,
    /// either way: a fatal error, as UTF-8 text; the sender ends.
    Error = 6,
}

impl FrameKind {
    pub fn from_u16(v: u16) -> Option<Self> {
        Some(match v {
            1 => Self::Hello,
            2 => Self::Welcome,
            3 => Self::Tick,
            4 => Self::Reply,
            5 => Self::Stop,
            6 => Self::Error,
            _ => return None,
        })
    }
}

/// The two kinds of external node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum NodeKind {
    /// Shoal simulates the body; the node commands it.
    Controller = 1,
    /// The node owns its body and reports its true state.
    Full = 2,
}

impl NodeKind {
    pub fn from_u32(v: u32) -> Option<Self> {
        match v {
            1 => Some(Self::Controller),
            2 => Some(Self::Full),
            _ => None,
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Self::Controller => "controller",
            Self::Full => "full",
        }
    }
}

/// Why a frame was refused: always a sentence naming what is wrong.
#[derive(Debug, Clone, PartialEq)]
pub struct ProtocolError(pub String);

impl std::fmt::Display for ProtocolError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for ProtocolError {}

pub(crate) fn bad<T>(s: impl Into<String>) -> Result<T, ProtocolError> {
    Err(ProtocolError(s.into()))
}

/// Bytes 0..16 of every frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameHeader {
    pub version: u16,
    pub kind: FrameKind,
    /// The node index the frame is from or for.
    pub node: u32,
}

/// A message between nodes, as the protocol carries it (Shoal turns it into its own message
/// and charges airtime for that message's encoded size, docs/protocol.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Message {
    /// kind 1: navigation state.
    State {
        stamp_s: f64,
        x_m: f64,
        y_m: f64,
        heading_rad: f64,
        speed_mps: f64,
    },
    /// kind 2: coordination state (ch. 4): gamma and the rate applied.
    Coordination {
        stamp_s: f64,
        gamma: f64,
        gamma_rate: f64,
    },
    /// kind 3: the exosystem's heading (ch. 5), rad.
    Exosystem { stamp_s: f64, phi_rad: f64 },
    /// kind 4: a tracker's cross-track error (6.13), m.
    CrossTrack { stamp_s: f64, error_m: f64 },
    /// kind 5: the formation error relayed to the target (Algorithm 1), m.
    FormationError { stamp_s: f64, error_m: f64 },
}

impl Message {
    /// Kind code and the five value slots (unused slots 0).
    pub fn to_slots(&self) -> (u32, [f64; 5]) {
        match *self {
            Message::State {
                stamp_s,
                x_m,
                y_m,
                heading_rad,
                speed_mps,
            } => (1, [stamp_s, x_m, y_m, heading_rad, speed_mps]),
            Message::Coordination {
                stamp_s,
                gamma,
                gamma_rate,
            } => (2, [stamp_s, gamma, gamma_rate, 0.0, 0.0]),
            Message::Exosystem { stamp_s, phi_rad } => (3, [stamp_s, phi_rad, 0.0, 0.0, 0.0]),
            Message::CrossTrack { stamp_s, error_m } => (4, [stamp_s, error_m, 0.0, 0.0, 0.0]),
            Message::FormationError { stamp_s, error_m } => (5, [stamp_s, error_m, 0.0, 0.0, 0.0]),
        }
    }
    pub fn from_slots(kind: u32, v: [f64; 5]) -> Result<Self, ProtocolError> {
        if let Some(k) = v.iter().position(|x| !x.is_finite()) {
            return bad(format!("message of kind {kind}: value {k} is not finite"));
        }
        Ok(match kind {
            1 => Message::State {
                stamp_s: v[0],
                x_m: v[1],
                y_m: v[2],
                heading_rad: v[3],
                speed_mps: v[4],
            },
            2 => Message::Coordination {
                stamp_s: v[0],
                gamma: v[1],
                gamma_rate: v[2],
            },
            3 => Message::Exosystem {
                stamp_s: v[0],
                phi_rad: v[1],
            },
            4 => Message::CrossTrack {
                stamp_s: v[0],
                error_m: v[1],
            },
            5 => Message::FormationError {
                stamp_s: v[0],
                error_m: v[1],
            },
            _ => return bad(format!("unknown message kind {kind} (allowed 1 to 5)")),
        })
    }
    /// Bytes the channel charges for this message (its encoding by Shoal's codec).
    pub fn airtime_bytes(&self) -> usize {
        match self {
            Message::State { .. } => 41,
            Message::Coordination { .. } => 25,
            _ => 17,
        }
    }
}

/// Shoal → node after a matching hello.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Welcome {
    pub index: u32,
    pub nodes: u32,
    /// 1: vehicle, 2: target.
    pub role: u32,
    pub kind: NodeKind,
    pub tick_s: f64,
    /// Ticks of the mission.
    pub total_ticks: u64,
    pub seed: u64,
    /// Initial position, m, and heading, rad, from the scenario.
    pub position_m: [f64; 2],
    pub heading_rad: f64,
    /// The scenario's desired speed, m/s (a target: its speed).
    pub speed_mps: f64,
    /// Body Shoal simulates: 0 none (full), 1 MEDUSA, 2 unicycle.
    pub model: u32,
}

/// What a controller node measures at the start of a tick (Shoal's simulated body with the
/// scenario's navigation noise; all zero for a full node).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurement {
    /// Measured position (GPS-like, with `position_noise_m`), m.
    pub position_m: [f64; 2],
    /// Measured water-relative velocity (DVL-like, with `velocity_noise_mps`), m/s.
    pub water_velocity_mps: [f64; 2],
    /// Heading, rad.
    pub heading_rad: f64,
    pub surge_mps: f64,
    pub sway_mps: f64,
    pub yaw_rate_rad_s: f64,
}

/// A delivered message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inbound {
    pub src: u32,
    pub seq: u32,
    pub t_tx: f64,
    pub t_rx: f64,
    pub message: Message,
}

/// Shoal → node: one tick.
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    pub tick: u64,
    pub t_s: f64,
    pub measurement: Measurement,
    pub inbox: Vec<Inbound>,
}

/// A controller's command, or a full node's true state at the end of the tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// code 1: heading reference psi_d, rad, and surge reference u*, m/s (any model's inner
    /// loops: MEDUSA's servo (3.13) and speed law (3.14), or the unicycle's).
    HeadingSpeed { heading_rad: f64, speed_mps: f64 },
    /// code 2: surge, m/s, and yaw rate, rad/s, directly (unicycle only, as (5.8)).
    SurgeYawRate { surge_mps: f64, yaw_rate_rad_s: f64 },
    /// code 4: surge force, N, and yaw moment, N·m, held over the tick (MEDUSA only; clamped
    /// to its thruster limits).
    ThrustTorque { surge_n: f64, yaw_nm: f64 },
    /// code 3 (full nodes): true position, m, velocity over ground, m/s, heading, rad, at the
    /// end of the tick.
    Truth {
        position_m: [f64; 2],
        velocity_mps: [f64; 2],
        heading_rad: f64,
    },
}

/// What the node says of itself for the trace (NaN: none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Report {
    pub gamma: f64,
    pub v_c: f64,
    pub cross_track_error_m: f64,
    pub along_track_m: f64,
}

impl Default for Report {
    fn default() -> Self {
        Self {
            gamma: f64::NAN,
            v_c: f64::NAN,
            cross_track_error_m: f64::NAN,
            along_track_m: f64::NAN,
        }
    }
}

/// node → Shoal: the tick's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct Reply {
    pub tick: u64,
    pub command: Command,
    pub report: Report,
    /// Promise: no message before this tick unless one is received first (`u64::MAX`:
    /// never; at or below tick + 1: no promise).
    pub quiet_until: u64,
    /// Promise: no message shorter than this on the air, bytes (0 or 1: none).
    pub min_packet_bytes: u32,
    /// `quiet_until` holds whatever the node receives.
    pub quiet_despite_receptions: bool,
    pub messages: Vec<Message>,
}

impl Reply {
    /// A reply that promises nothing.
    pub fn new(tick: u64, command: Command) -> Self {
        Self {
            tick,
            command,
            report: Report::default(),
            quiet_until: tick + 1,
            min_packet_bytes: 0,
            quiet_despite_receptions: false,
            messages: Vec::new(),
        }
    }
}

/// Little-endian writer.
#[derive(Default)]
struct W(Vec<u8>);
impl W {
    fn u16(&mut self, v: u16) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn message(&mut self, m: &Message) {
        let (k, v) = m.to_slots();
        self.u32(k);
        self.u32(0);
        for x in v {
            self.f64(x);
        }
    }
}

/// Little-endian reader over a body that knows what it is reading (for errors).
struct R<'a> {
    b: &'a [u8],
    at: usize,
    what: &'static str,
}
impl<'a> R<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], ProtocolError> {
        if self.at + n > self.b.len() {
            return bad(format!(
                "{} body truncated: {} bytes, needs at least {}",
                self.what,
                self.b.len(),
                self.at + n
            ));
        }
        let s = &self.b[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32, ProtocolError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()))
    }
    fn u64(&mut self) -> Result<u64, ProtocolError> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn f64(&mut self) -> Result<f64, ProtocolError> {
        Ok(f64::from_le_bytes(self.take(8)?.try_into().unwrap()))
    }
    fn message(&mut self) -> Result<Message, ProtocolError> {
        let k = self.u32()?;
        self.u32()?;
        let mut v = [0.0; 5];
        for x in &mut v {
            *x = self.f64()?;
        }
        Message::from_slots(k, v)
    }
    fn count(&mut self, what: &str) -> Result<u32, ProtocolError> {
        let n = self.u32()?;
        self.u32()?;
        if n > MAX_MESSAGES {
            return bad(format!("{n} {what}: allowed at most {MAX_MESSAGES}"));
        }
        Ok(n)
    }
    fn end(&self) -> Result<(), ProtocolError> {
        if self.at != self.b.len() {
            return bad(format!(
                "{} body has {} bytes, expected {}",
                self.what,
                self.b.len(),
                self.at
            ));
        }
        Ok(())
    }
}

/// A whole frame: header and body.
pub fn frame(kind: FrameKind, node: u32, body: &[u8]) -> Vec<u8> {
    frame_with_version(PROTOCOL_VERSION, kind, node, body)
}

/// A frame with another version (tests of the version check).
pub fn frame_with_version(version: u16, kind: FrameKind, node: u32, body: &[u8]) -> Vec<u8> {
    let mut w = W::default();
    w.0.extend_from_slice(&MAGIC);
    w.u16(version);
    w.u16(kind as u16);
    w.u32(node);
    w.u32(body.len() as u32);
    w.0.extend_from_slice(body);
    w.0
}

/// Split a frame into its header and body. The version is not checked here (see
/// [`check_version`]), so that a mismatch can be named.
pub fn parse_frame(bytes: &[u8]) -> Result<(FrameHeader, &[u8]), ProtocolError> {
    if bytes.len() < HEADER_BYTES {
        return bad(format!(
            "frame of {} bytes: shorter than its 16-byte header",
            bytes.len()
        ));
    }
    if bytes[0..4] != MAGIC {
        return bad(format!(
            "frame does not start with the magic \"SHXN\" (got {:02x?})",
            &bytes[0..4]
        ));
    }
    let version = u16::from_le_bytes([bytes[4], bytes[5]]);
    let kind_code = u16::from_le_bytes([bytes[6], bytes[7]]);
    let node = u32::from_le_bytes(bytes[8..12].try_into().unwrap());
    let len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let Some(kind) = FrameKind::from_u16(kind_code) else {
        return bad(format!("unknown frame kind {kind_code} (allowed 1 to 6)"));
    };
    if bytes.len() != HEADER_BYTES + len {
        return bad(format!(
            "frame header says a {len}-byte body, the frame has {}",
            bytes.len() - HEADER_BYTES
        ));
    }
    Ok((
        FrameHeader {
            version,
            kind,
            node,
        },
        &bytes[HEADER_BYTES..],
    ))
}

/// The error of a version mismatch, naming both versions.
pub fn check_version(theirs: u16, who_they_are: &str) -> Result<(), ProtocolError> {
    if theirs != PROTOCOL_VERSION {
        return bad(format!(
            "protocol version mismatch: {who_they_are} speaks version {theirs}, this side speaks version {PROTOCOL_VERSION}"
        ));
    }
    Ok(())
}

pub fn encode_hello(kind: NodeKind) -> Vec<u8> {
    let mut w = W::default();
    w.u32(kind as u32);
    w.u32(0);
    w.0
}

pub fn decode_hello(b: &[u8]) -> Result<NodeKind, ProtocolError> {
    let mut r = R {
        b,
        at: 0,
        what: "hello",
    };
    let k = r.u32()?;
    r.u32()?;
    r.end()?;
    NodeKind::from_u32(k).ok_or_else(|| {
        ProtocolError(format!(
            "hello names node kind {k} (allowed 1 controller, 2 full)"
        ))
    })
}

pub fn encode_welcome(w0: &Welcome) -> Vec<u8> {
    let mut w = W::default();
    w.u32(w0.index);
    w.u32(w0.nodes);
    w.u32(w0.role);
    w.u32(w0.kind as u32);
    w.f64(w0.tick_s);
    w.u64(w0.total_ticks);
    w.u64(w0.seed);
    w.f64(w0.position_m[0]);
    w.f64(w0.position_m[1]);
    w.f64(w0.heading_rad);
    w.f64(w0.speed_mps);
    w.u32(w0.model);
    w.u32(0);
    debug_assert_eq!(w.0.len(), WELCOME_BYTES);
    w.0
}

pub fn decode_welcome(b: &[u8]) -> Result<Welcome, ProtocolError> {
    let mut r = R {
        b,
        at: 0,
        what: "welcome",
    };
    let index = r.u32()?;
    let nodes = r.u32()?;
    let role = r.u32()?;
    let kind = r.u32()?;
    let kind = NodeKind::from_u32(kind)
        .ok_or_else(|| ProtocolError(format!("welcome names node kind {kind}")))?;
    let w = Welcome {
        index,
        nodes,
        role,
        kind,
        tick_s: r.f64()?,
        total_ticks: r.u64()?,
        seed: r.u64()?,
        position_m: [r.f64()?, r.f64()?],
        heading_rad: r.f64()?,
        speed_mps: r.f64()?,
        model: r.u32()?,
    };
    r.u32()?;
    r.end()?;
    Ok(w)
}

pub fn encode_tick(t: &Tick) -> Vec<u8> {
    let mut w = W::default();
    w.u64(t.tick);
    w.f64(t.t_s);
    let m = &t.measurement;
    for x in [
        m.position_m[0],
        m.position_m[1],
        m.water_velocity_mps[0],
        m.water_velocity_mps[1],
        m.heading_rad,
        m.surge_mps,
        m.sway_mps,
        m.yaw_rate_rad_s,
    ] {
        w.f64(x);
    }
    w.u32(t.inbox.len() as u32);
    w.u32(0);
    for i in &t.inbox {
        w.u32(i.src);
        w.u32(i.seq);
        w.f64(i.t_tx);
        w.f64(i.t_rx);
        w.message(&i.message);
    }
    w.0
}

pub fn decode_tick(b: &[u8]) -> Result<Tick, ProtocolError> {
    let mut r = R {
        b,
        at: 0,
        what: "tick",
    };
    let tick = r.u64()?;
    let t_s = r.f64()?;
    let mut v = [0.0; 8];
    for x in &mut v {
        *x = r.f64()?;
    }
    let n = r.count("inbox messages")?;
    let mut inbox = Vec::with_capacity(n as usize);
    for _ in 0..n {
        inbox.push(Inbound {
            src: r.u32()?,
            seq: r.u32()?,
            t_tx: r.f64()?,
            t_rx: r.f64()?,
            message: r.message()?,
        });
    }
    r.end()?;
    Ok(Tick {
        tick,
        t_s,
        measurement: Measurement {
            position_m: [v[0], v[1]],
            water_velocity_mps: [v[2], v[3]],
            heading_rad: v[4],
            surge_mps: v[5],
            sway_mps: v[6],
            yaw_rate_rad_s: v[7],
        },
        inbox,
    })
}

pub fn encode_reply(p: &Reply) -> Vec<u8> {
    let mut w = W::default();
    w.u64(p.tick);
    let (code, a, b, t) = match p.command {
        Command::HeadingSpeed {
            heading_rad,
            speed_mps,
        } => (1, heading_rad, speed_mps, [0.0; 5]),
        Command::SurgeYawRate {
            surge_mps,
            yaw_rate_rad_s,
        } => (2, surge_mps, yaw_rate_rad_s, [0.0; 5]),
        Command::ThrustTorque { surge_n, yaw_nm } => (4, surge_n, yaw_nm, [0.0; 5]),
        Command::Truth {
            position_m,
            velocity_mps,
            heading_rad,
        } => (
            3,
            0.0,
            0.0,
            [
                position_m[0],
                position_m[1],
                velocity_mps[0],
                velocity_mps[1],
                heading_rad,
            ],
        ),
    };
    w.u32(code);
    w.u32(0);
    w.f64(a);
    w.f64(b);
    for x in t {
        w.f64(x);
    }
    let rep = &p.report;
    for x in [
        rep.gamma,
        rep.v_c,
        rep.cross_track_error_m,
        rep.along_track_m,
    ] {
        w.f64(x);
    }
    w.u64(p.quiet_until);
    w.u32(p.min_packet_bytes);
    w.u32(p.quiet_despite_receptions as u32);
    w.u32(p.messages.len() as u32);
    w.u32(0);
    debug_assert_eq!(w.0.len(), REPLY_FIXED_BYTES);
    for m in &p.messages {
        w.message(m);
    }
    w.0
}

pub fn decode_reply(b: &[u8]) -> Result<Reply, ProtocolError> {
    let mut r = R {
        b,
        at: 0,
        what: "reply",
    };
    let tick = r.u64()?;
    let code = r.u32()?;
    r.u32()?;
    let (a, bb) = (r.f64()?, r.f64()?);
    let mut t = [0.0; 5];
    for x in &mut t {
        *x = r.f64()?;
    }
    let command = match code {
        1 => Command::HeadingSpeed {
            heading_rad: a,
            speed_mps: bb,
        },
        2 => Command::SurgeYawRate {
            surge_mps: a,
            yaw_rate_rad_s: bb,
        },
        3 => Command::Truth {
            position_m: [t[0], t[1]],
            velocity_mps: [t[2], t[3]],
            heading_rad: t[4],
        },
        4 => Command::ThrustTorque {
            surge_n: a,
            yaw_nm: bb,
        },
        _ => return bad(format!("reply has command code {code} (allowed 1 to 4)")),
    };
    let (used, what) = match code {
        1 | 2 | 4 => (&[a, bb][..], "command"),
        _ => (&t[..], "truth"),
    };
    if used.iter().any(|x| !x.is_finite()) {
        return bad(format!("reply of tick {tick}: its {what} is not finite"));
    }
    let report = Report {
        gamma: r.f64()?,
        v_c: r.f64()?,
        cross_track_error_m: r.f64()?,
        along_track_m: r.f64()?,
    };
    let quiet_until = r.u64()?;
    let min_packet_bytes = r.u32()?;
    let flags = r.u32()?;
    let n = r.count("messages")?;
    let mut messages = Vec::with_capacity(n as usize);
    for _ in 0..n {
        messages.push(r.message()?);
    }
    r.end()?;
    Ok(Reply {
        tick,
        command,
        report,
        quiet_until,
        min_packet_bytes,
        quiet_despite_receptions: flags & 1 == 1,
        messages,
    })
}

pub use crate::bounds::*;

/// An error frame's text.
pub fn decode_error_text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn absurd_but_finite_replies_are_refused_with_the_field_and_the_bound() {
        let ok = Reply::new(
            7,
            Command::HeadingSpeed {
                heading_rad: 1.0,
                speed_mps: 1.5,
            },
        );
        assert_eq!(check_reply(&ok), Ok(()));
        let e = check_reply(&Reply::new(
            7,
            Command::HeadingSpeed {
                heading_rad: 0.0,
                speed_mps: 1e300,
            },
        ))
        .unwrap_err()
        .0;
        assert_eq!(e, "reply of tick 7: its speed reference = 1e300 m/s is not plausible (allowed [-100, 100] m/s)");
        let truth = |p: [f64; 2], v: [f64; 2]| {
            Reply::new(
                1,
                Command::Truth {
                    position_m: p,
                    velocity_mps: v,
                    heading_rad: 0.0,
                },
            )
        };
        assert!(check_reply(&truth([1e9, 0.0], [0.0; 2]))
            .unwrap_err()
            .0
            .contains("its true position x = 1000000000 m"));
        assert!(check_reply(&truth([0.0; 2], [1e300, 0.0]))
            .unwrap_err()
            .0
            .contains("1e300 m/s"));
        assert_eq!(check_reply(&truth([-1e6, 1e6], [99.0, 0.0])), Ok(()));
        let mut r = ok.clone();
        r.messages.push(Message::Coordination {
            stamp_s: 0.0,
            gamma: 1e300,
            gamma_rate: 0.0,
        });
        assert!(check_reply(&r).unwrap_err().0.contains("gamma = 1e300"));
        let mut r = ok;
        r.report.gamma = -1e12;
        assert!(check_reply(&r)
            .unwrap_err()
            .0
            .contains("its report's gamma = -1000000000000"));
        // A jump: the speed times the tick, plus the margin.
        assert_eq!(
            check_jump(([0.0; 2], [2.0, 0.0]), ([1.2, 0.0], [2.0, 0.0]), 0.1),
            Ok(())
        );
        let e = check_jump(([0.0; 2], [2.0, 0.0]), ([1e9, 0.0], [2.0, 0.0]), 0.1)
            .unwrap_err()
            .0;
        assert!(e.contains("jumps 1000000000 m in one tick"), "{e}");
    }

    #[test]
    fn frames_round_trip_with_their_documented_sizes() {
        let w = Welcome {
            index: 2,
            nodes: 3,
            role: 1,
            kind: NodeKind::Controller,
            tick_s: 0.1,
            total_ticks: 1200,
            seed: 7,
            position_m: [1.0, -2.0],
            heading_rad: 0.5,
            speed_mps: 0.5,
            model: 1,
        };
        let b = encode_welcome(&w);
        assert_eq!(b.len(), WELCOME_BYTES);
        assert_eq!(decode_welcome(&b).unwrap(), w);
        let m = Message::Coordination {
            stamp_s: 1.0,
            gamma: 2.0,
            gamma_rate: 0.5,
        };
        let t = Tick {
            tick: 5,
            t_s: 0.5,
            measurement: Measurement::default(),
            inbox: vec![Inbound {
                src: 1,
                seq: 3,
                t_tx: 0.1,
                t_rx: 0.4,
                message: m,
            }],
        };
        let b = encode_tick(&t);
        assert_eq!(b.len(), TICK_FIXED_BYTES + INBOX_ENTRY_BYTES);
        assert_eq!(decode_tick(&b).unwrap(), t);
        let mut p = Reply::new(
            5,
            Command::HeadingSpeed {
                heading_rad: 0.1,
                speed_mps: 0.5,
            },
        );
        p.messages.push(m);
        let b = encode_reply(&p);
        assert_eq!(b.len(), REPLY_FIXED_BYTES + MESSAGE_BYTES);
        let back = decode_reply(&b).unwrap();
        assert_eq!(back.messages, p.messages);
        assert_eq!(back.command, p.command);
        let f = frame(FrameKind::Reply, 2, &b);
        let (h, body) = parse_frame(&f).unwrap();
        assert_eq!((h.kind, h.node, h.version), (FrameKind::Reply, 2, 1));
        assert_eq!(body, &b[..]);
    }

    /// The bytes of the dump after `<!-- example: NAME -->` in docs/protocol.md.
    fn documented(name: &str) -> Vec<u8> {
        let doc = include_str!("../../docs/protocol.md");
        let at = doc
            .find(&format!("<!-- example: {name} -->"))
            .expect("example in the docs");
        let block = doc[at..].split("```").nth(1).expect("a fenced dump");
        block
            .split_whitespace()
            .map(|h| u8::from_str_radix(h, 16).expect("hex"))
            .collect()
    }

    #[test]
    fn the_documented_frames_are_exactly_these_bytes() {
        let hello = frame(FrameKind::Hello, 2, &encode_hello(NodeKind::Controller));
        assert_eq!(hello, documented("hello"));
        let mut r = Reply::new(
            5,
            Command::HeadingSpeed {
                heading_rad: 0.25,
                speed_mps: 0.5,
            },
        );
        r.report = Report {
            gamma: 2.0,
            v_c: -0.125,
            cross_track_error_m: 0.5,
            along_track_m: 2.0,
        };
        r.messages.push(Message::Coordination {
            stamp_s: 0.5,
            gamma: 2.0,
            gamma_rate: 0.375,
        });
        let bytes = frame(FrameKind::Reply, 2, &encode_reply(&r));
        assert_eq!(bytes, documented("reply"));
        let (h, body) = parse_frame(&bytes).unwrap();
        assert_eq!((h.kind, h.node), (FrameKind::Reply, 2));
        assert_eq!(decode_reply(body).unwrap(), r);
    }

    #[test]
    fn malformed_frames_are_named_errors() {
        assert!(parse_frame(&[1, 2, 3]).unwrap_err().0.contains("shorter"));
        let mut f = frame(FrameKind::Hello, 0, &encode_hello(NodeKind::Full));
        f[0] = b'X';
        assert!(parse_frame(&f).unwrap_err().0.contains("magic"));
        let mut f = frame(FrameKind::Hello, 0, &encode_hello(NodeKind::Full));
        f.push(0);
        assert!(parse_frame(&f).unwrap_err().0.contains("body"));
        let e = check_version(9, "node 2").unwrap_err().0;
        assert!(e.contains("version 9") && e.contains("version 1"), "{e}");
        let mut b = encode_reply(&Reply::new(
            0,
            Command::SurgeYawRate {
                surge_mps: 0.1,
                yaw_rate_rad_s: 0.0,
            },
        ));
        b[8] = 9;
        assert!(decode_reply(&b).unwrap_err().0.contains("command code 9"));
        assert!(decode_reply(&b[..20]).unwrap_err().0.contains("truncated"));
        assert!(Message::from_slots(7, [0.0; 5]).is_err());
        assert!(Message::from_slots(1, [f64::NAN, 0.0, 0.0, 0.0, 0.0]).is_err());
    }
}
