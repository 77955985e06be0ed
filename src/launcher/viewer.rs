//! The live view of a multi-process run: the launcher subscribes to the fleet's odometry and
//! the emulator's counters over iceoryx2 and serves them with [`crate::view`].

use super::children::Children;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// The live view: odometry and counters from iceoryx2, served over HTTP by its own thread.
pub(super) struct Viewer {
    node: iceoryx2::prelude::Node<shoal_runtime::transport::ShoalIpc>,
    odometry: Vec<shoal_runtime::transport::OdometrySubscriber>,
    status: shoal_runtime::transport::StatusSubscriber,
    control: shoal_runtime::transport::ControlPublisher,
    state: Arc<Mutex<crate::view::ViewState>>,
    server: std::thread::JoinHandle<()>,
    stop: Arc<AtomicBool>,
}

impl Viewer {
    /// Subscribe to the fleet's view services and serve the page from `bound` (the port the
    /// run bound before it started anything).
    pub(super) fn start(
        bound: &crate::view::Bound,
        ipc: &shoal_runtime::transport::RunIpc,
        s: &crate::scenario::Scenario,
    ) -> Result<Viewer, String> {
        let stop = Arc::new(AtomicBool::new(false));
        let node = ipc.create_node("shoal-viewer")?;
        let odometry = (0..s.node_count())
            .map(|i| shoal_runtime::transport::odometry_subscriber(&node, i))
            .collect::<Result<Vec<_>, _>>()?;
        let status = shoal_runtime::transport::status_subscriber(&node)?;
        let control = shoal_runtime::transport::control_publisher(&node)?;
        let state = Arc::new(Mutex::new(crate::view::ViewState::for_scenario(s)));
        let server = crate::view::serve(bound, state.clone(), stop.clone())
            .map_err(|e| format!("live view: {e}"))?;
        // The token is in the address: only whoever sees this line can open the page.
        let mut out = std::io::stdout().lock();
        let _ =
            std::io::Write::write_all(&mut out, format!("live view: {}\n", bound.url()).as_bytes());
        let _ = std::io::Write::flush(&mut out);
        Ok(Viewer {
            node,
            odometry,
            status,
            control,
            state,
            server,
            stop,
        })
    }

    /// Take the latest samples into the page's state and pass a pacing factor asked for from
    /// the page on to the emulator.
    pub(super) fn update(&self, children: &Children) {
        let mut st = self.state.lock().unwrap();
        for (i, sub) in self.odometry.iter().enumerate() {
            if let Some(o) = shoal_runtime::transport::latest(sub) {
                st.record(i, o);
            }
            let p = &children.nodes()[i];
            st.dead[i] = !p.running() && p.exit_code() != Some(0);
        }
        if let Some(x) = shoal_runtime::transport::latest(&self.status) {
            st.status = Some(x);
        }
        if let Some(f) = st.pending_factor.take() {
            if let Ok(sample) = self.control.loan_uninit() {
                let _ = sample.write_payload(f).send();
            }
        }
    }

    /// Tell the page the run is over, stop the server, then close the iceoryx2 ports and node.
    pub(super) fn finish(self) {
        let Viewer {
            node,
            odometry,
            status,
            control,
            state,
            server,
            stop,
        } = self;
        state.lock().unwrap().finished = true;
        stop.store(true, Ordering::Relaxed);
        // The server ends within one request's deadline of `stop`; never wait longer than
        // that (the run's outputs are written after this).
        let until = std::time::Instant::now() + crate::view::REQUEST_DEADLINE * 2;
        while !server.is_finished() && std::time::Instant::now() < until {
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        if server.is_finished() {
            let _ = server.join();
        }
        drop((odometry, status, control));
        drop(node);
    }
}
