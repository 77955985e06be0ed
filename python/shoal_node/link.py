"""The iceoryx2 link of an external node: the services and QoS of docs/protocol.md."""

import ctypes
import os
import time

import iceoryx2 as iox2

from . import protocol as p

FRAME_BUFFER = 4
INITIAL_SLICE_BYTES = 4096
LIVENESS_CHECK_MS = 500


def _config(prefix: str, root: str):
    c = iox2.config.default()
    c.global_cfg.prefix = iox2.FileName.new(prefix)
    c.global_cfg.root_path = iox2.Path.new(root.rstrip("/") + "/")
    return c


def _frame_service(node, name):
    return (
        node.service_builder(iox2.ServiceName.new(name))
        .publish_subscribe(iox2.Slice[ctypes.c_uint8])
        .enable_safe_overflow(False)
        .history_size(0)
        .subscriber_max_buffer_size(FRAME_BUFFER)
        .subscriber_max_borrowed_samples(2)
        .max_publishers(1)
        .max_subscribers(1)
        .max_nodes(2)
        .open_or_create()
    )


def _wake_service(node, name):
    return (
        node.service_builder(iox2.ServiceName.new(name))
        .event()
        .max_notifiers(2)
        .max_listeners(2)
        .max_nodes(2)
        .open_or_create()
    )


class Link:
    """The external side's ports of node ``index``."""

    def __init__(self, prefix: str, root: str, index: int):
        self.index = index
        self.config = _config(prefix, root)
        self.node = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(f"shoal-ext-{index}"))
            .config(self.config)
            .signal_handling_mode(iox2.SignalHandlingMode.HandleTerminationRequests)
            .create(iox2.ServiceType.Ipc)
        )
        up = _frame_service(self.node, f"shoal/ext/{index}/up")
        down = _frame_service(self.node, f"shoal/ext/{index}/down")
        self.publisher = (
            up.publisher_builder()
            .initial_max_slice_len(INITIAL_SLICE_BYTES)
            .allocation_strategy(iox2.AllocationStrategy.PowerOfTwo)
            .backpressure_strategy(iox2.BackpressureStrategy.DiscardData)
            .create()
        )
        self.subscriber = down.subscriber_builder().buffer_size(FRAME_BUFFER).create()
        self.notifier = _wake_service(self.node, f"shoal/ext/{index}/up_ev").notifier_builder().create()
        self.listener = _wake_service(self.node, f"shoal/ext/{index}/down_ev").listener_builder().create()

    def send(self, frame: bytes) -> int:
        sample = self.publisher.loan_slice_uninit(len(frame))
        ctypes.memmove(sample.payload_ptr, frame, len(frame))
        n = sample.assume_init().send()
        self.notifier.notify()
        return n

    def receive(self):
        sample = self.subscriber.receive()
        if sample is None:
            return None
        s = sample.payload()
        data = ctypes.string_at(s.data_ptr, s.number_of_elements)
        sample.delete()
        return data

    def wait(self, ms: int) -> bool:
        try:
            return len(self.listener.timed_wait(iox2.Duration.from_millis(ms))) > 0
        except Exception as e:  # noqa: BLE001 - the binding raises a plain error on EINTR
            # A signal interrupted the wait (SIGCONT after Ctrl-Z, SIGCHLD...): no frame yet.
            # A termination request ends us anyway: Shoal's side goes, and the liveness check
            # after a wait that found nothing sees it.
            if str(e) == "InterruptSignal":
                return False
            raise

    def shoal_alive(self) -> bool:
        want = f"shoal-extlink-{self.index}"
        for state in iox2.Node.list(iox2.ServiceType.Ipc, self.config):
            if isinstance(state, iox2.NodeState.Alive):
                d = state[0].details
                if d is not None and d.name.as_str() == want:
                    return True
        return False


def serve(node, version: int = p.PROTOCOL_VERSION):
    """Serve ``node`` at the endpoint the environment names, until Shoal says stop."""
    try:
        prefix = os.environ["SHOAL_IOX2_PREFIX"]
        root = os.environ["SHOAL_IOX2_ROOT"]
        index = int(os.environ["SHOAL_NODE_INDEX"])
    except KeyError as e:
        raise SystemExit(f"shoal_node: {e.args[0]} is not set (Shoal sets it, or prints it for attach)")
    serve_at(node, prefix, root, index, version)


def serve_at(node, prefix: str, root: str, index: int, version: int = p.PROTOCOL_VERSION):
    """Hello, welcome, one reply per tick, until stop; raises ProtocolError or RuntimeError
    with a sentence when something is wrong (a version mismatch names both versions)."""
    link = Link(prefix, root, index)
    hello = p.frame(p.HELLO, index, p.encode_hello(node.kind), version)
    deadline = time.monotonic() + 10.0
    while link.send(hello) == 0:
        if time.monotonic() > deadline:
            raise RuntimeError(f"no Shoal side listens for external node {index} (prefix {prefix})")
        time.sleep(0.02)
    while True:
        while True:
            data = link.receive()
            if data is None:
                break
            version_, kind, _, body = p.parse_frame(data)
            if kind == p.ERROR:
                raise RuntimeError("Shoal: " + body.decode("utf-8", "replace"))
            p.check_version(version_, "Shoal")
            if kind == p.WELCOME:
                w = p.decode_welcome(body)
                if hasattr(node, "welcome"):
                    node.welcome(w)
            elif kind == p.TICK:
                reply = node.step(p.decode_tick(body))
                link.send(p.frame(p.REPLY, index, p.encode_reply(reply)))
            elif kind == p.STOP:
                return
            else:
                raise p.ProtocolError(f"unexpected frame kind {kind} from Shoal")
        if not link.wait(LIVENESS_CHECK_MS):
            if link.subscriber.has_samples():
                continue
            if not link.shoal_alive():
                raise RuntimeError(f"Shoal's side of external node {index} is gone")
