"""
Actuation: per-axis saturation and the first-order low-pass filter of Section 4.

The filter (unit gain, cut-off w_c [rad/s]) acts in stage 2 only, as in the paper.
Its place relative to the saturation is a parameter (the paper does not say):
'saturate_then_filter' y_dot = w_c (sat(x) - y), applied y; 'filter_then_saturate'
y_dot = w_c (x - y), applied sat(y).
"""

import math

from ..jit import is_choice, jitable
from ..params import Actuation


@jitable
def limits(a: Actuation):
    """Return the per-axis saturation bounds as a tuple [N, N, N m]."""
    return (a.tau_u_max, a.tau_v_max, a.tau_w_max)


@jitable
def saturate(tau, lim):
    """Clip each axis of tau to +-lim."""
    a, b, c = tau
    la, lb, lc = lim
    return (la if a > la else (-la if a < -la else a),
            lb if b > lb else (-lb if b < -lb else b),
            lc if c > lc else (-lc if c < -lc else c))


@jitable
def filter_input(tau_cmd, a: Actuation):
    """Return what enters the filter for a commanded tau."""
    if is_choice(a.filter_order, 'saturate_then_filter'):
        return saturate(tau_cmd, limits(a))
    return tau_cmd


@jitable
def applied(tau_cmd, y, filtering: bool, a: Actuation):
    """Return the applied tau for command tau_cmd and filter state y."""
    if not filtering:
        return saturate(tau_cmd, (a.tau_u_max, a.tau_v_max, a.tau_w_max))
    return y if is_choice(a.filter_order, 'saturate_then_filter') else saturate(y, limits(a))


@jitable
def filter_rate(tau_cmd, y, a: Actuation):
    """Return y_dot = w_c (input - y) of the continuous filter."""
    x = filter_input(tau_cmd, a)
    wc = a.filter_cutoff
    return (wc * (x[0] - y[0]), wc * (x[1] - y[1]), wc * (x[2] - y[2]))


@jitable
def hold_gain(x: float) -> float:
    """Return 1 - exp(-x): the gain of a first-order low-pass over x = h / T (input held)."""
    return 1.0 - math.exp(-x)


@jitable
def low_pass(y: float, u: float, g: float) -> float:
    """Return y + g (u - y): a first-order low-pass at y after a step of gain g (hold_gain)."""
    return y + g * (u - y)


@jitable
def filter_step(tau_cmd, y, dt: float, a: Actuation):
    """Return the filter state after dt [s] with the input held (exact discretisation)."""
    x = filter_input(tau_cmd, a)
    k = hold_gain(a.filter_cutoff * dt)
    return low_pass(y[0], x[0], k), low_pass(y[1], x[1], k), low_pass(y[2], x[2], k)


@jitable
def plant_wrench(tau, plant):
    """
    Return the wrench the plant's thrusters give for the applied tau (a params.Plant).

    With the controller's limits (no truth of them) tau is within them already, as it is.
    """
    if plant.clip:
        return saturate(tau, limits(plant.actuation))
    return tau
