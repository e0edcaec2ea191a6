"""
Stage 1: the underactuated initial docking law, eqs. (4)-(15) of the paper.

Inputs are the body-frame fixes t_l, t_r [m] and body velocities u, v [m/s], w [rad/s].
delta = t_l - t_r, L_t = |delta| (measured, so that |v_d| = V_d holds exactly).
The commands are tau_u [N] (eq. (9)) and tau_w [N m] (eq. (15)); tau_v = 0.
"""

import math
from typing import NamedTuple

from ..jit import jitable
from ..params import Stage1, Vehicle


class Stage1Terms(NamedTuple):
    """Error variables and commands of stage 1 (names as in the paper)."""

    z1: float  # [m^2] eq. (4)
    z2: float  # [m/s] eq. (7)
    z3: tuple  # [m/s] eq. (8)
    z4: float  # [rad/s] eq. (12)
    v_d: tuple  # [m/s] eq. (5)
    v_d_dot: tuple  # [m/s^2] eq. (6)
    omega_d: float  # [rad/s] eq. (11)
    omega_d_dot: float  # [rad/s^2] expression after eq. (14)
    tau_u: float  # [N] eq. (9)
    tau_w: float  # [N m] eq. (15)


@jitable
def stage1_law(t_l, t_r, u: float, v: float, w: float, g: Stage1, veh: Vehicle) -> Stage1Terms:
    """
    Return the stage-1 commands and error variables, eqs. (4)-(15).

    g and veh are the dataclasses or their `jit.as_tuple` NamedTuples (compiled code).
    """
    dx, dy = t_l[0] - t_r[0], t_l[1] - t_r[1]
    L_t = math.hypot(dx, dy)
    K1, V_d = g.K1, g.V_d
    # z1 = |t_l|^2 - |t_r|^2, eq. (4)
    z1 = t_l[0] ** 2 + t_l[1] ** 2 - t_r[0] ** 2 - t_r[1] ** 2
    q = 1.0 + K1 * K1 * z1 * z1
    sq = math.sqrt(q)
    # v_d = V_d/(L_t sqrt(q)) (K1 z1 delta - S(1) delta), S(1) delta = [-dy, dx], eq. (5)
    k = V_d / (L_t * sq)
    vdx = k * (K1 * z1 * dx + dy)
    vdy = k * (K1 * z1 * dy - dx)
    dTv = dx * u + dy * v  # delta^T v
    # eq. (6): v_d_dot = -(w + 2 K1 delta^T v / q) S(1) v_d
    a = w + 2.0 * K1 * dTv / q
    vd_dot = (a * vdy, -a * vdx)
    z2 = u - V_d  # eq. (7)
    z3 = (vdx - V_d, vdy)  # eq. (8)
    # eq. (11)
    omega_d = -2.0 * K1 * dTv / q + g.K3 * vdy
    z4 = w - omega_d  # eq. (12)
    du = veh.D_u + veh.D_uu * abs(u)
    dv = veh.D_v + veh.D_vv * abs(v)
    dw = veh.D_w + veh.D_ww * abs(w)
    # eq. (9); the cancellation term is written M_v v w so z2_dot = -K2 z2 holds for the
    # plant eq. (3) with any M; it is the printed M_u v w for Table I (M_u = M_v).
    tau_u = du * u - veh.M_v * v * w - veh.M_u * g.K2 * z2
    # v_dot assumed by the paper after eq. (14): [-K2 z2, -(D_v + d_v) v/M_v - u w]
    # (general M: -(M_u/M_v) u w, eq. (3)).
    u_dot = -g.K2 * z2
    v_dot = -dv * v / veh.M_v - veh.M_u / veh.M_v * u * w
    # delta^T S(w) v = w (dy u - dx v)
    dSv = w * (dy * u - dx * v)
    omega_d_dot = (-(2.0 * K1 * dSv + 2.0 * K1 * (dx * u_dot + dy * v_dot)) / q
                   - 8.0 * K1 ** 3 * z1 * dTv * dTv / (q * q)
                   + g.K3 * vd_dot[1])
    # eq. (15)
    tau_w = dw * w + veh.J * (omega_d_dot + V_d * z3[1] - g.K4 * z4)
    return Stage1Terms(z1, z2, z3, z4, (vdx, vdy), vd_dot, omega_d, omega_d_dot, tau_u, tau_w)


@jitable
def alpha_1(t_l, t_r) -> float:
    """
    Return alpha_1 [rad], body x axis to the docking direction -S(1)(t_l - t_r), eq. (18).

    cos(alpha_1) = dy/L_t, sin(alpha_1) = -dx/L_t with [dx, dy] = t_l - t_r.
    """
    return math.atan2(-(t_l[0] - t_r[0]), t_l[1] - t_r[1])


def lyapunov_v1(terms: Stage1Terms) -> float:
    """Return V1 = |z3|^2/2 + z4^2/2, eq. (13)."""
    return 0.5 * (terms.z3[0] ** 2 + terms.z3[1] ** 2) + 0.5 * terms.z4 ** 2


def v1_dot_paper(terms: Stage1Terms, g: Stage1) -> float:
    """Return V1_dot as eq. (16) predicts: -K3 V_d ([0 1] z3)^2 - K4 z4^2."""
    return -g.K3 * g.V_d * terms.z3[1] ** 2 - g.K4 * terms.z4 ** 2
