"""
Station observer (ours): the transponder fixes filtered through the vehicle's kinematics.

Why: docs/anywhere.md (The station observer). The station is rigid and fixed in the
world, so seen from the body its midpoint t_s = (t_l + t_r)/2 moves as
    t_s_dot = -S(w) t_s - v                 (as each transponder, core.models.fixes)
and its baseline t_l - t_r = L_t (cos b, sin b) only turns:  b_dot = -w.
A constant-gain observer on these exact kinematics, fed with the latest fixes
(t_s_m, b_m), body velocities (u, v, w) and the known baseline L_t:
    c_dot = -S(w) c - v + k_c (t_s_m - c)
    b_dot = -w + k_b wrap(b_m - b)
    t_l = c + (L_t/2) e(b),  t_r = c - (L_t/2) e(b),  e(b) = (cos b, sin b).
With exact fixes and velocities the errors obey e_c_dot = -S(w) e_c - k_c e_c and
e_b_dot = -k_b e_b (|e_b| < pi): they decay at k_c and k_b and stay zero from an exact
start, so noise-free runs do not change. With noise the midpoint averages over about
1/k_c seconds and the bearing over 1/k_b seconds, while the velocities carry the
estimate between fixes (no lag from the motion). Only the USBL fixes and the body
velocities are used, as by the laws themselves.

Start: the gain is that of the running mean of the fixes since the start,
k(tau) = max(k, 1 / (tau + TAU0)) at tau seconds after it (the first fix counting as
TAU0 of fixes), and k from 1/k - TAU0 on.

A rate of 0 leaves that part as measured; both 0 (the default) is the paper (off).
Continuous mode integrates (c, b) with the plant (core.sim.loop); the discrete
controller (controller.step) propagates (c, b) exactly over its period h with the
velocity averaged over the period, then blends with g = 1 - exp(-k(tau) h), the exact
solution of the correction for a fix held over h.
"""

import math
from typing import NamedTuple

from .actuation import hold_gain, low_pass
from ..geometry import wrap_angle
from ..jit import jitable
from ..models.fixes import propagate
from ..models.usbl import from_single, Measurement

TAU0 = 0.1  # [s] weight of the first fix in the running mean of the start


class Memory(NamedTuple):
    """What the discrete observer (controller.observe) keeps from one step to the next."""

    t: float  # [s] time of its last step
    state: tuple  # (c_x, c_y [m], b [rad]) at t
    vel: tuple  # (u, v [m/s], w [rad/s]) seen at t
    t_start: float  # [s] when it last started from the fixes


@jitable
def enabled(usbl) -> bool:
    """Return whether the observer runs (usbl: the usbl parameter section)."""
    return usbl.observer_rate > 0.0 or usbl.observer_bearing_rate > 0.0


@jitable
def gain(k: float, tau: float) -> float:
    """Return the observer gain k(tau) = max(k, 1/(tau + TAU0)) [1/s] tau [s] after start."""
    return max(k, 1.0 / (max(tau, 0.0) + TAU0))


@jitable
def from_fixes(t_l, t_r):
    """Return the observer state (c_x, c_y, b) of a pair of fixes [m]."""
    return (0.5 * (t_l[0] + t_r[0]), 0.5 * (t_l[1] + t_r[1]),
            math.atan2(t_l[1] - t_r[1], t_l[0] - t_r[0]))


@jitable
def estimate(o, m, usbl, L_t: float):
    """
    Return the Measurement the laws see: the observer's fixes, m's velocities.

    o = (c_x, c_y, b); a part whose rate is 0 is taken from the fixes of m as they are.
    """
    if usbl.observer_rate > 0.0:
        cx, cy = o[0], o[1]
    else:
        cx, cy = 0.5 * (m.t_l[0] + m.t_r[0]), 0.5 * (m.t_l[1] + m.t_r[1])
    if usbl.observer_bearing_rate > 0.0:
        b = o[2]
    else:
        b = math.atan2(m.t_l[1] - m.t_r[1], m.t_l[0] - m.t_r[0])
    # direction of arrival d = S(1) e(b) = (-sin b, cos b): t_l, t_r = c +- (L_t/2) e(b)
    t_l, t_r = from_single((cx, cy), (-math.sin(b), math.cos(b)), L_t)
    return Measurement(t_l, t_r, m.u, m.v, m.w)


@jitable
def rates(o, m, tau: float, usbl):
    """Return (c_x_dot, c_y_dot, b_dot) at tau [s] after the start; fixes, velocities m."""
    s = from_fixes(m.t_l, m.t_r)
    kc, kb = gain(usbl.observer_rate, tau), gain(usbl.observer_bearing_rate, tau)
    # -S(w) c = (w c_y, -w c_x)
    return (m.w * o[1] - m.u + kc * (s[0] - o[0]),
            -m.w * o[0] - m.v + kc * (s[1] - o[1]),
            -m.w + kb * wrap_angle(s[2] - o[2]))


def step(o, m, h: float, vel, tau: float, usbl):
    """
    Return the observer state after a period of h [s] ending with the fixes of m.

    vel = (u, v, w) at the start of the period; the propagation uses the average of it
    and m's velocities (second order in h). tau [s]: time since the start at the end of
    the period.
    """
    ua, va, wa = 0.5 * (vel[0] + m.u), 0.5 * (vel[1] + m.v), 0.5 * (vel[2] + m.w)
    cx, cy = propagate((o[0], o[1]), h, ua, va, wa)
    b = o[2] - wa * h
    s = from_fixes(m.t_l, m.t_r)
    gc = hold_gain(gain(usbl.observer_rate, tau) * h)
    gb = hold_gain(gain(usbl.observer_bearing_rate, tau) * h)
    return (low_pass(cx, s[0], gc), low_pass(cy, s[1], gc),
            wrap_angle(b + gb * wrap_angle(s[2] - b)))
