"""
The docking scene in the station (world) frame: what Fig. 4 and docking/markers draw.

All in the scenario's world frame (x, y [m], the frame of station.t_l, station.t_r,
Section 2): the transponders, the docking path (the half-line from the dock I_t_s
along the direction of arrival I_d, Section 2.3, which the vehicle follows inwards
in stage 2, l_y = 0), the switch circle (radius supervisor.switch_range around the
dock), and the vehicle pose recovered from one pair of body-frame fixes.
"""

import math

import numpy as np

from .usbl import direction_of_arrival, dock_position


def switch_circle(station, radius: float, n: int = 73) -> np.ndarray:
    """Return n points (n x 2) [m] of the closed circle of radius [m] around the dock."""
    cx, cy = dock_position(station)
    a = np.linspace(0.0, 2.0 * math.pi, n)
    return np.column_stack([cx + radius * np.cos(a), cy + radius * np.sin(a)])


def docking_path(station, length: float) -> np.ndarray:
    """Return the docking path (2 x 2) [m]: from length [m] out along I_d to the dock."""
    cx, cy = dock_position(station)
    dx, dy = direction_of_arrival(station)
    return np.array([[cx + length * dx, cy + length * dy], [cx, cy]])


def transponders(station) -> np.ndarray:
    """Return the transponders t_l, t_r (2 x 2) [m], world frame."""
    return np.array([station.t_l, station.t_r], dtype=float)


def pose_from_fixes(t_l, t_r, station):
    """
    Return the vehicle pose (x [m], y [m], psi [rad]) from body-frame fixes t_l, t_r [m].

    Ours (the controller never needs it): the body baseline d_b = t_l - t_r is the world
    baseline d_w rotated by -psi, so psi is the angle that turns d_b onto d_w, one atan2
    of (d_b x d_w, d_b . d_w), already in (-pi, pi]: no wrap; the body midpoint is
    R(psi)^T (I_t_s - p), so p = I_t_s - R(psi) (t_l + t_r)/2. Works on scalars (one fix
    pair, shape (2,)) and on arrays of pairs (shape (n, 2)).
    """
    t_l, t_r = np.asarray(t_l, dtype=float), np.asarray(t_r, dtype=float)
    (lx, ly), (rx, ry) = station.t_l, station.t_r
    d_b = t_l - t_r
    wx, wy = lx - rx, ly - ry
    psi = np.arctan2(d_b[..., 0] * wy - d_b[..., 1] * wx, d_b[..., 0] * wx + d_b[..., 1] * wy)
    mid = 0.5 * (t_l + t_r)
    c, s = np.cos(psi), np.sin(psi)
    x = 0.5 * (lx + rx) - (c * mid[..., 0] - s * mid[..., 1])
    y = 0.5 * (ly + ry) - (s * mid[..., 0] + c * mid[..., 1])
    return x, y, psi


def pose_of_pair(t_l, t_r, station) -> tuple:
    """
    Return pose_from_fixes of one fix pair as floats (x [m], y [m], psi [rad]), math only.

    The same formula on scalars, bit for bit (for ros/markers' trail sampling, without
    numpy's per-call work on 2-vectors). The trigonometry stays numpy's (math.cos and
    numpy's differ in the last bit at times).
    """
    (lx, ly), (rx, ry) = station.t_l, station.t_r
    bx, by = float(t_l[0]) - float(t_r[0]), float(t_l[1]) - float(t_r[1])
    wx, wy = float(lx) - float(rx), float(ly) - float(ry)
    psi = float(np.arctan2(bx * wy - by * wx, bx * wx + by * wy))
    mx = 0.5 * (float(t_l[0]) + float(t_r[0]))
    my = 0.5 * (float(t_l[1]) + float(t_r[1]))
    c, s = float(np.cos(psi)), float(np.sin(psi))
    return (0.5 * (float(lx) + float(rx)) - (c * mx - s * my),
            0.5 * (float(ly) + float(ry)) - (s * mx + c * my), psi)


def arrow_points(x, y, n: int = 12):
    """Return indices of n points spread evenly by arc length along the path (x, y)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 2:
        return np.zeros(0, dtype=int)
    idx = np.flatnonzero(ok)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x[idx]), np.diff(y[idx])))])
    if s[-1] <= 0.0:
        return idx[:1]
    want = np.linspace(0.0, s[-1], n + 2)[1:-1]
    return idx[np.unique(np.searchsorted(s, want))]


class Trail:
    """
    The vehicle trail for docking/markers: at most `size` points, one per `spacing` [m].

    A fixed ring buffer (no growth): a new point is kept only when it lies at least
    spacing from the last one kept; the oldest is dropped when full.
    """

    def __init__(self, size: int = 2000, spacing: float = 0.5):
        """Make an empty trail of at most size points (size >= 2), spacing [m] > 0."""
        if size < 2 or not spacing > 0.0:
            raise ValueError(f'trail: size {size} must be >= 2, spacing {spacing} > 0')
        self.buf = np.full((size, 2), np.nan)
        self.n = 0  # points kept so far (may exceed size: a ring)
        self.spacing = spacing

    def add(self, x: float, y: float) -> bool:
        """Keep (x, y) [m] if it is spacing from the last kept point; return whether kept."""
        if not (math.isfinite(x) and math.isfinite(y)):
            return False
        size = len(self.buf)
        if self.n:
            lx, ly = self.buf[(self.n - 1) % size]
            if math.hypot(x - lx, y - ly) < self.spacing:
                return False
        self.buf[self.n % size] = (x, y)
        self.n += 1
        return True

    def points(self) -> np.ndarray:
        """Return the kept points, oldest first: an array (k x 2) [m]."""
        size = len(self.buf)
        if self.n <= size:
            return self.buf[:self.n].copy()
        k = self.n % size
        return np.concatenate([self.buf[k:], self.buf[:k]])
