#!/usr/bin/env python3
"""An external controller in Python (docs/protocol.md): Shoal simulates the body (MEDUSA or
unicycle, with the scenario's noise and current); this process follows a straight line with
LOS guidance (3.15c) and coordinates its path parameter gamma with its neighbours by the tanh
law (4.22) on the estimated coordination error (4.27), with event-triggered broadcasts (6.14):
it sends its gamma when its neighbours' estimate of it, advanced at the nominal rate (4.26),
drifts k_c from it.

  line_vehicle.py --start X,Y --end X,Y --neighbours I,J [--v-r 0.5] [--k-e 0.2] [--k-c 0.15]
                  [--gamma-scale 1] [--gamma-offset 0] [--lookahead 8] [--first-broadcast-s 0]

Shoal starts it with SHOAL_IOX2_PREFIX, SHOAL_IOX2_ROOT and SHOAL_NODE_INDEX set.
"""

import argparse
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "python"))
import shoal_node as sn  # noqa: E402


def pair(s):
    x, y = s.split(",")
    return float(x), float(y)


class LineVehicle:
    kind = sn.CONTROLLER

    def __init__(self, a):
        self.a = a
        self.start = a.start
        dx, dy = a.end[0] - a.start[0], a.end[1] - a.start[1]
        n = math.hypot(dx, dy)
        self.u = (dx / n, dy / n)
        self.course = math.atan2(dy, dx)
        self.neighbours = set(a.neighbours)
        self.estimates = {}  # neighbour -> gamma estimate (4.26)
        self.own_hat = None  # the estimate of us our neighbours share
        self.dt = 0.1

    def welcome(self, w):
        self.dt = w.tick_s

    def step(self, t):
        a = self.a
        # News from the neighbours resets our estimates of them (4.26).
        for r in t.inbox:
            m = r.message
            if m.kind == sn.protocol.COORDINATION and r.src in self.neighbours:
                self.estimates[r.src] = m.values[1]
        p = t.measurement.position_m
        rx, ry = p[0] - self.start[0], p[1] - self.start[1]
        along = rx * self.u[0] + ry * self.u[1]
        cross = self.u[0] * ry - self.u[1] * rx  # left of the line is positive
        gamma = along / a.gamma_scale + a.gamma_offset
        # (4.27) on the neighbours heard so far, the tanh law (4.22), the speed (4.21).
        heard = list(self.estimates.values())
        zeta_hat = gamma - sum(heard) / len(heard) if heard else 0.0
        v_c = -a.k_e * math.tanh(zeta_hat)
        speed = max(0.0, a.gamma_scale * (a.v_r + v_c))
        # LOS (3.15c): aim lookahead metres ahead on the line.
        heading = self.course + math.atan2(-cross, a.lookahead)
        reply = sn.Reply(
            t.tick,
            heading_speed=(heading, speed),
            gamma=gamma,
            v_c=v_c,
            cross_track_error_m=cross,
            along_track_m=along,
        )
        # (6.14): broadcast when |gamma - gamma_hat| >= k_c.
        err = math.inf if self.own_hat is None else abs(gamma - self.own_hat)
        if t.t_s >= a.first_broadcast_s - 1e-9 and err >= a.k_c:
            reply.messages.append(sn.Message.coordination(t.t_s, gamma, a.v_r + v_c))
            self.own_hat = gamma
        # (4.26): every estimate moves on at the nominal rate until the next news.
        if self.own_hat is not None:
            self.own_hat += a.v_r * self.dt
        for j in self.estimates:
            self.estimates[j] += a.v_r * self.dt
        return reply


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--start", type=pair, required=True)
    ap.add_argument("--end", type=pair, required=True)
    ap.add_argument("--neighbours", type=lambda s: [int(x) for x in s.split(",") if x], required=True)
    ap.add_argument("--v-r", type=float, default=0.5)
    ap.add_argument("--k-e", type=float, default=0.2)
    ap.add_argument("--k-c", type=float, default=0.15)
    ap.add_argument("--gamma-scale", type=float, default=1.0)
    ap.add_argument("--gamma-offset", type=float, default=0.0)
    ap.add_argument("--lookahead", type=float, default=8.0)
    ap.add_argument("--first-broadcast-s", type=float, default=0.0)
    try:
        sn.serve(LineVehicle(ap.parse_args()))
    except (sn.ProtocolError, RuntimeError) as e:
        sys.exit(f"line_vehicle.py: {e}")


if __name__ == "__main__":
    main()
