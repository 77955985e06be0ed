//! The frames between a node process and the emulator, defined once for both execution modes.
//!
//! One frame per node per synchronisation window, each way: a small `#[repr(C)]`
//! [`FrameHeader`] as iceoryx2 user header (enough to route without decoding), and a body
//! encoded with Shoal's one codec ([`shoal_base::codec`]): [`Uplink`] or [`Downlink`]. The
//! acoustic packets inside are opaque bytes here: the agents own their messages.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};
pub use shoal_agents::OracleState;
pub use shoal_channel::model::{Delivery, TickReport};

/// Which frame an iceoryx2 sample carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
pub enum FrameKind {
    /// emulator → node: deliveries for a window and the grant to run it.
    #[default]
    Grant = 1,
    /// emulator → node: the run is over; finish and exit.
    Stop = 2,
    /// node → emulator: the window's packets and true positions, then the end-of-window marker.
    Report = 3,
    /// node → emulator: the node's ports exist (startup handshake).
    Hello = 4,
}

/// Body of a hello frame: who the node is, so the emulator can watch its process (a pidfd,
/// checked when a wait times out) and kill it if it stalls.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Hello {
    pub pid: u32,
}

/// Routing header of every frame (iceoryx2 user header): enough to route without decoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("shoal::FrameHeader")]
pub struct FrameHeader {
    pub kind: FrameKind,
    /// Index of the node the frame is from or for.
    pub node: u32,
    /// First tick of the window.
    pub window_start: u64,
    /// Number of ticks in the window.
    pub window_len: u32,
}

/// Odometry for viewing and recording, published by every node after each window over its own
/// iceoryx2 service, outside the acoustic channel (never read by controllers).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("shoal::Odometry")]
pub struct Odometry {
    pub t_s: f64,
    pub x_m: f64,
    pub y_m: f64,
    pub heading_rad: f64,
    pub speed_mps: f64,
    pub broadcasts: u64,
    /// How old the newest news from any neighbour is, s (negative: nothing heard yet).
    pub news_age_s: f64,
    /// Per sender node index (the first [`ODOMETRY_LINKS`]): how old the newest news from it
    /// is, s; negative: nothing heard from it yet; NaN for the node itself. The live view's
    /// per-link lights.
    pub link_news_age_s: [f64; ODOMETRY_LINKS],
    /// The node's path parameter gamma (NaN: it does not coordinate), for the live view's
    /// coordination error.
    pub gamma: f64,
}

/// The senders whose news age [`Odometry`] carries (the scenario's most nodes).
pub const ODOMETRY_LINKS: usize = 64;

impl Default for Odometry {
    fn default() -> Self {
        Self {
            t_s: 0.0,
            x_m: 0.0,
            y_m: 0.0,
            heading_rad: 0.0,
            speed_mps: 0.0,
            broadcasts: 0,
            news_age_s: -1.0,
            link_news_age_s: [-1.0; ODOMETRY_LINKS],
            gamma: f64::NAN,
        }
    }
}

/// Fleet-wide counters the emulator publishes for the viewer after each window.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("shoal::ViewStatus")]
pub struct ViewStatus {
    pub t_s: f64,
    pub delivered: u64,
    /// Reception and sender drops, in the order of `DropReason::ALL`.
    pub drops: [u64; shoal_channel::DropReason::COUNT],
    pub realtime_factor: f64,
}

/// emulator → node, once per window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Downlink {
    pub window_start: u64,
    pub window_len: u32,
    /// Sorted by tick, then arrival time, then sender.
    pub deliveries: Vec<Delivery>,
    /// The `ideal` option only (thesis reproduction): the true state of the nodes the
    /// scenario names at the start of every tick of the window, tick-major (`window_len`
    /// groups of one state per source). Outside the acoustic channel, and explicit.
    pub oracle: Vec<OracleState>,
}

/// node → emulator, once per window: the end-of-window marker with its contents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Uplink {
    pub window_start: u64,
    pub ticks: Vec<TickReport>,
    /// The node's promise: it will hand no packet to its modem before this tick unless it
    /// receives one first (`u64::MAX`: never). Lets the emulator grant longer windows.
    pub quiet_until: u64,
    /// `quiet_until` holds even if the node receives packets before then.
    pub quiet_despite_receptions: bool,
    /// The node's promise: no packet it hands its modem is shorter than this, bytes. A longer
    /// packet takes longer on the air, so it is due later: longer windows again.
    pub min_packet_bytes: u32,
}
