"""
The edges of the safety features: thresholds, wiring and resets (from mutants).

Each test was written from a mutant of test/benchmarks/mutation.py that the suite let
survive, and checked by applying that mutant by hand: the docstring names it ("fails
on: ..."). The thresholds are checked at the value itself and just past it, since the
parameter documentation says which side is which ("for this long", "above this").
Only public entry points are used.
"""

import math

from auv_docking.core.laws.supervisor import Stage
from auv_docking.core.models.fixes import FixTracker, propagate
from auv_docking.core.models.usbl import Measurement
from auv_docking.core.onboard import controller
from auv_docking.core.onboard.runtime import ControllerRuntime
from auv_docking.core.params import Current
import pytest
from test_safety_core import BASE, body_fixes, feed, PAPER, started, still_tracker

# Body-frame fixes (a, b + 1), (a, b - 1) of the paper's station (L_t = 2 m) give exactly
# l_x = a, l_y = b (core.laws.stage2.distances: l_x = (t_l,y t_r,x - t_l,x t_r,y) / L_t,
# l_y = (|t_l|^2 - |t_r|^2) / (2 L_t)), in binary floating point too for these values.


def fixes_at(l_x, l_y):
    """Return body fixes (t_l, t_r) whose station distances are exactly l_x, l_y [m]."""
    return (l_x, l_y + 1.0), (l_x, l_y - 1.0)


FAR = fixes_at(50.0, 0.0)  # 50 m ahead of the dock: stage 1


# ----- runtime: start, the current, the measurement it builds -------------------------

def test_start_engages_only_from_idle():
    """
    Check start() is refused (False, nothing changed) once started or aborted.

    Fails on: runtime start()'s `return False` -> `return True`.
    """
    rt = started(PAPER)
    before = rt.cs.sup
    assert rt.start(5.0) is False and rt.cs.sup == before
    rt.abort(6.0, 'test')
    assert rt.start(7.0) is False and rt.stage == Stage.ABORTED


def test_the_runtime_never_holds_the_plants_current():
    """
    Check a runtime made on a scenario with a current runs on one without it.

    The current is the plant's truth (runtime.controller_scenario). Fails on: the
    `s = controller_scenario(s)` line removed; its `==` -> `!=`.
    """
    s = PAPER.with_values({'current.x': 0.3, 'current.y': -0.2})
    assert ControllerRuntime(s).s.current == Current()
    assert ControllerRuntime(PAPER).s == PAPER


def test_the_law_sees_the_twist_as_given():
    """
    Check the runtime's command is the controller's on Measurement(fixes, u, v, w).

    u, v, w all different, so that no component can stand for another. Fails on:
    `tw[1], tw[2], tw[3]` -> `tw[1], tw[3], tw[3]` (v read as w).
    """
    t_l, t_r = body_fixes(-30.0, 20.0, 0.4)
    rt = started(PAPER)
    feed(rt, 1.0, t_l, t_r, twist=(1.2, 0.3, -0.05))
    res = rt.step(1.0, 0.01)
    cs = controller.initial_state(PAPER, started=True)
    _, out = controller.step(cs, Measurement(t_l, t_r, 1.2, 0.3, -0.05), 1.0, 0.01, PAPER)
    assert res.faults == () and res.tau == out.tau


# ----- runtime: the timeouts and limits at their values ------------------------------

@pytest.mark.parametrize('old', ['left', 'right'])
def test_a_fix_exactly_usbl_timeout_old_is_still_good(old):
    """
    Check usbl_timeout (3 s): a fix 3 s old is good, 3 s + 1 ms old is the timeout.

    Fails on: `t - tl.t_fix > usbl_timeout` -> `>=` (old='left') and the same for tr
    (old='right').
    """
    rt = started(PAPER)
    to = PAPER.safety.usbl_timeout
    t_l, t_r = FAR
    assert rt.on_fix(old, 0.5, *(t_l if old == 'left' else t_r), BASE) is None
    other = 'right' if old == 'left' else 'left'
    assert rt.on_fix(other, 3.0, *(t_r if old == 'left' else t_l), BASE) is None
    assert rt.on_twist(0.5 + to, 0.0, 0.0, 0.0, BASE) is None
    assert 'usbl_timeout' not in rt.step(0.5 + to, 0.01).faults
    assert 'usbl_timeout' in rt.step(0.5 + to + 1e-3, 0.01).faults


def test_a_velocity_exactly_velocity_timeout_old_is_still_good():
    """
    Check velocity_timeout (1 s): a twist 1 s old is good, 1 s + 1 ms old is not.

    Fails on: `t - self.twist[0] > velocity_timeout` -> `>=`.
    """
    rt = started(PAPER)
    assert rt.on_twist(2.5, 0.0, 0.0, 0.0, BASE) is None
    for side, p in zip(('left', 'right'), FAR):
        assert rt.on_fix(side, 3.0, *p, BASE) is None
    assert 'no_velocity' not in rt.step(3.5, 0.01).faults
    assert 'no_velocity' in rt.step(3.5 + 1e-3, 0.01).faults


@pytest.mark.parametrize('name', ['fix', 'twist'])
def test_a_value_at_the_limit_is_taken_and_beyond_it_rejected(name):
    """
    Check max_fix_range (10 km) and max_speed (20 m/s) are "farther / above this".

    Fails on: `abs(x) > limit` -> `>=`.
    """
    rt = ControllerRuntime(PAPER)
    if name == 'fix':
        lim = PAPER.safety.max_fix_range
        assert rt.on_fix('left', 1.0, lim, -lim, BASE) is None
        assert rt.on_fix('left', 2.0, lim * (1 + 1e-12), 0.0, BASE) == 'out_of_range'
    else:
        lim = PAPER.safety.max_speed
        assert rt.on_twist(1.0, lim, -lim, lim, BASE) is None
        assert rt.on_twist(2.0, 0.0, 0.0, lim * (1 + 1e-12), BASE) == 'out_of_range'


@pytest.mark.parametrize('ratio, sep, coincident', [
    (0.25, 0.5, False),  # exactly ratio L_t = 0.5 m apart: not below it
    (0.25, 0.4, True),  # below 0.5 m (but above ratio / L_t = 0.125 m)
    (0.0, 1.5e-6, False),  # the 1 um floor, with the ratio off
    (0.0, 0.5e-6, True),
])
def test_coincident_transponders_below_ratio_times_baseline_or_one_micron(ratio, sep,
                                                                          coincident):
    """
    Check 'coincident_transponders' holds below max(ratio L_t, 1 um), not at it.

    Fails on: `< max(...)` -> `<=` (case 1), `ratio * L_t` -> `ratio / L_t` (case 2),
    the floor 1e-6 -> 2e-6 (case 3).
    """
    s = PAPER.with_values({'safety.min_baseline_ratio': ratio})
    rt = started(s)
    feed(rt, 1.0, (40.0, 0.5 * sep), (40.0, -0.5 * sep), twist=(0.0, 0.0, 0.0))
    assert ('coincident_transponders' in rt.step(1.0, 0.01).faults) is coincident


def in_stage2_at(margin):
    """Return a runtime in stage 2 (switched at t = 0 on fixes 1 m ahead), margin [m]."""
    s = PAPER.with_values({'safety.overshoot_margin': margin,
                           'safety.overshoot_hold': 0.05})
    rt = started(s)
    feed(rt, 0.0, *fixes_at(1.0, 0.0), twist=(0.0, 0.0, 0.0))
    assert rt.step(0.0, 0.01).out is not None and rt.stage == Stage.STAGE2
    return rt


@pytest.mark.parametrize('l_x, l_y, aborts', [
    (-1.0, 0.0, False),  # l_x = -margin exactly: not past it
    (-1.25, 0.0, True),
    (-3.0, 2.0, False),  # |l_y| = L_t / 2 + margin exactly: not within the width
    (-3.0, -1.75, True),
])
def test_overshoot_is_strictly_past_the_margin_and_strictly_within_the_width(l_x, l_y,
                                                                             aborts):
    """
    Check the stage-2 overshoot rule at its two thresholds (margin 1 m, L_t = 2 m).

    Held for 0.1 s (hold 0.05 s). Fails on: `l_x < -margin` -> `<=` (case 1) and
    `abs(l_y) < 0.5 L_t + margin` -> `<=` (case 3).
    """
    rt = in_stage2_at(1.0)
    for k in range(1, 11):
        t = 0.01 * k
        feed(rt, t, *fixes_at(l_x, l_y), twist=(0.0, 0.0, 0.0))
        rt.step(t, 0.01)
    assert (rt.stage == Stage.ABORTED) is aborts


# ----- runtime: what a clock going back forgets ---------------------------------------

def accepted_until_100():
    """Return a runtime that took a twist (u = 1 m/s) and both fixes at 99-100 s."""
    rt = started(PAPER)
    for t in (99.0, 100.0):
        assert rt.on_twist(t, 1.0, 0.0, 0.0, BASE, now=t) is None
        for side, p in zip(('left', 'right'), FAR):
            assert rt.on_fix(side, t, *p, BASE, now=t) is None
    assert rt.step(100.0, 0.01).faults == ()
    return rt


def test_a_clock_back_on_the_twist_forgets_the_twist():
    """
    Check a twist 95 s in the past of the last one, and bad, leaves no velocity.

    The twist accepted at 100 s is forgotten (its stamp is ahead of the clock now), so
    'no_velocity' holds beside the bad input's own fault. Fails on: `self.twist = None`
    removed; `if name == 'twist'` -> `!=`.
    """
    rt = accepted_until_100()
    assert rt.on_twist(5.0, math.nan, 0.0, 0.0, BASE, now=5.0) == 'invalid_input'
    assert set(rt.step(5.0, 0.01).faults) >= {'invalid_input', 'no_velocity'}


def test_after_a_clock_back_fixes_are_carried_with_the_new_velocities_only():
    """
    Check the velocity history of before the clock went back is not used after it.

    After the clock back, the vehicle is still (u = 0): a fix stamped 4 s is carried
    to 5 s unchanged. With the old history (u = 1 m/s up to 100 s, kept because the new
    sample is older than its last) it would move 1 m. Fails on:
    `self.tracker.vel.clear()` removed.
    """
    rt = accepted_until_100()
    assert rt.on_twist(5.0, 0.0, 0.0, 0.0, BASE, now=5.0) is None
    for side, p in zip(('left', 'right'), FAR):
        assert rt.on_fix(side, 4.0, *p, BASE, now=5.0) is None
    res = rt.step(5.0, 0.01)
    assert res.faults == ()
    assert res.measurement.t_l == pytest.approx(FAR[0], abs=1e-12)
    assert res.measurement.t_r == pytest.approx(FAR[1], abs=1e-12)


def test_after_a_clock_back_the_law_runs_on_the_new_fixes():
    """
    Check a fix's track is dropped when the clock goes back past it.

    New fixes 10 m away from the old ones, stamped at the new clock: the law must see
    them (the old track, stamped 100 s, would refuse them as older and be carried back
    instead). Fails on: `self.tracker.tracks.pop(name, None)` removed; `if name ==
    'twist'` -> `!=`.
    """
    rt = accepted_until_100()
    new = fixes_at(40.0, 0.0)
    assert rt.on_twist(5.0, 0.0, 0.0, 0.0, BASE, now=5.0) is None
    for side, p in zip(('left', 'right'), new):
        assert rt.on_fix(side, 5.0, *p, BASE, now=5.0) is None
    res = rt.step(5.0, 0.01)
    assert res.faults == ()
    assert res.measurement.t_l == new[0] and res.measurement.t_r == new[1]


def test_a_law_that_raises_is_the_numerical_fault():
    """
    Check an ArithmeticError inside the law is the 'numerical' fault, not a crash.

    K1 = 1e110: the stage-1 law's K1 ** 3 raises OverflowError (a float power, unlike a
    product, raises). Fails on: `cs, out = None, None` (the except branch) removed:
    the step raised UnboundLocalError.
    """
    rt = started(PAPER.with_values({'stage1.K1': 1e110}))
    feed(rt, 0.0, *FAR)
    res = rt.step(0.0, 0.01)
    assert res.faults == ('numerical',) and res.out is None
    assert res.tau == (0.0, 0.0, 0.0) and rt.counts['numerical'] == 1


# ----- supervisor: stage codes, switch, homing decisions, baseline crossings ----------

def test_stage_codes_are_distinct_and_round_trip():
    """
    Check every stage has its own code, STAGE_OF inverts STAGE_CODE, declined is 7.

    The codes are what the logs, the campaign records and compiled code carry. Fails
    on: any constant of `range(8)` changed (the unpacking raises), two stages given
    one code.
    """
    from auv_docking.core.laws import supervisor as sup
    assert sorted(sup.STAGE_CODE.values()) == list(range(len(Stage)))
    assert all(sup.STAGE_OF[sup.STAGE_CODE[s]] is s for s in Stage)
    assert (sup.IDLE, sup.STAGE1, sup.STAGE2, sup.DOCKED, sup.DECLINED) == (0, 1, 2, 3, 7)


def test_supervisor_switch_codes_and_thresholds():
    """
    Check switch() on codes: stage 1 -> 2 at <= switch_range, 2 -> docked at <= dock_range.

    Only stage 1 switches and only stage 2 docks (homing, declined, idle keep their
    code at any range); threshold() is the range whose crossing ends the stage.
    Fails on: `code == STAGE1` -> `!=`, `range_m <= p.switch_range` -> `<`, the
    dock's `<=` -> `<`, `and` -> `or` in either, threshold's `==` -> `!=`.
    """
    from auv_docking.core.laws import supervisor as sup
    p = PAPER.supervisor  # switch 25 m, dock 0.5 m
    assert sup.switch(sup.STAGE1, 25.0, p) == sup.STAGE2
    assert sup.switch(sup.STAGE1, 25.0 + 1e-9, p) == sup.STAGE1
    assert sup.switch(sup.STAGE1, 0.5, p) == sup.DOCKED  # both in one step
    assert sup.switch(sup.STAGE2, 0.5, p) == sup.DOCKED
    assert sup.switch(sup.STAGE2, 0.5 + 1e-9, p) == sup.STAGE2
    assert sup.switch(sup.STAGE2, 100.0, p) == sup.STAGE2
    for code in (sup.IDLE, sup.HOMING, sup.DECLINED, sup.DOCKED, sup.ABORTED, sup.FAULT):
        assert sup.switch(code, 0.1, p) == code
    assert sup.threshold(sup.STAGE1, p) == 25.0
    assert sup.threshold(sup.STAGE2, p) == 0.5


def test_supervisor_homing_side_follows_the_fixes_while_settling_then_stays():
    """
    Check homing_step(): side from the fixes at first or while settling, kept after.

    Hand-over when l_x_bar >= staging_distance and l_y_bar <= handover_lateral, never
    while settling. Fails on: `side == 0.0 or settling` -> `and`, `not settling`
    dropped, the side kept while settling.
    """
    from auv_docking.core.laws import supervisor as sup
    ap = PAPER.approach
    left_side = body_fixes(-5.0, 30.0)  # x < 0: l_y = -x > 0: side +1
    right_side = body_fixes(5.0, 30.0)  # side -1
    ready = (ap.staging_distance, ap.handover_lateral)  # exactly at both limits
    not_ready = (ap.staging_distance - 1e-6, ap.handover_lateral)
    assert sup.homing_step(0.0, False, *left_side, *not_ready, ap) == (1.0, False)
    assert sup.homing_step(0.0, False, *right_side, *not_ready, ap) == (-1.0, False)
    assert sup.homing_step(1.0, False, *right_side, *not_ready, ap) == (1.0, False)
    assert sup.homing_step(1.0, True, *right_side, *ready, ap) == (-1.0, False)
    assert sup.homing_step(1.0, False, *right_side, *ready, ap) == (1.0, True)
    assert sup.homing_step(-1.0, False, *left_side,
                           ap.staging_distance, ap.handover_lateral + 1e-6, ap) == (-1.0, False)


def crossing_reference(p0, p1, a, b):
    """Return (r, f): p0 + r (p1 - p0) = a + f (b - a), a 2x2 linear solve."""
    import numpy as np
    d, e = np.subtract(p1, p0), np.subtract(b, a)
    r, f = np.linalg.solve(np.array([[d[0], -e[0]], [d[1], -e[1]]]), np.subtract(a, p0))
    return float(r), float(f)


@pytest.mark.parametrize('t_l, t_r', [((1.0, 0.0), (-1.0, 0.0)), ((3.0, -2.0), (1.5, 4.0))])
def test_supervisor_crosses_is_a_segment_intersection(t_l, t_r):
    """
    Check crosses() against a solved 2x2 intersection on 3000 random segments.

    Two stations, one skewed (both components of the baseline non-zero). Segments
    within 1e-6 of a degenerate case (an end on the line, the crossing at a
    transponder) are left out; the transponders themselves belong to the baseline.
    Fails on: each operator of crosses() swapped, the side test's `==` -> `!=`,
    `0.0 <= f <= 1.0` -> `<`.
    """
    import numpy as np
    from auv_docking.core.laws import supervisor as sup
    station = PAPER.with_values({'station.t_l': list(t_l), 'station.t_r': list(t_r)}).station
    rng = np.random.default_rng(17)
    n = [0, 0]
    for p in rng.uniform(-6.0, 6.0, (3000, 4)):
        p0, p1 = (float(p[0]), float(p[1])), (float(p[2]), float(p[3]))
        r, f = crossing_reference(p0, p1, t_l, t_r)
        if min(abs(r), abs(r - 1.0), abs(f), abs(f - 1.0)) < 1e-6:
            continue
        want = 0.0 <= r <= 1.0 and 0.0 <= f <= 1.0
        assert sup.crosses(p0, p1, station) == want, (p0, p1)
        n[want] += 1
    assert min(n) > 300, n  # enough of both answers
    for a in (t_l, t_r):  # through a transponder, across the baseline: a crossing
        nx, ny = t_r[1] - t_l[1], t_l[0] - t_r[0]  # normal to the baseline
        assert sup.crosses((a[0] + nx, a[1] + ny), (a[0] - nx, a[1] - ny), station)


def test_the_controller_runs_without_the_plants_truth_and_current():
    """
    Check the runtime's scenario has neither the plant's own vehicle values nor its current.

    A scenario with neither is kept as it is (the same object). Fails on: the truth kept
    when there is no current (`and not s.truth` dropped), the current kept.
    """
    from auv_docking.core.onboard.runtime import controller_scenario
    assert controller_scenario(PAPER) is PAPER
    truth = PAPER.with_truth({'vehicle.D_u': 2.0 * PAPER.vehicle.D_u})
    assert truth.truth and ControllerRuntime(truth).s.truth == ()
    sea = PAPER.with_values({'current.speed': 0.3})
    assert ControllerRuntime(sea).s.current == Current()
    assert ControllerRuntime(sea).s.vehicle == PAPER.vehicle


def test_controller_state_evolve_is_dataclasses_replace():
    """
    Check ControllerState.evolve gives what dataclasses.replace gives, and names fields.

    Fails on: a field not copied, a change not applied, the original changed, an unknown
    name taken silently.
    """
    from dataclasses import replace
    cs = controller.initial_state(PAPER, started=True)
    new = cs.evolve(side=-1.0, y=(1.0, 2.0, 3.0))
    assert new == replace(cs, side=-1.0, y=(1.0, 2.0, 3.0)) and new is not cs
    assert cs.side == 0.0 and cs.y == controller.ZERO3
    assert cs.evolve() == cs
    with pytest.raises(TypeError, match='not fields of ControllerState'):
        cs.evolve(sidee=1.0)


# ----- fix tracking: history window and count, instants, backwards carry, series -------

def test_fixes_history_keeps_the_last_30_s_and_holds_the_oldest_before_it():
    """
    Check the velocity history keeps 30 s (HISTORY_S): older velocities are not used.

    Samples every 1 s at u = 0.01 k m/s (k = 0..50): after t = 50 s the oldest kept
    is t = 19 s (the first at most 30 s before 50 s is 20 s; one older one is kept to
    cover it). A fix stamped 18.5 s carried to 50 s: 0.5 s at u(19 s), then each 1 s
    at u(k). Fails on: `popleft()` removed, HISTORY_S 30 -> 60, `vel[1][0] < t -
    HISTORY_S` -> `<=`, `len(self.vel) > 2` -> `> 3` (the 3-sample case).
    """
    tr = FixTracker(PAPER.usbl)
    for k in range(51):
        tr.add_velocity(float(k), 0.01 * k, 0.0, 0.0)
    moved = 0.5 * 0.19 + sum(0.01 * k for k in range(19, 50))
    assert tr.carry((100.0, 0.0), 18.5, 50.0) == pytest.approx((100.0 - moved, 0.0),
                                                               abs=1e-9)
    sparse = FixTracker(PAPER.usbl)  # 3 samples: the oldest goes, 2 stay
    for t, u in ((0.0, 5.0), (1.0, 1.0), (40.0, 0.0)):
        sparse.add_velocity(t, u, 0.0, 0.0)
    assert sparse.carry((100.0, 0.0), 0.5, 40.0)[0] == pytest.approx(100.0 - 39.5, abs=1e-9)


def test_fixes_history_is_bounded_at_8192_samples():
    """
    Check at most 8192 samples are kept (HISTORY_N): the 8193rd newest is dropped.

    8200 samples 1 ms apart, u = k m/s for sample k: a fix at sample 0 carried to the
    last is held at the oldest kept velocity (sample 8), not at sample 7. Fails on:
    HISTORY_N 8192 -> 8193.
    """
    tr = FixTracker(PAPER.usbl)
    n = 8200
    for k in range(n):
        tr.add_velocity(k * 1e-3, float(k), 0.0, 0.0)
    moved = 8 * 1e-3 * 8.0 + sum(1e-3 * k for k in range(8, n - 1))
    got = tr.carry((1e5, 0.0), 0.0, (n - 1) * 1e-3)
    assert got[0] == pytest.approx(1e5 - moved, abs=1e-6)


@pytest.mark.parametrize('h, carried', [(0.5e-9, False), (1e-9, True), (1.5e-9, True)])
def test_fixes_times_closer_than_a_nanosecond_are_one_instant(h, carried):
    """
    Check carry() leaves a point as it is over less than 1 ns (TIME_EPS), not over 1 ns.

    At u = 1000 m/s so that the motion over 1 ns (1 um) shows. Fails on: TIME_EPS
    1e-9 -> 2e-9 (h = 1.5 ns), `abs(t1 - t0) < TIME_EPS` -> `<=` (h = 1 ns), `t1 - t0`
    -> `t1 + t0` (at 100 s).
    """
    tr = FixTracker(PAPER.usbl)
    tr.add_velocity(0.0, 1000.0, 0.0, 0.0)
    got = tr.carry((5.0, 0.0), 0.0, h)
    assert (got != (5.0, 0.0)) is carried
    if carried:
        assert got[0] == pytest.approx(5.0 - 1000.0 * h, abs=1e-12)
    else:  # and at 100 s (t1 - t0, not its sum, is what is compared)
        assert tr.carry((5.0, 0.0), 100.0, 100.0 + h) == (5.0, 0.0)


def test_fixes_carry_backwards_undoes_carry_forwards():
    """
    Check a point carried back in time (t1 < t0) is where it was: the inverse motion.

    A station 20 m ahead seen from a vehicle at 1 m/s turning at 0.1 rad/s: 2 s back
    is the forward motion undone (round trip), and the straight part is u h. Fails
    on: `propagate(p, -h, ...)` -> `propagate(p, h, ...)` or removed.
    """
    tr = FixTracker(PAPER.usbl)
    tr.add_velocity(0.0, 1.0, 0.2, 0.1)
    tr.add_velocity(1.0, 1.5, 0.0, -0.05)
    p = (20.0, 3.0)
    fwd = tr.carry(p, 0.5, 2.5)
    assert tr.carry(fwd, 2.5, 0.5) == pytest.approx(p, abs=1e-12)
    straight = FixTracker(PAPER.usbl)
    straight.add_velocity(0.0, 2.0, 0.0, 0.0)
    assert straight.carry(p, 3.0, 1.0) == pytest.approx((24.0, 3.0), abs=1e-12)


def test_fixes_carry_after_the_newest_sample_is_one_piece_at_its_velocity():
    """
    Check a carry over an interval after the newest velocity sample, forwards or back.

    It is one constant-velocity piece at the newest sample's u, v, w: the same numbers
    as propagate() over t1 - t0. Fails on: the oldest sample used, the sign of the
    backwards piece, the interval's length.
    """
    tr = FixTracker(PAPER.usbl)
    tr.add_velocity(0.0, 1.0, 0.2, 0.1)
    tr.add_velocity(1.0, 1.5, 0.0, -0.05)
    p = (20.0, 3.0)
    assert tr.carry(p, 1.0, 2.5) == propagate(p, 1.5, 1.5, 0.0, -0.05)
    assert tr.carry(p, 2.5, 1.25) == propagate(p, -1.25, 1.5, 0.0, -0.05)
    assert tr.carry(p, 1.75, 1.0) == propagate(p, -0.75, 1.5, 0.0, -0.05)


def test_fixes_age_is_the_time_since_the_last_accepted_fix():
    """
    Check age(): inf before any fix, then t - stamp of the last accepted fix.

    Fails on: `tr is None` -> `is not`, `t - tr.t_fix` -> `+`, the lookup removed.
    """
    tr = FixTracker(PAPER.usbl)
    assert tr.age('left', 5.0) == math.inf
    tr.add_fix('left', 2.0, (10.0, 1.0))
    assert tr.age('left', 5.5) == 3.5 and tr.age('right', 5.5) == math.inf


@pytest.mark.parametrize('w', [9.9e-7, -5e-7, 1e-7])
def test_fixes_small_turn_series_matches_the_closed_form(w):
    """
    Check propagate() for |w h| < 1e-6 (series) against the closed form, to 1e-14.

    The closed form in a cancellation-free shape: G = [[sin a, 2 sin^2(a/2)], ...] / w.
    h = 1 s, u = v = 1000 m/s so that the a^2 and a^3 terms of the series show (a^2/6
    is ~2e-13 relative at a = 1e-6). Fails on: each sign and operator of the series
    line (`1.0 - a * a / 6.0`, `0.5 * a - a ** 3 / 24.0`).
    """
    h, u, v = 1.0, 1000.0, -700.0
    a = w * h
    g11, g12 = math.sin(a) / w, 2.0 * math.sin(0.5 * a) ** 2 / w
    want = (math.cos(a) * 3.0 + math.sin(a) * 4.0 - (g11 * u + g12 * v),
            -math.sin(a) * 3.0 + math.cos(a) * 4.0 - (-g12 * u + g11 * v))
    got = propagate((3.0, 4.0), h, u, v, w)
    assert got[0] == pytest.approx(want[0], rel=1e-14, abs=0.0)
    assert got[1] == pytest.approx(want[1], rel=1e-14, abs=0.0)
    # the a^3 term alone: u = 0, so the first component is -g12 v
    assert propagate((0.0, 0.0), h, 0.0, v, w)[0] == pytest.approx(-g12 * v, rel=1e-14,
                                                                   abs=0.0)


# ----- the measurement model: station vectors, noise columns, hold, the suite ----------

SKEWED = PAPER.with_values({'station.t_l': [3.0, -2.0], 'station.t_r': [1.5, 4.0]})


def test_usbl_station_vectors_of_a_skewed_station():
    """
    Check L_t, the dock I_t_s and the direction I_d on a station off both axes.

    By hand: t_l - t_r = (1.5, -6), L_t = sqrt(38.25), I_t_s = (2.25, 1),
    I_d = S(1)(t_l - t_r) / L_t = (6, 1.5) / L_t. Fails on: each sign, factor and index
    of baseline(), dock_position(), direction_of_arrival().
    """
    from auv_docking.core.models import usbl
    st = SKEWED.station
    L_t = math.sqrt(38.25)
    assert usbl.baseline(st) == pytest.approx(L_t, rel=1e-15)
    assert usbl.dock_position(st) == (2.25, 1.0)
    assert usbl.direction_of_arrival(st) == pytest.approx((6.0 / L_t, 1.5 / L_t), rel=1e-15)


def test_usbl_range_to_dock_and_coincident_fixes():
    """
    Check |t_s| by hand, and to_single() refusing only coincident fixes (1 m apart: fine).

    Fails on: each operator of range_to_dock(); the raise removed; `n == 0.0` -> `1.0`.
    """
    from auv_docking.core.models import usbl
    assert usbl.range_to_dock((3.0, 4.0), (5.0, 6.0)) == math.sqrt(41.0)
    t_s, d = usbl.to_single((2.0, 0.5), (2.0, -0.5))
    assert t_s == (2.0, 0.0) and d == (-1.0, 0.0)  # S(1)(0, 1)
    with pytest.raises(ValueError, match='coincident'):
        usbl.to_single((2.0, 0.5), (2.0, 0.5))


def test_usbl_measure_is_the_world_to_body_transform_of_the_pose():
    """
    Check measure() at a pose with x != y and a turn: t = R(psi)^T (I_t - p) by hand.

    Fails on: `(x[0], x[1])` read with an index changed; the default t = 0.0 of a tidal
    current -> 1.0 (measure(x, s) must be measure(x, s, None, 0.0)).
    """
    from auv_docking.core.models.usbl import measure
    x = (-30.0, 20.0, 0.4, 1.0, 0.2, 0.05)
    m = measure(x, PAPER)
    c, s = math.cos(0.4), math.sin(0.4)
    for got, (tx, ty) in ((m.t_l, (1.0, 0.0)), (m.t_r, (-1.0, 0.0))):
        dx, dy = tx + 30.0, ty - 20.0
        assert got == pytest.approx((c * dx + s * dy, -s * dx + c * dy), rel=1e-14)
    tide = PAPER.with_values({'current.speed': 0.5, 'current.rotation_rate': 30.0})
    assert measure(x, tide) == measure(x, tide, None, 0.0) != measure(x, tide, None, 1.0)


NZ = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8)  # t_l x, y, t_r x, y, u, v, w, heading


def test_usbl_noise_enters_each_column_where_it_belongs():
    """
    Check each column of a noise row lands on its own measured quantity.

    Two transponders: t_l += (0.1, 0.2), t_r += (0.3, 0.4), u, v, w += 0.5, 0.6, 0.7.
    Fails on: a column index (N_TL ... N_W or a +1) changed, a sign flipped, a line
    of the noise removed.
    """
    from auv_docking.core.models.usbl import measure
    x = (-30.0, 20.0, 0.4, 1.0, 0.2, 0.05)
    a, b = measure(x, PAPER), measure(x, PAPER, NZ)
    assert b.t_l == pytest.approx((a.t_l[0] + 0.1, a.t_l[1] + 0.2), rel=1e-14)
    assert b.t_r == pytest.approx((a.t_r[0] + 0.3, a.t_r[1] + 0.4), rel=1e-14)
    assert (b.u, b.v, b.w) == pytest.approx((a.u + 0.5, a.v + 0.6, a.w + 0.7), rel=1e-14)


def test_usbl_suite_noise_is_on_t_s_and_the_heading():
    """
    Check the Section 2.3 suite: t_s += (0.1, 0.2), d from the heading + 0.8 rad.

    By hand: d = R(psi + 0.8)^T I_d, t_l = t_s - (L_t/2) S(1) d, t_r = t_s + (L_t/2) S(1) d
    with S(1) d = (-d_y, d_x). Fails on: the t_s noise or the heading noise removed
    or its sign flipped, from_single() not used, a column index changed.
    """
    from auv_docking.core.models.usbl import measure
    s = PAPER.with_values({'station.suite': 'transponder_and_direction'})
    x = (-30.0, 20.0, 0.4, 1.0, 0.2, 0.05)
    clean, m = measure(x, PAPER), measure(x, s, NZ)
    t_s = (0.5 * (clean.t_l[0] + clean.t_r[0]) + 0.1, 0.5 * (clean.t_l[1] + clean.t_r[1]) + 0.2)
    psi = 0.4 + 0.8
    d = (math.sin(psi), math.cos(psi))  # I_d = (0, 1) (station along x): R^T (0, 1)
    sd = (-d[1], d[0])
    assert m.t_l == pytest.approx((t_s[0] - sd[0], t_s[1] - sd[1]), rel=1e-14)
    assert m.t_r == pytest.approx((t_s[0] + sd[0], t_s[1] + sd[1]), rel=1e-14)
    assert (m.u, m.v, m.w) == pytest.approx((clean.u + 0.5, clean.v + 0.6, clean.w + 0.7))


def test_usbl_noise_is_held_per_sample_and_covers_t_max():
    """
    Check noise_row(): the sample of floor(t rate) (within 1e-9 of a boundary: at it).

    The table covers 0..t_max (rows at 9.9 s and 10 s are different samples), and a
    time past it gets the last row. Fails on: each operator and constant of
    noise_row's index; noise_table's `+ 2` -> `- 2`.
    """
    from auv_docking.core.models.usbl import noise_row, noise_table
    nz = PAPER.with_values({'noise.enabled': True, 'noise.rate_hz': 10.0}).noise
    table = noise_table(nz, 10.0)
    assert table.shape[1] == 8 and not (table[:, :4] == 0.0).any()
    rows = {k: tuple(table[k]) for k in range(table.shape[0])}
    assert tuple(noise_row(table, 0.25, 10.0)) == rows[2]
    assert tuple(noise_row(table, 0.3, 10.0)) == rows[3]  # 0.3 * 10 = 2.9999999999999996
    assert tuple(noise_row(table, (3.0 - 1.5e-9) / 10.0, 10.0)) == rows[2]
    assert noise_row(table, 9.9, 10.0).tolist() != noise_row(table, 10.0, 10.0).tolist()
    assert tuple(noise_row(table, 1e6, 10.0)) == rows[table.shape[0] - 1]
    off = noise_table(PAPER.noise, 10.0)
    assert off.shape == table.shape and not off.any()


# ----- the decline: decline_update's rules and controller.decline_step ----------

# the decision's own rules: decline 0.95, resume 0.85 v_lim, no resume average, gate, hold
EST = PAPER.with_values({'estimator.enabled': True, 'estimator.resume_ratio': 0.85,
                         'estimator.resume_filter': 0.0, 'estimator.commit_time': 0.0,
                         'estimator.hold_time': 0.0})


def test_declin_update_declines_outside_the_hold_range_and_resumes_what_it_left():
    """
    Check current.decline_update(): decline, commitment, hysteresis, resume, settling.

    v_lim = 0.2 m/s; the hold range is switch_range + hold_margin = 35 m. Fails on:
    `rng < r_hold` -> `<=` (a decline at exactly 35 m), `switch_range + hold_margin` ->
    `-`, `was = code == DECLINED` -> `!=`, a resume that does not go back to `left`,
    the hold point not taken or not kept, the settle time ignored, `t_run <
    settle_time` -> `<=`.
    """
    from auv_docking.core.laws import current as cur
    from auv_docking.core.laws import supervisor as sup
    e, v = EST.estimator, 0.2
    t_l, t_r = fixes_at(35.0, 0.0)  # exactly 35 m ahead
    hold = cur.hold_point(t_l, t_r, 35.0)
    nan = math.nan

    def up(code, left, hold, c, t_run, rng, tl, tr, sw, e, v):  # before any decline
        return cur.decline_update(code, left, hold, c, nan, t_run, 0.0, rng, tl, tr, sw, e,
                                  v)[:3]
    assert up(sup.STAGE1, sup.STAGE1, None, 0.19, 31.0, 35.0, t_l, t_r, 25.0, e, v) == (
        sup.DECLINED, sup.STAGE1, hold)
    assert up(sup.HOMING, sup.HOMING, None, -0.19, 31.0, 35.0, t_l, t_r, 25.0, e, v)[:2] == (
        sup.DECLINED, sup.HOMING)
    near = fixes_at(34.9, 0.0)
    assert up(sup.STAGE1, sup.STAGE1, None, 0.5, 31.0, 34.9, *near, 25.0, e, v) == (
        sup.STAGE1, sup.STAGE1, None)  # committed inside 35 m
    assert up(sup.STAGE1, sup.STAGE1, None, 0.5, 29.9, 50.0, t_l, t_r, 25.0, e, v) == (
        sup.STAGE1, sup.STAGE1, None)  # still settling
    assert up(sup.STAGE1, sup.STAGE1, None, 0.5, 30.0, 50.0, t_l, t_r, 25.0, e, v)[0] == \
        sup.DECLINED  # settled at settle_time exactly
    assert up(sup.STAGE1, sup.STAGE1, None, 0.189, 31.0, 50.0, t_l, t_r, 25.0, e, v)[0] == \
        sup.STAGE1
    # declined: held while |c| > 0.85 v_lim (even inside 35 m), back to what it left at it
    p = (3.0, -40.0)

    def held(c):  # resume_filter 0: c_r is c_f
        return cur.decline_update(sup.DECLINED, sup.HOMING, p, c, c, 40.0, 10.0, 10.0, t_l,
                                  t_r, 25.0, e, v)[:3]
    assert held(0.171) == (sup.DECLINED, sup.HOMING, p)
    assert held(0.17) == (sup.HOMING, sup.HOMING, p)


def started_with_current(stage_from, c_x, t_start=0.0):
    """
    Return (controller state in stage 1 or homing with current estimate (c_x, 0), t).

    The decline's low-passed estimate (cur.c_f, current.decline_filtered) is c_x as well.
    """
    from dataclasses import replace
    s = EST if stage_from == Stage.STAGE1 else EST.with_values({'approach.mode': 'anywhere'})
    cs = controller.initial_state(s, started=True)
    assert cs.sup.stage == stage_from
    from auv_docking.core.laws import current as cur
    cs = replace(cs, cur=cur.Memory(40.0, cur.Estimate(1.0, 0.0, c_x, 0.0), (1.0, 0.0, 0.0, 0.0),
                                    t_start, c_x))
    return cs, s


@pytest.mark.parametrize('stage_from', [Stage.STAGE1, Stage.HOMING])
def test_declin_step_declines_with_the_reason_and_resumes_the_stage_it_left(stage_from):
    """
    Check controller.decline_step(): declined with reason and hold, then resumed.

    The cross-track estimate (station x) 0.19 m/s >= 0.95 x 0.2 m/s, 50 m out, the
    estimator running for 40 s: declined (reason current_exceeds_authority, the stage
    left and the hold point kept); at 0.1 m/s it resumes that stage. Stage 2 is never
    declined. Fails on: the stage filter's `not in` -> `in`, the resume not to
    `declined_from`, `t - cs.cur.t_start` -> `+` (t_start 30 s: 10 s run, still settling).
    """
    from dataclasses import replace
    from auv_docking.core.laws import current as cur
    m = Measurement(*fixes_at(50.0, 0.0), 1.0, 0.0, 0.0)
    v_lim = cur.authority_limit(EST.vehicle, EST.actuation)
    cs, s = started_with_current(stage_from, 0.95 * v_lim + 1e-3)
    d = controller.decline_step(cs, m, 40.0, s)
    assert d.sup.stage == Stage.DECLINED and d.declined_from == stage_from
    assert d.sup.reason.startswith(cur.REASON) and d.hold == cur.hold_point(
        m.t_l, m.t_r, 35.0)
    low = cs.cur._replace(est=cs.cur.est._replace(c_x=0.1), c_f=0.1, c_r=0.1)  # 0.1 m/s
    back = controller.decline_step(replace(d, cur=low), m,
                                   41.0, s)
    assert back.sup.stage == stage_from and back.sup.reason.startswith('resumed')
    late, _ = started_with_current(stage_from, 0.95 * v_lim + 1e-3, t_start=30.0)
    assert controller.decline_step(late, m, 40.0, s) == late  # settling: 10 s < 30 s
    s2 = replace(cs, sup=replace(cs.sup, stage=Stage.STAGE2))
    assert controller.decline_step(s2, m, 40.0, s) is s2


def test_declin_step_gate_keeps_the_resume_average_and_says_why():
    """
    Check controller.decline_step() with the commit gate and the resume's average.

    40 m out (the gate's band 35-45 m), 60 s of estimation (< commit_time 75 s), the
    estimate 0.85 v_lim (>= commit_ratio 0.8, < decline_ratio): declined, the reason
    says before the estimate settled, cur.c_r starts at 0.95 v_lim; at 70 s with c_r
    low it stays declined (before commit_time), at 80 s it resumes. Fails on: c_r not
    stored at the decline (NaN), the gate's reason for a plain decline.
    """
    from dataclasses import replace
    from auv_docking.core.laws import current as cur
    s0 = EST.with_values({'estimator.resume_filter': 120.0, 'estimator.commit_time': 75.0,
                          'estimator.resume_ratio': 0.92})
    m = Measurement(*fixes_at(40.0, 0.0), 1.0, 0.0, 0.0)
    v_lim = cur.authority_limit(s0.vehicle, s0.actuation)
    cs, _ = started_with_current(Stage.STAGE1, 0.85 * v_lim)
    d = controller.decline_step(cs, m, 60.0, s0)
    assert d.sup.stage == Stage.DECLINED and 'before the estimate settled' in d.sup.reason
    assert d.cur.c_r == pytest.approx(0.95 * v_lim, abs=1e-15)
    low = replace(d, cur=d.cur._replace(c_f=0.1, c_r=0.1))
    assert controller.decline_step(low, m, 70.0, s0).sup.stage == Stage.DECLINED
    assert controller.decline_step(low, m, 80.0, s0).sup.stage == Stage.STAGE1
    plain, _ = started_with_current(Stage.STAGE1, 0.96 * v_lim)
    assert 'settled' not in controller.decline_step(plain, m, 60.0, s0).sup.reason


def test_declin_step_holds_hold_time_from_the_latest_decline():
    """
    Check controller.decline_step() with estimator.hold_time 120 s.

    Declined at 200 s (the estimator running since 0 s, past commit_time): with the
    resume's average low at once, it stays declined at 260 s and 319 s and resumes at
    321 s; declined again at 400 s, the hold counts from there (held at 450 s). Fails
    on: t_declined not stored at the decline (resumed at 260 s), the first decline's
    time kept (resumed at 450 s).
    """
    from dataclasses import replace
    from auv_docking.core.laws import current as cur
    s0 = EST.with_values({'estimator.resume_filter': 120.0, 'estimator.hold_time': 120.0,
                          'estimator.resume_ratio': 0.92})
    m = Measurement(*fixes_at(50.0, 0.0), 1.0, 0.0, 0.0)
    v_lim = cur.authority_limit(s0.vehicle, s0.actuation)
    cs, _ = started_with_current(Stage.STAGE1, 0.96 * v_lim)
    d = controller.decline_step(cs, m, 200.0, s0)
    assert d.sup.stage == Stage.DECLINED and d.t_declined == 200.0
    low = replace(d, cur=d.cur._replace(c_f=0.1, c_r=0.1))
    for t in (260.0, 319.0):
        assert controller.decline_step(low, m, t, s0).sup.stage == Stage.DECLINED
    back = controller.decline_step(low, m, 321.0, s0)
    assert back.sup.stage == Stage.STAGE1
    high = replace(back, cur=back.cur._replace(c_f=0.3, c_r=0.3))
    again = controller.decline_step(high, m, 400.0, s0)
    assert again.sup.stage == Stage.DECLINED and again.t_declined == 400.0
    low2 = replace(again, cur=again.cur._replace(c_f=0.1, c_r=0.1))
    assert controller.decline_step(low2, m, 450.0, s0).sup.stage == Stage.DECLINED
    assert controller.decline_step(low2, m, 521.0, s0).sup.stage == Stage.STAGE1


def test_declin_authority_limit_of_a_linear_sway_damping():
    """
    Check v_lim = tau_v_max / D_v without quadratic damping, inf without any damping.

    Fails on: `veh.D_v > 0.0` -> `>=` (ZeroDivisionError at D_v = 0) and 0.0 -> 1.0
    (inf at D_v = 0.5).
    """
    from auv_docking.core.laws.current import authority_limit
    for d_v, want in ((346.0, 100.0 / 346.0), (0.5, 200.0), (0.0, math.inf)):
        veh = PAPER.with_values({'vehicle.D_vv': 0.0, 'vehicle.D_v': d_v}).vehicle
        assert authority_limit(veh, PAPER.actuation) == want


def test_fixes_gate_below_one_metre_and_its_age_below_one_second():
    """
    Check a 0.5 m gate gates, and the growth counts the age as it is below 1 s.

    gate 3 m + 1 m/s x 0.5 s = 3.5 m: a fix 3.6 m from its prediction after 0.5 s is
    gated (with the age taken as at least 1 s it would be let through). Fails on:
    `par.gate > 0.0` -> `> 1.0`, `max(t_m - t_fix, 0.0)` -> `max(..., 1.0)`.
    """
    small = still_tracker(gate=0.5, gate_growth=0.0)
    small.add_fix('left', 0.0, (10.0, 1.0))
    assert small.add_fix('left', 0.1, (10.6, 1.0)) == 'gated'
    tr = still_tracker(gate=3.0, gate_growth=1.0)
    tr.add_fix('left', 0.0, (10.0, 1.0))
    assert tr.add_fix('left', 0.5, (13.6, 1.0)) == 'gated'
    assert tr.add_fix('left', 0.5, (13.4, 1.0)) is None


def test_step_result_errors_match_their_names_in_both_stages():
    """
    Check StepResult.errors() lines up with ERROR_NAMES in stage 1 and stage 2.

    Every value against its source: the stage code, range, l_x, l_y, alpha_1 of the fixes,
    the stage's terms (NaN for the other stage's), l_xd of the profile (NaN in stage 1),
    the commands, the estimates after the step and the current estimate.
    """
    import math
    from auv_docking.core.laws.stage1 import alpha_1
    from auv_docking.core.laws.stage2 import distances
    from auv_docking.core.laws.supervisor import STAGE_CODE
    from auv_docking.core.onboard.runtime import ControllerRuntime, ERROR_NAMES
    from auv_docking.core.params import Scenario
    # the fixes jump from 60 m to 10 m in 0.01 s (to reach stage 2): no plausibility gate
    rt = ControllerRuntime(Scenario().with_values({'safety.plausibility': False}),
                           started=True)
    stage1 = ('z1', 'z2', 'z3x', 'z3y', 'z4')
    stage2 = ('z6x', 'z6y', 'z7', 'z8x', 'z8y', 'z9', 'l_xd')
    for k, (t_l, t_r) in enumerate((((60.0, 1.3), (60.2, -0.7)), ((10.0, 1.2), (10.1, -0.8)))):
        t = 0.01 * k
        for side, p in (('left', t_l), ('right', t_r)):
            assert rt.on_fix(side, t, *p, 'base_link') is None
        assert rt.on_twist(t, 1.0, 0.1, 0.02, 'base_link') is None
        res = rt.step(t, 0.01)
        v = dict(zip(ERROR_NAMES, res.errors()))
        assert len(res.errors()) == len(ERROR_NAMES)
        cs, out = rt.cs, res.out
        l_x, l_y = distances(out.m.t_l, out.m.t_r)
        assert v['stage'] == STAGE_CODE[cs.sup.stage] and v['range'] == out.range_m
        assert (v['l_x'], v['l_y'], v['alpha_1']) == (l_x, l_y, alpha_1(out.m.t_l, out.m.t_r))
        assert [v[f'tau_{a}_cmd'] for a in 'uvw'] == list(out.tau_cmd)
        assert [v[n] for n in ERROR_NAMES[-8:-2]] == [*cs.psi_hat_v, *cs.psi_hat_w]
        assert (v['current_x'], v['current_y']) == res.current() == (0.0, 0.0)
        if cs.sup.stage.value == 'stage1':
            assert [v[n] for n in stage1] == [out.terms.z1, out.terms.z2, *out.terms.z3,
                                              out.terms.z4]
            assert all(math.isnan(v[n]) for n in stage2)
        else:
            assert cs.sup.stage.value == 'stage2'
            assert [v[n] for n in stage2] == [*out.terms.z6, out.terms.z7, *out.terms.z8,
                                              out.terms.z9, cs.profile.at(t)[0]]
            assert all(math.isnan(v[n]) for n in stage1)


def test_fixes_carry_within_the_history_ignores_newer_samples():
    """
    Check carry() over [0.5, 1.5] s integrates 0.5 s at u(0) and 0.5 s at u(1) only.

    Velocity samples at 0, 1 and 2 s (u = 1, 2, 3 m/s): the sample at 2 s is newer than
    the interval and must not lengthen it, forwards or backwards (a delayed fix judged
    while newer velocities are in). Fails on: `end = a` for a sample at or after the
    interval's end (the carry then ran 1.5 s: x 7.5 instead of 8.5).
    """
    tr = FixTracker(PAPER.usbl)
    for t, u in ((0.0, 1.0), (1.0, 2.0), (2.0, 3.0)):
        tr.add_velocity(t, u, 0.0, 0.0)
    assert tr.carry((10.0, 0.0), 0.5, 1.5) == pytest.approx((8.5, 0.0), abs=1e-12)
    assert tr.carry((10.0, 0.0), 1.5, 0.5) == pytest.approx((11.5, 0.0), abs=1e-12)
    assert tr.carry((10.0, 0.0), 1.2, 1.7) == pytest.approx((9.0, 0.0), abs=1e-12)
    assert tr.carry((10.0, 0.0), 2.5, 1.5) == pytest.approx((10.0 + 0.5 * 2 + 0.5 * 3, 0.0),
                                                            abs=1e-12)
