"""
Docking from anywhere (ours): a homing leg on a virtual station, then the paper.

The paper's stage-1 law steers onto the docking line in the fixed docking direction,
whether the dock lies ahead or behind. Mode 'anywhere' adds one leg before it. Station
frame: a = distance ahead of the dock along the approach path (= l_x), b = l_y.

Homing (stage 'homing') runs the unchanged `stage1_law` on the fixes of a virtual
station: the real one turned by 180 deg and moved `lateral_offset` w to the vehicle's
side sigma = sign(l_y), which follows the fixes for the first `side_settle` seconds
(while the station observer's running mean settles, core.laws.observer) and is then fixed
for good. Its docking path is the line
b = sigma w travelled towards +a: the vehicle passes beside the station, never across
the transponder baseline, and leaves it behind. With n = (t_l - t_r)/L_t the virtual
fixes are t_l' = t_r - sigma w n, t_r' = t_l - sigma w n (swapping the transponders
turns the docking direction -S(1)(t_l - t_r) by 180 deg; l_y = t_s^T n > 0 puts the
vehicle on the -n side, so subtracting sigma w n shifts the line to the vehicle's side).
The virtual station is fixed in the world, so eqs. (5)-(16) hold as they are,
feed-forward included.

Hand-over to stage 1 (one-shot) when the low-passed l_x, l_x_bar_dot = k (l_x - l_x_bar),
l_x_bar(0) = 0, reaches `staging_distance` while the low-passed lateral distance,
l_y_bar_dot = k (|l_y| - l_y_bar), l_y_bar(0) = |l_y| of the first fix, is within
`handover_lateral` (> w). A vehicle that starts far ahead *and* far aside first homes
onto the line b = sigma w (moving away from the station), then hands over; l_x_bar
starting at 0 never hands over at t = 0 on one fix, and there is no hand-over while
the side is still settling. Everything uses the body-frame fixes and the body
velocities only. Why each rule: docs/anywhere.md (The design).
"""

import math

from .actuation import hold_gain, low_pass
from .stage1 import stage1_law
from .stage2 import distances
from ..jit import jitable


@jitable
def choose_side(t_l, t_r) -> float:
    """Return sigma = +1 or -1, the side of the docking path the vehicle is on (l_y sign)."""
    _, l_y = distances(t_l, t_r)
    return 1.0 if l_y >= 0.0 else -1.0


@jitable
def virtual_fixes(t_l, t_r, side: float, w_off: float):
    """Return the fixes (t_l', t_r') [m] of the homing leg's virtual station, body frame."""
    dx, dy = t_l[0] - t_r[0], t_l[1] - t_r[1]
    k = -side * w_off / math.hypot(dx, dy)  # l_y > 0: the vehicle is on the -n side
    return (t_r[0] + k * dx, t_r[1] + k * dy), (t_l[0] + k * dx, t_l[1] + k * dy)


@jitable
def homing_law(t_l, t_r, u: float, v: float, w: float, side: float, g1, veh, ap):
    """Return the Stage1Terms of the unchanged stage-1 law on the virtual station."""
    vl, vr = virtual_fixes(t_l, t_r, side, ap.lateral_offset)
    return stage1_law(vl, vr, u, v, w, g1, veh)


@jitable
def l_bar_rates(t_l, t_r, l_x_bar: float, l_y_bar: float, ap):
    """Return d/dt (l_x_bar, l_y_bar) = k (l_x - l_x_bar, |l_y| - l_y_bar) [m/s]."""
    l_x, l_y = distances(t_l, t_r)
    return ap.lx_filter_rate * (l_x - l_x_bar), ap.lx_filter_rate * (abs(l_y) - l_y_bar)


@jitable
def l_bar_step(t_l, t_r, l_x_bar: float, l_y_bar: float, dt: float, ap):
    """Return (l_x_bar, l_y_bar) [m] after dt [s] with the fix held (exact discretisation)."""
    l_x, l_y = distances(t_l, t_r)
    g = hold_gain(ap.lx_filter_rate * dt)
    return low_pass(l_x_bar, l_x, g), low_pass(l_y_bar, abs(l_y), g)


@jitable
def hand_over(l_x_bar: float, l_y_bar: float, ap) -> bool:
    """Return whether homing ends: l_x_bar >= staging_distance, l_y_bar <= lateral [m]."""
    return l_x_bar >= ap.staging_distance and l_y_bar <= ap.handover_lateral
