//! Exit codes of every Shoal process, in one place (README lists those of `shoal run`).

/// Done.
pub const OK: i32 = 0;
/// A failure (I/O, transport, a bug).
pub const FAILURE: i32 = 1;
/// Bad input: a scenario or option that does not validate. Nothing was started.
pub const BAD_INPUT: i32 = 2;
/// `shoal run`: a node process died; the others finished the mission.
pub const NODE_DIED: i32 = 3;
/// `shoal run`: the channel emulator died and every node was stopped. A node process exits
/// with it too when it finds the emulator gone.
pub const EMULATOR_DIED: i32 = 4;
/// `shoal run`: a process made no progress for `sim.stall_timeout_s` of wall time and was
/// killed (summary.json `dead_nodes`, how = "stalled"). A stalled node: the others finished the
/// mission without it. A stalled emulator: every node was stopped.
pub const STALLED: i32 = 5;
/// Ended by SIGHUP (128 + 1): a closed terminal or a dropped ssh, treated as SIGTERM.
pub const SIGHUP: i32 = 129;
/// Ended by SIGINT (128 + 2).
pub const SIGINT: i32 = 130;
/// Ended by SIGTERM (128 + 15).
pub const SIGTERM: i32 = 143;

/// The payload with which a node's logic ends its process from deep inside a step (an
/// external node that broke the protocol: [`crate::external`]), by
/// `std::panic::resume_unwind` (no panic message, no hook): the stack unwinds, so the node
/// process's writers still flush and it keeps every trace row recorded before the failing
/// tick (`node_process::run_node_process` catches it and exits with `0`'s code). A plain
/// `process::exit` there lost up to 8 KiB of buffered rows, or the header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EndProcess(pub i32);
