#!/usr/bin/env python3
"""The Python twin of external/examples/line_controller.rs (docs/protocol.md): a controller
that steers Shoal's simulated body along the line y = Y (m, the first argument; default the
start's y) towards +x with LOS guidance (3.15c), broadcasting its navigation state once per
second, with promises (quiet until the next broadcast whatever it hears; none under 41 bytes).
Given the same scenario, it produces the same outputs as the Rust one, byte for byte."""

import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "python"))
import shoal_node as sn  # noqa: E402


class LineController:
    kind = sn.CONTROLLER

    def __init__(self, line_y_m=None):
        self.line_y_m = line_y_m
        self.lookahead_m = 8.0

    def welcome(self, w):
        if self.line_y_m is None:
            self.line_y_m = w.position_m[1]
        self.speed = w.speed_mps
        self.period = max(1, round(1.0 / w.tick_s))
        self.phase = (w.index * 3) % self.period

    def next_broadcast(self, tick):
        if tick <= self.phase:
            return self.phase
        return self.phase + -(-(tick - self.phase) // self.period) * self.period

    def step(self, t):
        m = t.measurement
        e = m.position_m[1] - self.line_y_m
        r = sn.Reply(
            t.tick,
            heading_speed=(math.atan2(-e, self.lookahead_m), self.speed),
            cross_track_error_m=e,
            along_track_m=m.position_m[0],
            quiet_until=self.next_broadcast(t.tick + 1),
            quiet_despite_receptions=True,
            min_packet_bytes=41,
        )
        if t.tick == self.next_broadcast(t.tick):
            r.messages.append(sn.Message.state(t.t_s, m.position_m[0], m.position_m[1], m.heading_rad, m.surge_mps))
        return r


if __name__ == "__main__":
    try:
        sn.serve(LineController(float(sys.argv[1]) if len(sys.argv) > 1 else None))
    except (sn.ProtocolError, RuntimeError) as e:
        sys.exit(f"line_controller.py: {e}")
