"""
The paper's continuous closed loop, written once for `simulate()` and the batch kernel.

`simulate()` runs it as Python; the kernel of core.sim.batch is this source compiled.

The law is evaluated inside every RK4 stage (`vehicle.rk4`) and the damping estimates,
the actuation filter, the homing filters and the station observer are integrated with
the plant, as in the paper. The switch and the stop are located inside the step
(regula falsi on the step length, `locate`) to well below 1 ms; the homing hand-over
happens on step boundaries. Vectors are lists in Python, arrays compiled (`jit.buffer`):
the arithmetic and its order are the same, so both give the same numbers.

Augmented state X (NX numbers), with the offset of each part:
    PLANT    x = [p_x, p_y, psi, u, v, w] (models.vehicle)             6
    PSI_V    psi_hat_v, stage-2 estimates of psi_v                     4
    PSI_W    psi_hat_w                                                 2
    FILTER   actuation filter state y [N, N, N m]                      3
    L_X_BAR  homing's low-passed l_x [m] (laws.approach)               1
    L_Y_BAR  homing's low-passed |l_y| [m]                             1
    OBS      station observer c_x, c_y [m], b [rad] (laws.observer)    3
    CUR      current estimator u_hat, v_hat [m/s], c_sx, c_sy [m/s]    4
             (laws.current: predicted over-ground velocity, station-frame current)
X ends after the last part the scenario uses (`state_size`: without the estimator
before CUR, and so on down to PSI_W); a part that is off but within X keeps its value.
Compiled, `jit.is_enabled` makes the estimator's branches constants: the kernel without
it is compiled without them.

The plant integrates eq. (3) with its own vehicle and thrust limits (s.plant: the
controller's model unless the scenario gives the plant a truth); the laws, the damping
estimates and the current estimator use the controller's model (s.vehicle) only.

With estimator.enabled the laws are core.laws.current's compensated ones on the estimate
(as controller.law_current in ZOH mode), and the decline decision
(current.decline_update) is taken on step bounds, as the homing hand-over; declined,
the vehicle holds its hold point (stage-2 law on a virtual station) until it resumes.
"""

import math

from ..jit import buffer, is_choice, is_enabled, jitable, specialise
from ..laws.actuation import applied, filter_rate, plant_wrench
from ..laws.approach import homing_law, l_bar_rates, virtual_fixes
from ..laws.current import (authority_limit, bearing, decline_update, hold_fixes,
                            rates as current_rates, resume_filtered, stage1_law_c,
                            stage2_law_c, stage2_reference, to_body)
from ..laws.observer import enabled as observer_on, estimate, from_fixes, rates as observer_rates
from ..laws.stage1 import alpha_1, stage1_law
from ..laws.stage2 import distances, profile_at, profile_duration, stage2_law
from ..laws.supervisor import crosses, DECLINED, DOCKED, FAULT, HOMING, homing_step, STAGE1, \
    STAGE2, switch, threshold
from ..laws.terms import CURRENT, ESTIMATES, stage1_terms, stage2_terms, STEP, TAU_CMD, \
    TERMS
from ..models.ocean import current_at
from ..models.usbl import baseline, dock_position, measure, noise_sample, range_to_dock
from ..models.vehicle import dynamics, rk4

PLANT, PSI_V, PSI_W, FILTER, L_X_BAR, L_Y_BAR, OBS, CUR, NX = 0, 6, 10, 12, 15, 16, 17, 20, 24
WS = 12  # run's work vectors: X(0), RK4's 4, k1 x 2, X x 2, locate's 2, X after an event
EVENT_TOL = 1e-5  # [s] event location tolerance
NAN = math.nan

# Columns of a logged row (one per step; `record`): the plant state, the commanded and
# the applied wrench, then what a step reports (core.laws.terms).
COLS = ('t', 'x', 'y', 'psi', 'u', 'v', 'w', *TAU_CMD, 'tau_u', 'tau_v', 'tau_w', *STEP,
        *TERMS, *ESTIMATES, *CURRENT)
COL = {name: i for i, name in enumerate(COLS)}
C_TERMS = COL['z1']  # the 12 law terms z1 .. l_xd of `deriv`, NaN where not defined


@jitable(inline='always')
def sense(X, s, nz, t: float):
    """Return (what the laws see, the raw measurement) at X, time t [s], noise row nz."""
    m = measure(X, s, nz, t)
    if not observer_on(s.usbl):
        return m, m
    return estimate((X[OBS], X[OBS + 1], X[OBS + 2]), m, s.usbl, baseline(s.station)), m


@jitable(inline='always')
def range_of(X, m, s) -> float:
    """Return the range [m] the supervisor decides on: true, or of the measurement m."""
    if is_choice(s.supervisor.range_source, 'true'):
        d = dock_position(s.station)
        return math.hypot(X[0] - d[0], X[1] - d[1])
    return range_to_dock(m.t_l, m.t_r)


@jitable
def psi_hat(X):
    """Return the stage-2 estimates (psi_hat_v, psi_hat_w) in X as tuples (no array views)."""
    return (X[PSI_V], X[PSI_V + 1], X[PSI_V + 2], X[PSI_V + 3]), (X[PSI_W], X[PSI_W + 1])


@jitable(inline='always')
def deriv(X, t: float, p, s, out):
    """
    Write X_dot into out; return (tau_cmd, tau, measurement, law terms) (`rk4`'s f).

    p = (stage code, homing side, stage-2 profile (l0, t0, T), noise row, hold point):
    held over the step. The terms are z1, z2, z3, z4, z6, z7, z8, z9, l_xd (12 numbers,
    NaN where the stage has none).
    """
    return deriv_sensed(X, t, p, s, out, sense(X, s, p[3], t))


@jitable(inline='always')
def deriv_sensed(X, t: float, p, s, out, sensed):
    """
    Do `deriv` with sensed = sense(X, s, p[3], t) already made (run: once per step).

    The plant state goes to `dynamics` as read before out is written: compiled, out
    might be X for all LLVM knows, so a psi read after it would make cos and sin of psi
    again instead of reusing measure's (the same floats).
    """
    stage, side, prof, nz, hold = p
    m, m_raw = sensed
    x = (X[0], X[1], X[2], X[3], X[4], X[5])  # the plant state, read before out is written
    for i in range(len(out)):
        out[i] = 0.0
    if observer_on(s.usbl):
        out[OBS], out[OBS + 1], out[OBS + 2] = observer_rates(
            (X[OBS], X[OBS + 1], X[OBS + 2]), m_raw, t, s.usbl)
    tau_cmd, z = law(X, t, p, m, s, out)
    filtering = stage == STAGE2 and s.actuation.filter_cutoff > 0.0
    y = (X[FILTER], X[FILTER + 1], X[FILTER + 2]) if filtering else (0.0, 0.0, 0.0)
    tau = applied(tau_cmd, y, filtering, s.actuation)
    out[0], out[1], out[2], out[3], out[4], out[5] = dynamics(
        x, plant_wrench(tau, s.plant), s.plant.vehicle, current_at(s.current, t))
    if filtering:
        out[FILTER], out[FILTER + 1], out[FILTER + 2] = filter_rate(tau_cmd, y, s.actuation)
    if is_enabled(s.estimator):  # the estimator sees the raw DVL and the applied wrench
        out[CUR], out[CUR + 1], out[CUR + 2], out[CUR + 3] = current_rates(
            (X[CUR], X[CUR + 1], X[CUR + 2], X[CUR + 3]), m.u, m.v, m.w, tau,
            bearing(m.t_l, m.t_r), s.vehicle, s.estimator)
    return tau_cmd, tau, m, z


@jitable(inline='always')
def _law(X, t: float, p, m, s, out):
    """Return (tau_cmd, law terms) of the paper's laws; write the estimates' rates."""
    stage, side, prof = p[0], p[1], p[2]
    tau_cmd = (0.0, 0.0, 0.0)
    z = (NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN)
    if stage == STAGE1:
        a = stage1_law(m.t_l, m.t_r, m.u, m.v, m.w, s.stage1, s.vehicle)
        tau_cmd, z = (a.tau_u, 0.0, a.tau_w), stage1_terms(a)
    elif stage == HOMING:
        a = homing_law(m.t_l, m.t_r, m.u, m.v, m.w, side, s.stage1, s.vehicle, s.approach)
        tau_cmd, z = (a.tau_u, 0.0, a.tau_w), stage1_terms(a)
        out[L_X_BAR], out[L_Y_BAR] = l_bar_rates(m.t_l, m.t_r, X[L_X_BAR], X[L_Y_BAR],
                                                 s.approach)
    elif stage == STAGE2:
        l_d = profile_at(prof[0], prof[1], prof[2], t)
        pv, pw = psi_hat(X)
        b = stage2_law(m.t_l, m.t_r, m.u, m.v, m.w, pv, pw, l_d, s.stage2, s.vehicle)
        tau_cmd = (b.tau_u, b.tau_v, b.tau_w)
        out[PSI_V], out[PSI_V + 1], out[PSI_V + 2], out[PSI_V + 3] = b.psi_hat_v_dot
        out[PSI_W], out[PSI_W + 1] = b.psi_hat_w_dot
        z = stage2_terms(b, l_d[0])
    return tau_cmd, z


@jitable(inline='always')
def _law_current(X, t: float, p, m, s, out):
    """
    Return (tau_cmd, law terms) with the current estimate counteracted (core.laws.current).

    As controller.law_current: the laws see the estimator's over-ground velocity with
    estimator.filter_velocity, and the current in the body frame of the fixes.
    """
    stage, side, prof, hold = p[0], p[1], p[2], p[4]
    cb = to_body((X[CUR + 2], X[CUR + 3]), bearing(m.t_l, m.t_r))
    u, v = m.u, m.v
    if s.estimator.filter_velocity:
        u, v = X[CUR], X[CUR + 1]
    tau_cmd = (0.0, 0.0, 0.0)
    z = (NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN, NAN)
    if stage == STAGE1 or stage == HOMING:
        t_l, t_r = m.t_l, m.t_r
        if stage == HOMING:
            t_l, t_r = virtual_fixes(m.t_l, m.t_r, side, s.approach.lateral_offset)
            out[L_X_BAR], out[L_Y_BAR] = l_bar_rates(m.t_l, m.t_r, X[L_X_BAR], X[L_Y_BAR],
                                                     s.approach)
        a = stage1_law_c(t_l, t_r, u, v, m.w, cb, s.stage1, s.vehicle)
        tau_cmd, z = (a.tau_u, 0.0, a.tau_w), stage1_terms(a)
    elif stage == STAGE2:  # the guard (l_xd off the baseline while |l_y| is large), the lead
        l_d = stage2_reference(profile_at(prof[0], prof[1], prof[2], t), prof[0], m.t_l,
                               m.t_r, u, v, s.estimator)
        pv, pw = psi_hat(X)
        b = stage2_law_c(m.t_l, m.t_r, u, v, m.w, cb, pv, pw, l_d, s.stage2, s.vehicle)
        tau_cmd = (b.tau_u, b.tau_v, b.tau_w)
        out[PSI_V], out[PSI_V + 1], out[PSI_V + 2], out[PSI_V + 3] = b.psi_hat_v_dot
        out[PSI_W], out[PSI_W + 1] = b.psi_hat_w_dot
        z = stage2_terms(b, l_d[0])
    elif stage == DECLINED:  # hold the hold point, bow into the current (no adaptation)
        vl, vr = hold_fixes(m.t_l, m.t_r, hold, cb, s.estimator.hold_sway_ratio
                            * authority_limit(s.vehicle, s.actuation))
        pv, pw = psi_hat(X)
        b = stage2_law_c(vl, vr, u, v, m.w, cb, pv, pw, (0.0, 0.0, 0.0), s.stage2, s.vehicle)
        tau_cmd = (b.tau_u, b.tau_v, b.tau_w)
    return tau_cmd, z


def law(X, t: float, p, m, s, out):
    """
    Return (tau_cmd, law terms): core.laws.current's laws with the estimator, else the paper's.

    Compiled, only the one the estimator section's type picks is compiled and inlined
    (jit.specialise): the kernel without the estimator has none of _law_current.
    """
    if is_enabled(s.estimator):
        return _law_current(X, t, p, m, s, out)
    return _law(X, t, p, m, s, out)


specialise(law, _law_current, _law, 'estimator')


@jitable
def locate(X, t: float, h: float, p, s, k1, thr: float, w, xs):
    """
    Return (h*, X(t + h*)) where the range crosses thr [m] inside the step of h [s].

    xs: two work vectors for the bracket's states; X(t + h*) is one of them.
    """
    a, fa = 0.0, range_of(X, sense(X, s, p[3], t)[0], s) - thr
    b, ib = h, 0
    Xb = rk4(deriv, X, t, b, p, s, k1, w, xs[ib])
    fb = range_of(Xb, sense(Xb, s, p[3], t + b)[0], s) - thr
    for _ in range(60):
        c = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
        c = min(max(c, a + 1e-3 * (b - a)), b - 1e-3 * (b - a))
        Xc = rk4(deriv, X, t, c, p, s, k1, w, xs[1 - ib])
        fc = range_of(Xc, sense(Xc, s, p[3], t + c)[0], s) - thr
        if fc > 0.0:
            a, fa = c, fc
        else:
            b, fb, Xb, ib = c, fc, Xc, 1 - ib
        if b - a < EVENT_TOL:
            break
    return b, Xb


@jitable(inline='always')
def record(row, t: float, X, tau_cmd, tau, stage: int, rng: float, m, z, est: bool):
    """Write one history row (columns COLS) of the step at t [s] (est: estimator on)."""
    row[0] = t
    for i in range(6):
        row[1 + i] = X[i]
    row[7], row[8], row[9] = tau_cmd
    row[10], row[11], row[12] = tau
    row[13], row[14] = stage, rng
    row[15], row[16] = distances(m.t_l, m.t_r)
    row[17] = alpha_1(m.t_l, m.t_r)
    for i in range(12):
        row[C_TERMS + i] = z[i]
    for i in range(6):
        row[C_TERMS + 12 + i] = X[PSI_V + i]
    if est:
        row[C_TERMS + 18], row[C_TERMS + 19] = X[CUR + 2], X[CUR + 3]


@jitable(inline='always')
def state_size(s) -> int:
    """Return the length of X: up to the end of the last part the scenario uses."""
    if is_enabled(s.estimator):
        return NX
    if observer_on(s.usbl):
        return CUR
    if is_choice(s.approach.mode, 'anywhere'):
        return OBS
    return L_X_BAR if s.actuation.filter_cutoff > 0.0 else FILTER


def workspace(s):
    """Return run's WS work vectors of state_size(s) numbers (Python lists; see batch)."""
    return [buffer(state_size(s)) for _ in range(WS)]


@jitable
def initial_state(x0, s, nz, X):
    """Write X at t = 0 from plant state x0 into X (estimates offset as in Section 4)."""
    for i in range(len(X)):
        X[i] = 0.0
    for i in range(6):
        X[i] = x0[i]
    k_psi = 1.0 + s.stage2.psi_offset  # stage2.initial_estimates
    veh = s.vehicle
    X[PSI_V], X[PSI_V + 1], X[PSI_V + 2], X[PSI_V + 3] = (
        k_psi * veh.D_u, k_psi * veh.D_uu, k_psi * veh.D_v, k_psi * veh.D_vv)
    X[PSI_W], X[PSI_W + 1] = k_psi * veh.D_w, k_psi * veh.D_ww
    m0 = measure(X, s, nz)
    if len(X) > L_Y_BAR:
        X[L_Y_BAR] = abs(distances(m0.t_l, m0.t_r)[1])  # l_y_bar(0): the first fix
    if len(X) > OBS:
        X[OBS], X[OBS + 1], X[OBS + 2] = from_fixes(m0.t_l, m0.t_r)
    if is_enabled(s.estimator):  # current.initial: the measured velocity, no current
        X[CUR], X[CUR + 1] = m0.u, m0.v
    return X


@jitable(inline='always')
def decline_check(t: float, stage: int, left: int, hold, m, r_m: float, s, v_lim: float,
                  c_f: float, c_r: float, t_held: float):
    """
    Return (stage, the stage a decline left, hold point, c_r) on a step bound (estimator on).

    m: what the laws see at t (`sense`), r_m [m] its range to the dock (range_to_dock);
    c_f, c_r [m/s]: the decline's and the resume's low-passed cross-track estimate
    (current.resume_filtered); t_held [s]: how long the vehicle has been declined.
    """
    if stage != HOMING and stage != STAGE1 and stage != DECLINED:
        return stage, left, hold, c_r
    return decline_update(stage, left, hold, c_f, c_r, t, t_held, r_m, m.t_l, m.t_r,
                          s.supervisor.switch_range, s.estimator, v_lim)


@jitable
def run(x0, table, s, rec_every: int, traj, events, final, log, ws) -> int:
    """
    Simulate one run from plant state x0 (6) with noise table `table` (usbl.noise_table).

    Writes traj[j] = (x, y) every rec_every steps, events (supervisor.EVENTS: NaN where
    an event did not happen), final = plant state at the end, and, when log has rows,
    one row per step (COLS); returns the number of steps logged. ws: WS work vectors of
    state_size(s) numbers (`workspace`): the run allocates nothing, so the kernel is
    compiled without reference counting (core.sim.batch).
    """
    rate, dt, t_max = s.noise.rate_hz, s.sim.dt, s.sim.t_max
    nz0 = noise_sample(table, 0.0, rate)
    X = initial_state(x0, s, nz0, ws[0])
    stage = HOMING if is_choice(s.approach.mode, 'anywhere') else STAGE1
    side, prof = 0.0, (0.0, 0.0, 1.0)
    t_hand, t_switch, t_dock = NAN, NAN, NAN
    est, v_lim = is_enabled(s.estimator), authority_limit(s.vehicle, s.actuation)
    left, hold, t_decl, r_decl, t_held0 = stage, (0.0, 0.0), NAN, NAN, 0.0
    c_f, c_r, t_f = 0.0, NAN, 0.0  # the decline's, the resume's low-pass (NaN: none yet)
    dock = dock_position(s.station)
    t, tau_last = 0.0, (0.0, 0.0, 0.0)
    have_prev, Xp, tp, hp, pp = False, X, 0.0, 0.0, (stage, side, prof, nz0, hold)
    p_last = (X[0], X[1])
    crossings, k, j = 0, 0, 0
    n = len(X)
    work = (ws[1], ws[2], ws[3], ws[4])
    kbuf, xbuf, nb = (ws[5], ws[6]), (ws[7], ws[8]), 0  # alternating
    k1p = kbuf[1]
    while True:
        nz = noise_sample(table, t, rate)
        sensed = sense(X, s, nz, t)  # once a step: the decline, homing and deriv's k1
        if est:  # decline / resume on step bounds (core.laws.current)
            c_f, c_r = resume_filtered(c_f, c_r, X[CUR + 2], t - t_f, s.estimator)
            t_f = t
            m = sensed[0]  # (its range, made here on every step, is range_of's below)
            was = stage == DECLINED
            stage, left, hold, c_r = decline_check(t, stage, left, hold, m,
                                                   range_to_dock(m.t_l, m.t_r), s, v_lim,
                                                   c_f, c_r, t - t_held0)
            if stage == DECLINED:
                if not was:
                    t_held0 = t  # the latest decline (hold_time counts from here)
                if math.isnan(t_decl):
                    t_decl = t
                r_d = math.hypot(X[0] - dock[0], X[1] - dock[1])
                if not r_d >= r_decl:  # also when r_decl is still NaN
                    r_decl = r_d
        if stage == HOMING:
            m = sensed[0]
            settling = t < s.approach.side_settle
            side, due = homing_step(side, settling, m.t_l, m.t_r, X[L_X_BAR], X[L_Y_BAR],
                                    s.approach)
            if due:
                stage, t_hand = STAGE1, t
        p = (stage, side, prof, nz, hold)
        k1 = kbuf[nb]  # kbuf[1 - nb] holds k1p
        tau_cmd, tau, m, z = deriv_sensed(X, t, p, s, k1, sensed)
        rng = range_of(X, m, s)
        thr = threshold(stage, s.supervisor)
        if have_prev and rng <= thr and (stage == STAGE1 or stage == STAGE2):
            h_e, X_e = locate(Xp, tp, hp, pp, s, k1p, thr, work, (ws[9], ws[10]))
            X = ws[11]  # not one of locate's: the next event's Xp may be this X
            for i in range(n):
                X[i] = X_e[i]
            t = tp + h_e
            m_e = sense(X, s, pp[3], t)[0]
            stage = switch(stage, thr, s.supervisor)
            if stage == STAGE2:
                t_switch = t
                l0 = distances(m_e.t_l, m_e.t_r)[0]
                prof = (l0, t, profile_duration(l0, s.stage2))
                if len(X) > FILTER:  # bumpless filter start
                    X[FILTER], X[FILTER + 1], X[FILTER + 2] = tau_last
            else:
                t_dock = t
            have_prev = False
            p_last = (X[0], X[1])
            continue
        for i in range(n):
            if not math.isfinite(X[i]):
                stage = FAULT
        if k < log.shape[0]:
            record(log[k], t, X, tau_cmd, tau, stage, rng, m, z, est)
        p_new = (X[0], X[1])
        if crosses(p_last, p_new, s.station):
            crossings += 1
            if crossings == 1:
                events[6] = stage
        p_last = p_new
        if k % rec_every == 0 and j < traj.shape[0]:
            traj[j, 0], traj[j, 1] = X[0], X[1]
            j += 1
        k += 1
        tau_last = tau
        if stage == DOCKED or stage == FAULT or t >= t_max - 1e-9:
            break
        h = min(dt, t_max - t)
        have_prev, Xp, tp, hp, pp, k1p = True, X, t, h, p, k1
        X, t = rk4(deriv, X, t, h, p, s, k1, work, xbuf[nb]), t + h
        nb = 1 - nb  # X is xbuf[old nb]; Xp (still needed) is the X before it
    if j < traj.shape[0]:
        traj[j, 0], traj[j, 1] = X[0], X[1]
    events[0], events[1], events[2], events[3] = t_hand, t_switch, t_dock, t
    events[4], events[5] = stage, crossings
    events[7], events[8] = t_decl, r_decl
    for i in range(6):
        final[i] = X[i]
    return k
