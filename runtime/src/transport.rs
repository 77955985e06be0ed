//! The iceoryx2 plumbing every Shoal process shares: one place for service names and QoS, so
//! that every process opens every service with the same settings.
//!
//! Services of a run with N nodes (all under the run's own prefix and root):
//! * `shoal/node/<i>/tx`  pub/sub `[u8]` + [`FrameHeader`]: node i → emulator (hello, reports);
//! * `shoal/node/<i>/rx`  pub/sub `[u8]` + [`FrameHeader`]: emulator → node i (grants, stop);
//! * `shoal/node/<i>/rx_ev` event: emulator wakes node i;
//! * `shoal/uplink_ev`    event: any node wakes the emulator.

use crate::frames::FrameHeader;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

/// The service type of every service of a run (all but external nodes' own): iceoryx2's
/// `ipc::Service` with a futex wake-up ([`crate::futex_event`]).
pub type ShoalIpc = crate::futex_event::Service;

pub type FramePublisher = Publisher<ShoalIpc, [u8], FrameHeader>;
pub type FrameSubscriber = Subscriber<ShoalIpc, [u8], FrameHeader>;
pub type FrameService = PubSubFactory<ShoalIpc, [u8], FrameHeader>;
pub type WakeService = EventFactory<ShoalIpc>;
pub type WakeListener = Listener<ShoalIpc>;
pub type WakeNotifier = Notifier<ShoalIpc>;

/// Error of the transport layer, with what was being done.
pub type TransportError = String;

fn err<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> TransportError + '_ {
    move |e| format!("{what}: {e:?}")
}

/// Where a run's iceoryx2 files live: a prefix for /dev/shm and a root directory.
#[derive(Debug, Clone)]
pub struct RunIpc {
    pub prefix: String,
    pub root: String,
}

/// Name of the emulator's iceoryx2 node (used to tell whether it is alive).
pub const EMULATOR_NODE_NAME: &str = "shoal-emulator";

/// Name of node i's iceoryx2 node.
pub fn node_name(index: usize) -> String {
    format!("shoal-node-{index}")
}

impl RunIpc {
    /// The iceoryx2 configuration of the run: its own prefix and root path.
    pub fn config(&self) -> Result<Config, TransportError> {
        let mut config = Config::default();
        config.global.prefix =
            FileName::new(self.prefix.as_bytes()).map_err(err("iceoryx2 prefix"))?;
        let root = format!("{}/", self.root.trim_end_matches('/'));
        config
            .global
            .set_root_path(&Path::new(root.as_bytes()).map_err(err("iceoryx2 root path"))?);
        // No scan of every node of the run when a node is created or dropped or a service is
        // opened (iceoryx2's defaults): each lists and opens every node's files, which made
        // start-up and shutdown O(N^2) in files. A run's prefix and root are its own and the
        // launcher removes them; the emulator cleans up after a node it finds dead.
        config.global.node.cleanup_dead_nodes_on_creation = false;
        config.global.node.cleanup_dead_nodes_on_destruction = false;
        config.global.service.cleanup_dead_nodes_on_open = false;
        Ok(config)
    }

    /// A node of the run: `S` is [`ShoalIpc`] for Shoal's own services, `ipc::Service` for an
    /// external node's (which any language's bindings open).
    pub fn create_node<S: iceoryx2::service::Service>(
        &self,
        name: &str,
    ) -> Result<Node<S>, TransportError> {
        let config = self.config()?;
        NodeBuilder::new()
            .name(&NodeName::new(name).map_err(err("node name"))?)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<S>()
            .map_err(err("create iceoryx2 node"))
    }

    /// Names of the live iceoryx2 nodes of this run (dead ones are left out).
    pub fn alive_node_names(&self) -> Vec<String> {
        let mut names = Vec::new();
        if let Ok(config) = self.config() {
            let _ = Node::<ShoalIpc>::list(&config, |state| {
                if let NodeState::Alive(view) = state {
                    if let Some(d) = iceoryx2::node::NodeView::details(&view) {
                        names.push(d.name().to_string());
                    }
                }
                CallbackProgression::Continue
            });
        }
        names
    }
}

/// Make this run's POSIX shared-memory objects in /dev/shm private (mode 0600). Only an external
/// node's services (`ipc::Service`) have any, and iceoryx2 makes one of them, the node counter
/// (`…node.<version>.global_mgmt`), writable by every user: another user could corrupt it and
/// break the run. Called at once after that node is created, before the external process
/// starts. Files are opened without following links, and only the user's own are changed.
pub fn make_shm_private(prefix: &str) -> Result<(), TransportError> {
    use std::os::unix::fs::{MetadataExt, OpenOptionsExt, PermissionsExt};
    let Ok(dir) = std::fs::read_dir("/dev/shm") else {
        return Ok(());
    };
    // SAFETY: geteuid has no preconditions.
    let uid = unsafe { libc::geteuid() };
    for e in dir.flatten() {
        if !e.file_name().to_string_lossy().starts_with(prefix) {
            continue;
        }
        let Ok(f) = std::fs::OpenOptions::new()
            .read(true)
            .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK)
            .open(e.path())
        else {
            continue;
        };
        let Ok(md) = f.metadata() else { continue };
        if md.is_file() && md.uid() == uid && md.mode() & 0o077 != 0 {
            f.set_permissions(std::fs::Permissions::from_mode(0o600))
                .map_err(|err| {
                    format!(
                        "{}: cannot make it private (mode 0600): {err}",
                        e.path().display()
                    )
                })?;
        }
    }
    Ok(())
}

fn service_name(s: &str) -> Result<ServiceName, TransportError> {
    ServiceName::new(s).map_err(err("service name"))
}

/// Subscriber buffer: lockstep keeps at most one frame in flight each way; 4 is headroom.
const FRAME_BUFFER: usize = 4;

/// Open (or create) a frame service with Shoal's one QoS: no safe overflow (a full buffer is
/// never silently overwritten), no history, one publisher and one subscriber.
pub fn frame_service(node: &Node<ShoalIpc>, name: &str) -> Result<FrameService, TransportError> {
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<[u8]>()
        .user_header::<FrameHeader>()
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

pub fn frame_publisher(service: &FrameService) -> Result<FramePublisher, TransportError> {
    service
        .publisher_builder()
        .initial_max_slice_len(4096)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        // A dead peer must never block us: a frame it cannot take is discarded and reported.
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .create()
        .map_err(err("create publisher"))
}

pub fn frame_subscriber(service: &FrameService) -> Result<FrameSubscriber, TransportError> {
    service
        .subscriber_builder()
        .buffer_size(FRAME_BUFFER)
        .create()
        .map_err(err("create subscriber"))
}

/// Open (or create) a wake-up event service for up to `nodes` notifiers. Event ids run from 0
/// to `nodes - 1`: on the shared uplink event node i notifies with id i
/// ([`notify_node_id`]), so that the emulator's wait says who reported and it looks at those
/// nodes only (iceoryx2 0.10's default largest id is 255; the listener's bit set is sized by it,
/// so a one-notifier event keeps a bit set of 2).
pub fn wake_service(
    node: &Node<ShoalIpc>,
    name: &str,
    nodes: usize,
) -> Result<WakeService, TransportError> {
    node.service_builder(&service_name(name)?)
        .event()
        .max_notifiers(nodes + 1)
        .max_listeners(1)
        .max_nodes(nodes + 2)
        .event_id_max_value(nodes.max(1))
        .open_or_create()
        .map_err(err(name))
}

/// Wake the emulator on the shared uplink event, saying that node `index` has a frame for it.
pub fn notify_node_id(n: &WakeNotifier, index: usize) -> Result<(), TransportError> {
    n.notify_with_custom_event_id(EventId::new(index))
        .map(|_| ())
        .map_err(err("notify"))
}

pub fn tx_name(i: usize) -> String {
    format!("shoal/node/{i}/tx")
}
pub fn rx_name(i: usize) -> String {
    format!("shoal/node/{i}/rx")
}
pub fn rx_event_name(i: usize) -> String {
    format!("shoal/node/{i}/rx_ev")
}
pub const UPLINK_EVENT: &str = "shoal/uplink_ev";

/// Send one frame; returns how many subscribers got it. The body is copied once, into the
/// loaned shared-memory sample.
pub fn send_frame(
    p: &FramePublisher,
    header: FrameHeader,
    body: &[u8],
) -> Result<usize, TransportError> {
    let mut sample = p.loan_slice_uninit(body.len()).map_err(err("loan"))?;
    *sample.user_header_mut() = header;
    let sample = sample.write_from_slice(body);
    sample.send().map_err(err("send"))
}

/// Encode `value` with Shoal's codec into `buf` (cleared first; its capacity is kept from
/// window to window, so a steady run allocates nothing here) and send it as one frame.
pub fn send_encoded<T: serde::Serialize>(
    p: &FramePublisher,
    header: FrameHeader,
    value: &T,
    buf: &mut Vec<u8>,
) -> Result<usize, TransportError> {
    buf.clear();
    bincode::serde::encode_into_std_write(value, buf, shoal_base::codec::WIRE_CONFIG)
        .map_err(err("encode"))?;
    send_frame(p, header, buf)
}

/// A received frame, still in shared memory: its header and body are read in place (decode
/// from [`FrameSample::payload`]; nothing is copied out).
pub type FrameSample = iceoryx2::sample::Sample<ShoalIpc, [u8], FrameHeader>;

/// Receive one frame, if any.
pub fn receive_frame(s: &FrameSubscriber) -> Result<Option<FrameSample>, TransportError> {
    s.receive().map_err(err("receive"))
}

/// Why a wait ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// The listener fired: look for frames.
    Ready,
    /// Nothing happened for the whole timeout.
    Timeout,
    /// SIGTERM.
    Terminate,
    /// SIGINT.
    Interrupt,
}

/// Take SIGINT and SIGTERM as [`signalled`] reads them (iceoryx2's handler), and leave job
/// control as the shell expects: iceoryx2 also catches SIGTSTP, SIGTTIN, SIGTTOU and SIGCONT,
/// so that Ctrl-Z stopped the launcher but not the fleet, which ran on unwatched (issue 24),
/// and a SIGCONT could overwrite a SIGTERM not yet read. Call once, first thing, in a child.
pub fn take_signals() {
    let _ = signalled();
    for sig in [libc::SIGTSTP, libc::SIGTTIN, libc::SIGTTOU, libc::SIGCONT] {
        // SAFETY: restoring the default disposition of a job-control signal.
        unsafe { libc::signal(sig, libc::SIG_DFL) };
    }
}

/// Has SIGINT or SIGTERM reached this process? (iceoryx2 installs the handlers.) A plain
/// atomic read: `Node::wait(0)` would cost a nanosleep, up to the 50 µs timer slack.
///
/// Sticky: iceoryx2's `last_signal` takes the signal it returns, so a look that did not act
/// on it (a liveness check) would lose it for the wait that does; once seen, every later call
/// answers it (SIGTERM wins over SIGINT). Once a signal has come, a standard output or error
/// that was a terminal and is gone (hung up: every write fails, and the print macros panic)
/// goes to /dev/null.
pub fn signalled() -> Option<Wake> {
    use iceoryx2_bb_posix::signal::{NonFatalFetchableSignal, SignalHandler};
    use std::sync::atomic::{AtomicU8, Ordering};
    static SEEN: AtomicU8 = AtomicU8::new(0);
    match SignalHandler::last_signal() {
        Some(NonFatalFetchableSignal::Terminate) => {
            SEEN.store(2, Ordering::Relaxed);
        }
        Some(NonFatalFetchableSignal::Interrupt) => {
            let _ = SEEN.compare_exchange(0, 1, Ordering::Relaxed, Ordering::Relaxed);
        }
        _ => {}
    }
    let seen = match SEEN.load(Ordering::Relaxed) {
        2 => Some(Wake::Terminate),
        1 => Some(Wake::Interrupt),
        _ => None,
    };
    if seen.is_some() {
        mute_lost_terminal();
    }
    seen
}

/// Standard output and error, if they are a terminal that has hung up (isatty fails with
/// EIO), go to /dev/null: the process writes its outputs and ends instead of panicking in a
/// print macro.
pub fn mute_lost_terminal() {
    use std::os::fd::AsRawFd;
    for fd in [1, 2] {
        // SAFETY: isatty on our own standard descriptor; errno read right after.
        let hung_up = unsafe { libc::isatty(fd) } == 0
            && std::io::Error::last_os_error().raw_os_error() == Some(libc::EIO);
        if hung_up {
            if let Ok(null) = std::fs::OpenOptions::new().write(true).open("/dev/null") {
                // SAFETY: dup2 onto our own standard descriptor from one we hold.
                unsafe { libc::dup2(null.as_raw_fd(), fd) };
            }
        }
    }
}

/// How a process waits on its listener: it polls for `spin` first, yielding the CPU between
/// polls, then sleeps until a wake-up or `timeout`.
///
/// Why poll: on a virtual machine an idle CPU is slow to wake (its virtual CPU is descheduled
/// by the host), and in lockstep every process goes idle once per window. Polling for a while
/// keeps the CPU awake for the wake-up that usually follows within microseconds, and a
/// notifier then finds no sleeper to wake. Yielding hands the CPU to any other process that
/// can run, so a poll costs only CPU that would be idle. `sim.wait_spin_us` sets `spin`.
#[derive(Debug, Clone, Copy)]
pub struct WaitPolicy {
    pub timeout: std::time::Duration,
    pub spin: std::time::Duration,
}

/// Wait on `listener` as `policy` says and drain it, so that the next wait blocks again. Every
/// event id drained is pushed onto `ids` (on the uplink event: the nodes that notified).
///
/// The listener's own wait, not a WaitSet: the futex trigger ([`crate::futex_event`]) has no
/// file descriptor to multiplex. (The ids themselves are bits set before the wake-up is sent
/// and read after it is taken, so a wait that returns has every id notified before it; callers
/// still rescan on a real timeout.)
pub fn wait_ids(
    listener: &WakeListener,
    policy: WaitPolicy,
    ids: &mut Vec<usize>,
) -> Result<Wake, TransportError> {
    wait_with(listener, policy, |id| ids.push(id))
}

/// [`wait_ids`] for a listener whose ids do not matter.
pub fn wait_on(listener: &WakeListener, policy: WaitPolicy) -> Result<Wake, TransportError> {
    wait_with(listener, policy, |_| {})
}

fn wait_with(
    listener: &WakeListener,
    policy: WaitPolicy,
    mut on_id: impl FnMut(usize),
) -> Result<Wake, TransportError> {
    use iceoryx2::port::listener::ListenerWaitError;
    // A signal interrupts a wait; which one is looked at below.
    let taken = |r: Result<u64, ListenerWaitError>| match r {
        Ok(n) => Ok(n),
        Err(ListenerWaitError::InterruptSignal) => Ok(0),
        Err(e) => Err(format!("wait: {e:?}")),
    };
    if !policy.spin.is_zero() {
        let until = std::time::Instant::now() + policy.spin;
        loop {
            let n = taken(listener.try_wait(|a| on_id(a.id.as_value())))?;
            if let Some(w) = signalled() {
                return Ok(w);
            }
            if n > 0 {
                return Ok(Wake::Ready);
            }
            if std::time::Instant::now() >= until {
                break;
            }
            std::thread::yield_now();
        }
    }
    let n = taken(listener.timed_wait(|a| on_id(a.id.as_value()), policy.timeout))?;
    if let Some(w) = signalled() {
        return Ok(w);
    }
    Ok(if n > 0 { Wake::Ready } else { Wake::Timeout })
}

pub type OdometryPublisher = Publisher<ShoalIpc, crate::frames::Odometry, ()>;
pub type OdometrySubscriber = Subscriber<ShoalIpc, crate::frames::Odometry, ()>;
pub type StatusPublisher = Publisher<ShoalIpc, crate::frames::ViewStatus, ()>;
pub type StatusSubscriber = Subscriber<ShoalIpc, crate::frames::ViewStatus, ()>;
pub type ControlPublisher = Publisher<ShoalIpc, f64, ()>;
pub type ControlSubscriber = Subscriber<ShoalIpc, f64, ()>;

pub fn odometry_name(i: usize) -> String {
    format!("shoal/node/{i}/odom")
}
pub const VIEW_STATUS: &str = "shoal/view/status";
pub const VIEW_CONTROL: &str = "shoal/view/control";

/// A lossy viewing stream: the newest sample wins (safe overflow), no back-pressure.
fn view_service<T: std::fmt::Debug + ZeroCopySend + 'static>(
    node: &Node<ShoalIpc>,
    name: &str,
) -> Result<PubSubFactory<ShoalIpc, T, ()>, TransportError> {
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<T>()
        .enable_safe_overflow(true)
        .history_size(1)
        .subscriber_max_buffer_size(4)
        .max_publishers(1)
        .max_subscribers(2)
        .max_nodes(3)
        .open_or_create()
        .map_err(err(name))
}

pub fn odometry_publisher(
    node: &Node<ShoalIpc>,
    i: usize,
) -> Result<OdometryPublisher, TransportError> {
    view_service::<crate::frames::Odometry>(node, &odometry_name(i))?
        .publisher_builder()
        .create()
        .map_err(err("odometry publisher"))
}
pub fn odometry_subscriber(
    node: &Node<ShoalIpc>,
    i: usize,
) -> Result<OdometrySubscriber, TransportError> {
    view_service::<crate::frames::Odometry>(node, &odometry_name(i))?
        .subscriber_builder()
        .create()
        .map_err(err("odometry subscriber"))
}
pub fn status_publisher(node: &Node<ShoalIpc>) -> Result<StatusPublisher, TransportError> {
    view_service::<crate::frames::ViewStatus>(node, VIEW_STATUS)?
        .publisher_builder()
        .create()
        .map_err(err("status publisher"))
}
pub fn status_subscriber(node: &Node<ShoalIpc>) -> Result<StatusSubscriber, TransportError> {
    view_service::<crate::frames::ViewStatus>(node, VIEW_STATUS)?
        .subscriber_builder()
        .create()
        .map_err(err("status subscriber"))
}
pub fn control_publisher(node: &Node<ShoalIpc>) -> Result<ControlPublisher, TransportError> {
    view_service::<f64>(node, VIEW_CONTROL)?
        .publisher_builder()
        .create()
        .map_err(err("control publisher"))
}
pub fn control_subscriber(node: &Node<ShoalIpc>) -> Result<ControlSubscriber, TransportError> {
    view_service::<f64>(node, VIEW_CONTROL)?
        .subscriber_builder()
        .create()
        .map_err(err("control subscriber"))
}

/// The newest sample on a lossy viewing stream, if any arrived.
pub fn latest<T: std::fmt::Debug + ZeroCopySend + Copy>(
    s: &Subscriber<ShoalIpc, T, ()>,
) -> Option<T> {
    let mut last = None;
    while let Ok(Some(sample)) = s.receive() {
        last = Some(*sample.payload());
    }
    last
}
