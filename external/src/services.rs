//! The iceoryx2 services between Shoal and external node i, with their one QoS (both sides
//! open them through these functions; docs/protocol.md lists the same values for other
//! languages). Payloads are `[u8]` slices ("u8", size 1, alignment 1) with no user header
//! ("()"): the frame header is inside the payload.

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;

pub type FramePublisher = Publisher<ipc::Service, [u8], ()>;
pub type FrameSubscriber = Subscriber<ipc::Service, [u8], ()>;
pub type WakeListener = Listener<ipc::Service>;
pub type WakeNotifier = Notifier<ipc::Service>;

/// Shoal → node frames (welcome, ticks, stop, error).
pub fn down_name(i: u32) -> String {
    format!("shoal/ext/{i}/down")
}
/// node → Shoal frames (hello, replies, error).
pub fn up_name(i: u32) -> String {
    format!("shoal/ext/{i}/up")
}
/// Shoal wakes the node.
pub fn down_event_name(i: u32) -> String {
    format!("shoal/ext/{i}/down_ev")
}
/// The node wakes Shoal.
pub fn up_event_name(i: u32) -> String {
    format!("shoal/ext/{i}/up_ev")
}
/// The external process's iceoryx2 node name (Shoal watches it for liveness).
pub fn external_node_name(i: u32) -> String {
    format!("shoal-ext-{i}")
}

/// Subscriber buffer of a frame service: one frame in flight each way; 4 is headroom.
pub const FRAME_BUFFER: usize = 4;
/// Initial publisher slice length, bytes (grows by powers of two).
pub const INITIAL_SLICE_BYTES: usize = 4096;

fn err<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> String + '_ {
    move |e| format!("{what}: {e:?}")
}

/// The iceoryx2 config of a run: its prefix and root path.
pub fn config(prefix: &str, root: &str) -> Result<Config, String> {
    let mut config = Config::default();
    config.global.prefix = FileName::new(prefix.as_bytes()).map_err(err("iceoryx2 prefix"))?;
    let root = format!("{}/", root.trim_end_matches('/'));
    config
        .global
        .set_root_path(&Path::new(root.as_bytes()).map_err(err("iceoryx2 root path"))?);
    Ok(config)
}

fn frame_service(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, [u8], ()>,
    String,
> {
    node.service_builder(&ServiceName::new(name).map_err(err("service name"))?)
        .publish_subscribe::<[u8]>()
        .enable_safe_overflow(false)
        .history_size(0)
        .subscriber_max_buffer_size(FRAME_BUFFER)
        .subscriber_max_borrowed_samples(2)
        .max_publishers(1)
        .max_subscribers(1)
        .max_nodes(2)
        .open_or_create()
        .map_err(err(name))
}

fn wake_service(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, String> {
    node.service_builder(&ServiceName::new(name).map_err(err("service name"))?)
        .event()
        .max_notifiers(2)
        .max_listeners(2)
        .max_nodes(2)
        .open_or_create()
        .map_err(err(name))
}

/// One side's ports: what it publishes and what it subscribes to, and the wake-ups.
pub struct Ports {
    pub publisher: FramePublisher,
    pub subscriber: FrameSubscriber,
    pub notifier: WakeNotifier,
    pub listener: WakeListener,
}

/// Which side of the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    Shoal,
    External,
}

impl Ports {
    pub fn open(node: &Node<ipc::Service>, i: u32, side: Side) -> Result<Self, String> {
        let (out, inc, out_ev, in_ev) = match side {
            Side::Shoal => (
                down_name(i),
                up_name(i),
                down_event_name(i),
                up_event_name(i),
            ),
            Side::External => (
                up_name(i),
                down_name(i),
                up_event_name(i),
                down_event_name(i),
            ),
        };
        let publisher = frame_service(node, &out)?
            .publisher_builder()
            .initial_max_slice_len(INITIAL_SLICE_BYTES)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .create()
            .map_err(err("create publisher"))?;
        let subscriber = frame_service(node, &inc)?
            .subscriber_builder()
            .buffer_size(FRAME_BUFFER)
            .create()
            .map_err(err("create subscriber"))?;
        let notifier = wake_service(node, &out_ev)?
            .notifier_builder()
            .create()
            .map_err(err("create notifier"))?;
        let listener = wake_service(node, &in_ev)?
            .listener_builder()
            .create()
            .map_err(err("create listener"))?;
        Ok(Self {
            publisher,
            subscriber,
            notifier,
            listener,
        })
    }

    /// Send one frame and wake the peer; returns how many subscribers got it.
    pub fn send(&self, frame: &[u8]) -> Result<usize, String> {
        let sample = self
            .publisher
            .loan_slice_uninit(frame.len())
            .map_err(err("loan"))?;
        let n = sample.write_from_slice(frame).send().map_err(err("send"))?;
        self.notifier.notify().map_err(err("notify"))?;
        Ok(n)
    }

    /// Receive one frame, if any (a copy of its bytes).
    pub fn receive(&self) -> Result<Option<Vec<u8>>, String> {
        match self.subscriber.receive().map_err(err("receive"))? {
            Some(s) => Ok(Some(s.payload().to_vec())),
            None => Ok(None),
        }
    }

    /// Block until the peer notifies or `timeout` passes (the listener drained). Returns
    /// false on a timeout.
    pub fn wait(&self, timeout: std::time::Duration) -> Result<bool, String> {
        let mut fired = false;
        match self.listener.timed_wait(|_| fired = true, timeout) {
            Ok(_) | Err(iceoryx2::port::listener::ListenerWaitError::InterruptSignal) => {}
            Err(e) => return Err(format!("wait: {e:?}")),
        }
        Ok(fired)
    }
}

/// Is a node of this name alive in the run's domain?
pub fn node_alive(config: &Config, name: &str) -> bool {
    let mut alive = false;
    let _ = Node::<ipc::Service>::list(config, |state| {
        if let NodeState::Alive(view) = state {
            if let Some(d) = iceoryx2::node::NodeView::details(&view) {
                if *d.name() == name {
                    alive = true;
                }
            }
        }
        CallbackProgression::Continue
    });
    alive
}

/// SIGINT or SIGTERM reached this process (iceoryx2's handlers note them)?
pub fn signalled() -> bool {
    use iceoryx2_bb_posix::signal::{NonFatalFetchableSignal, SignalHandler};
    matches!(
        SignalHandler::last_signal(),
        Some(NonFatalFetchableSignal::Terminate) | Some(NonFatalFetchableSignal::Interrupt)
    )
}
