//! Shoal's external node protocol and a small library to write an external node in Rust:
//! implement [`ExternalNode`], call [`serve`]. docs/protocol.md is the language-neutral
//! description (a Python module with the same API is python/shoal_node).

pub mod bounds;
pub mod protocol;
pub mod services;

pub use protocol::{
    Command, Inbound, Measurement, Message, NodeKind, Reply, Report, Tick, Welcome,
    PROTOCOL_VERSION,
};

use iceoryx2::prelude::*;
use protocol::FrameKind;
use services::{Ports, Side};
use std::time::{Duration, Instant};

/// An external node: a controller of a body Shoal simulates, or a full node with its own.
pub trait ExternalNode {
    /// Which kind this node is (must match the scenario's `external.kind`).
    fn kind(&self) -> NodeKind;
    /// Called once, before the first tick.
    fn welcome(&mut self, _welcome: &Welcome) {}
    /// One tick: read the measurements and the inbox, answer the command (or the true state
    /// at the end of the tick), the messages to send and the promises.
    fn step(&mut self, tick: &Tick) -> Reply;
}

/// Where the node's link lives: the run's iceoryx2 prefix and root, and the node's index.
#[derive(Debug, Clone)]
pub struct Endpoint {
    pub prefix: String,
    pub root: String,
    pub index: u32,
}

impl Endpoint {
    /// From the environment Shoal gives the command it launches (and prints for `attach`):
    /// `SHOAL_IOX2_PREFIX`, `SHOAL_IOX2_ROOT`, `SHOAL_NODE_INDEX`.
    pub fn from_env() -> Result<Self, String> {
        let var = |k: &str| std::env::var(k).map_err(|_| format!("{k} is not set"));
        let index = var("SHOAL_NODE_INDEX")?;
        Ok(Self {
            prefix: var("SHOAL_IOX2_PREFIX")?,
            root: var("SHOAL_IOX2_ROOT")?,
            index: index
                .parse()
                .map_err(|_| format!("SHOAL_NODE_INDEX={index:?} is not an index"))?,
        })
    }
}

/// The name of the Shoal-side iceoryx2 node of external node i.
pub fn shoal_side_node_name(i: u32) -> String {
    format!("shoal-extlink-{i}")
}

/// How long the node waits between liveness checks of Shoal's side.
const LIVENESS_CHECK: Duration = Duration::from_millis(500);

/// Serve `node` at the endpoint the environment names until Shoal says stop.
pub fn serve<N: ExternalNode>(node: &mut N) -> Result<(), String> {
    serve_at(&Endpoint::from_env()?, node)
}

/// Serve `node` at `ep`: hello, welcome, then one reply per tick until stop. Errors are
/// sentences (a version mismatch names both versions); the node never hangs: it ends when
/// Shoal's side is gone or a signal comes.
pub fn serve_at<N: ExternalNode>(ep: &Endpoint, node: &mut N) -> Result<(), String> {
    serve_with_version(ep, node, PROTOCOL_VERSION)
}

/// As [`serve_at`], but saying another protocol version at hello (to test Shoal's check).
pub fn serve_with_version<N: ExternalNode>(
    ep: &Endpoint,
    node: &mut N,
    version: u16,
) -> Result<(), String> {
    let config = services::config(&ep.prefix, &ep.root)?;
    let i = ep.index;
    let iox = NodeBuilder::new()
        .name(
            &NodeName::new(&services::external_node_name(i))
                .map_err(|e| format!("node name: {e:?}"))?,
        )
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(|e| format!("create iceoryx2 node: {e:?}"))?;
    let ports = Ports::open(&iox, i, Side::External)?;
    let hello = protocol::frame_with_version(
        version,
        FrameKind::Hello,
        i,
        &protocol::encode_hello(node.kind()),
    );
    let deadline = Instant::now() + Duration::from_secs(10);
    while ports.send(&hello)? == 0 {
        if Instant::now() > deadline {
            return Err(format!(
                "no Shoal side listens for external node {i} (prefix {})",
                ep.prefix
            ));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let shoal_side = shoal_side_node_name(i);
    loop {
        while let Some(bytes) = ports.receive()? {
            let (h, body) =
                protocol::parse_frame(&bytes).map_err(|e| format!("from Shoal: {e}"))?;
            if h.kind == FrameKind::Error {
                return Err(format!("Shoal: {}", protocol::decode_error_text(body)));
            }
            protocol::check_version(h.version, "Shoal").map_err(|e| e.0)?;
            match h.kind {
                FrameKind::Welcome => {
                    let w = protocol::decode_welcome(body).map_err(|e| e.0)?;
                    node.welcome(&w);
                }
                FrameKind::Tick => {
                    let t = protocol::decode_tick(body).map_err(|e| e.0)?;
                    let reply = node.step(&t);
                    let f = protocol::frame(FrameKind::Reply, i, &protocol::encode_reply(&reply));
                    ports.send(&f)?;
                }
                FrameKind::Stop => return Ok(()),
                k => return Err(format!("unexpected frame {k:?} from Shoal")),
            }
        }
        if !ports.wait(LIVENESS_CHECK)? {
            if services::signalled() {
                return Err("stopped by a signal".into());
            }
            if ports.subscriber.has_samples().unwrap_or(true) {
                continue;
            }
            if !services::node_alive(&config, &shoal_side) {
                return Err(format!("Shoal's side of external node {i} is gone"));
            }
        } else if services::signalled() {
            return Err("stopped by a signal".into());
        }
    }
}
