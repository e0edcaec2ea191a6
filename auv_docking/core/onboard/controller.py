"""
The two-stage docking controller as a pure, discrete-time step (what the node runs).

`law` evaluates the active stage's law; `step` adds the supervisor, the stage-2
profile, the adaptation (explicit Euler over the step) and the actuation stage. The
offline continuous loop (core.sim.loop) calls the same law functions inside RK4 instead.
"""

from dataclasses import dataclass, fields
import math
from typing import NamedTuple

from ..laws import actuation
from ..laws import approach
from ..laws import current as cur
from ..laws import observer
from ..laws import supervisor as sup
from ..laws.stage1 import stage1_law
from ..laws.stage2 import distances, initial_estimates, Profile, stage2_law
from ..laws.supervisor import Stage, SupervisorState
from ..models.usbl import baseline, Measurement, range_to_dock
from ..models.vehicle import psi_v_true, psi_w_true
from ..params import Scenario

ZERO3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class ControllerState:
    """Everything the controller carries from one step to the next."""

    sup: SupervisorState
    psi_hat_v: tuple  # [kg/s, kg/m, kg/s, kg/m] estimates of psi_v
    psi_hat_w: tuple  # [kg m^2/s, kg m^2] estimates of psi_w
    profile: Profile | None = None  # l_xd profile, set at the switch
    y: tuple = ZERO3  # actuation filter state [N, N, N m]
    tau_last: tuple = ZERO3  # last applied command
    side: float = 0.0  # homing side sigma (+1/-1), 0 until the first fix (mode anywhere)
    l_x_bar: float = 0.0  # [m] low-passed l_x of the homing hand-over (mode anywhere)
    l_y_bar: float = 0.0  # [m] low-passed |l_y| of the hand-over, from the first fix
    obs: observer.Memory | None = None  # station observer, between steps
    cur: 'cur.Memory | None' = None  # current estimator, None until its first step
    declined_from: Stage | None = None  # the stage a decline left (resumed after)
    hold: tuple | None = None  # [m] declined: hold point, station frame
    t_declined: float = 0.0  # [s] the latest decline (estimator.hold_time counts from it)

    def evolve(self, **changes) -> 'ControllerState':
        """
        Return a copy with the named fields changed, as dataclasses.replace(self, **changes).

        Raises TypeError for a name that is not a field. The copy is made without a call
        of __init__ (docs/design.md, "Per-step Python").
        """
        if not _FIELDS.issuperset(changes):
            raise TypeError(f'not fields of ControllerState: {sorted(set(changes) - _FIELDS)}')
        new = object.__new__(ControllerState)
        new.__dict__.update(self.__dict__, **changes)
        return new


_FIELDS = frozenset(f.name for f in fields(ControllerState))


def current_estimate(cs: ControllerState) -> tuple:
    """Return the station-frame current estimate (c_x, c_y) [m/s] (0 before the first)."""
    return (0.0, 0.0) if cs.cur is None else (cs.cur.est.c_x, cs.cur.est.c_y)


def current_body(cs: ControllerState, m: Measurement) -> tuple:
    """Return the current estimate in the body frame of the fixes m [m/s]."""
    return cur.to_body(current_estimate(cs), cur.bearing(m.t_l, m.t_r))


class Output(NamedTuple):
    """One controller step's result."""

    tau_cmd: tuple  # [N, N, N m] law output before saturation
    tau: tuple  # [N, N, N m] applied (saturated, filtered)
    terms: object  # Stage1Terms, Stage2Terms or None
    range_m: float  # [m] measured range to the dock
    m: Measurement  # what the laws saw (the station observer's fixes when it runs)


def initial_state(s: Scenario, started: bool = False, t: float = 0.0) -> ControllerState:
    """Return the controller state at start-up (estimates offset as in Section 4)."""
    pv, pw = initial_estimates(psi_v_true(s.vehicle), psi_w_true(s.vehicle),
                               s.stage2.psi_offset)
    st = SupervisorState()
    if started:
        st = sup.start(st, t, homing=s.approach.mode == 'anywhere')
    return ControllerState(st, pv, pw)


def law(stage: Stage, m: Measurement, t: float, cs: ControllerState, s: Scenario):
    """Return (tau_cmd, terms) of the active stage's law; zero when not active."""
    if s.estimator.enabled:
        return law_current(stage, m, t, cs, s)
    if stage == Stage.HOMING:
        terms = approach.homing_law(m.t_l, m.t_r, m.u, m.v, m.w, cs.side, s.stage1,
                                    s.vehicle, s.approach)
        return (terms.tau_u, 0.0, terms.tau_w), terms
    if stage == Stage.STAGE1:
        terms = stage1_law(m.t_l, m.t_r, m.u, m.v, m.w, s.stage1, s.vehicle)
        return (terms.tau_u, 0.0, terms.tau_w), terms
    if stage == Stage.STAGE2:
        terms = stage2_law(m.t_l, m.t_r, m.u, m.v, m.w, cs.psi_hat_v, cs.psi_hat_w,
                           cs.profile.at(t), s.stage2, s.vehicle)
        return (terms.tau_u, terms.tau_v, terms.tau_w), terms
    return ZERO3, None


def law_current(stage: Stage, m: Measurement, t: float, cs: ControllerState, s: Scenario):
    """
    Return (tau_cmd, terms) of the active stage's law with the current counteracted.

    With estimator.filter_velocity the laws see the estimator's over-ground velocity.
    """
    cb = current_body(cs, m)
    if s.estimator.filter_velocity and cs.cur is not None:
        m = Measurement(m.t_l, m.t_r, cs.cur.est.u_hat, cs.cur.est.v_hat, m.w)
    if stage == Stage.HOMING:
        vl, vr = approach.virtual_fixes(m.t_l, m.t_r, cs.side, s.approach.lateral_offset)
        terms = cur.stage1_law_c(vl, vr, m.u, m.v, m.w, cb, s.stage1, s.vehicle)
        return (terms.tau_u, 0.0, terms.tau_w), terms
    if stage == Stage.STAGE1:
        terms = cur.stage1_law_c(m.t_l, m.t_r, m.u, m.v, m.w, cb, s.stage1, s.vehicle)
        return (terms.tau_u, 0.0, terms.tau_w), terms
    if stage == Stage.STAGE2:  # the guard (l_xd off the baseline while |l_y| large), lead
        l_d = cur.stage2_reference(cs.profile.at(t), cs.profile.l0, m.t_l, m.t_r, m.u, m.v,
                                   s.estimator)
        terms = cur.stage2_law_c(m.t_l, m.t_r, m.u, m.v, m.w, cb, cs.psi_hat_v, cs.psi_hat_w,
                                 l_d, s.stage2, s.vehicle)
        return (terms.tau_u, terms.tau_v, terms.tau_w), terms
    if stage == Stage.DECLINED:
        vl, vr = cur.hold_fixes(m.t_l, m.t_r, cs.hold, cb, s.estimator.hold_sway_ratio
                                * cur.authority_limit(s.vehicle, s.actuation))
        terms = cur.stage2_law_c(vl, vr, m.u, m.v, m.w, cb, cs.psi_hat_v, cs.psi_hat_w,
                                 ZERO3, s.stage2, s.vehicle)
        return (terms.tau_u, terms.tau_v, terms.tau_w), None
    return ZERO3, None


def estimate_current(cs: ControllerState, m: Measurement, t: float, s: Scenario):
    """
    Return the state after the current estimator has seen m at t [s] (core.laws.current).

    The wrench applied over the period is the last one sent; after a gap longer than
    safety.velocity_timeout (a safe state) the velocity part restarts from m, the
    current estimate is kept.
    """
    b = cur.bearing(m.t_l, m.t_r)
    o = cs.cur
    if o is None:
        est, t0 = cur.Estimate(*cur.initial(m.u, m.v)), t
        c_f, c_r = est.c_x, math.nan  # c_r: none before the first decline
    else:
        h, t0 = t - o.t, o.t_start
        if 0.0 <= h <= s.safety.velocity_timeout:
            est = cur.Estimate(*cur.step(o.est, o.seen, (m.u, m.v, m.w, b), cs.tau_last, h,
                                         s.vehicle, s.estimator))
        else:
            est = o.est._replace(u_hat=m.u, v_hat=m.v)
        c_f, c_r = cur.resume_filtered(o.c_f, o.c_r, est.c_x, h, s.estimator)
    return cs.evolve(cur=cur.Memory(t, est, (m.u, m.v, m.w, b), t0, c_f, c_r))


def decline_step(cs: ControllerState, m: Measurement, t: float, s: Scenario):
    """Return the state after the decline decision (homing, stage 1, declined only)."""
    stage = cs.sup.stage
    if stage not in (Stage.HOMING, Stage.STAGE1, Stage.DECLINED):
        return cs
    c_x, c_r = cs.cur.c_f, cs.cur.c_r  # low-passed cross-track (current.resume_filtered)
    e = s.estimator
    v_lim = cur.authority_limit(s.vehicle, s.actuation)
    code = sup.STAGE_CODE[stage]
    left = sup.STAGE_CODE[cs.declined_from] if cs.declined_from is not None else code
    new, left, hold, c_r2 = cur.decline_update(
        code, left, cs.hold, c_x, c_r, t - cs.cur.t_start, t - cs.t_declined,
        range_to_dock(m.t_l, m.t_r), m.t_l, m.t_r, s.supervisor.switch_range, e, v_lim)
    if new == code:
        return cs
    c = cur.deciding(c_x, c_r)  # the estimate that decided (current.decide)
    if new == sup.DECLINED:
        ratio, until = e.decline_ratio, ''
        if abs(c) < e.decline_ratio * v_lim:  # the commit gate
            c, ratio = c_x, e.commit_ratio
            until = f' before the estimate settled ({e.commit_time} s)'
        why = (f'{cur.REASON}: cross-track current {abs(c):.3f} m/s >= '
               f'{ratio} x authority limit {v_lim:.3f} m/s{until}')
        return cs.evolve(sup=sup.decline(cs.sup, t, why), declined_from=stage, hold=hold,
                         cur=cs.cur._replace(c_r=c_r2), t_declined=t)
    why = (f'resumed: cross-track current {abs(c):.3f} m/s <= '
           f'{e.resume_ratio} x authority limit {v_lim:.3f} m/s')
    return cs.evolve(sup=sup.resume(cs.sup, cs.declined_from, t, why))


def engage_stage2(cs: ControllerState, m: Measurement, t: float, s: Scenario):
    """Return the state at the switch: profile from the current l_x, bumpless filter."""
    l_x, _ = distances(m.t_l, m.t_r)
    return cs.evolve(profile=Profile.start(l_x, t, s.stage2), y=cs.tau_last)


def advance_stage(cs: ControllerState, range_m: float, m: Measurement, t: float,
                  s: Scenario) -> ControllerState:
    """Return the state after the supervisor has seen range_m [m] at time t."""
    if cs.sup.stage == Stage.HOMING:
        return advance_homing(cs, m, t, s)
    new = sup.step(cs.sup, range_m, t, s.supervisor)
    if new is cs.sup:
        return cs
    cs2 = cs.evolve(sup=new)  # a new stage, or the switch's hold begun or ended
    if new.t_switch is not None and cs.sup.t_switch is None:
        cs2 = engage_stage2(cs2, m, t, s)
    return cs2


def advance_homing(cs: ControllerState, m: Measurement, t: float, s: Scenario):
    """Return the state of the homing leg: side settled at the start, one-shot hand-over."""
    settling = t - (cs.sup.t_start or 0.0) < s.approach.side_settle
    if cs.side == 0.0:  # the first fix
        cs = cs.evolve(l_y_bar=abs(distances(m.t_l, m.t_r)[1]))
    side, due = sup.homing_step(cs.side, settling, m.t_l, m.t_r, cs.l_x_bar, cs.l_y_bar,
                                s.approach)
    if side != cs.side:
        cs = cs.evolve(side=side)
    if due:
        why = (f'l_x_bar {cs.l_x_bar:.2f} m >= staging_distance '
               f'{s.approach.staging_distance} m, l_y_bar {cs.l_y_bar:.2f} m <= '
               f'handover_lateral {s.approach.handover_lateral} m')
        cs = cs.evolve(sup=sup.hand_over(cs.sup, t, why))
    return cs


def observe(cs: ControllerState, m: Measurement, t: float, s: Scenario):
    """
    Return (state, measurement) after the station observer has seen m at t [s].

    The observer starts from the fixes at its first step, and starts again from them
    after a gap longer than safety.usbl_timeout (a safe state stops the steps).
    """
    o = cs.obs
    h = -1.0 if o is None else t - o.t
    if 0.0 <= h <= s.safety.usbl_timeout:
        t0 = o.t_start
        x = observer.step(o.state, m, h, o.vel, t - t0, s.usbl)
    else:
        t0 = t
        x = observer.from_fixes(m.t_l, m.t_r)
    cs = cs.evolve(obs=observer.Memory(t, x, (m.u, m.v, m.w), t0))
    return cs, observer.estimate(x, m, s.usbl, baseline(s.station))


def step(cs: ControllerState, m: Measurement, t: float, dt: float, s: Scenario,
         range_m: float | None = None):
    """
    Run one controller period of dt [s] at time t [s]; return (new state, Output).

    m is the measurement at t; with the station observer on (usbl.observer_rate or
    observer_bearing_rate > 0) the laws and the supervisor see its estimate instead.
    range_m overrides the measured range for the supervisor (supervisor.range_source
    'true' in simulation).
    """
    if observer.enabled(s.usbl):
        cs, m = observe(cs, m, t, s)
    if s.estimator.enabled:
        cs = decline_step(estimate_current(cs, m, t, s), m, t, s)
    r = range_to_dock(m.t_l, m.t_r)
    cs = advance_stage(cs, r if range_m is None else range_m, m, t, s)
    stage = cs.sup.stage
    tau_cmd, terms = law(stage, m, t, cs, s)
    filtering = stage == Stage.STAGE2 and s.actuation.filter_cutoff > 0.0
    y = actuation.filter_step(tau_cmd, cs.y, dt, s.actuation) if filtering else cs.y
    tau = actuation.applied(tau_cmd, y, filtering, s.actuation)
    new = {'y': y, 'tau_last': tau}  # one copy of the state a step
    if stage == Stage.STAGE2:
        new['psi_hat_v'] = tuple(p + dt * d for p, d in zip(cs.psi_hat_v, terms.psi_hat_v_dot))
        new['psi_hat_w'] = tuple(p + dt * d for p, d in zip(cs.psi_hat_w, terms.psi_hat_w_dot))
    elif stage == Stage.HOMING:
        new['l_x_bar'], new['l_y_bar'] = approach.l_bar_step(m.t_l, m.t_r, cs.l_x_bar,
                                                             cs.l_y_bar, dt, s.approach)
    return cs.evolve(**new), Output(tau_cmd, tau, terms, r, m)
