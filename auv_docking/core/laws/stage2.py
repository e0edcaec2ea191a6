"""
Stage 2: the fully actuated adaptive law, eqs. (29)-(32), and the l_xd profile.

l_x = t_l^T S(1) t_r / L_t and l_y = (|t_l|^2 - |t_r|^2)/(2 L_t) (Sec. 3.2);
z6 = l - l_d, z7 = alpha_1, v_d2 = -R_a^T (l_d_dot - K5 z6), omega_d2 = K6 z7,
z8 = v - v_d2, z9 = w - omega_d2, with R_a = [[c, s], [-s, c]], c, s of alpha_1.

Derivatives the paper leaves out (ours). With l_dot = -R_a v, alpha_1_dot = -w and
d/dt rot(a) = a_dot S(1) rot(a), so d/dt R_a^T = -w S(1) R_a^T:
    v_d2_dot = -w S(1) v_d2 - R_a^T (l_d_ddot - K5 z6_dot),  z6_dot = -R_a v - l_d_dot,
    omega_d2_dot = -K6 w.
Both use measured quantities only (no v_dot), so the law has no algebraic loop.
"""

from dataclasses import dataclass
import math
from typing import NamedTuple

from .stage1 import alpha_1
from ..jit import jitable
from ..params import Stage2, Vehicle


@jitable
def profile_at(l0: float, t0: float, T: float, t: float):
    """Return (l_xd [m], l_xd_dot [m/s], l_xd_ddot [m/s^2]) of `Profile` at time t [s]."""
    r = (t - t0) / T
    if r <= 0.0:
        return l0, 0.0, 0.0
    if r >= 1.0:
        return 0.0, 0.0, 0.0
    s = r * r * r * (10.0 + r * (-15.0 + 6.0 * r))
    s1 = 30.0 * r * r * (1.0 - r) ** 2
    s2 = 60.0 * r * (1.0 - r) * (1.0 - 2.0 * r)
    return l0 * (1.0 - s), -l0 * s1 / T, -l0 * s2 / T ** 2


@jitable
def profile_duration(l0: float, g: Stage2) -> float:
    """Return the profile duration T = max(15 |l0| / (8 v_peak), t_min) [s]."""
    return max(15.0 * abs(l0) / (8.0 * g.v_peak), g.t_min)


@dataclass(frozen=True)
class Profile:
    """
    Smooth rest-to-rest l_xd(t) from l0 at t0 to 0 at t0 + T, held at 0 after (ours).

    Quintic (minimum-jerk) blend s(r) = 10 r^3 - 15 r^4 + 6 r^5, r = (t - t0)/T:
    l_xd = l0 (1 - s), so l_xd_dot and l_xd_ddot vanish at both ends. Its peak speed is
    (15/8)|l0|/T, so T = max(15 |l0| / (8 v_peak), t_min).
    """

    l0: float  # [m]
    t0: float  # [s]
    T: float  # [s]

    @staticmethod
    def start(l0: float, t0: float, g: Stage2) -> 'Profile':
        """Return the profile that starts at l0 [m] at time t0 [s] with the gains' v_peak."""
        return Profile(l0, t0, profile_duration(l0, g))

    def at(self, t: float):
        """Return (l_xd [m], l_xd_dot [m/s], l_xd_ddot [m/s^2]) at time t [s]."""
        return profile_at(self.l0, self.t0, self.T, t)


class Stage2Terms(NamedTuple):
    """Error variables, commands and adaptation rates of stage 2."""

    l_x: float  # [m]
    l_y: float  # [m]
    alpha_1: float  # [rad]
    z6: tuple  # [m]
    z7: float  # [rad]
    z8: tuple  # [m/s]
    z9: float  # [rad/s]
    v_d2: tuple  # [m/s]
    omega_d2: float  # [rad/s]
    v_d2_dot: tuple  # [m/s^2]
    omega_d2_dot: float  # [rad/s^2]
    tau_u: float  # [N] eq. (29)
    tau_v: float  # [N] eq. (29)
    tau_w: float  # [N m] eq. (30)
    psi_hat_v_dot: tuple  # eq. (31)
    psi_hat_w_dot: tuple  # eq. (32)


@jitable
def distances(t_l, t_r):
    """Return (l_x, l_y) [m] of Section 3.2 from the body-frame fixes."""
    L_t = math.hypot(t_l[0] - t_r[0], t_l[1] - t_r[1])
    l_x = (t_l[1] * t_r[0] - t_l[0] * t_r[1]) / L_t
    l_y = (t_l[0] ** 2 + t_l[1] ** 2 - t_r[0] ** 2 - t_r[1] ** 2) / (2.0 * L_t)
    return l_x, l_y


class Stage2Refs(NamedTuple):
    """The stage-2 references and errors (module docstring), before the commands."""

    v_d2: tuple  # [m/s] desired velocity
    v_d2_dot: tuple  # [m/s^2]
    omega_d2: float  # [rad/s] desired turn rate
    omega_d2_dot: float  # [rad/s^2]
    z6: tuple  # [m] l - l_d
    rz6: tuple  # [m] R_a^T z6
    z7: float  # [rad] alpha_1
    z8: tuple  # [m/s] v - v_d2
    z9: float  # [rad/s] w - omega_d2
    l_x: float  # [m] Sec. 3.2
    l_y: float  # [m]
    alpha_1: float  # [rad]


@jitable(inline='always')
def references(t_l, t_r, u: float, v: float, w: float, l_d, g: Stage2) -> Stage2Refs:
    """
    Return z6, z7, v_d2, omega_d2, their derivatives, z8, z9 and R_a^T z6 (Sec. 3.2).

    u, v [m/s], w [rad/s]: the body velocity the law sees (over ground); l_d = (l_xd,
    l_xd_dot, l_xd_ddot). Shared by eqs. (29)-(32) and core.laws.current's compensated law.
    """
    l_x, l_y = distances(t_l, t_r)
    a1 = alpha_1(t_l, t_r)
    c, s = math.cos(a1), math.sin(a1)
    l_xd, l_xd_dot, l_xd_ddot = l_d
    z6 = (l_x - l_xd, l_y)
    z7 = a1
    ax, ay = l_xd_dot - g.K5 * z6[0], -g.K5 * z6[1]
    v_d2 = (-(c * ax - s * ay), -(s * ax + c * ay))
    omega_d2 = g.K6 * z7
    z6_dot = (-(c * u + s * v) - l_xd_dot, -(-s * u + c * v))
    bx, by = l_xd_ddot - g.K5 * z6_dot[0], -g.K5 * z6_dot[1]
    v_d2_dot = (w * v_d2[1] - (c * bx - s * by), -w * v_d2[0] - (s * bx + c * by))
    omega_d2_dot = -g.K6 * w
    z8 = (u - v_d2[0], v - v_d2[1])
    z9 = w - omega_d2
    rz6 = (c * z6[0] - s * z6[1], s * z6[0] + c * z6[1])
    return Stage2Refs(v_d2, v_d2_dot, omega_d2, omega_d2_dot, z6, rz6, z7, z8, z9, l_x, l_y,
                      a1)


@jitable
def stage2_law(t_l, t_r, u: float, v: float, w: float, psi_hat_v, psi_hat_w, l_d,
               g: Stage2, veh: Vehicle) -> Stage2Terms:
    """
    Return the stage-2 commands (29)-(30) and estimate rates (31)-(32).

    psi_hat_v = [D_u, D_u|u|, D_v, D_v|v|] and psi_hat_w = [D_w, D_w|w|] estimates;
    l_d = (l_xd, l_xd_dot, l_xd_ddot) from the profile. The paper's law is
    `stage2_law_c` in still water (c_b = 0: nu_r = nu, the current terms vanish; the
    same floats, since x - 0 = x and x + 0 * y = x).
    """
    return stage2_law_c(t_l, t_r, u, v, w, (0.0, 0.0), psi_hat_v, psi_hat_w, l_d, g, veh)


@jitable
def stage2_law_c(t_l, t_r, u: float, v: float, w: float, cb, psi_hat_v, psi_hat_w, l_d,
                 g: Stage2, veh: Vehicle) -> Stage2Terms:
    """
    Return the stage-2 terms, eqs. (29)-(32), with the current c_b (body) compensated.

    u, v: over-ground body velocity [m/s]; cb: the current in the body frame [m/s]
    (core.laws.current); damping cancellation and the regressor of (31) on
    nu_r = nu - c_b, plus -M S(w) c_b (the current's turn in the body frame).
    """
    r = references(t_l, t_r, u, v, w, l_d, g)
    z8, z9, v_d2_dot, rz6 = r.z8, r.z9, r.v_d2_dot, r.rz6
    ur, vr = u - cb[0], v - cb[1]
    # eq. (29) on nu_r: S(w) M nu_r - M S(w) c_b + phi_v^T psi_hat_v
    #                   + M [v_d2_dot + R_a^T z6 - K7 z8]
    tau_u = (-w * veh.M_v * vr + psi_hat_v[0] * ur + psi_hat_v[1] * abs(ur) * ur
             - veh.M_u * w * cb[1] + veh.M_u * (v_d2_dot[0] + rz6[0] - g.K7 * z8[0]))
    tau_v = (w * veh.M_u * ur + psi_hat_v[2] * vr + psi_hat_v[3] * abs(vr) * vr
             + veh.M_v * w * cb[0] + veh.M_v * (v_d2_dot[1] + rz6[1] - g.K7 * z8[1]))
    # eq. (30)
    tau_w = (psi_hat_w[0] * w + psi_hat_w[1] * abs(w) * w
             + veh.J * (r.omega_d2_dot + r.z7 - g.K8 * z9))
    # eqs. (31)-(32) with adaptation gain gamma (1 = paper), regressor phi_v(nu_r)
    ex, ey = g.adaptation_gain * z8[0] / veh.M_u, g.adaptation_gain * z8[1] / veh.M_v
    ez = g.adaptation_gain * z9 / veh.J
    psi_v_dot = (-ur * ex, -abs(ur) * ur * ex, -vr * ey, -abs(vr) * vr * ey)
    psi_w_dot = (-w * ez, -abs(w) * w * ez)
    return Stage2Terms(r.l_x, r.l_y, r.alpha_1, r.z6, r.z7, z8, z9, r.v_d2, r.omega_d2,
                       v_d2_dot, r.omega_d2_dot, tau_u, tau_v, tau_w, psi_v_dot, psi_w_dot)


def initial_estimates(psi_v, psi_w, offset: float):
    """Return (psi_hat_v, psi_hat_w) = (1 + offset) times the true coefficients (Sec. 4)."""
    k = 1.0 + offset
    return tuple(k * p for p in psi_v), tuple(k * p for p in psi_w)


def lyapunov_v5(terms: Stage2Terms, psi_v, psi_w, psi_hat_v, psi_hat_w, gamma: float = 1.0):
    """Return V5 = |z6|^2/2 + z7^2/2 + |z8|^2/2 + z9^2/2 + |psi_tilde|^2/(2 gamma)."""
    e = sum((a - b) ** 2 for a, b in zip(psi_v, psi_hat_v))
    e += sum((a - b) ** 2 for a, b in zip(psi_w, psi_hat_w))
    return 0.5 * (terms.z6[0] ** 2 + terms.z6[1] ** 2 + terms.z7 ** 2 + terms.z8[0] ** 2
                  + terms.z8[1] ** 2 + terms.z9 ** 2 + e / gamma)


def v5_dot_paper(terms: Stage2Terms, g: Stage2) -> float:
    """Return V5_dot as eq. (33) predicts."""
    return -(g.K5 * (terms.z6[0] ** 2 + terms.z6[1] ** 2) + g.K6 * terms.z7 ** 2
             + g.K7 * (terms.z8[0] ** 2 + terms.z8[1] ** 2) + g.K8 * terms.z9 ** 2)
