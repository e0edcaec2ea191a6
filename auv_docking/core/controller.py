"""
The two-stage docking controller as a pure, discrete-time step (what the node runs).

`law` evaluates the active stage's law; `step` adds the supervisor, the stage-2
profile, the adaptation (explicit Euler over the step) and the actuation stage. The
offline continuous loop (core.loop) calls the same law functions inside RK4 instead.
"""

from dataclasses import dataclass, replace

from . import actuation
from . import approach
from . import observer
from . import supervisor as sup
from .params import Scenario
from .stage1 import stage1_law
from .stage2 import distances, initial_estimates, Profile, stage2_law
from .supervisor import Stage, SupervisorState
from .usbl import baseline, Measurement, range_to_dock
from .vehicle import psi_v_true, psi_w_true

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


@dataclass(frozen=True)
class Output:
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


def engage_stage2(cs: ControllerState, m: Measurement, t: float, s: Scenario):
    """Return the state at the switch: profile from the current l_x, bumpless filter."""
    l_x, _ = distances(m.t_l, m.t_r)
    return replace(cs, profile=Profile.start(l_x, t, s.stage2), y=cs.tau_last)


def advance_stage(cs: ControllerState, range_m: float, m: Measurement, t: float,
                  s: Scenario) -> ControllerState:
    """Return the state after the supervisor has seen range_m [m] at time t."""
    if cs.sup.stage == Stage.HOMING:
        return advance_homing(cs, m, t, s)
    new = sup.step(cs.sup, range_m, t, s.supervisor)
    if new.stage is cs.sup.stage:
        return cs
    cs2 = replace(cs, sup=new)
    if new.t_switch is not None and cs.sup.t_switch is None:
        cs2 = engage_stage2(cs2, m, t, s)
    return cs2


def advance_homing(cs: ControllerState, m: Measurement, t: float, s: Scenario):
    """Return the state of the homing leg: side settled at the start, one-shot hand-over."""
    settling = t - (cs.sup.t_start or 0.0) < s.approach.side_settle
    if cs.side == 0.0:  # the first fix
        cs = replace(cs, l_y_bar=abs(distances(m.t_l, m.t_r)[1]))
    side, due = sup.homing_step(cs.side, settling, m.t_l, m.t_r, cs.l_x_bar, cs.l_y_bar,
                                s.approach)
    if side != cs.side:
        cs = replace(cs, side=side)
    if due:
        why = (f'l_x_bar {cs.l_x_bar:.2f} m >= staging_distance '
               f'{s.approach.staging_distance} m, l_y_bar {cs.l_y_bar:.2f} m <= '
               f'handover_lateral {s.approach.handover_lateral} m')
        cs = replace(cs, sup=sup.hand_over(cs.sup, t, why))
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
    cs = replace(cs, obs=observer.Memory(t, x, (m.u, m.v, m.w), t0))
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
    r = range_to_dock(m.t_l, m.t_r)
    cs = advance_stage(cs, r if range_m is None else range_m, m, t, s)
    stage = cs.sup.stage
    tau_cmd, terms = law(stage, m, t, cs, s)
    filtering = stage == Stage.STAGE2 and s.actuation.filter_cutoff > 0.0
    y = actuation.filter_step(tau_cmd, cs.y, dt, s.actuation) if filtering else cs.y
    tau = actuation.applied(tau_cmd, y, filtering, s.actuation)
    if stage == Stage.STAGE2:
        pv = tuple(p + dt * d for p, d in zip(cs.psi_hat_v, terms.psi_hat_v_dot))
        pw = tuple(p + dt * d for p, d in zip(cs.psi_hat_w, terms.psi_hat_w_dot))
        cs = replace(cs, psi_hat_v=pv, psi_hat_w=pw)
    elif stage == Stage.HOMING:
        lx, ly = approach.l_bar_step(m.t_l, m.t_r, cs.l_x_bar, cs.l_y_bar, dt, s.approach)
        cs = replace(cs, l_x_bar=lx, l_y_bar=ly)
    return replace(cs, y=y, tau_last=tau), Output(tau_cmd, tau, terms, r, m)
