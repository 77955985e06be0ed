#!/usr/bin/env python3
"""An external target in Python (docs/protocol.md), a full node: it owns its body (a point
moving at constant velocity, integrated here), reports its true position and velocity each
tick, and broadcasts its state every --period-s seconds with promises (quiet until the next
broadcast whatever it hears; no packet under 41 bytes), so Shoal can grant long windows.

  target.py [--velocity VX,VY] [--period-s 4] [--phase-s 0]

The start position is the scenario's (the welcome frame).
"""

import argparse
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "python"))
import shoal_node as sn  # noqa: E402


class Target:
    kind = sn.FULL

    def __init__(self, a):
        self.v = a.velocity
        self.a = a

    def welcome(self, w):
        self.dt = w.tick_s
        self.x, self.y = w.position_m
        self.period = max(1, round(self.a.period_s / w.tick_s))
        self.phase = round(self.a.phase_s / w.tick_s) % self.period

    def next_broadcast(self, tick):
        if tick <= self.phase:
            return self.phase
        k = -(-(tick - self.phase) // self.period)
        return self.phase + k * self.period

    def step(self, t):
        heading = math.atan2(self.v[1], self.v[0])
        speed = math.hypot(*self.v)
        msgs = []
        if t.tick == self.next_broadcast(t.tick):
            msgs.append(sn.Message.state(t.t_s, self.x, self.y, heading, speed))
        # Move to the end of the tick: that is the truth Shoal's channel needs.
        self.x += self.v[0] * self.dt
        self.y += self.v[1] * self.dt
        return sn.Reply(
            t.tick,
            truth=(self.x, self.y, self.v[0], self.v[1], heading),
            messages=msgs,
            quiet_until=self.next_broadcast(t.tick + 1),
            quiet_despite_receptions=True,
            min_packet_bytes=41,
        )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--velocity", type=lambda s: tuple(float(x) for x in s.split(",")), default=(0.05, 0.05))
    ap.add_argument("--period-s", type=float, default=4.0)
    ap.add_argument("--phase-s", type=float, default=0.0)
    try:
        sn.serve(Target(ap.parse_args()))
    except (sn.ProtocolError, RuntimeError) as e:
        sys.exit(f"target.py: {e}")


if __name__ == "__main__":
    main()
