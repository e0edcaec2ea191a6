"""
USBL fixes between pings: propagation with the body velocities, gating, staleness.

A station transponder is fixed in the world, so seen from the body it moves as
    t_dot = -S(w) t - v                                   (from t = R^T (I_t - p))
For u, v, w constant over h this integrates exactly (ours):
    t(h) = R(-w h) t(0) - G(h) v,   G(h) = int_0^h R(-w s) ds
         = [[sin(wh), 1 - cos(wh)], [-(1 - cos(wh)), sin(wh)]] / w   (-> h I as w -> 0).
A fix stamped at its acoustic measurement time t_m is carried from t_m to the control
step through the recorded velocities, so a delayed fix is used at the time it was
measured. Fixes far from their prediction are rejected (gate growing with the age of
the last accepted fix), except after `max_rejects` rejections in a row (re-acquisition);
an accepted fix is blended with its prediction by `fix_gain` (1: the fix as it is).

Plausibility (ours, safety.plausibility): a transponder cannot move in the world, and
the vehicle cannot move faster than safety.max_speed, so a fix stamped t_m may differ
from the last accepted fix of its transponder, carried to t_m with the measured
velocities, by at most
    |p - carry(p_last, t_m)| <= max_speed (t_m - t_fix) + 2 fix_noise
(the vehicle's unmeasured motion over the age, plus the error of either fix). A fix
beyond it is 'implausible': rejected, never taken by a re-acquisition; the allowance
grows with the age, so after a gap the true fixes are taken again.

`FixTracker` keeps the per-transponder estimates and a short velocity history; it is
the one stateful object of the core, owned by one controller (node or simulator).
"""

from collections import deque
import math
from typing import NamedTuple

from ..params import Usbl

HISTORY_S = 30.0  # [s] velocity history kept for delayed fixes
HISTORY_N = 8192  # samples at most (memory bounded whatever the input rate: at 100 Hz
#                   the whole 30 s; above 273 Hz less, older fixes hold the oldest sample)
TIME_EPS = 1e-9  # [s] times closer than this are the same instant (stamps are in ns)


def propagate(p, h: float, u: float, v: float, w: float):
    """Return a world-fixed point's body position p [m] after h [s] at constant u, v, w."""
    if h == 0.0:
        return (p[0], p[1])
    a = w * h
    c, s = math.cos(a), math.sin(a)
    if abs(a) > 1e-6:
        g11, g12 = s / w, (1.0 - c) / w
    else:  # series of sin(a)/w and (1 - cos a)/w
        g11, g12 = h * (1.0 - a * a / 6.0), h * (0.5 * a - a ** 3 / 24.0)
    # R(-a) = [[c, s], [-s, c]]; G = [[g11, g12], [-g12, g11]]
    return (c * p[0] + s * p[1] - (g11 * u + g12 * v),
            -s * p[0] + c * p[1] - (-g12 * u + g11 * v))


class Track(NamedTuple):
    """The estimate of one transponder."""

    t: float  # [s] time the position refers to
    p: tuple  # [m] body-frame position at t
    t_fix: float  # [s] stamp of the last accepted fix
    rejects: int = 0  # consecutive rejected fixes


class FixTracker:
    """Per-transponder estimates carried forward with the body velocity history."""

    def __init__(self, params: Usbl, safety=None):
        """Track fixes by params; safety: the Safety section (None: no plausibility)."""
        self.params = params
        self.safety = safety if safety is not None and safety.plausibility else None
        self.tracks = {}
        self.vel = deque(maxlen=HISTORY_N)  # (t [s], u, v, w), increasing t

    def add_velocity(self, t: float, u: float, v: float, w: float):
        """Record the body velocity measured at t [s] (held until the next sample)."""
        if self.vel and t <= self.vel[-1][0]:
            if t == self.vel[-1][0]:
                self.vel[-1] = (t, u, v, w)
            return
        self.vel.append((t, u, v, w))
        while len(self.vel) > 2 and self.vel[1][0] < t - HISTORY_S:
            self.vel.popleft()

    def carry(self, p, t0: float, t1: float):
        """Return p at t0 carried to t1 through the velocity history (t1 may be < t0)."""
        if abs(t1 - t0) < TIME_EPS or not self.params.propagate or not self.vel:
            return p
        lo, hi = min(t0, t1), max(t0, t1)
        t_n, u, v, w = self.vel[-1]
        if t_n <= lo:  # the whole interval after the newest sample: one piece
            return propagate(p, t1 - t0, u, v, w)
        segs = []  # constant-velocity pieces of [lo, hi], newest first
        end = hi
        for t_i, u, v, w in reversed(self.vel):  # usually only the last sample or two
            a = max(lo, t_i)
            if end > a:  # a sample at or after hi (newer than the interval) adds nothing
                segs.append((end - a, u, v, w))
                end = a
            if t_i <= lo:
                break
        if end > lo:  # before the oldest sample: hold the oldest velocity
            segs.append((end - lo, *self.vel[0][1:]))
        if t1 > t0:
            for h, u, v, w in reversed(segs):
                p = propagate(p, h, u, v, w)
        else:
            for h, u, v, w in segs:
                p = propagate(p, -h, u, v, w)
        return p

    def predict(self, side: str, t: float):
        """Return the predicted position of a transponder at t, or None if unknown."""
        tr = self.tracks.get(side)
        return None if tr is None else self.carry(tr.p, tr.t, t)

    def add_fix(self, side: str, t_m: float, p) -> str | None:
        """
        Take a fix stamped t_m [s]; return a rejection reason or None.

        The estimate is kept at t_m and carried forward at the next `advance`: only
        stamps, never the receive time, enter the propagation, so a node whose clock is
        not the stamps' (a bag replayed without /clock) tracks the same.

        Reasons: 'stamp_backwards' (older than the last accepted fix), 'implausible'
        (farther from the carried last fix than the vehicle could have moved: module
        docstring), 'gated' (too far from the prediction at t_m).
        """
        tr = self.tracks.get(side)
        par = self.params
        if tr is not None:
            if t_m < tr.t_fix:
                return 'stamp_backwards'
            if self.safety is not None and self.implausible(tr, t_m, p):
                return 'implausible'
            if par.gate > 0.0 and tr.rejects < par.max_rejects:
                q = self.carry(tr.p, tr.t, t_m)
                gate = par.gate + par.gate_growth * max(t_m - tr.t_fix, 0.0)
                if math.hypot(p[0] - q[0], p[1] - q[1]) > gate:
                    self.tracks[side] = Track(tr.t, tr.p, tr.t_fix, tr.rejects + 1)
                    return 'gated'
        if tr is not None and par.fix_gain < 1.0:  # blend with the prediction at t_m
            q = self.carry(tr.p, tr.t, t_m)
            k = par.fix_gain
            p = (q[0] + k * (p[0] - q[0]), q[1] + k * (p[1] - q[1]))
        self.tracks[side] = Track(t_m, (p[0], p[1]), t_m)
        return None

    def implausible(self, tr: Track, t_m: float, p) -> bool:
        """Tell whether fix p [m] at t_m [s] jumped beyond the plausible from track tr."""
        sf = self.safety
        q = self.carry(tr.p, tr.t, t_m)
        allowed = sf.max_speed * max(t_m - tr.t_fix, 0.0) + 2.0 * sf.fix_noise
        return math.hypot(p[0] - q[0], p[1] - q[1]) > allowed

    def advance(self, t: float):
        """Carry every estimate to time t [s]."""
        for side, tr in self.tracks.items():
            if t != tr.t:
                self.tracks[side] = Track(t, self.carry(tr.p, tr.t, t), tr.t_fix,
                                          tr.rejects)

    def age(self, side: str, t: float) -> float:
        """Return the time since the last accepted fix of a transponder [s] (inf: none)."""
        tr = self.tracks.get(side)
        return math.inf if tr is None else t - tr.t_fix
