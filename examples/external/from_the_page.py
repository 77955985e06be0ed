"""An external controller written from docs/protocol.md alone (plain iceoryx2 + struct).

Follows the straight line --start X,Y --end X,Y by line-of-sight guidance (heading and speed
references, command code 1) at the welcome's speed_mps, and broadcasts a State message every
--period-s seconds, promising quiet until the next broadcast.

    external = { kind = "controller", command = ["python3", "examples/external/from_the_page.py",
                 "--start", "0,10", "--end", "100,10"] }
"""

import argparse
import ctypes
import math
import os
import struct
import sys
import time

import iceoryx2 as iox2

MAGIC = b"SHXN"
VERSION = 1
HELLO, WELCOME, TICK, REPLY, STOP, ERROR = 1, 2, 3, 4, 5, 6
CONTROLLER = 1

HEADER = struct.Struct("<4sHHII")  # 16
HELLO_BODY = struct.Struct("<II")  # 8
WELCOME_BODY = struct.Struct("<IIIIdQQddddII")  # 80
TICK_HEAD = struct.Struct("<Q" + "d" * 9 + "II")  # 88
INBOX_ENTRY = struct.Struct("<IIdd")  # 24, then a 48-byte message
MESSAGE = struct.Struct("<II5d")  # 48
REPLY_HEAD = struct.Struct("<QIIdd5d4dQIIII")  # 128
NO_QUIET = None
NEVER = 2**64 - 1

assert HEADER.size == 16 and WELCOME_BODY.size == 80 and TICK_HEAD.size == 88
assert MESSAGE.size == 48 and REPLY_HEAD.size == 128


def frame(index, kind, body):
    return HEADER.pack(MAGIC, VERSION, kind, index, len(body)) + body


def point(s):
    x, y = s.split(",")
    return float(x), float(y)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--start", type=point, required=True)
    ap.add_argument("--end", type=point, required=True)
    ap.add_argument("--lookahead-m", type=float, default=5.0)
    ap.add_argument("--period-s", type=float, default=5.0, help="State broadcast period, 0: none")
    ap.add_argument("--phase-s", type=float, default=0.0, help="time of the first broadcast, s")
    args = ap.parse_args()

    prefix = os.environ["SHOAL_IOX2_PREFIX"]
    root = os.environ["SHOAL_IOX2_ROOT"]
    index = int(os.environ["SHOAL_NODE_INDEX"])
    name = os.environ.get("SHOAL_NODE_NAME", f"node{index}")

    cfg = iox2.config.default()
    cfg.global_cfg.prefix = iox2.FileName.new(prefix)
    cfg.global_cfg.root_path = iox2.Path.new(root if root.endswith("/") else root + "/")
    node = (
        iox2.NodeBuilder.new()
        .name(iox2.NodeName.new(f"shoal-ext-{index}"))
        .config(cfg)
        .create(iox2.ServiceType.Ipc)
    )

    def pubsub(suffix):
        return (
            node.service_builder(iox2.ServiceName.new(f"shoal/ext/{index}/{suffix}"))
            .publish_subscribe(iox2.Slice[ctypes.c_uint8])
            .enable_safe_overflow(False)
            .history_size(0)
            .subscriber_max_buffer_size(4)
            .subscriber_max_borrowed_samples(2)
            .max_publishers(1)
            .max_subscribers(1)
            .max_nodes(2)
            .open_or_create()
        )

    def event(suffix):
        return (
            node.service_builder(iox2.ServiceName.new(f"shoal/ext/{index}/{suffix}"))
            .event()
            .max_notifiers(2)
            .max_listeners(2)
            .max_nodes(2)
            .open_or_create()
        )

    up, down = pubsub("up"), pubsub("down")
    up_ev, down_ev = event("up_ev"), event("down_ev")
    publisher = (
        up.publisher_builder()
        .initial_max_slice_len(4096)
        .allocation_strategy(iox2.AllocationStrategy.PowerOfTwo)
        .backpressure_strategy(iox2.BackpressureStrategy.DiscardData)
        .create()
    )
    subscriber = down.subscriber_builder().buffer_size(4).create()
    notifier = up_ev.notifier_builder().create()
    listener = down_ev.listener_builder().create()

    def publish(data):
        sample = publisher.loan_slice_uninit(len(data))
        ctypes.memmove(sample.payload_ptr, data, len(data))
        receivers = sample.assume_init().send()
        notifier.notify()
        return receivers

    def shoal_alive():
        want = f"shoal-extlink-{index}"
        for state in iox2.Node.list(iox2.ServiceType.Ipc, cfg):
            if isinstance(state, iox2.NodeState.Alive):
                details = state._0.details
                if details is not None and details.name.as_str() == want:
                    return True
        return False

    def fail(text):
        print(f"{name}: {text}", file=sys.stderr)
        try:
            publish(frame(index, ERROR, text.encode()))
        finally:
            sys.exit(1)

    # 3. the hello, until Shoal's subscriber got it
    hello = frame(index, HELLO, HELLO_BODY.pack(CONTROLLER, 0))
    deadline = time.monotonic() + 10.0
    while publish(hello) < 1:
        if time.monotonic() > deadline:
            print(f"{name}: nobody received the hello in 10 s", file=sys.stderr)
            sys.exit(1)
        time.sleep(0.02)

    (sx, sy), (ex, ey) = args.start, args.end
    length = math.hypot(ex - sx, ey - sy)
    tx, ty = (ex - sx) / length, (ey - sy) / length
    path_angle = math.atan2(ty, tx)
    speed = 0.5
    tick_s = 0.1
    period = 0
    phase = 0
    heard = {}

    def on_tick(body):
        (k, t_s, x, y, _vx, _vy, _psi, _u, _v, _r, m, _res) = TICK_HEAD.unpack_from(body, 0)
        if len(body) != TICK_HEAD.size + 72 * m:
            fail(f"a tick of {len(body)} bytes with {m} messages")
        for j in range(m):  # a line follower only counts what it hears
            sender, _seq, _t_tx, _t_rx = INBOX_ENTRY.unpack_from(body, TICK_HEAD.size + 72 * j)
            heard[sender] = heard.get(sender, 0) + 1
        along = (x - sx) * tx + (y - sy) * ty
        cross = -(x - sx) * ty + (y - sy) * tx  # left of the line positive
        psi_d = path_angle - math.atan2(cross, args.lookahead_m)
        messages = []
        quiet_until = k + 1
        flags = 0
        if period > 0:
            if k >= phase and (k - phase) % period == 0:
                messages.append(MESSAGE.pack(1, 0, t_s, x, y, _psi, _u))
            quiet_until = phase if k < phase else phase + ((k - phase) // period + 1) * period
            flags = 1
        else:
            quiet_until, flags = NEVER, 1
        nan = float("nan")
        body = REPLY_HEAD.pack(
            k, 1, 0, psi_d, speed, 0.0, 0.0, 0.0, 0.0, 0.0,
            along, nan, cross, along,
            quiet_until, 0, flags, len(messages), 0,
        ) + b"".join(messages)
        publish(frame(index, REPLY, body))

    while True:
        listener.timed_wait(iox2.Duration.from_millis(500))
        listener.try_wait()
        got = False
        while True:
            sample = subscriber.receive()
            if sample is None:
                break
            got = True
            data = bytes(sample.payload().as_memory_view())
            sample.delete()
            if len(data) < 16:
                fail(f"a frame of {len(data)} bytes")
            magic, version, kind, _i, n = HEADER.unpack_from(data, 0)
            body = data[16:]
            if magic != MAGIC or version != VERSION or len(body) != n:
                fail(f"a bad frame: magic {magic!r}, version {version}, body {len(body)} of {n}")
            if kind == WELCOME:
                w = WELCOME_BODY.unpack(body)
                tick_s, speed = w[4], w[10]
                if args.period_s > 0:
                    period = max(1, round(args.period_s / tick_s))
                    phase = round(args.phase_s / tick_s)
                print(f"{name}: welcome: node {w[0]} of {w[1]}, tick {tick_s} s, "
                      f"{w[5]} ticks, speed {speed} m/s, body {w[11]}", file=sys.stderr)
            elif kind == TICK:
                on_tick(body)
            elif kind == STOP:
                print(f"{name}: stop; messages heard by sender index: {heard}", file=sys.stderr)
                sys.exit(0)
            elif kind == ERROR:
                print(f"{name}: error from Shoal: {body.decode(errors='replace')}", file=sys.stderr)
                sys.exit(1)
            else:
                fail(f"an unexpected frame kind {kind}")
        if not got and not shoal_alive():
            print(f"{name}: shoal-extlink-{index} is gone", file=sys.stderr)
            sys.exit(1)


if __name__ == "__main__":
    main()
