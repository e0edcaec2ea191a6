"""
Ocean currents (ours, after Section 5 of the paper): estimate onboard, counteract, decline.

Frames. The plant's current V_c is in the world frame (`params.Current`, the truth only:
the controller never reads it). The controller works in the STATION frame, fixed on the
seabed: origin at the dock, x along I_t_l - I_t_r (cross-track), y = S(1) x, away from
the dock along the approach path (along-track). Seen from the body the baseline
t_l - t_r has the bearing b = atan2(dy, dx), so a station-frame vector c_s has body
components c_b = R(b) c_s.

Model (Fossen 2011, Handbook of Marine Craft Hydrodynamics and Motion Control, Sec. 8.3):
eq. (3) on the velocity through the water nu_r = nu - c_b, with nu = (u, v) the
over-ground body velocity the DVL measures and c_b_dot = -S(w) c_b:
    M_u u_r_dot =  w M_v v_r - D_u(u_r) + tau_u,    u_dot = u_r_dot + w c_by
    M_v v_r_dot = -w M_u u_r - D_v(v_r) + tau_v,    v_dot = v_r_dot - w c_bx.

Estimator (`rates`, `step`): a nonlinear observer with adaptive bias estimation (Fossen
2011, ch. 11), state o = (u_hat, v_hat, c_sx, c_sy), e = nu - nu_hat, driven by the
applied (saturated, filtered) wrench:
    nu_hat_dot = [the model at nu_r = nu_hat - R(b) c_hat_s] + k_v e
    c_hat_s_dot = k_c R(b)^T e.
With estimator.filter_velocity the laws see nu_hat instead of the raw DVL.

Counteraction: stage 1 (`stage1_law_c`) flies the paper's v_d, eq. (5), through the water,
v_dr = v_d - c_b (heading along v_dr, surge speed U = |v_dr|); stage 2
(stage2.stage2_law_c) is eq. (29) on nu_r with -M S(w) c_b, z8 over ground and the
adaptation (31) on phi_v(nu_r). Stage 2's reference is shaped near the dock
(`stage2_reference`).

Decline (`decide`, `decline_update`): beyond the authority limit v_lim (`authority_limit`)
the approach is declined (stage 'declined', reason REASON); the vehicle holds a point at
least switch_range + hold_margin from the dock (`hold_point`, `hold_fixes`) and resumes
the stage it left once the low-passed estimate (`resume_filtered`) is below resume_ratio
v_lim. docs/currents.md derives the laws and gives the reasons for each rule.
"""

import math
from typing import NamedTuple

from .actuation import hold_gain, low_pass
from .stage1 import alpha_1, Stage1Terms
from .stage2 import distances, stage2_law_c  # noqa: F401 (stage2_law_c: its home is stage 2)
from .supervisor import DECLINED
from ..geometry import rotate, unrotate
from ..jit import jitable
from ..models.vehicle import rk4
from ..params import drag_speed

REASON = 'current_exceeds_authority'
SUBSTEP = 0.02  # [s] longest RK4 substep of the discrete estimator


@jitable
def station_angle(station) -> float:
    """Return the angle [rad] of the station x axis (I_t_l - I_t_r) from world x."""
    return math.atan2(station.t_l[1] - station.t_r[1], station.t_l[0] - station.t_r[0])


@jitable
def world_to_station(station, vec):
    """Return the station-frame components of a world vector (a current) [m/s]."""
    return unrotate(vec, station_angle(station))


@jitable
def authority_limit(veh, act) -> float:
    """Return v_lim [m/s]: D_v v + D_v|v| v^2 = tau_v_max (the sway authority)."""
    return drag_speed(veh.D_v, veh.D_vv, act.tau_v_max)


@jitable
def bearing(t_l, t_r) -> float:
    """Return b [rad], the bearing of the baseline t_l - t_r in the body frame."""
    return math.atan2(t_l[1] - t_r[1], t_l[0] - t_r[0])


@jitable
def to_body(c_s, b: float):
    """Return c_b = R(b) c_s, station-frame components seen in the body [m/s]."""
    return rotate(c_s, b)


class Estimate(NamedTuple):
    """The estimator state o of `step` (velocity first, then the current)."""

    u_hat: float  # [m/s] predicted over-ground surge velocity (body)
    v_hat: float  # [m/s] predicted over-ground sway velocity (body)
    c_x: float  # [m/s] current estimate, station frame: cross-track
    c_y: float  # [m/s] along-track


class Memory(NamedTuple):
    """What the discrete estimator (controller.estimate_current) keeps between steps."""

    t: float  # [s] time of its last step
    est: Estimate  # at t
    seen: tuple  # (u, v [m/s], w [rad/s], b [rad]) measured at t: step's m0 next time
    t_start: float  # [s] when it started (no decline decision before settle_time)
    c_f: float  # [m/s] the decline's low-passed c_x (decline_filtered)
    c_r: float = math.nan  # [m/s] the resume's average (resume_filtered), NaN: none yet


@jitable
def initial(u: float, v: float):
    """Return the estimator state at its start: the measured velocity, no current."""
    return u, v, 0.0, 0.0


@jitable
def rates(o, u: float, v: float, w: float, tau, b: float, veh, e):
    """
    Return d/dt (u_hat, v_hat, c_sx, c_sy) of the observer (module docstring).

    o: estimator state; u, v [m/s], w [rad/s]: measured over-ground body velocity;
    tau: applied wrench [N, N, N m]; b: baseline bearing [rad]; e: the estimator section.
    """
    cbx, cby = to_body((o[2], o[3]), b)
    ur, vr = o[0] - cbx, o[1] - cby
    ur_dot = (w * veh.M_v * vr - (veh.D_u + veh.D_uu * abs(ur)) * ur + tau[0]) / veh.M_u
    vr_dot = (-w * veh.M_u * ur - (veh.D_v + veh.D_vv * abs(vr)) * vr + tau[1]) / veh.M_v
    ex, ey = u - o[0], v - o[1]
    k = e.velocity_gain
    gx, gy = unrotate((ex, ey), b)  # adaptive bias estimation (Fossen 2011, ch. 11):
    return (ur_dot + w * cby + k * ex, vr_dot - w * cbx + k * ey,  # c_hat_s_dot = k_c R(b)^T e
            e.current_gain * gx, e.current_gain * gy)


@jitable
def _unwrap(a: float, ref: float) -> float:
    """Return a + 2 pi k closest to ref."""
    return a - 2.0 * math.pi * math.floor((a - ref + math.pi) / (2.0 * math.pi))


def _held_rates(x, t: float, p, s, x_dot):
    """Write `rates` at t [s] into the period into x_dot, inputs linear in t (rk4's f)."""
    m0, m1, tau, h = p
    u, v, w, b = (a + t / h * (z - a) for a, z in zip(m0, m1))
    x_dot[:] = rates(x, u, v, w, tau, b, s[0], s[1])


def step(o, m0, m1, tau, h: float, veh, e):
    """
    Return the estimator state after h [s], inputs linear from m0 to m1, tau held.

    m0, m1 = (u, v, w, b) at the start and the end of the period (measured over-ground
    velocity and baseline bearing); the one RK4 (vehicle.rk4) on substeps of at most SUBSTEP.
    """
    n = max(1, int(math.ceil(h / SUBSTEP - 1e-9)))
    dt = h / n
    p = (m0, (*m1[:3], _unwrap(m1[3], m0[3])), tau, h)
    x, k1, w = list(o[:4]), [0.0] * 4, [[0.0] * 4 for _ in range(4)]
    for i in range(n):
        _held_rates(x, i * dt, p, (veh, e), k1)
        rk4(_held_rates, x, i * dt, dt, p, (veh, e), k1, w, x)
    return tuple(x)


@jitable
def stage1_law_c(t_l, t_r, u: float, v: float, w: float, cb, g, veh) -> Stage1Terms:
    """
    Return the stage-1 terms with the current c_b (body, [m/s]) counteracted.

    u, v: over-ground body velocity [m/s]. The paper's eqs. (4)-(15) on the desired
    velocity through the water v_dr = v_d - c_b (module docstring); v_d, v_d_dot and z1
    are the paper's. omega_d_dot is the exact derivative for a constant current (with
    u_r_dot = U_dot - K2 z2 from the surge law and the sway model), checked by finite
    differences in the tests.
    """
    dx, dy = t_l[0] - t_r[0], t_l[1] - t_r[1]
    L_t = math.hypot(dx, dy)
    K1, V_d = g.K1, g.V_d
    z1 = t_l[0] ** 2 + t_l[1] ** 2 - t_r[0] ** 2 - t_r[1] ** 2
    q = 1.0 + K1 * K1 * z1 * z1
    k = V_d / (L_t * math.sqrt(q))
    vdx = k * (K1 * z1 * dx + dy)
    vdy = k * (K1 * z1 * dy - dx)
    dTv = dx * u + dy * v
    a = w + 2.0 * K1 * dTv / q
    vd_dot = (a * vdy, -a * vdx)
    Om = -2.0 * K1 * dTv / q  # world turn rate of v_d, eq. (6)
    cbx, cby = cb[0], cb[1]
    ur, vr = u - cbx, v - cby
    rx, ry = vdx - cbx, vdy - cby  # v_dr, through the water
    U = max(math.hypot(rx, ry), 1e-3 * V_d)
    rho = (rx * vdx + ry * vdy) / (U * U)
    cross = -rx * vdy + ry * vdx  # v_dr^T S(1) v_d
    U_dot = Om * cross / U
    rho_dot = Om * cross * (1.0 - 2.0 * rho) / (U * U)
    Om_r = Om * rho  # world turn rate of v_dr
    z2 = ur - U
    z3 = (V_d * rx / U - V_d, V_d * ry / U)
    omega_d = Om_r + g.K3 * z3[1]
    z4 = w - omega_d
    du = veh.D_u + veh.D_uu * abs(ur)
    dv = veh.D_v + veh.D_vv * abs(vr)
    dw = veh.D_w + veh.D_ww * abs(w)
    tau_u = du * ur - veh.M_v * vr * w - veh.M_u * g.K2 * z2 + veh.M_u * U_dot
    ur_dot = U_dot - g.K2 * z2
    vr_dot = -dv * vr / veh.M_v - veh.M_u / veh.M_v * ur * w
    u_dot, v_dot = ur_dot + w * cby, vr_dot - w * cbx  # over ground
    dSv = w * (dy * u - dx * v)
    Om_dot = (-(2.0 * K1 * dSv + 2.0 * K1 * (dx * u_dot + dy * v_dot)) / q
              - 8.0 * K1 ** 3 * z1 * dTv * dTv / (q * q))
    omega_d_dot = Om_dot * rho + Om * rho_dot + g.K3 * (V_d * rx / U) * (Om_r - w)
    tau_w = dw * w + veh.J * (omega_d_dot + V_d * z3[1] - g.K4 * z4)
    return Stage1Terms(z1, z2, z3, z4, (vdx, vdy), vd_dot, omega_d, omega_d_dot, tau_u, tau_w)


@jitable
def decline_filtered(y: float, cross: float, h: float, e) -> float:
    """
    Return the low-passed cross-track estimate the decline decides on, h [s] after y.

    First order, exact for an input held over h: y + (1 - exp(-h / T)) (cross - y),
    T = estimator.decline_filter (0: the estimate itself); so the same at any step (the
    continuous loop updates it on step bounds, the discrete controller per period).
    """
    if e.decline_filter == 0.0:
        return cross
    return low_pass(y, cross, hold_gain(max(h, 0.0) / e.decline_filter))


@jitable
def guard_reference(l_d, l0: float, t_l, t_r, u: float, v: float, e):
    """
    Return stage 2's l_xd reference (l_xd, l_xd_dot, l_xd_ddot) with the crossing guard.

    Ours (why: docs/currents.md, Crossing guard). The guard holds the reference off the
    baseline on the side it approaches from (the sign k of l0): with sigma(|l_y|) =
    guard_standoff s3((|l_y| - guard_lateral) / guard_band), s3 the cubic smoothstep (0
    below, 1 above the band), p = k l_xd and q = 1 - p / w (w = guard_standoff), the
    reference is k (p + sigma q^3) while p < w: sigma at p = 0, and l_xd with its first
    two derivatives at p = w. It is l_d itself, the very tuple, while |l_y| <=
    guard_lateral or p >= w (so a run that reaches the baseline aligned, or no current
    at all, is unchanged bit for bit). u, v: the over-ground body velocity the law sees;
    l_y_dot = s u - c v (c, s of alpha_1: l_dot = -R_a v, stage2 module docstring), so
    l_xd_dot is exact; l_xd_ddot neglects sigma' l_y_ddot (no accelerations are
    measured), the only term of eq. (33) the guard adds while it acts.
    """
    w = e.guard_standoff
    if w == 0.0:
        return l_d
    k = 1.0 if l0 >= 0.0 else -1.0
    p = k * l_d[0]
    if p >= w:
        return l_d
    l_x, l_y = distances(t_l, t_r)
    r = (abs(l_y) - e.guard_lateral) / e.guard_band
    if r <= 0.0:
        return l_d
    a1 = alpha_1(t_l, t_r)
    ly_dot = math.sin(a1) * u - math.cos(a1) * v
    if r >= 1.0:
        sg, sg1, sg2 = w, 0.0, 0.0
    else:
        sg = w * r * r * (3.0 - 2.0 * r)
        sg1 = w * 6.0 * r * (1.0 - r) / e.guard_band  # d sigma / d|l_y|
        sg2 = w * 6.0 * (1.0 - 2.0 * r) / (e.guard_band * e.guard_band)
    d_abs = ly_dot if l_y >= 0.0 else -ly_dot  # d|l_y|/dt
    sd, sdd = sg1 * d_abs, sg2 * d_abs * d_abs
    pd, pdd = k * l_d[1], k * l_d[2]
    q = 1.0 - p / w
    qd, qdd = -pd / w, -pdd / w
    g = p + sg * q ** 3
    gd = pd + sd * q ** 3 + 3.0 * sg * q * q * qd
    gdd = pdd + sdd * q ** 3 + 6.0 * sd * q * q * qd + sg * (6.0 * q * qd * qd
                                                             + 3.0 * q * q * qdd)
    return k * g, k * gd, k * gdd


@jitable
def lead_limited(l_d, l0: float, t_l, t_r, e):
    """
    Return stage 2's l_xd reference with its lead on the vehicle bounded (ours).

    With a = estimator.lead_limit [m] and k the sign of l0 (the side it comes from),
    while k l_xd < k l_x - a the reference is (l_x - k a, 0, 0): a set point a ahead of
    the vehicle that moves with it, derivatives zero, so that aligned, with the damping
    cancelled, the vehicle closes at a (1 + K5 K7) / (K5 + K7) [m/s] (docs/currents.md).
    A lead the other way is not bounded. l_d itself, the very tuple, while
    k l_xd >= k l_x - a or a = 0.
    """
    a = e.lead_limit
    if a == 0.0:
        return l_d
    k = 1.0 if l0 >= 0.0 else -1.0
    l_x = distances(t_l, t_r)[0]
    if k * l_d[0] >= k * l_x - a:
        return l_d
    return l_x - k * a, 0.0, 0.0


@jitable
def stage2_reference(l_d, l0: float, t_l, t_r, u: float, v: float, e):
    """Return stage 2's l_xd reference with the currents' shaping: the guard, then the lead."""
    return lead_limited(guard_reference(l_d, l0, t_l, t_r, u, v, e), l0, t_l, t_r, e)


@jitable
def resume_filtered(c_f: float, c_r: float, cross: float, h: float, e):
    """
    Return (c_f, c_r): the decline's low-pass after h [s], and the resume's average.

    c_f: `decline_filtered` of the cross-track estimate `cross`. c_r: NaN until the
    first decline; from there (`decline_update` starts it from at least decline_ratio
    v_lim) a slower first-order low-pass of `cross` over estimator.resume_filter, exact
    for an input held over h as c_f, on which every later decision is taken (`deciding`).
    With resume_filter 0 it is c_f itself.
    """
    c_f = decline_filtered(c_f, cross, h, e)
    if e.resume_filter == 0.0:
        return c_f, c_f
    if not math.isnan(c_r):
        c_r = low_pass(c_r, cross, hold_gain(max(h, 0.0) / e.resume_filter))
    return c_f, c_r


@jitable
def deciding(c_f: float, c_r: float) -> float:
    """Return the low-passed estimate a decision is on: c_f until the first decline, then c_r."""
    return c_f if math.isnan(c_r) else c_r


@jitable
def decide(declined: bool, c_f: float, c_r: float, t_run: float, t_held: float,
           committed: bool, gate: bool, e, v_lim: float) -> bool:
    """
    Return whether the approach is declined after seeing the cross-track estimate.

    c_f, c_r [m/s]: the decline's and the resume's low-passed cross-track estimate
    (`resume_filtered`): the decision is on c_f until the first decline, on c_r (the
    slower) after it; t_run [s]: how long the estimator has run (no decision before
    estimator.settle_time); t_held [s]: how long the vehicle has been declined (read
    only when declined). Declines at |c| >= decline_ratio v_lim, resumes at |c| <=
    resume_ratio v_lim, not before commit_time nor before it has held hold_time.
    committed: the vehicle is within switch_range + hold_margin (homing or stage 1): no
    new decline there. gate: it is about to commit (within hold_margin outside that
    circle): before commit_time it declines there from |c_f| >= commit_ratio v_lim.
    """
    if not e.decline or t_run < e.settle_time:
        return declined
    c = deciding(c_f, c_r)
    if not declined:
        if committed:
            return False
        if gate and t_run < e.commit_time and abs(c_f) >= e.commit_ratio * v_lim:
            return True
        return abs(c) >= e.decline_ratio * v_lim
    if t_run < e.commit_time or t_held < e.hold_time:
        return True
    return abs(c) > e.resume_ratio * v_lim


@jitable
def decline_update(code: int, left: int, hold, c_f: float, c_r: float, t_run: float,
                   t_held: float, rng: float, t_l, t_r, switch_range: float, e,
                   v_lim: float):
    """
    Return (stage code, the code a decline left, hold point, c_r) after the decision.

    code: homing, stage 1 or declined (supervisor codes); c_f, c_r [m/s]: the decline's
    and the resume's low-passed cross-track estimate (`resume_filtered`); t_run, t_held
    [s]: how long the estimator has run and the vehicle has been declined (`decide`);
    rng [m]: the measured range of the fixes t_l, t_r. Committed within switch_range + hold_margin,
    the commit gate within hold_margin outside that (`decide`); on a decline the hold
    point is taken there (`hold_point`) and c_r starts from the estimate that decided,
    at least decline_ratio v_lim (returned); a resume returns to the stage the decline
    left. The one home of the decision for the discrete controller and the continuous
    loop.
    """
    was = code == DECLINED
    r_hold = switch_range + e.hold_margin
    now = decide(was, c_f, c_r, t_run, t_held, not was and rng < r_hold,
                 rng < r_hold + e.hold_margin, e, v_lim)
    if now and not was:
        c = deciding(c_f, c_r)
        k = max(abs(c), e.decline_ratio * v_lim)
        return DECLINED, code, hold_point(t_l, t_r, r_hold), k if c >= 0.0 else -k
    if was and not now:
        return left, left, hold, c_r
    return code, left, hold, c_r


@jitable
def hold_point(t_l, t_r, r_min: float):
    """
    Return the hold point (x, y) [m] in the station frame.

    It is the vehicle's own position, moved radially out to at least r_min from the dock.
    """
    ts = (0.5 * (t_l[0] + t_r[0]), 0.5 * (t_l[1] + t_r[1]))
    px, py = unrotate(ts, bearing(t_l, t_r))
    px, py = -px, -py  # -R(b)^T t_s
    r = math.hypot(px, py)
    if r < r_min:
        if r < 1e-9:
            return 0.0, r_min
        px, py = px * r_min / r, py * r_min / r
    return px, py


@jitable
def hold_fixes(t_l, t_r, p_s, cb, r: float):
    """
    Return the fixes (t_l', t_r') [m] of a virtual station at the hold point p_s.

    Its docking direction d is into the current, d_c = -c_b/|c_b| (the real one if
    |c_b| is below 1 mm/s), turned towards the real docking direction d_0 (the
    approach's heading) as far as the sway part of the current, |c_b| sin(angle from
    d_c), stays within r [m/s] (estimator.hold_sway_ratio x the authority limit; r = 0:
    d_c itself). So the stage-2 law on it holds p_s with the bow near the approach's
    heading (docs/currents.md).
    """
    dx, dy = t_l[0] - t_r[0], t_l[1] - t_r[1]
    L = math.hypot(dx, dy)
    b = math.atan2(dy, dx)
    ox, oy = to_body(p_s, b)
    px, py = 0.5 * (t_l[0] + t_r[0]) + ox, 0.5 * (t_l[1] + t_r[1]) + oy
    n = math.hypot(cb[0], cb[1])
    if n < 1e-3:
        ex, ey = dx / L, dy / L
    else:
        cx, cy = -cb[0] / n, -cb[1] / n  # d_c
        if r > 0.0:
            d0x, d0y = dy / L, -dx / L  # the real docking direction -S(1)(t_l - t_r)/L
            delta = math.atan2(cx * d0y - cy * d0x, cx * d0x + cy * d0y)  # d_c to d_0
            a = math.asin(min(1.0, r / n))
            cx, cy = rotate((cx, cy), min(a, abs(delta)) if delta >= 0.0 else -min(a, abs(delta)))
        ex, ey = -cy, cx  # e' = S(1) d
    h = 0.5 * L
    return (px + h * ex, py + h * ey), (px - h * ex, py - h * ey)
