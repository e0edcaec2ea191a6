"""
The controller as it runs onboard: inputs checked, fixes tracked, safe states, the law.

`ControllerRuntime` is what the docking_controller node and the offline ZOH simulator
both run, so they cannot drift apart. Inputs come in as plain numbers with their stamps
and frames; `step(t, dt)` returns the wrench to apply and what the node publishes
(`StepResult.errors`: docking/errors in ERROR_NAMES order, `StepResult.current`).

Safe states (ours; the paper assumes perfect sensors). While any of these holds the
controller commands the safe wrench, a ZERO force and torque (the vehicle coasts and its
damping slows it; depth and attitude stay with the vehicle's own controllers), keeps
its stage, estimates and profile as they were, and reports the fault; it resumes on its
own when the inputs are good again:
- 'usbl_timeout': no accepted fix of a transponder for safety.usbl_timeout (or none yet);
- 'no_velocity': no velocity for safety.velocity_timeout (or none yet);
- 'invalid_input': the last message of an input was NaN/inf (dropped);
- 'wrong_frame': the last message of an input was not in safety.frame_id (dropped);
- 'stamp_backwards': the last message of an input was older than its predecessor;
- 'stamp_ahead': the last message of an input was stamped more than
  safety.max_stamp_ahead after `now` (the node clock; in lockstep the step being
  computed), when the caller gives `now`. Such a stamp never becomes the input's latest
  stamp; and an accepted stamp that `now` has fallen behind by more than that (the clock
  went back) is forgotten with what was built on it, so good input is taken again at
  once, whatever stamps came before;
- 'coincident_transponders': |t_l - t_r| < safety.min_baseline_ratio L_t (and always
  below 1 um, where the laws would divide by zero);
- 'out_of_range': the last fix was beyond safety.max_fix_range, or the last velocity
  beyond safety.max_speed (dropped);
- 'numerical': the law gave a non-finite command (or overflowed): never sent.
A fix that jumped beyond what the vehicle's measured motion allows (safety.plausibility,
core.models.fixes) is rejected and counted ('<side>_implausible'), not a fault: the
carried estimate goes on, and a transponder with only such fixes ends in usbl_timeout.
A stage-2 overshoot (l_x < -safety.overshoot_margin within the station's width, for
safety.overshoot_hold) aborts.
"""

from dataclasses import replace
import math
from typing import NamedTuple

from . import controller
from ..laws import supervisor as sup
from ..laws.stage1 import alpha_1
from ..laws.stage2 import distances, Stage2Terms
from ..laws.supervisor import ACTIVE, Stage, STAGE_CODE
from ..laws.terms import CURRENT, ESTIMATES, law_terms, STEP, TAU_CMD, TERMS
from ..models.fixes import FixTracker
from ..models.usbl import baseline, Measurement
from ..params import Current, Scenario

SAFE_WRENCH = (0.0, 0.0, 0.0)  # [N, N, N m]
INPUTS = ('left', 'right', 'twist')
ERROR_NAMES = [*STEP, *TERMS, *TAU_CMD, *ESTIMATES, *CURRENT]  # docking/errors, in order


class StepResult(NamedTuple):
    """One step: the wrench to apply, the law's output (None if not run), the faults."""

    tau: tuple  # [N, N, N m]
    out: object  # controller.Output or None
    faults: tuple  # active fault names, empty when healthy
    measurement: object  # Measurement used, or None
    cs: object = None  # controller.ControllerState after the step (with out)
    t: float = math.nan  # [s] the step's time (with out)

    def errors(self) -> list:
        """Return docking/errors of a step that ran the law: ERROR_NAMES' values."""
        return error_values(self.cs, self.out, self.t)

    def current(self) -> tuple:
        """Return the station-frame current estimate (c_x, c_y) [m/s] after the step."""
        return controller.current_estimate(self.cs)


def error_values(cs, out, t: float) -> list:
    """
    Return docking/errors (ERROR_NAMES order) of a step at t [s]: state cs, law output out.

    l_x, l_y, alpha_1 [m, m, rad] of out.m, as stage 2's law computed them (Stage2Terms);
    l_xd [m] is the profile's at t in stage 2, NaN elsewhere.
    """
    terms, m = out.terms, out.m
    if isinstance(terms, Stage2Terms):
        geo, l_xd = (terms.l_x, terms.l_y, terms.alpha_1), cs.profile.at(t)[0]
    else:
        geo, l_xd = (*distances(m.t_l, m.t_r), alpha_1(m.t_l, m.t_r)), math.nan
    return [STAGE_CODE[cs.sup.stage], out.range_m, *geo, *law_terms(terms, l_xd),
            *out.tau_cmd, *cs.psi_hat_v, *cs.psi_hat_w, *controller.current_estimate(cs)]


def finite(*xs) -> bool:
    """Tell whether every number is finite."""
    return all(map(math.isfinite, xs))


def controller_scenario(s: Scenario) -> Scenario:
    """
    Return the scenario the controller runs on: the plant's current and truth removed.

    The current and the plant's own vehicle values (Scenario.truth) are the plant's
    truth (core.models.ocean, model error): a controller that read them would know what
    a vehicle cannot; it estimates the current (estimator section) and adapts the damping
    (stage 2) on its nominal model.
    """
    if s.current == Current() and not s.truth:
        return s
    return replace(s, current=Current(), truth=())


class ControllerRuntime:
    """Input checks, fix tracking, safe states and the pure controller, for one vehicle."""

    def __init__(self, s: Scenario, started: bool = False, t: float = 0.0):
        s = controller_scenario(s)
        self.s = s
        self.cs = controller.initial_state(s, started=started, t=t)
        self.tracker = FixTracker(s.usbl, s.safety)
        self.twist = None  # (t, u, v, w)
        self.input_fault = dict.fromkeys(INPUTS)  # input -> fault name or None
        self.last_stamp = dict.fromkeys(INPUTS, -math.inf)
        self.counts = {}
        self.faults = ()
        self.overshoot_since = None
        self.L_t = baseline(s.station)

    @property
    def stage(self) -> Stage:
        """Return the latched stage."""
        return self.cs.sup.stage

    def count(self, key: str):
        """Count a rejected input by reason."""
        self.counts[key] = self.counts.get(key, 0) + 1

    def _check(self, name: str, t: float, frame: str, values, now=None) -> str | None:
        sf = self.s.safety
        limit = sf.max_speed if name == 'twist' else sf.max_fix_range
        if now is not None and self.last_stamp[name] > now + sf.max_stamp_ahead:
            self._forget(name)  # the clock went back past what was accepted
        if not finite(t, *values):
            why = 'invalid_input'
        elif max(map(abs, values)) > limit:
            why = 'out_of_range'
        elif frame != sf.frame_id:
            why = 'wrong_frame'
        elif now is not None and t > now + sf.max_stamp_ahead:
            why = 'stamp_ahead'
        elif t < self.last_stamp[name]:
            why = 'stamp_backwards'
        else:
            self.input_fault[name] = None
            self.last_stamp[name] = t
            return None
        self.input_fault[name] = why
        self.count(f'{name}_{why}')
        return why

    def _forget(self, name: str):
        """Drop an input's latest stamp and the estimates built on it (clock went back)."""
        self.count(f'{name}_clock_back')
        self.last_stamp[name] = -math.inf
        if name == 'twist':
            self.twist = None
            self.tracker.vel.clear()
        else:
            self.tracker.tracks.pop(name, None)

    def on_fix(self, side: str, t_m: float, x: float, y: float, frame: str,
               now: float | None = None) -> str | None:
        """Take a fix of 'left'/'right' stamped t_m [s] (`now` [s]: see stamp_ahead)."""
        why = self._check(side, t_m, frame, (x, y), now)
        if why is not None:
            return why
        why = self.tracker.add_fix(side, t_m, (x, y))
        if why is not None:
            self.count(f'{side}_{why}')
        return why

    def on_twist(self, t: float, u: float, v: float, w: float, frame: str,
                 now: float | None = None) -> str | None:
        """Take a body velocity stamped t [s]; return a rejection reason."""
        why = self._check('twist', t, frame, (u, v, w), now)
        if why is None:
            self.twist = (t, u, v, w)
            self.tracker.add_velocity(t, u, v, w)
        return why

    def start(self, t: float) -> bool:
        """Engage the docking from idle; return whether it started."""
        if self.stage != Stage.IDLE:
            return False
        self.cs = self.cs.evolve(sup=sup.start(
            self.cs.sup, t, homing=self.s.approach.mode == 'anywhere'))
        return True

    def abort(self, t: float, why: str):
        """Abort the docking (terminal)."""
        self.cs = self.cs.evolve(sup=sup.abort(self.cs.sup, t, why))

    def current_faults(self, t: float) -> tuple:
        """Return the faults that hold at time t [s]."""
        sf = self.s.safety
        f = [why for why in self.input_fault.values() if why is not None]
        if len(f) > 1:
            f = list(dict.fromkeys(f))
        tl, tr = self.tracker.tracks.get('left'), self.tracker.tracks.get('right')
        if tl is None or tr is None or t - tl.t_fix > sf.usbl_timeout or \
                t - tr.t_fix > sf.usbl_timeout:
            f.append('usbl_timeout')
        if self.twist is None or t - self.twist[0] > sf.velocity_timeout:
            f.append('no_velocity')
        if tl is not None and tr is not None:  # both carried to t by advance()
            pl, pr = self.tracker.predict('left', t), self.tracker.predict('right', t)
            if math.hypot(pl[0] - pr[0], pl[1] - pr[1]) < max(sf.min_baseline_ratio * self.L_t,
                                                              1e-6):
                f.append('coincident_transponders')
        return tuple(f)

    def step(self, t: float, dt: float, range_m: float | None = None) -> StepResult:
        """Run one control period at t [s] (dt [s] since the last); return the result."""
        if self.stage not in ACTIVE:
            return StepResult(SAFE_WRENCH, None, (), None)
        self.tracker.advance(t)
        self.faults = self.current_faults(t)
        if self.faults:
            return StepResult(SAFE_WRENCH, None, self.faults, None)
        tw = self.twist
        m = Measurement(self.tracker.tracks['left'].p, self.tracker.tracks['right'].p,
                        tw[1], tw[2], tw[3])
        try:
            cs, out = controller.step(self.cs, m, t, dt, self.s, range_m=range_m)
        except (ArithmeticError, ValueError):
            cs, out = None, None
        if out is None or not finite(*out.tau, *out.tau_cmd):
            self.count('numerical')
            self.faults = ('numerical',)
            return StepResult(SAFE_WRENCH, None, self.faults, m)
        self.cs = cs
        self._check_overshoot(out.m, t)
        return StepResult(out.tau, out, (), out.m, self.cs, t)

    def _check_overshoot(self, m: Measurement, t: float):
        sf = self.s.safety
        if sf.overshoot_margin <= 0.0 or self.stage != Stage.STAGE2:
            return
        l_x, l_y = distances(m.t_l, m.t_r)
        if not (l_x < -sf.overshoot_margin and abs(l_y) < 0.5 * self.L_t + sf.overshoot_margin):
            self.overshoot_since = None
            return
        if self.overshoot_since is None:
            self.overshoot_since = t
        if t - self.overshoot_since >= sf.overshoot_hold:
            self.abort(t, f'stage-2 overshoot: l_x = {l_x:.2f} m past the dock for '
                          f'{t - self.overshoot_since:.1f} s (margin {sf.overshoot_margin} m)')
