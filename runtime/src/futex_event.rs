//! The iceoryx2 service type of a run's own services: iceoryx2's `ipc::Service` in every part
//! but one, the trigger that puts a waiting listener to sleep and wakes it (`Service::Event`).
//!
//! Why: 0.10's `ipc::Service` wakes a listener with a datagram on a Unix socket. One wake-up
//! then costs about eight system calls (the notifier's `sendto`; the listener's four `fcntl`,
//! a `setsockopt` for the timeout and two `recvfrom`, the second to find the socket empty),
//! and the lockstep clock wakes every node once per window. Here the wake-up is a futex word in
//! the event's own iceoryx2 shared memory (the trigger's slot of the event's dynamic storage,
//! created, mapped and removed by iceoryx2 as every other part of the service): a notifier
//! adds one to the word and calls `FUTEX_WAKE` only if the listener sleeps; the listener calls
//! `FUTEX_WAIT` only if the word is still zero. One system call each way at most, none when the
//! listener is already awake. The event ids themselves stay iceoryx2's (its counting bit set,
//! its notified/idle state machine: a notifier that finds the listener already notified does
//! not touch the trigger at all).
//!
//! iceoryx2 ships a trigger of the same shape (`SemaphoreShmCountingBitSet`), but its timed
//! wait on a monotonic clock polls (yield, then sleeps of a millisecond), and every Shoal wait
//! has a timeout (liveness of the peers, the stall watchdog).
//!
//! One more difference: the services' static configurations are written with iceoryx2's
//! postcard serializer, not TOML (every node reads four of them at start-up, and the emulator
//! writes 3N + 1).
//!
//! And every shared part (dynamic configurations, data segments, connections, the node
//! counter) is a file under the run's root, not a POSIX shared-memory object in /dev/shm: the
//! root is in the user's own folder, mode 0700, so no other user can open a run's memory.
//!
//! Only Shoal's own processes meet on these services. External nodes' services
//! (`shoal/ext/...`, docs/protocol.md) stay on `ipc::Service`, so that any language's
//! iceoryx2 bindings can open them.

use core::fmt::Debug;
use core::marker::PhantomData;
use core::mem::MaybeUninit;
use core::ptr::NonNull;
use core::sync::atomic::{AtomicU32, Ordering};
use core::time::Duration;
use std::time::Instant;

use iceoryx2_bb_elementary_traits::testing::abandonable::Abandonable;
use iceoryx2_bb_elementary_traits::zero_copy_send::ZeroCopySend;
use iceoryx2_bb_lock_free::mpmc::counting_bit_set::RelocatableCountingBitSet;
use iceoryx2_bb_system_types::file_name::FileName;
use iceoryx2_bb_system_types::path::Path;
use iceoryx2_cal::dynamic_storage::DynamicStorage;
use iceoryx2_cal::event::common::EventImpl;
use iceoryx2_cal::event::event_state::EventState;
use iceoryx2_cal::event::trigger::{Configuration, HandlerInterface, State, WaiterInterface};
use iceoryx2_cal::event::{
    ListenerCreateError, ListenerWaitError, NotifierNotifyError, NotifierOpenError,
};
use iceoryx2_cal::named_concept::{NamedConceptPathHintRemoveError, NamedConceptRemoveError};

/// The trigger's state in shared memory: the notifications not yet taken, and whether the
/// listener is (about to be) asleep on `pending`.
#[derive(Debug)]
#[repr(C)]
pub struct FutexWord {
    pending: AtomicU32,
    sleeping: AtomicU32,
}

// SAFETY: two 32-bit atomics, `repr(C)`, no pointers: the same bytes mean the same in every
// process that maps them.
unsafe impl ZeroCopySend for FutexWord {}

fn futex(word: &AtomicU32, op: libc::c_int, value: u32, timeout: Option<&libc::timespec>) -> i64 {
    let timeout = timeout.map_or(core::ptr::null(), |t| t as *const libc::timespec);
    // SAFETY: `word` lives in a shared mapping for as long as the port that holds it; the
    // kernel only reads it (no private flag: the word is shared between processes).
    unsafe {
        libc::syscall(
            libc::SYS_futex,
            word.as_ptr(),
            op,
            value,
            timeout,
            core::ptr::null::<u32>(),
            0u32,
        )
    }
}

/// A notifier's side.
#[derive(Debug)]
pub struct FutexHandle<E, S> {
    word: *const FutexWord,
    _state: PhantomData<(E, S)>,
}

// SAFETY: the word is made of atomics and outlives the handle (its storage does).
unsafe impl<E, S> Send for FutexHandle<E, S> {}
unsafe impl<E, S> Sync for FutexHandle<E, S> {}

impl<E, S> Abandonable for FutexHandle<E, S> {
    unsafe fn abandon_in_place(_this: NonNull<Self>) {}
}

impl<E: EventState, S: DynamicStorage<State<E, FutexWord>>> HandlerInterface<E, FutexWord, S>
    for FutexHandle<E, S>
{
    fn open(
        _name: &FileName,
        _config: &Configuration,
        mgmt: &FutexWord,
    ) -> Result<Self, NotifierOpenError> {
        Ok(Self {
            word: mgmt as *const FutexWord,
            _state: PhantomData,
        })
    }

    fn notify(&self) -> Result<(), NotifierNotifyError> {
        // SAFETY: see the type.
        let word = unsafe { &*self.word };
        // Store, then load (both SeqCst), against the listener's store of `sleeping`, then load
        // of `pending`: one of the two sees the other, so a wake-up is never lost.
        word.pending.fetch_add(1, Ordering::SeqCst);
        if word.sleeping.load(Ordering::SeqCst) != 0
            && futex(&word.pending, libc::FUTEX_WAKE, 1, None) < 0
        {
            return Err(NotifierNotifyError::InternalFailure);
        }
        Ok(())
    }
}

/// The listener's side.
#[derive(Debug)]
pub struct FutexWaiter<E, S> {
    word: *const FutexWord,
    _state: PhantomData<(E, S)>,
}

// SAFETY: as for the handle.
unsafe impl<E, S> Send for FutexWaiter<E, S> {}
unsafe impl<E, S> Sync for FutexWaiter<E, S> {}

impl<E, S> Abandonable for FutexWaiter<E, S> {
    unsafe fn abandon_in_place(_this: NonNull<Self>) {}
}

impl<E, S> FutexWaiter<E, S> {
    fn word(&self) -> &FutexWord {
        // SAFETY: see the handle.
        unsafe { &*self.word }
    }

    /// Sleep until a notification is pending or `timeout` has passed (None: no timeout).
    /// Returns with the notifications still pending (`empty_buffer` takes them).
    fn wait(&self, timeout: Option<Duration>) -> Result<(), ListenerWaitError> {
        let word = self.word();
        if word.pending.load(Ordering::SeqCst) != 0 {
            return Ok(());
        }
        let deadline = timeout.map(|t| Instant::now() + t);
        loop {
            let remaining = match deadline {
                Some(d) => match d.checked_duration_since(Instant::now()) {
                    Some(r) if !r.is_zero() => Some(libc::timespec {
                        tv_sec: r.as_secs() as libc::time_t,
                        tv_nsec: r.subsec_nanos() as libc::c_long,
                    }),
                    _ => return Ok(()),
                },
                None => None,
            };
            word.sleeping.store(1, Ordering::SeqCst);
            let result = if word.pending.load(Ordering::SeqCst) == 0 {
                // The timeout of FUTEX_WAIT is relative, on the monotonic clock.
                futex(&word.pending, libc::FUTEX_WAIT, 0, remaining.as_ref())
            } else {
                0
            };
            let errno = if result < 0 {
                std::io::Error::last_os_error().raw_os_error().unwrap_or(0)
            } else {
                0
            };
            word.sleeping.store(0, Ordering::SeqCst);
            match errno {
                0 | libc::EAGAIN => {
                    if word.pending.load(Ordering::SeqCst) != 0 {
                        return Ok(());
                    }
                }
                libc::ETIMEDOUT => return Ok(()),
                // A signal (SIGTERM, SIGINT): the caller looks at which.
                libc::EINTR => return Err(ListenerWaitError::InterruptSignal),
                _ => return Err(ListenerWaitError::InternalFailure),
            }
        }
    }
}

impl<E: EventState, S: DynamicStorage<State<E, FutexWord>>> WaiterInterface<E, FutexWord, S>
    for FutexWaiter<E, S>
{
    const IS_FILE_DESCRIPTOR_BASED: bool = false;

    unsafe fn remove(
        _name: &FileName,
        _config: &Configuration,
    ) -> Result<bool, NamedConceptRemoveError> {
        // Nothing beside the storage, which iceoryx2 removes.
        Ok(true)
    }

    fn remove_path_hint(_value: &Path) -> Result<(), NamedConceptPathHintRemoveError> {
        Ok(())
    }

    fn create(
        _name: &FileName,
        _config: &Configuration,
        mgmt: &mut MaybeUninit<FutexWord>,
    ) -> Result<Self, ListenerCreateError> {
        let word = mgmt.write(FutexWord {
            pending: AtomicU32::new(0),
            sleeping: AtomicU32::new(0),
        });
        Ok(Self {
            word: word as *const FutexWord,
            _state: PhantomData,
        })
    }

    fn try_wait(&self) -> Result<(), ListenerWaitError> {
        self.empty_buffer()
    }

    fn timed_wait(&self, timeout: Duration) -> Result<(), ListenerWaitError> {
        self.wait(Some(timeout))?;
        self.empty_buffer()
    }

    fn blocking_wait(&self) -> Result<(), ListenerWaitError> {
        self.wait(None)?;
        self.empty_buffer()
    }

    fn empty_buffer(&self) -> Result<(), ListenerWaitError> {
        self.word().pending.swap(0, Ordering::SeqCst);
        Ok(())
    }
}

type FutexStorage =
    iceoryx2_cal::dynamic_storage::file::Storage<State<RelocatableCountingBitSet, FutexWord>>;

/// iceoryx2's event concept with the futex trigger.
pub type FutexEvent = EventImpl<
    RelocatableCountingBitSet,
    FutexWord,
    FutexStorage,
    FutexHandle<RelocatableCountingBitSet, FutexStorage>,
    FutexWaiter<RelocatableCountingBitSet, FutexStorage>,
>;

/// The service type of every Shoal-internal service: `ipc::Service` with [`FutexEvent`] and
/// postcard static configurations.
#[derive(Debug, Clone)]
pub struct Service {}

use iceoryx2_cal::shm_allocator::bump_allocator::BumpAllocator;
use iceoryx2_cal::shm_allocator::pool_allocator::PoolAllocator;
use iceoryx2_cal::*;

impl iceoryx2::service::Service for Service {
    type StaticStorage = static_storage::recommended::Ipc;
    type ConfigSerializer = serialize::postcard::Postcard;
    // Every shared part is a file under the run's root (on tmpfs: the same memory as POSIX shared
    // memory), not a POSIX shared-memory object, which lives directly in /dev/shm where every
    // user sees it (and the node counter is made writable by all): a run's files stay in its
    // user's own root, mode 0700 (issue 24).
    type PersistentDynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> =
        dynamic_storage::file::Storage<T>;
    type Bag = bag::recommended::Recommended;
    type DynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> =
        dynamic_storage::file::Storage<T>;
    type ServiceNameHasher = hash::recommended::Recommended;
    type SharedMemory = shared_memory::file::Memory<PoolAllocator>;
    type ResizableSharedMemory = resizable_shared_memory::dynamic::DynamicMemory<
        PoolAllocator,
        shared_memory::file::Memory<PoolAllocator>,
    >;
    type Connection = zero_copy_connection::file::Connection;
    type Event = FutexEvent;
    type Monitoring = monitoring::recommended::Ipc;
    type Reactor = reactor::recommended::Ipc;
    type ArcThreadSafetyPolicy<T: Send + Debug + Abandonable> =
        arc_sync_policy::single_threaded::SingleThreaded<T>;
    type BlackboardMgmt<KeyType: Send + Sync + Debug + ZeroCopySend + 'static> =
        dynamic_storage::file::Storage<KeyType>;
    type BlackboardPayload = shared_memory::file::Memory<BumpAllocator>;
    type UniqueId = iceoryx2::unique_id_generator::unique_system_id::UniqueSystemId;
}

impl iceoryx2::service::internal::ServiceInternal<Service> for Service {}

#[cfg(test)]
mod tests {
    use crate::transport::{self, RunIpc, WaitPolicy, Wake};
    use std::time::{Duration, Instant};

    fn sleep_only(timeout: Duration) -> WaitPolicy {
        WaitPolicy {
            timeout,
            spin: Duration::ZERO,
        }
    }

    /// Removes the test's iceoryx2 files when dropped, also when the test fails.
    struct Cleanup(RunIpc);
    impl Drop for Cleanup {
        fn drop(&mut self) {
            if let Ok(dir) = std::fs::read_dir("/dev/shm") {
                for e in dir.flatten() {
                    if e.file_name().to_string_lossy().starts_with(&self.0.prefix) {
                        let _ = std::fs::remove_file(e.path());
                    }
                }
            }
            let _ = std::fs::remove_dir_all(&self.0.root);
        }
    }

    fn run_ipc(tag: &str) -> RunIpc {
        let nonce = format!("{}_{tag}_{:?}", std::process::id(), Instant::now());
        let nonce: String = nonce
            .chars()
            .filter(|c| c.is_ascii_alphanumeric())
            .collect();
        RunIpc {
            prefix: format!("iox2_futex_test_{nonce}_"),
            root: std::env::temp_dir()
                .join(format!("shoal-futex-test-{nonce}"))
                .display()
                .to_string(),
        }
    }

    #[test]
    fn a_timed_wait_without_a_notification_sleeps_for_its_timeout() {
        let ipc = run_ipc("timeout");
        let _cleanup = Cleanup(ipc.clone());
        let node = ipc.create_node::<super::Service>("waiter").unwrap();
        let ev = transport::wake_service(&node, "ev", 1).unwrap();
        let listener = ev.listener_builder().create().unwrap();
        let started = Instant::now();
        let wake = transport::wait_on(&listener, sleep_only(Duration::from_millis(50))).unwrap();
        assert_eq!(wake, Wake::Timeout);
        assert!(started.elapsed() >= Duration::from_millis(50));
    }

    /// Ping-pong between two threads, each with its own iceoryx2 node, over two event
    /// services: a lost wake-up would leave one side in its 2 s timeout, which fails the test.
    /// The notifier sometimes spins a little before notifying, so that notifications arrive
    /// both while the listener sleeps and while it is on its way to sleep.
    #[test]
    fn no_wake_up_is_lost_in_a_ping_pong_of_twenty_thousand_rounds() {
        ping_pong("sleep", Duration::ZERO);
    }

    /// The same with waits that poll for 20 µs before they sleep: wake-ups then come both
    /// while the listener polls and while it sleeps.
    #[test]
    fn no_wake_up_is_lost_when_waits_poll_first() {
        ping_pong("spin", Duration::from_micros(20));
    }

    fn ping_pong(tag: &str, spin: Duration) {
        const ROUNDS: u32 = 20_000;
        let policy = WaitPolicy {
            timeout: Duration::from_secs(2),
            spin,
        };
        let ipc = run_ipc(tag);
        let _cleanup = Cleanup(ipc.clone());
        // Both listeners exist before either side creates its notifier.
        let barrier = std::sync::Arc::new(std::sync::Barrier::new(2));
        let peer_barrier = barrier.clone();
        let peer_ipc = ipc.clone();
        let peer = std::thread::spawn(move || {
            let node = peer_ipc.create_node::<super::Service>("pong").unwrap();
            let ping = transport::wake_service(&node, "ping", 1).unwrap();
            let pong = transport::wake_service(&node, "pong", 1).unwrap();
            let listener = ping.listener_builder().create().unwrap();
            peer_barrier.wait();
            let notifier = pong.notifier_builder().create().unwrap();
            for round in 0..ROUNDS {
                let wake = transport::wait_on(&listener, policy).unwrap();
                assert_eq!(wake, Wake::Ready, "pong: round {round} timed out");
                for _ in 0..(round % 7) * 50 {
                    std::hint::spin_loop();
                }
                notifier.notify().unwrap();
            }
        });
        let node = ipc.create_node::<super::Service>("ping").unwrap();
        let ping = transport::wake_service(&node, "ping", 1).unwrap();
        let pong = transport::wake_service(&node, "pong", 1).unwrap();
        let listener = pong.listener_builder().create().unwrap();
        barrier.wait();
        let notifier = ping.notifier_builder().create().unwrap();
        for round in 0..ROUNDS {
            for _ in 0..(round % 5) * 50 {
                std::hint::spin_loop();
            }
            notifier.notify().unwrap();
            let wake = transport::wait_on(&listener, policy).unwrap();
            assert_eq!(wake, Wake::Ready, "ping: round {round} timed out");
        }
        peer.join().unwrap();
        drop((listener, notifier, ping, pong, node));
    }
}
