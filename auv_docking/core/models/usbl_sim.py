"""
A real USBL for the simulator: pings, sequential interrogation, delay, dropouts, outliers.

usbl.rate_hz = 0 is the paper's ideal sensor (both fixes every control step, Section
4's held noise table).

Each ping at t_p gives a fix of the transponder in the body frame at t_p (the stamp),
with Gaussian noise noise.usbl_std per axis; with `travel_time` it is delivered at
t_p + 2 r / c (interrogation and reply), else at once. The pose at t_p is interpolated
between the two plant states around it.
"""

from dataclasses import dataclass
import math

import numpy as np

from .usbl import (baseline, direction_of_arrival, from_single, measure, noise_row,
                   noise_table, to_single, transponders_body)
from ..geometry import world_to_body, wrap_angle
from ..params import Scenario


@dataclass(frozen=True)
class SimFix:
    """A simulated fix: which transponder, stamp, delivery time, body position."""

    side: str  # 'left' or 'right'
    t_stamp: float  # [s] acoustic measurement time
    t_deliver: float  # [s] when it reaches the controller
    p: tuple  # [m] body frame


class UsblSimulator:
    """The sensor model; `fixes(t_prev, x_prev, t, x)` returns the fixes due at t."""

    def __init__(self, s: Scenario):
        self.s = s
        self.table = noise_table(s.noise, s.sim.t_max)
        self.rng = np.random.default_rng(s.noise.seed + 7919)
        self.pending = []
        self.next_ping = 0  # index of the next ping

    def ideal(self, t: float, x):
        """Return both fixes at t from pose x, as the paper's ideal sensor."""
        s = self.s
        nz = noise_row(self.table, t, s.noise.rate_hz) if s.noise.enabled else None
        m = measure(x, s, nz)
        return [SimFix('left', t, t, m.t_l), SimFix('right', t, t, m.t_r)]

    def fixes(self, t_prev: float, x_prev, t: float, x):
        """Return the fixes delivered in (t_prev, t], oldest first."""
        if self.s.usbl.rate_hz <= 0.0:
            return [] if self.blacked_out(t) else self.ideal(t, x)
        for t_e, sides in self.pings_until(t):
            self.pending.extend(self.ping(t_e, sides,
                                          self.pose_at(t_e, t_prev, x_prev, t, x)))
        due = [f for f in self.pending if f.t_deliver <= t + 1e-12]
        self.pending = [f for f in self.pending if f.t_deliver > t + 1e-12]
        return sorted(due, key=lambda f: (f.t_deliver, f.side))

    def pings_until(self, t: float):
        """Yield (ping time, sides) up to t: both at k/rate, or right at (k + 1/2)/rate."""
        usbl = self.s.usbl
        while True:
            k, half = divmod(self.next_ping, 2)
            if usbl.sequential:
                t_e = (k + 0.5 * half) / usbl.rate_hz
                sides = ('right',) if half else ('left',)
            else:
                if half:
                    self.next_ping += 1
                    continue
                t_e, sides = k / usbl.rate_hz, ('left', 'right')
            if t_e > t + 1e-12:
                return
            self.next_ping += 1
            yield t_e, sides

    @staticmethod
    def pose_at(t_p, t0, x0, t1, x1):
        """Return the pose (x, y, psi) at t_p, interpolated between (t0, x0), (t1, x1)."""
        a = 0.0 if t1 <= t0 else min(max((t_p - t0) / (t1 - t0), 0.0), 1.0)
        dpsi = wrap_angle(x1[2] - x0[2])
        return (x0[0] + a * (x1[0] - x0[0]), x0[1] + a * (x1[1] - x0[1]), x0[2] + a * dpsi)

    def ping(self, t_p: float, sides, pose):
        """Return the fixes of the transponders interrogated at t_p."""
        s = self.s
        t_l, t_r = transponders_body((pose[0], pose[1]), pose[2], s.station)
        if self.blacked_out(t_p):
            return []
        if s.station.suite == 'transponder_and_direction':
            t_s, _ = to_single(t_l, t_r)
            q = self.corrupt(t_s)
            if q is None:
                return []
            d_w = direction_of_arrival(s.station)
            d = world_to_body(d_w, (0.0, 0.0), pose[2])
            lf, rf = from_single(q, d, baseline(s.station))
            t_d = t_p + self.delay(t_s)
            return [SimFix('left', t_p, t_d, lf), SimFix('right', t_p, t_d, rf)]
        out = []
        for side in sides:
            p = t_l if side == 'left' else t_r
            q = self.corrupt(p)
            if q is not None:
                out.append(SimFix(side, t_p, t_p + self.delay(p), q))
        return out

    def blacked_out(self, t: float) -> bool:
        """Tell whether t [s] is inside the simulated blackout."""
        usbl = self.s.usbl
        return usbl.blackout_duration > 0.0 and \
            usbl.blackout_start <= t < usbl.blackout_start + usbl.blackout_duration

    def delay(self, p) -> float:
        """Return the acoustic round trip 2 r / c [s] of a fix (0 without travel_time)."""
        usbl = self.s.usbl
        return 2.0 * math.hypot(p[0], p[1]) / usbl.sound_speed if usbl.travel_time else 0.0

    def corrupt(self, p):
        """Return p with noise and maybe a wild point, or None for a dropout."""
        s, usbl = self.s, self.s.usbl
        r = self.rng.random(2)
        if r[0] < usbl.dropout_prob:
            return None
        q = (p[0], p[1])
        if s.noise.enabled:
            e = self.rng.standard_normal(2) * s.noise.usbl_std
            q = (q[0] + e[0], q[1] + e[1])
        if r[1] < usbl.outlier_prob:
            a = self.rng.random() * 2.0 * math.pi
            q = (q[0] + usbl.outlier_size * math.cos(a), q[1] + usbl.outlier_size * math.sin(a))
        return q
