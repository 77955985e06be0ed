//! The emulator process: the iceoryx2 shell of [`EmulatorCore`]. It creates every service,
//! prints `READY`, waits for every node's hello, then runs the lockstep clock to the end:
//! grant a window, wait for every live node's report (noticing the dead), complete it. Writes
//! `packets.csv` and `parts/channel.json`.

use crate::emulator::{EmulatorCore, Grant};
use crate::exit;
use crate::frames::{FrameHeader, FrameKind, Hello, Uplink};
use crate::liveness::{self, Progress, StallClock, Watched};
use crate::pacing::Pacer;
use crate::transport::{self, RunIpc, ShoalIpc, Wake};
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use serde_json::Value;
use shoal_base::codec;
use std::io::Write;
use std::time::{Duration, Instant};

/// What the emulator process needs besides the core.
pub struct EmulatorShell {
    pub ipc: RunIpc,
    pub out_dir: std::path::PathBuf,
    /// Pace windows to the wall clock at this many times real time.
    pub realtime: Option<f64>,
    pub startup_timeout: Duration,
    /// How long a wait polls before it sleeps (`sim.wait_spin_us`).
    pub wait_spin: Duration,
    /// Publish fleet counters for the live view and take pacing changes from it.
    pub view: bool,
    /// A node that has not reported a granted window this long after its grant (wall time) is
    /// killed as stalled and the others go on (None: wait forever).
    pub stall_timeout: Option<Duration>,
}

/// How long a wait blocks before the emulator checks that the nodes it waits for are alive.
/// The check runs only once this much wall time has really passed since the last one (a wait
/// can return early with no event).
const LIVENESS_CHECK: Duration = Duration::from_millis(100);

/// How long start-up may take: the emulator's services (the launcher waits this long for
/// READY), and then every node's hello (the emulator waits this long for them).
pub const STARTUP_TIMEOUT: Duration = Duration::from_secs(30);

/// The emulator's watch over the nodes' processes, and its own sign of life to the launcher.
struct Watch {
    /// Node i's process, from its hello (None: its hello carried no pid).
    peers: Vec<Option<Watched>>,
    /// The last liveness check.
    last_check: Instant,
    /// The last `alive` line written for the launcher.
    last_beat: Instant,
    /// How often to tell the launcher we are alive (None: no watchdog, say nothing).
    beat_every: Option<Duration>,
}

impl Watch {
    fn new(n: usize, stall_timeout: Option<Duration>) -> Self {
        Self {
            peers: (0..n).map(|_| None).collect(),
            last_check: Instant::now(),
            last_beat: Instant::now(),
            beat_every: stall_timeout
                .map(|t| (t / 4).clamp(Duration::from_millis(20), LIVENESS_CHECK * 5)),
        }
    }

    /// Has a liveness check's interval passed since the last one? (Then it is due, now.)
    fn check_due(&mut self) -> bool {
        let due = self.last_check.elapsed() >= LIVENESS_CHECK;
        if due {
            self.last_check = Instant::now();
        }
        due
    }

    /// Tell the launcher we are alive at `tick` (at most every `beat_every`, and whenever we
    /// are about to pace for `pacing`, which the launcher does not count as a stall).
    fn beat(&mut self, tick: u64, pacing: Duration) {
        let Some(every) = self.beat_every else {
            return;
        };
        if pacing.is_zero() && self.last_beat.elapsed() < every {
            return;
        }
        self.last_beat = Instant::now();
        tell_launcher(Progress::Alive {
            tick,
            pacing_s: pacing.as_secs_f64(),
        });
    }
}

/// One progress line on stdout, for the launcher (which reads it after `READY`).
fn tell_launcher(p: Progress) {
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(p.line().as_bytes());
    let _ = out.flush();
}

/// Node's report for the window starting at `window_start`, if it has arrived (decoded in
/// place from shared memory, or the decoding error of a broken one).
fn take_report(
    sub: &transport::FrameSubscriber,
    window_start: u64,
) -> Result<Option<Result<Uplink, codec::DecodeError>>, String> {
    while let Some(sample) = transport::receive_frame(sub)? {
        let h = sample.user_header();
        if h.kind == FrameKind::Report && h.window_start == window_start {
            return Ok(Some(codec::decode::<Uplink>(sample.payload())));
        }
    }
    Ok(None)
}

/// What the lockstep loop reuses from window to window, so that a steady run allocates none of
/// it: whom the emulator waits for, the event ids a wait drained, the encoding buffer.
struct Scratch {
    /// Node i's report for the granted window is still awaited.
    waiting: Vec<bool>,
    /// How many `waiting` are true.
    remaining: usize,
    /// The ids (node indices) the last wait drained from the uplink event.
    ids: Vec<usize>,
    /// A grant, encoded.
    buf: Vec<u8>,
}

impl Scratch {
    fn new(n: usize) -> Self {
        Self {
            waiting: vec![false; n],
            remaining: 0,
            ids: Vec::with_capacity(n),
            buf: Vec::with_capacity(4096),
        }
    }
    /// Node i is no longer waited for.
    fn done(&mut self, i: usize) {
        if self.waiting[i] {
            self.waiting[i] = false;
            self.remaining -= 1;
        }
    }
    fn recount(&mut self) {
        self.remaining = self.waiting.iter().filter(|w| **w).count();
    }
}

/// Run the emulator process: create every service, print `READY`, wait for every node's hello,
/// then run the lockstep clock to the end. Writes `packets.csv` and `parts/channel.json`.
pub fn run_emulator_process(mut core: EmulatorCore, shell: EmulatorShell) -> i32 {
    transport::take_signals();
    match emulate(&mut core, &shell) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("shoal emulator: {e}");
            exit::FAILURE
        }
    }
}

/// The emulator's iceoryx2 ports: per node a frame subscriber (its reports), a frame
/// publisher (its grants) and a notifier (its wake-up); one listener for every node's reports;
/// the live view's status and control.
struct Ports {
    node: Node<ShoalIpc>,
    subs: Vec<transport::FrameSubscriber>,
    pubs: Vec<transport::FramePublisher>,
    wakers: Vec<transport::WakeNotifier>,
    listener: transport::WakeListener,
    /// How the emulator waits on `listener`: the liveness interval, after polling a while.
    wait: transport::WaitPolicy,
    rx_services: Vec<transport::FrameService>,
    // Kept open for the run: the nodes' report services.
    _tx_services: Vec<transport::FrameService>,
}

impl Ports {
    fn open(shell: &EmulatorShell, n: usize) -> Result<Self, String> {
        let node = shell.ipc.create_node(transport::EMULATOR_NODE_NAME)?;
        let mut tx_services = Vec::new();
        let mut rx_services = Vec::new();
        let mut subs = Vec::new();
        let mut pubs = Vec::new();
        let mut wakers = Vec::new();
        for i in 0..n {
            let tx = transport::frame_service(&node, &transport::tx_name(i))?;
            subs.push(transport::frame_subscriber(&tx)?);
            tx_services.push(tx);
            let rx = transport::frame_service(&node, &transport::rx_name(i))?;
            pubs.push(transport::frame_publisher(&rx)?);
            rx_services.push(rx);
            let ev = transport::wake_service(&node, &transport::rx_event_name(i), 1)?;
            wakers.push(
                ev.notifier_builder()
                    .create()
                    .map_err(|e| format!("notifier: {e:?}"))?,
            );
        }
        let up = transport::wake_service(&node, transport::UPLINK_EVENT, n)?;
        let listener = up
            .listener_builder()
            .create()
            .map_err(|e| format!("listener: {e:?}"))?;
        Ok(Self {
            node,
            subs,
            pubs,
            wakers,
            listener,
            wait: transport::WaitPolicy {
                timeout: LIVENESS_CHECK,
                spin: shell.wait_spin,
            },
            rx_services,
            _tx_services: tx_services,
        })
    }

    /// Send node `i` a frame (`value` encoded into `buf`) and wake it; false if its
    /// subscriber is gone.
    fn send<T: serde::Serialize>(
        &self,
        i: usize,
        header: FrameHeader,
        value: &T,
        buf: &mut Vec<u8>,
    ) -> Result<bool, String> {
        if transport::send_encoded(&self.pubs[i], header, value, buf)? == 0 {
            return Ok(false);
        }
        self.wakers[i]
            .notify()
            .map_err(|e| format!("notify: {e:?}"))?;
        Ok(true)
    }

    /// Wait for the uplink event; the nodes that notified are pushed onto `ids`.
    fn wait(&self, ids: &mut Vec<usize>) -> Result<Wake, String> {
        transport::wait_ids(&self.listener, self.wait, ids)
    }

    /// The same without polling: for the hellos, while the fleet is starting (a polling
    /// emulator would take CPU from the node processes that are).
    fn wait_sleeping(&self, ids: &mut Vec<usize>) -> Result<Wake, String> {
        let sleep = transport::WaitPolicy {
            spin: Duration::ZERO,
            ..self.wait
        };
        transport::wait_ids(&self.listener, sleep, ids)
    }
}

/// `packets.csv` as the run goes, and the channel's summary part at the end.
struct Outputs {
    csv: std::io::BufWriter<std::fs::File>,
    /// The same rows in binary form, for the launcher (`parts/packets.bin`).
    binary: crate::records::BinaryPacketWriter<std::io::BufWriter<std::fs::File>>,
    part_path: std::path::PathBuf,
    /// When the buffered rows were last pushed to the files ([`crate::parts::FLUSH_EVERY`]):
    /// an emulator killed as stalled keeps all but the last second's rows.
    flushed: Instant,
}

impl Outputs {
    fn create(out_dir: &std::path::Path) -> Result<Self, String> {
        let csv = crate::parts::create(&out_dir.join("packets.csv"))?;
        let parts = out_dir.join("parts");
        std::fs::create_dir_all(&parts).map_err(|e| format!("{}: {e}", parts.display()))?;
        let binary_path = parts.join(crate::records::PACKETS_PART_FILE);
        let binary = crate::records::BinaryPacketWriter::new(crate::parts::create(&binary_path)?)
            .map_err(|e| format!("{}: {e}", binary_path.display()))?;
        Ok(Self {
            csv,
            binary,
            part_path: parts.join("channel.json"),
            flushed: Instant::now(),
        })
    }
    fn write_rows(&mut self, core: &mut EmulatorCore) -> Result<(), String> {
        core.write_rows(&mut self.csv, &mut self.binary)
            .map_err(|e| format!("packets.csv or parts/packets.bin: {e}"))?;
        if self.flushed.elapsed() >= crate::parts::FLUSH_EVERY {
            self.flushed = Instant::now();
            self.csv.flush().map_err(|e| format!("packets.csv: {e}"))?;
            self.binary
                .flush()
                .map_err(|e| format!("parts/packets.bin: {e}"))?;
        }
        Ok(())
    }
    fn finish(&mut self, core: &mut EmulatorCore, part: &Value) -> Result<(), String> {
        self.write_rows(core)?;
        self.csv.flush().map_err(|e| format!("packets.csv: {e}"))?;
        // Complete only once the CSV is: the launcher then reads it instead.
        self.binary
            .finish()
            .map_err(|e| format!("parts/packets.bin: {e}"))?;
        let links = self
            .part_path
            .with_file_name(crate::records::LINKS_PART_FILE);
        let mut file = crate::parts::create(&links)?;
        core.write_link_rows(&mut file)
            .and_then(|()| file.flush())
            .map_err(|e| format!("parts/links.csv: {e}"))?;
        crate::parts::write_part(
            &self.part_path,
            serde_json::to_string_pretty(part).unwrap().as_bytes(),
        )
    }
}

fn emulate(core: &mut EmulatorCore, shell: &EmulatorShell) -> Result<i32, String> {
    let n = core.names().len();
    let ports = Ports::open(shell, n)?;
    let mut outputs = Outputs::create(&shell.out_dir)?;
    println!("READY");
    let _ = std::io::stdout().flush();
    let mut watch = Watch::new(n, shell.stall_timeout);
    let mut scratch = Scratch::new(n);
    if let Some(code) = await_hellos(core, shell, &ports, &mut watch, &mut scratch.ids)? {
        return Ok(code);
    }
    tell_launcher(Progress::Started);
    let view_ports = if shell.view {
        Some((
            transport::status_publisher(&ports.node)?,
            transport::control_subscriber(&ports.node)?,
        ))
    } else {
        None
    };
    let mut pacer = Pacer::new(shell.realtime);
    let mut uplinks: Vec<Option<Uplink>> = vec![None; n];
    let mut exit = exit::OK;
    loop {
        // Signals are also seen in every wait; check here too, for windows without one.
        if let Some(w) = transport::signalled() {
            exit = exit_code(w);
            break;
        }
        if (0..n).all(|i| !core.is_alive(i)) {
            eprintln!("shoal emulator: every node has died; ending the run");
            break;
        }
        let Some(grant) = core.next_grant() else {
            break;
        };
        if let Some(w) = pace(
            core,
            &view_ports,
            &mut pacer,
            &mut watch,
            grant.window_start,
        ) {
            exit = exit_code(w);
            break;
        }
        let sent = send_grants(core, &ports, &grant, &mut uplinks, &mut scratch);
        // The previous window's packet rows, formatted and written while the nodes step (and
        // before an error in sending ends the run, so that none is lost).
        outputs.write_rows(core)?;
        if let Err(w) = sent? {
            exit = exit_code(w);
            break;
        }
        let reports = collect_reports(
            core,
            shell,
            &ports,
            &mut watch,
            &grant,
            &mut uplinks,
            &mut scratch,
        )?;
        if let Some(w) = reports {
            exit = exit_code(w);
            break;
        }
        core.complete(&uplinks);
    }
    let completed = exit == exit::OK && core.next_tick() == core.total_ticks();
    let part = core.finish(completed);
    outputs.finish(core, &part)?;
    stop_nodes(core, &ports);
    Ok(exit)
}

fn exit_code(w: Wake) -> i32 {
    if w == Wake::Terminate {
        exit::SIGTERM
    } else {
        exit::SIGINT
    }
}

/// Startup: wait (event-driven) for every node's hello; then every port has its peer.
/// Returns an exit code if a signal ended the wait.
///
/// Each wake looks only at the nodes whose ids the uplink event carried (O(N) in all, not a
/// scan of the fleet per hello); a wait that really timed out looks at every node not heard yet.
fn await_hellos(
    core: &mut EmulatorCore,
    shell: &EmulatorShell,
    ports: &Ports,
    watch: &mut Watch,
    ids: &mut Vec<usize>,
) -> Result<Option<i32>, String> {
    let n = core.names().len();
    let mut hello = vec![false; n];
    let mut heard = 0;
    let started = Instant::now();
    while heard < n {
        ids.clear();
        let wake = ports.wait_sleeping(ids)?;
        match wake {
            w @ (Wake::Terminate | Wake::Interrupt) => return Ok(Some(exit_code(w))),
            Wake::Ready => {
                for &i in ids.iter().filter(|&&i| i < n) {
                    heard += take_hello(core, ports, i, &mut hello, watch)?;
                }
            }
            Wake::Timeout => {
                for i in 0..n {
                    heard += take_hello(core, ports, i, &mut hello, watch)?;
                }
            }
        }
        watch.beat(0, Duration::ZERO);
        if heard < n && started.elapsed() > shell.startup_timeout {
            let missing: Vec<&str> = (0..n)
                .filter(|&i| !hello[i])
                .map(|i| core.names()[i].as_str())
                .collect();
            return Err(format!("nodes never came up: {missing:?}"));
        }
    }
    for p in &ports.pubs {
        p.update_connections()
            .map_err(|e| format!("update_connections: {e:?}"))?;
    }
    for (i, s) in ports.rx_services.iter().enumerate() {
        if core.is_alive(i) && s.dynamic_config().number_of_subscribers() < 1 {
            return Err(format!(
                "node {} has no rx subscriber after its hello",
                core.names()[i]
            ));
        }
    }
    Ok(None)
}

/// Node i's hello, if it has come and was not heard before (1: heard now); its pid is watched.
/// A hello that names another node, or a pid that is not a live process of this run (0, a
/// negative one, another user's or another run's: signalling it could kill a whole process
/// group, or every process of the user), is refused: the node is ended and the others go on.
fn take_hello(
    core: &mut EmulatorCore,
    ports: &Ports,
    i: usize,
    hello: &mut [bool],
    watch: &mut Watch,
) -> Result<usize, String> {
    let mut new = 0;
    while let Some(sample) = transport::receive_frame(&ports.subs[i])? {
        if sample.user_header().kind == FrameKind::Hello && !hello[i] {
            hello[i] = true;
            new = 1;
            let name = &core.names()[i];
            let what = format!("node {name}'s hello");
            let header_node = sample.user_header().node;
            let checked = if header_node as usize != i {
                let other = core.names().get(header_node as usize);
                Err(format!(
                    "{what} names node index {header_node} ({}), not its own {i}",
                    other.map_or("no such node", |s| s.as_str())
                ))
            } else {
                match codec::decode::<Hello>(sample.payload()) {
                    Ok(Hello { pid }) => liveness::sibling(pid as i64, &what),
                    Err(e) => Err(format!("{what} is malformed: {e}")),
                }
            };
            match checked {
                Ok(w) => watch.peers[i] = Some(w),
                Err(e) => {
                    eprintln!("shoal emulator: {e}: refused, the node is ended; the others go on");
                    core.node_refused(i);
                }
            }
        }
    }
    Ok(new)
}

/// The live view's ports in the emulator: its status publisher and its pace control.
type ViewPorts = Option<(transport::StatusPublisher, transport::ControlSubscriber)>;

/// Wait for the window at `window_start` to be due at the run's pace, in slices (issue 24):
/// before each, the live view's counters are published and a new pace from the page is taken
/// (so that a slow pace can be undone at once), and the launcher is told that the emulator
/// is alive and for how long it now sleeps, which is not a stall; after each, a signal ends
/// the wait. However slow the pace, the launcher hears from the emulator every slice, so a
/// frozen emulator is still found within the stall timeout. Returns the signal, if one came.
fn pace(
    core: &EmulatorCore,
    view_ports: &ViewPorts,
    pacer: &mut Pacer,
    watch: &mut Watch,
    window_start: u64,
) -> Option<Wake> {
    let t_now = shoal_base::tick_time_s(window_start, core.tick_s());
    loop {
        if let Some((status, control)) = view_ports {
            publish_status(core, status, control, pacer, t_now);
        }
        let slice = pacer.due_in(t_now).min(crate::pacing::PACING_SLICE);
        watch.beat(window_start, slice);
        if slice.is_zero() {
            return None;
        }
        pacer.sleep(slice);
        if let Some(w) = transport::signalled() {
            return Some(w);
        }
    }
}

/// The live view: take a pace change from the page, publish the fleet's counters.
fn publish_status(
    core: &EmulatorCore,
    status: &transport::StatusPublisher,
    control: &transport::ControlSubscriber,
    pacer: &mut Pacer,
    t_now: f64,
) {
    // The launcher takes only factors in range from the page; anything else is ignored here.
    if let Some(f) = transport::latest(control).filter(|f| crate::pacing::factor_in_range(*f)) {
        pacer.retime(t_now, f);
    }
    let (delivered, drops) = core.counters();
    if let Ok(sample) = status.loan_uninit() {
        let _ = sample
            .write_payload(crate::frames::ViewStatus {
                t_s: t_now,
                delivered,
                drops,
                realtime_factor: pacer.factor().unwrap_or(0.0),
            })
            .send();
    }
}

/// Send every live node its grant; afterwards `scratch.waiting` says whom to wait for. Returns
/// the signal that ended the run, if one did (a node that is gone because the run's signal
/// stopped it is not dead).
fn send_grants(
    core: &mut EmulatorCore,
    ports: &Ports,
    grant: &Grant,
    uplinks: &mut [Option<Uplink>],
    scratch: &mut Scratch,
) -> Result<Result<(), Wake>, String> {
    scratch.waiting.fill(false);
    for (i, up) in uplinks.iter_mut().enumerate() {
        *up = None;
        if !core.is_alive(i) {
            continue;
        }
        let header = FrameHeader {
            kind: FrameKind::Grant,
            node: i as u32,
            window_start: grant.window_start,
            window_len: grant.window_len,
        };
        if !ports.send(i, header, &grant.downlinks[i], &mut scratch.buf)? {
            if let Some(w) = transport::signalled() {
                return Ok(Err(w));
            }
            core.node_died(i);
            continue;
        }
        scratch.waiting[i] = true;
    }
    scratch.recount();
    Ok(Ok(()))
}

/// Take node i's report if it has come: stored in `uplinks`, or, if it does not decode, the
/// node is dropped as broken. Either way it is no longer waited for.
fn take_from(
    core: &mut EmulatorCore,
    ports: &Ports,
    grant: &Grant,
    uplinks: &mut [Option<Uplink>],
    scratch: &mut Scratch,
    i: usize,
) -> Result<(), String> {
    match take_report(&ports.subs[i], grant.window_start)? {
        Some(Ok(u)) => uplinks[i] = Some(u),
        // A report that does not decode is a broken node: treat it as dead.
        Some(Err(e)) => {
            eprintln!("shoal emulator: bad report from {}: {e}", core.names()[i]);
            core.node_died(i);
        }
        None => return Ok(()),
    }
    scratch.done(i);
    Ok(())
}

/// Wait for every node in `scratch.waiting` to report the granted window, noticing the ones
/// that died. Returns the signal that ended the wait, if one did.
///
/// The wait is event-driven, and each wake looks only at the nodes whose ids the uplink event
/// carried (node i notifies with id i): O(N) per window, where looking at every node still
/// waited for on every wake was O(N^2). Once a liveness interval has really passed, the
/// emulator looks at every node still waited for (the safety net, should a wake-up ever be
/// missed), tells the launcher it is alive, checks the processes it waits for (pidfds), and
/// kills as stalled those that have not reported within the stall timeout of their grant.
fn collect_reports(
    core: &mut EmulatorCore,
    shell: &EmulatorShell,
    ports: &Ports,
    watch: &mut Watch,
    grant: &Grant,
    uplinks: &mut [Option<Uplink>],
    scratch: &mut Scratch,
) -> Result<Option<Wake>, String> {
    // Counts only time in which this loop ran: a suspended emulator does not, on resume, kill
    // nodes that were stopped with it (or that reported meanwhile) as stalled.
    let mut stall = StallClock::new(shell.stall_timeout);
    let n = uplinks.len();
    while scratch.remaining > 0 {
        let mut ids = std::mem::take(&mut scratch.ids);
        ids.clear();
        let wake = ports.wait(&mut ids);
        for &i in &ids {
            if i < n && scratch.waiting[i] {
                take_from(core, ports, grant, uplinks, scratch, i)?;
            }
        }
        scratch.ids = ids;
        match wake? {
            w @ (Wake::Terminate | Wake::Interrupt) => return Ok(Some(w)),
            Wake::Ready | Wake::Timeout => {}
        }
        if scratch.remaining > 0 && watch.check_due() {
            for i in 0..n {
                if scratch.waiting[i] {
                    take_from(core, ports, grant, uplinks, scratch, i)?;
                }
            }
            watch.beat(grant.window_start, Duration::ZERO);
            notice_dead(
                core,
                shell,
                ports,
                watch,
                grant,
                uplinks,
                &mut scratch.waiting,
            )?;
            if stall.expired() {
                kill_stalled(core, shell, watch, &mut scratch.waiting);
            }
            scratch.recount();
        }
    }
    Ok(None)
}

/// Every node still waited for has made no progress for the stall timeout: report it, kill
/// it, and go on without it.
fn kill_stalled(
    core: &mut EmulatorCore,
    shell: &EmulatorShell,
    watch: &Watch,
    waiting: &mut [bool],
) {
    let timeout = shell.stall_timeout.unwrap_or_default().as_secs_f64();
    for (i, still_waiting) in waiting.iter_mut().enumerate() {
        if !*still_waiting {
            continue;
        }
        let t_s = core.current_time_s();
        eprintln!(
            "shoal emulator: node {} made no progress for {timeout} s of wall time (window at t = {t_s} s): stalled, killed; the others go on",
            core.names()[i],
        );
        tell_launcher(Progress::Stalled { node: i, t_s });
        if let Some(p) = &watch.peers[i] {
            p.kill();
        }
        core.node_stalled(i);
        *still_waiting = false;
    }
}

/// Nothing new for a while: is everyone we wait for still alive? A process known by its pid is
/// asked through its pidfd (one poll, no file opened); only nodes whose hello carried no pid
/// are looked up in iceoryx2's node list.
fn notice_dead(
    core: &mut EmulatorCore,
    shell: &EmulatorShell,
    ports: &Ports,
    watch: &Watch,
    grant: &Grant,
    uplinks: &mut [Option<Uplink>],
    waiting: &mut [bool],
) -> Result<(), String> {
    let unknown_pid = (0..waiting.len()).any(|i| waiting[i] && watch.peers[i].is_none());
    let listed = if unknown_pid {
        shell.ipc.alive_node_names()
    } else {
        Vec::new()
    };
    let mut found_dead = false;
    for i in 0..waiting.len() {
        let gone = waiting[i]
            && match &watch.peers[i] {
                Some(p) => p.has_ended(),
                None => !listed.contains(&transport::node_name(i)),
            };
        if gone {
            // A node the run's signal stopped is not dead: the wait sees the signal next.
            if transport::signalled().is_some() {
                return Ok(());
            }
            // Last look: it may have reported just before it died.
            if let Some(Ok(u)) = take_report(&ports.subs[i], grant.window_start)? {
                uplinks[i] = Some(u);
                waiting[i] = false;
                continue;
            }
            eprintln!(
                "shoal emulator: node {} died (window at t = {} s); the others go on",
                core.names()[i],
                shoal_base::tick_time_s(grant.window_start, core.tick_s())
            );
            core.node_died(i);
            waiting[i] = false;
            found_dead = true;
        }
    }
    if found_dead {
        ports.node.try_cleanup_dead_nodes();
    }
    Ok(())
}

/// Tell every live node the run is over.
fn stop_nodes(core: &EmulatorCore, ports: &Ports) {
    for i in 0..core.names().len() {
        if core.is_alive(i) {
            let header = FrameHeader {
                kind: FrameKind::Stop,
                node: i as u32,
                window_start: core.next_tick(),
                window_len: 0,
            };
            let _ = transport::send_frame(&ports.pubs[i], header, &[]);
            let _ = ports.wakers[i].notify();
        }
    }
}
