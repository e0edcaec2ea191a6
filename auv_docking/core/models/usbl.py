"""
USBL measurement model (Sec. 2.1), the Section 2.3 suite, and Section 4's sensor noise.

t_l = R^T (I_t_l - p), t_r = R^T (I_t_r - p): transponders in the body frame [m].
Section 2.3: t_s = (t_l + t_r)/2, d = S(1)(t_l - t_r)/|S(1)(t_l - t_r)|, and back
t_l = t_s - (L_t/2) S(1) d, t_r = t_s + (L_t/2) S(1) d.
"""

import math
from typing import NamedTuple

import numpy as np

from .ocean import current_at
from ..geometry import world_to_body
from ..jit import is_choice, jitable
from ..params import Noise, Scenario, Station

# Columns of a noise table row.
N_TL, N_TR, N_U, N_V, N_W, N_PSI = 0, 2, 4, 5, 6, 7
NOISE_COLS = 8


class Measurement(NamedTuple):
    """What the controller sees: transponder fixes and body velocities (over ground)."""

    t_l: tuple  # [m] left transponder, body frame
    t_r: tuple  # [m] right transponder, body frame
    u: float  # [m/s]
    v: float  # [m/s]
    w: float  # [rad/s]


@jitable
def baseline(station: Station) -> float:
    """Return L_t = |I_t_l - I_t_r| [m]."""
    return math.hypot(station.t_l[0] - station.t_r[0], station.t_l[1] - station.t_r[1])


@jitable
def dock_position(station: Station):
    """Return the docking position I_t_s = (I_t_l + I_t_r)/2 [m], Section 2.3."""
    return (0.5 * (station.t_l[0] + station.t_r[0]), 0.5 * (station.t_l[1] + station.t_r[1]))


@jitable
def direction_of_arrival(station: Station):
    """Return I_d = S(1)(I_t_l - I_t_r)/|.|, the world direction of arrival, Section 2.3."""
    dx, dy = station.t_l[0] - station.t_r[0], station.t_l[1] - station.t_r[1]
    n = math.hypot(dx, dy)
    return (-dy / n, dx / n)


def transponders_body(p, psi: float, station: Station):
    """Return (t_l, t_r), the transponders in the body frame for pose (p, psi)."""
    return world_to_body(station.t_l, p, psi), world_to_body(station.t_r, p, psi)


@jitable
def to_single(t_l, t_r):
    """Return (t_s, d) of Section 2.3 from the two transponder fixes."""
    t_s = (0.5 * (t_l[0] + t_r[0]), 0.5 * (t_l[1] + t_r[1]))
    dx, dy = t_l[0] - t_r[0], t_l[1] - t_r[1]
    n = math.hypot(dx, dy)
    if n == 0.0:
        raise ValueError('coincident transponder fixes: the direction d is undefined')
    return t_s, (-dy / n, dx / n)


@jitable
def from_single(t_s, d, L_t: float):
    """
    Return (t_l, t_r) from one transponder t_s and the body direction of arrival d.

    t_l = t_s - (L_t/2) S(1) d and t_r = t_s + (L_t/2) S(1) d, with S(1) d = [-d_y, d_x].
    """
    h = 0.5 * L_t
    return (t_s[0] + h * d[1], t_s[1] - h * d[0]), (t_s[0] - h * d[1], t_s[1] + h * d[0])


@jitable
def range_to_dock(t_l, t_r) -> float:
    """Return |t_s| [m], the range from the vehicle to the docking position."""
    return math.hypot(0.5 * (t_l[0] + t_r[0]), 0.5 * (t_l[1] + t_r[1]))


def noise_table(noise: Noise, t_max: float) -> np.ndarray:
    """
    Return the held noise samples, one row per 1/rate_hz from t = 0 to t_max.

    Columns: t_l (2), t_r (2) [m], u, v [m/s], w [rad/s], heading [rad]; all zero when
    noise is disabled. Gaussian, zero mean, stds of Section 4, seeded.
    """
    n = int(math.ceil(t_max * noise.rate_hz)) + 2
    table = np.zeros((n, NOISE_COLS))
    if not noise.enabled:
        return table
    rng = np.random.default_rng(noise.seed)
    std = np.array([noise.usbl_std] * 4 + [noise.velocity_std] * 2
                   + [math.radians(noise.yaw_rate_std_deg), math.radians(noise.heading_std_deg)])
    return rng.standard_normal((n, NOISE_COLS)) * std


@jitable(inline='always')
def noise_index(table: np.ndarray, t: float, rate_hz: float) -> int:
    """Return the row of the noise sample held at time t [s] (zero-order hold at rate_hz)."""
    return min(int(t * rate_hz + 1e-9), table.shape[0] - 1)


@jitable(inline='always')
def noise_row(table: np.ndarray, t: float, rate_hz: float):
    """Return the noise sample held at time t [s] (zero-order hold at rate_hz)."""
    return table[noise_index(table, t, rate_hz)]


@jitable(inline='always')
def noise_sample(table: np.ndarray, t: float, rate_hz: float):
    """
    Return `noise_row` as a tuple of its NOISE_COLS numbers, as Python floats.

    A tuple of floats, not an array view nor numpy scalars (docs/design.md, "The
    compiled kernel").
    """
    k = noise_index(table, t, rate_hz)
    return (float(table[k, 0]), float(table[k, 1]), float(table[k, 2]), float(table[k, 3]),
            float(table[k, 4]), float(table[k, 5]), float(table[k, 6]), float(table[k, 7]))


@jitable
def measure(x, s: Scenario, nz=None, t: float = 0.0) -> Measurement:
    """
    Return the measurement for true state x with noise row nz (None: noise-free) at t [s].

    Velocities are over ground (DVL bottom track): water-relative velocity plus the
    current in body axes. With the Section 2.3 suite, t_s is measured and d comes from
    the known I_d and the (noisy) heading.
    """
    p, psi = (x[0], x[1]), x[2]
    c, sn = math.cos(psi), math.sin(psi)
    cx, cy = current_at(s.current, t)  # the plant's truth (core.models.ocean)
    u = x[3] + c * cx + sn * cy  # + R^T V_c
    v = x[4] - sn * cx + c * cy
    w = x[5]
    t_l = world_to_body(s.station.t_l, p, psi)
    t_r = world_to_body(s.station.t_r, p, psi)
    if is_choice(s.station.suite, 'transponder_and_direction'):
        t_s, _ = to_single(t_l, t_r)
        if nz is not None:
            t_s = (t_s[0] + nz[N_TL], t_s[1] + nz[N_TL + 1])
            psi = psi + nz[N_PSI]
        d_w = direction_of_arrival(s.station)
        d = world_to_body(d_w, (0.0, 0.0), psi)
        t_l, t_r = from_single(t_s, d, baseline(s.station))
    elif nz is not None:
        t_l = (t_l[0] + nz[N_TL], t_l[1] + nz[N_TL + 1])
        t_r = (t_r[0] + nz[N_TR], t_r[1] + nz[N_TR + 1])
    if nz is not None:
        u, v, w = u + nz[N_U], v + nz[N_V], w + nz[N_W]
    return Measurement(t_l, t_r, u, v, w)
