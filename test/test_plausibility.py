"""
The plausibility gate and the confirmed switch: what the controller believes of a fix.

A fix may differ from the carried last accepted fix of its transponder by at most
safety.max_speed x its age + 2 safety.fix_noise (core.models.fixes); the switch to
stage 2 needs the range at or below switch_range for supervisor.switch_hold
(core.laws.supervisor.step). On the paper's fixes (ideal, or Section 4's noise) the
gate is inert: the ZOH runs, what the nodes run, are the same to the bit with it off.
"""

import math

from auv_docking.config import load_scenario
from auv_docking.core.laws import supervisor as sup
from auv_docking.core.laws.supervisor import Stage
from auv_docking.core.models import fixes
from auv_docking.core.models.fixes import FixTracker
from auv_docking.core.onboard.runtime import ControllerRuntime
from auv_docking.core.params import ParameterError, Supervisor
from auv_docking.core.sim.simulate import simulate
import numpy as np
import pytest

PAPER = load_scenario('paper.yaml')
FRAME = PAPER.safety.frame_id


def _zoh(cfg, sets=()):
    return simulate(load_scenario(cfg, ['sim.continuous=false', *sets]))


@pytest.mark.parametrize('cfg, sets', [('paper.yaml', ()),
                                       ('paper_noisy.yaml', ('sim.t_max=40.0',))])
def test_the_gate_is_inert_on_the_papers_fixes(cfg, sets, monkeypatch):
    """
    Check paper.yaml and paper_noisy.yaml in the ZOH path: the same log with the gate off.

    The gate never fires on them (counted), and a tight gate (fix_noise 0, max_speed
    0.3 m/s) does change the noisy run, so the comparison can see the gate act.
    """
    fired = []
    real = FixTracker.implausible

    def counted(self, tr, t_m, p):
        out = real(self, tr, t_m, p)
        fired.append(out)
        return out
    monkeypatch.setattr(FixTracker, 'implausible', counted)
    on = _zoh(cfg, sets)
    assert fired and not any(fired), sum(fired)
    off = _zoh(cfg, (*sets, 'safety.plausibility=false'))
    assert np.array_equal(on.log, off.log, equal_nan=True)
    assert (on.t_switch, on.t_dock) == (off.t_switch, off.t_dock)
    if cfg == 'paper_noisy.yaml':
        tight = _zoh(cfg, (*sets, 'safety.fix_noise=0.0', 'safety.max_speed=0.3'))
        assert not np.array_equal(on.log, tight.log, equal_nan=True)


def _tracker(**safety):
    s = load_scenario('paper.yaml', [f'safety.{k}={v}' for k, v in safety.items()])
    tr = FixTracker(s.usbl, s.safety)
    tr.add_velocity(0.0, 1.0, 0.0, 0.0)  # 1 m/s forward: a fixed point comes 1 m/s closer
    return tr


def test_a_jump_beyond_max_speed_and_the_noise_is_implausible():
    """
    Check the rule at its value: |p - carry(p_last)| <= max_speed x age + 2 fix_noise.

    Carried with the velocity (1 m/s forward), a fix at (40 - t, 1) is the same point;
    the allowance after 1 s is 2 x 1 + 2 x 0.5 = 3 m. Broken on purpose once: the fix
    compared with the last fix uncarried: the 'moved as the vehicle did' fix at 10 s
    (10 m off its uncarried predecessor) was called implausible.
    """
    tr = _tracker(max_speed=2.0, fix_noise=0.5)
    assert tr.add_fix('left', 0.0, (40.0, 1.0)) is None  # the first fix: nothing to check
    assert tr.add_fix('left', 1.0, (39.0 + 3.0 - 1e-6, 1.0)) is None  # at the allowance
    tr = _tracker(max_speed=2.0, fix_noise=0.5)
    tr.add_fix('left', 0.0, (40.0, 1.0))
    assert tr.add_fix('left', 1.0, (39.0 + 3.0 + 1e-6, 1.0)) == 'implausible'
    assert tr.add_fix('left', 1.0, (39.0, 1.0 - 3.0 - 1e-6)) == 'implausible'
    assert tr.add_fix('left', 10.0, (30.0, 1.0)) is None  # where the motion carried it
    for k in range(10):  # never taken by a re-acquisition (usbl.max_rejects 5)
        assert tr.add_fix('left', 10.0 + 0.01 * k, (5.0, 1.0)) == 'implausible'
    assert tr.add_fix('left', 40.0, (5.0, 1.0)) is None  # the allowance grew with the age
    off = _tracker(plausibility='false', max_speed=2.0, fix_noise=0.5)
    off.add_fix('left', 0.0, (40.0, 1.0))
    assert off.add_fix('left', 0.1, (5.0, 1.0)) is None  # gate off: as before
    assert FixTracker(PAPER.usbl).add_fix('left', 0.0, (1.0, 1.0)) is None  # no safety


def test_the_allowance_is_exact_at_its_bound_and_counts_a_short_age():
    """
    Check a jump of exactly the allowance is taken, and a short age is not rounded up.

    No velocity history, so the last fix is not carried: at an age of 0.5 s the
    allowance is 20 x 0.5 + 2 x 5 = 20 m, in exact floats. A jump of 20 m is taken; at
    an age of 0.1 s, 13 m is beyond 20 x 0.1 + 10 = 12 m. Fails on: `>` -> `>=`, the
    age's floor 0.0 -> 1.0.
    """
    s = load_scenario('paper.yaml', ['safety.max_speed=20.0', 'safety.fix_noise=5.0'])
    tr = FixTracker(s.usbl, s.safety)
    assert tr.add_fix('left', 1.0, (30.0, 4.0)) is None
    assert tr.add_fix('left', 1.5, (50.0, 4.0)) is None  # |jump| = 20 m = the allowance
    assert tr.add_fix('left', 1.6, (50.0, 17.0)) == 'implausible'  # 13 m > 12 m


def test_the_rule_is_documented_with_its_formula():
    """Check the module docstring states the rule the code applies."""
    assert 'max_speed (t_m - t_fix) + 2 fix_noise' in fixes.__doc__


def _stage1_runtime(s=PAPER):
    rt = ControllerRuntime(s, started=True)
    return rt


def _feed(rt, t, left, right, forged=()):
    rt.on_twist(t, 1.0, 0.0, 0.0, FRAME)
    for side, p in (('left', left), ('right', right)):
        rt.on_fix(side, t, p[0], p[1], FRAME)
    for side, p in forged:
        rt.on_fix(side, t, p[0], p[1], FRAME)
    return rt.step(t, 0.01)


def test_forged_teleporting_pairs_leave_stage_and_commands_as_without_them():
    """
    Check forged pairs of 3 s at a 5 m range, 100 Hz, next to the true fixes.

    The vehicle at about 40.8 m from the dock; the forged pairs say 5 m (it switched to
    stage 2 and commanded (-500, -100, 12.5) before). With the gate: the same stage and
    the same commands as the run without them, every forged fix counted implausible.
    Broken on purpose once: the gate off (safety.plausibility false): stage 2 at the
    first forged pair and the commands differed.
    """
    runs = []
    for forge in (False, True):
        rt = _stage1_runtime()
        taus = []
        for k in range(300):
            t = 0.01 * k
            x = 40.8 - 1.0 * t  # closing at 1 m/s
            forged = ((('left', (5.0, 1.0)), ('right', (5.0, -1.0))) if forge else ())
            taus.append(_feed(rt, t, (x, 1.0), (x, -1.0), forged).tau)
        runs.append((rt.stage, taus, rt.counts))
    assert runs[0][0] == runs[1][0] == Stage.STAGE1
    assert runs[0][1] == runs[1][1]
    assert runs[1][2].get('left_implausible') == runs[1][2].get('right_implausible') == 300
    assert 'left_implausible' not in runs[0][2]


def test_the_switch_waits_for_the_range_to_stay_below_for_switch_hold():
    """
    Check supervisor.switch_hold: below switch_range for the hold, every step, then stage 2.

    A dip below for less than the hold starts nothing; back above, the hold starts
    again; switch_hold 0 is the paper's switch at once. Broken on purpose once: t_below
    not reset when the range went back above: the second dip switched early.
    """
    p = Supervisor(switch_range=25.0, switch_hold=2.0)
    s = sup.start(sup.SupervisorState(), 0.0)
    s = sup.step(s, 24.0, 1.0, p)
    assert s.stage == Stage.STAGE1 and s.t_below == 1.0
    s = sup.step(s, 24.0, 2.9, p)
    assert s.stage == Stage.STAGE1
    s = sup.step(s, 26.0, 3.0, p)  # back above: the hold starts again
    assert s.t_below is None
    s = sup.step(s, 24.0, 3.5, p)
    s = sup.step(s, 23.0, 5.4, p)
    assert s.stage == Stage.STAGE1
    s = sup.step(s, 22.0, 5.5, p)
    assert s.stage == Stage.STAGE2 and s.t_switch == 5.5 and 'for 2.00 s' in s.reason
    paper = sup.step(sup.start(sup.SupervisorState(), 0.0), 25.0, 1.0, Supervisor())
    assert paper.stage == Stage.STAGE2 and paper.t_switch == 1.0
    assert paper.reason == 'range 25.00 m <= switch_range 25.0 m'


def test_switch_hold_needs_the_discrete_loop():
    """Check switch_hold > 0 with sim.continuous true is refused (the loop switches at once)."""
    with pytest.raises(ParameterError, match='needs sim.continuous false'):
        load_scenario('paper.yaml', ['supervisor.switch_hold=1.0'])
    s = load_scenario('paper.yaml', ['supervisor.switch_hold=1.0', 'sim.continuous=false',
                                     'sim.t_max=80.0'])
    r = simulate(s)
    base = simulate(load_scenario('paper.yaml', ['sim.continuous=false', 'sim.t_max=80.0']))
    assert math.isclose(r.t_switch, base.t_switch + 1.0, abs_tol=0.011), \
        (r.t_switch, base.t_switch)


def test_a_campaign_of_fixes_runs_the_onboard_gate(monkeypatch):
    """
    Check campaigns of a scenario with fixes apply the node's gate (one law, not two).

    realistic.yaml (1 Hz fixes) runs the onboard runtime per run (batch_py), not the
    numba kernel: the gate judges every fix of its runs (counted here), and each run is
    simulate()'s. Broken on purpose once: the runtime's FixTracker made without the
    safety section: no fix judged, the test failed.
    """
    from auv_docking.core.sim.batch_py import needs_python_engine
    from auv_docking.core.sim.campaign import run_campaign
    judged = []
    real = FixTracker.implausible

    def counted(self, tr, t_m, p):
        judged.append(real(self, tr, t_m, p))
        return judged[-1]
    monkeypatch.setattr(FixTracker, 'implausible', counted)
    s = load_scenario('realistic.yaml', ['sim.t_max=40.0'])
    assert needs_python_engine(s)
    a = run_campaign(s, 2, 1, (60.0, 150.0))
    assert len(judged) > 2 * 2 * 30, len(judged)  # 2 runs, 2 sides, ~1 fix a second
    i = s.initial
    x0 = a.x0[0]
    one = simulate(load_scenario('realistic.yaml', [
        'sim.t_max=40.0', f'initial.x={float(x0[0])!r}', f'initial.y={float(x0[1])!r}',
        f'initial.yaw_deg={math.degrees(x0[2])!r}', f'noise.seed={int(a.seeds[0])}']))
    assert (i.u, i.v, i.w) == tuple(x0[3:])
    final = one.log[-1, [1, 2, 3, 4, 5, 6]]
    assert np.array_equal(final, a.results['final'][0])
