"""The external node protocol, version 1: fixed little-endian frames (docs/protocol.md).

Pure Python (struct only): no iceoryx2 here, so the layouts can be tested alone.
"""

import math
import struct
from dataclasses import dataclass, field
from typing import List, Optional, Tuple

PROTOCOL_VERSION = 1
MAGIC = b"SHXN"

# Frame kinds.
HELLO, WELCOME, TICK, REPLY, STOP, ERROR = 1, 2, 3, 4, 5, 6
# Node kinds.
CONTROLLER, FULL = 1, 2
# Reply command codes.
HEADING_SPEED, SURGE_YAW_RATE, TRUTH, THRUST_TORQUE = 1, 2, 3, 4
# Message kinds and the bytes Shoal charges on the air for each (its codec's encoding).
STATE, COORDINATION, EXOSYSTEM, CROSS_TRACK, FORMATION_ERROR = 1, 2, 3, 4, 5
AIRTIME_BYTES = {STATE: 41, COORDINATION: 25, EXOSYSTEM: 17, CROSS_TRACK: 17, FORMATION_ERROR: 17}
NEVER = 2**64 - 1

HEADER = struct.Struct("<4sHHII")  # magic, version, kind, node, body length: 16 bytes
MESSAGE = struct.Struct("<II5d")  # kind, reserved, 5 values: 48 bytes
WELCOME_BODY = struct.Struct("<IIIIdQQddddII")  # 80 bytes
TICK_FIXED = struct.Struct("<Qd8dII")  # 88 bytes
INBOX_STAMPS = struct.Struct("<IIdd")  # src, seq, t_tx, t_rx: 24 bytes
REPLY_FIXED = struct.Struct("<QII2d5d4dQIIII")  # 128 bytes
HELLO_BODY = struct.Struct("<II")  # kind, reserved: 8 bytes


class ProtocolError(Exception):
    """A frame that breaks the protocol, with what is wrong."""


@dataclass
class Message:
    """kind (STATE, COORDINATION, ...) and its values in order (docs/protocol.md):
    STATE: stamp_s, x_m, y_m, heading_rad, speed_mps; COORDINATION: stamp_s, gamma,
    gamma_rate; EXOSYSTEM: stamp_s, phi_rad; CROSS_TRACK, FORMATION_ERROR: stamp_s, error_m."""

    kind: int
    values: Tuple[float, ...]

    @staticmethod
    def state(stamp_s, x_m, y_m, heading_rad, speed_mps):
        return Message(STATE, (stamp_s, x_m, y_m, heading_rad, speed_mps))

    @staticmethod
    def coordination(stamp_s, gamma, gamma_rate):
        return Message(COORDINATION, (stamp_s, gamma, gamma_rate))


def airtime_bytes(m: Message) -> int:
    return AIRTIME_BYTES[m.kind]


@dataclass
class Welcome:
    index: int
    nodes: int
    role: int  # 1 vehicle, 2 target
    kind: int
    tick_s: float
    total_ticks: int
    seed: int
    position_m: Tuple[float, float]
    heading_rad: float
    speed_mps: float
    model: int  # 0 none (full), 1 MEDUSA, 2 unicycle


@dataclass
class Measurement:
    position_m: Tuple[float, float]
    water_velocity_mps: Tuple[float, float]
    heading_rad: float
    surge_mps: float
    sway_mps: float
    yaw_rate_rad_s: float


@dataclass
class Inbound:
    src: int
    seq: int
    t_tx: float
    t_rx: float
    message: Message


@dataclass
class Tick:
    tick: int
    t_s: float
    measurement: Measurement
    inbox: List[Inbound]


@dataclass
class Reply:
    """The answer to one tick. A controller sets ``heading_speed`` or ``surge_yaw_rate``; a
    full node sets ``truth`` (position, velocity over ground, heading at the tick's end).
    A MEDUSA controller may set ``thrust_torque`` (surge force N, yaw moment N·m) instead."""

    tick: int
    heading_speed: Optional[Tuple[float, float]] = None
    surge_yaw_rate: Optional[Tuple[float, float]] = None
    thrust_torque: Optional[Tuple[float, float]] = None
    truth: Optional[Tuple[float, float, float, float, float]] = None
    gamma: float = math.nan
    v_c: float = math.nan
    cross_track_error_m: float = math.nan
    along_track_m: float = math.nan
    quiet_until: Optional[int] = None  # None: no promise
    min_packet_bytes: int = 0
    quiet_despite_receptions: bool = False
    messages: List[Message] = field(default_factory=list)


def frame(kind: int, node: int, body: bytes, version: int = PROTOCOL_VERSION) -> bytes:
    return HEADER.pack(MAGIC, version, kind, node, len(body)) + body


def parse_frame(b: bytes):
    """(version, kind, node, body); the version is checked by the caller (to name it)."""
    if len(b) < HEADER.size:
        raise ProtocolError(f"frame of {len(b)} bytes: shorter than its 16-byte header")
    magic, version, kind, node, n = HEADER.unpack_from(b, 0)
    if magic != MAGIC:
        raise ProtocolError(f"frame does not start with the magic \"SHXN\" (got {magic!r})")
    if not 1 <= kind <= 6:
        raise ProtocolError(f"unknown frame kind {kind} (allowed 1 to 6)")
    if len(b) != HEADER.size + n:
        raise ProtocolError(f"frame header says a {n}-byte body, the frame has {len(b) - HEADER.size}")
    return version, kind, node, b[HEADER.size:]


def check_version(theirs: int, who: str):
    if theirs != PROTOCOL_VERSION:
        raise ProtocolError(
            f"protocol version mismatch: {who} speaks version {theirs}, "
            f"this side speaks version {PROTOCOL_VERSION}"
        )


def encode_hello(kind: int) -> bytes:
    return HELLO_BODY.pack(kind, 0)


def decode_welcome(b: bytes) -> Welcome:
    if len(b) != WELCOME_BODY.size:
        raise ProtocolError(f"welcome body has {len(b)} bytes, expected {WELCOME_BODY.size}")
    v = WELCOME_BODY.unpack(b)
    return Welcome(v[0], v[1], v[2], v[3], v[4], v[5], v[6], (v[7], v[8]), v[9], v[10], v[11])


def _message(b: bytes, at: int) -> Message:
    k, _, *vals = MESSAGE.unpack_from(b, at)
    if not 1 <= k <= 5:
        raise ProtocolError(f"unknown message kind {k} (allowed 1 to 5)")
    n = {STATE: 5, COORDINATION: 3}.get(k, 2)
    return Message(k, tuple(vals[:n]))


def decode_tick(b: bytes) -> Tick:
    if len(b) < TICK_FIXED.size:
        raise ProtocolError(f"tick body truncated: {len(b)} bytes")
    v = TICK_FIXED.unpack_from(b, 0)
    n = v[10]
    if len(b) != TICK_FIXED.size + n * (INBOX_STAMPS.size + MESSAGE.size):
        raise ProtocolError(f"tick body of {len(b)} bytes does not hold its {n} inbox messages")
    inbox = []
    at = TICK_FIXED.size
    for _ in range(n):
        src, seq, t_tx, t_rx = INBOX_STAMPS.unpack_from(b, at)
        inbox.append(Inbound(src, seq, t_tx, t_rx, _message(b, at + INBOX_STAMPS.size)))
        at += INBOX_STAMPS.size + MESSAGE.size
    m = Measurement((v[2], v[3]), (v[4], v[5]), v[6], v[7], v[8], v[9])
    return Tick(v[0], v[1], m, inbox)


def encode_reply(r: Reply) -> bytes:
    a = b = 0.0
    truth = (0.0,) * 5
    if r.truth is not None:
        code, truth = TRUTH, tuple(r.truth)
    elif r.thrust_torque is not None:
        code, (a, b) = THRUST_TORQUE, r.thrust_torque
    elif r.surge_yaw_rate is not None:
        code, (a, b) = SURGE_YAW_RATE, r.surge_yaw_rate
    elif r.heading_speed is not None:
        code, (a, b) = HEADING_SPEED, r.heading_speed
    else:
        raise ProtocolError(f"reply to tick {r.tick} has neither a command nor a truth")
    quiet = r.tick + 1 if r.quiet_until is None else r.quiet_until
    out = [
        REPLY_FIXED.pack(
            r.tick, code, 0, a, b, *truth,
            r.gamma, r.v_c, r.cross_track_error_m, r.along_track_m,
            quiet, r.min_packet_bytes, 1 if r.quiet_despite_receptions else 0,
            len(r.messages), 0,
        )
    ]
    for m in r.messages:
        vals = tuple(m.values) + (0.0,) * (5 - len(m.values))
        out.append(MESSAGE.pack(m.kind, 0, *vals))
    return b"".join(out)
