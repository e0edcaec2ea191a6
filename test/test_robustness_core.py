"""Onboard robustness, pure: fix propagation, gating, the real USBL model, safe states."""

import math
import random

from auv_docking.config import load_scenario
from auv_docking.core.geometry import world_to_body
from auv_docking.core.laws.supervisor import ACTIVE, Stage
from auv_docking.core.models.fixes import FixTracker, propagate
from auv_docking.core.models.usbl import transponders_body
from auv_docking.core.models.usbl_sim import UsblSimulator
from auv_docking.core.onboard.runtime import ControllerRuntime, SAFE_WRENCH
from auv_docking.core.params import ParameterError, Scenario
from auv_docking.core.sim.simulate import simulate
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

FLT = st.floats(-50.0, 50.0, allow_nan=False)
PAPER = Scenario()


def kinematic_path(u, v, w, T, n=2000, psi0=0.3):
    """Return times and poses of a vehicle at constant body velocity (exact arcs)."""
    t = np.linspace(0.0, T, n)
    psi = psi0 + w * t
    # The arc's chord: sin(psi) - sin(psi0) = 2 cos(mid) sin(w t / 2) and likewise for cos,
    # so no difference of nearly equal numbers is divided by a small w (at w = 1e-9 the
    # textbook form lost 1e-7 m and failed a 1e-8 check).
    mid = psi0 + 0.5 * w * t
    chord = t if w == 0.0 else 2.0 * np.sin(0.5 * w * t) / w
    x = chord * (u * np.cos(mid) - v * np.sin(mid))
    y = chord * (u * np.sin(mid) + v * np.cos(mid))
    return t, x, y, psi


@settings(max_examples=60, deadline=None)
@given(u=st.floats(-2, 2), v=st.floats(-1, 1), w=st.floats(-0.5, 0.5),
       px=FLT, py=FLT, h=st.floats(0.0, 5.0))
def test_propagation_is_the_exact_motion_of_a_world_fixed_point(u, v, w, px, py, h):
    """Check propagate() against the body view of a fixed point along an exact arc."""
    t, x, y, psi = kinematic_path(u, v, w, h, n=2)
    c0, s0 = math.cos(psi[0]), math.sin(psi[0])
    p_w = np.array([x[0], y[0]]) + np.array([[c0, -s0], [s0, c0]]) @ [px, py]
    expect = world_to_body(p_w, (x[-1], y[-1]), psi[-1])
    got = propagate((px, py), h, u, v, w)
    assert got == pytest.approx(expect, abs=1e-8)


def test_propagation_obeys_t_dot():
    """Check the derivative of propagate() is -S(w) t - v (finite differences)."""
    p, u, v, w, h = (12.0, -3.0), 1.3, 0.2, 0.07, 1e-5
    a, b = propagate(p, h, u, v, w), propagate(p, -h, u, v, w)
    d = ((a[0] - b[0]) / (2 * h), (a[1] - b[1]) / (2 * h))
    assert d == pytest.approx((w * p[1] - u, -w * p[0] - v), rel=1e-7)


def test_a_delayed_fix_is_used_at_its_measurement_time():
    """Check a fix stamped 2 s ago, carried with the velocities, is where the point is now."""
    u, v, w = 1.5, 0.1, 0.05
    t, x, y, psi = kinematic_path(u, v, w, 5.0, n=501)
    tr = FixTracker(PAPER.usbl)
    for tk in t:
        tr.add_velocity(float(tk), u, v, w)
    station = (20.0, 5.0)
    k_m = 300  # the fix was measured at t = 3 s
    fix = world_to_body(station, (x[k_m], y[k_m]), psi[k_m])
    assert tr.add_fix('left', float(t[k_m]), fix) is None
    tr.advance(5.0)
    now = world_to_body(station, (x[-1], y[-1]), psi[-1])
    assert tr.tracks['left'].p == pytest.approx(now, abs=1e-6)
    assert math.dist(fix, now) > 2.0  # the propagation did something


def test_gate_rejects_a_wild_point_then_reacquires():
    """Check the gate rejects a 10 m outlier, and after max_rejects takes the fix anyway."""
    s = PAPER.with_values({'usbl.gate': 3.0, 'usbl.gate_growth': 0.0, 'usbl.max_rejects': 2})
    tr = FixTracker(s.usbl)
    tr.add_velocity(0.0, 0.0, 0.0, 0.0)
    assert tr.add_fix('left', 0.0, (10.0, 1.0)) is None
    assert tr.add_fix('left', 1.0, (20.0, 1.0)) == 'gated'
    assert tr.add_fix('left', 1.5, (10.5, 1.0)) is None  # back near the prediction
    assert tr.add_fix('left', 2.0, (30.0, 1.0)) == 'gated'
    assert tr.add_fix('left', 3.0, (30.0, 1.0)) == 'gated'
    assert tr.add_fix('left', 4.0, (30.0, 1.0)) is None  # re-acquired after 2 rejections
    assert tr.tracks['left'].p == (30.0, 1.0)
    assert tr.add_fix('left', 3.5, (30.0, 1.0)) == 'stamp_backwards'


def test_real_usbl_timing_delay_dropouts_and_outliers():
    """Check 1 Hz sequential pings, stamps at the ping, delivery after 2 r / c, and rates."""
    s = load_scenario('realistic.yaml', ['noise.enabled=false', 'usbl.dropout_prob=0.0',
                                         'usbl.outlier_prob=0.0'])
    sim = UsblSimulator(s)
    x = [60.0, -80.0, 1.0, 0.0, 0.0, 0.0]
    got, t_prev = [], 0.0
    for k in range(1, 1001):
        t = k * 0.01
        got += [(t, f) for f in sim.fixes(t_prev, x, t, x)]
        t_prev = t
    left = [f for _, f in got if f.side == 'left']
    right = [f for _, f in got if f.side == 'right']
    assert [f.t_stamp for f in left] == pytest.approx([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0,
                                                       7.0, 8.0, 9.0])
    assert [f.t_stamp for f in right] == pytest.approx([0.5 + k for k in range(10)])
    t_l, t_r = transponders_body((x[0], x[1]), x[2], s.station)
    for t_seen, f in got[:4]:
        r = math.hypot(*(t_l if f.side == 'left' else t_r))
        assert f.t_deliver - f.t_stamp == pytest.approx(2.0 * r / 1500.0)
        assert f.t_deliver <= t_seen < f.t_deliver + 0.01
    assert left[0].p == pytest.approx(t_l)
    s2 = load_scenario('realistic.yaml', ['noise.enabled=false'])
    sim2, n, lost, wild, t_prev = UsblSimulator(s2), 0, 0, 0, 0.0
    for k in range(1, 200001):
        t = k * 0.05
        fs = sim2.fixes(t_prev, x, t, x)
        t_prev = t
        n += len(fs)
        wild += sum(math.dist(f.p, t_l) > 5.0 for f in fs if f.side == 'left')
    pings = 2 * 10000
    lost = pings - n
    assert lost / pings == pytest.approx(0.10, abs=0.01)
    assert wild / (n / 2) == pytest.approx(0.02, abs=0.005)


def started(s):
    """Return a started runtime."""
    rt = ControllerRuntime(s)
    assert rt.start(0.0)
    return rt


def feed(rt, t, t_l=(50.0, 1.0), t_r=(50.0, -1.0), twist=(1.0, 0.0, 0.0), frame='base_link'):
    """Give the runtime consistent inputs at t."""
    rt.on_twist(t, *twist, frame)
    rt.on_fix('left', t, *t_l, frame)
    rt.on_fix('right', t, *t_r, frame)


@pytest.mark.parametrize('bad, fault', [
    ({'t_l': (math.nan, 1.0)}, 'invalid_input'),
    ({'twist': (math.inf, 0.0, 0.0)}, 'invalid_input'),
    ({'frame': 'odom'}, 'wrong_frame'),
    ({'t_l': (50.0, 0.0), 't_r': (50.0, 0.0)}, 'coincident_transponders'),
])
def test_each_bad_input_gives_the_safe_wrench_and_resumes(bad, fault):
    """Check a bad input: safe wrench, named fault, stage kept; good inputs resume."""
    rt = started(PAPER)
    feed(rt, 0.0)
    assert rt.step(0.0, 0.01).faults == ()
    feed(rt, 0.01, **bad)
    res = rt.step(0.01, 0.01)
    assert res.tau == SAFE_WRENCH and fault in res.faults and rt.stage == Stage.STAGE1
    feed(rt, 0.02)
    res = rt.step(0.02, 0.01)
    assert res.faults == () and res.tau != SAFE_WRENCH


def test_stale_fixes_missing_velocity_and_stamps_going_backwards():
    """Check usbl_timeout, no_velocity and stamp_backwards faults, and the recovery."""
    rt = started(PAPER)
    assert set(rt.step(0.0, 0.01).faults) == {'usbl_timeout', 'no_velocity'}  # nothing yet
    feed(rt, 1.0)
    assert rt.step(1.0, 0.01).faults == ()
    rt.on_twist(4.5, 1.0, 0.0, 0.0, 'base_link')
    res = rt.step(4.5, 0.01)  # fixes 3.5 s old > usbl_timeout 3 s
    assert res.faults == ('usbl_timeout',) and res.tau == SAFE_WRENCH
    feed(rt, 4.6)
    rt.on_twist(4.0, 1.0, 0.0, 0.0, 'base_link')  # older than the last twist
    assert 'stamp_backwards' in rt.step(4.6, 0.01).faults
    rt.on_twist(4.7, 1.0, 0.0, 0.0, 'base_link')
    assert rt.step(4.7, 0.01).faults == ()
    assert rt.step(6.0, 0.01).faults == ('no_velocity',)


def test_stage2_overshoot_aborts():
    """Check a stage-2 vehicle behind the station (l_x < -margin) for the hold time aborts."""
    s = PAPER.with_values({'safety.overshoot_margin': 1.0, 'safety.overshoot_hold': 0.5})
    rt = started(s)
    feed(rt, 0.0, t_l=(1.0, 1.0), t_r=(1.0, -1.0))  # range 1 m < 25 m: switches at once
    rt.step(0.0, 0.01)
    assert rt.stage == Stage.STAGE2
    behind = {'t_l': (-3.0, 1.0), 't_r': (-3.0, -1.0)}  # the dock 3 m behind: l_x = -3 m
    for k in range(1, 60):
        feed(rt, k * 0.01, **behind)
        rt.step(k * 0.01, 0.01)
    assert rt.stage == Stage.ABORTED and 'overshoot' in rt.cs.sup.reason


# Faults the property test below puts into a step: (input, what is wrong) -> the fault.
FAULTS = {
    ('left', 'nan'): 'invalid_input', ('right', 'frame'): 'wrong_frame',
    ('left', 'backwards'): 'stamp_backwards', ('right', 'far'): 'out_of_range',
    ('twist', 'inf'): 'invalid_input', ('twist', 'fast'): 'out_of_range',
}
FAULT_SHARE = 0.2  # of the steps after the first


# 300 examples in CI (3 x the profile's 100); fewer under the mutation profile
@settings(max_examples=3 * settings().max_examples, deadline=None)
@given(data=st.data())
def _commands_over_random_runs(data, tally):
    """One random run: valid inputs with a known share of faults; tally what happened."""
    gains = {f'{sec}.K{i}': getattr(getattr(PAPER, sec), f'K{i}') * 10.0 ** data.draw(
        st.floats(-2.0, 2.0)) for sec, i in [('stage1', i) for i in (1, 2, 3, 4)]
        + [('stage2', i) for i in (5, 6, 7, 8)]}  # the paper's gains / 100 to * 100
    gains['stage1.V_d'] = data.draw(st.floats(0.05, 3.75))  # below U = 3.758 m/s (Table I)
    gains['safety.plausibility'] = False  # a random pose every step: no plausible motion
    s = PAPER.with_values(gains)
    rt = started(s)
    lim = (s.actuation.tau_u_max, s.actuation.tau_v_max, s.actuation.tau_w_max)
    delay = data.draw(st.floats(0.0, 0.3))  # fixes stamped at their measurement
    rng = random.Random(data.draw(st.integers(0, 2 ** 32)))  # the faults: a known share
    t = 0.0
    for k in range(data.draw(st.integers(3, 15))):
        t += data.draw(st.floats(0.01, 0.5))  # stamps move forward
        r, bearing = data.draw(st.floats(1.0, 300.0)), data.draw(st.floats(-math.pi, math.pi))
        p, psi = (r * math.cos(bearing), r * math.sin(bearing)), data.draw(st.floats(-4, 4))
        t_l, t_r = transponders_body(p, psi, s.station)
        tw = (data.draw(st.floats(-3.0, 3.0)), data.draw(st.floats(-1.0, 1.0)),
              data.draw(st.floats(-0.5, 0.5)))
        fault = None
        if k > 0 and rng.random() < FAULT_SHARE:
            fault = rng.choice(sorted(FAULTS))
        fixes = {'left': [t - delay, *t_l, 'base_link'], 'right': [t - delay, *t_r, 'base_link']}
        twist = [t, *tw, 'base_link']
        what = fault[1] if fault else None
        bad = {'twist': twist, **fixes}[fault[0]] if fault else None
        if what in ('nan', 'inf'):
            bad[1] = math.nan if what == 'nan' else math.inf
        elif what == 'frame':
            bad[-1] = 'odom'
        elif what == 'backwards':
            bad[0] = -10.0  # older than any accepted fix
        elif what == 'far':
            bad[2] = 2.0 * s.safety.max_fix_range
        elif what == 'fast':
            bad[1] = 1.5 * s.safety.max_speed
        rt.on_twist(*twist)
        for side in ('left', 'right'):
            rt.on_fix(side, *fixes[side])
        active = rt.stage in ACTIVE
        res = rt.step(t, 0.01)
        assert all(math.isfinite(x) and abs(x) <= m for x, m in zip(res.tau, lim)), res.tau
        if not active:
            tally['inactive'] += 1
            continue
        if fault:
            assert FAULTS[fault] in res.faults and res.tau == SAFE_WRENCH and res.out is None
            tally['fault'] += 1
        else:  # every good step runs the law: nothing of a fault is left over
            assert res.faults == () and res.out is not None, (res.faults, k)
            tally['law'] += 1
            tally['stage2'] += rt.stage == Stage.STAGE2 or rt.cs.sup.t_switch is not None
            tally['saturated'] += any(abs(x) > m for x, m in zip(res.out.tau_cmd, lim))


def test_every_command_is_finite_and_within_the_limits():
    """
    Check every command is finite and within the limits, the law ran.

    Check, over random gains, fixes within 300 m, velocities and forward stamps with
    one step in five made bad, that the law runs on every good step, each bad one is
    its fault with the safe wrench, and every command is finite and within the limits.

    The share of steps that ran the law, were faults, and saturated is asserted, so
    the test cannot pass on safe wrenches alone. Broken on purpose once: saturation
    removed from actuation.applied: the test failed on the first saturated step.
    """
    tally = dict.fromkeys(('law', 'fault', 'inactive', 'stage2', 'saturated'), 0)
    _commands_over_random_runs(tally=tally)
    steps = sum(tally[k] for k in ('law', 'fault', 'inactive'))
    assert tally['law'] >= 0.7 * steps, tally
    assert 0.08 * steps <= tally['fault'] <= 0.3 * steps, tally
    assert tally['saturated'] >= 0.1 * tally['law'], tally
    # and unsaturated: 2 % of the law's steps over the CI profile's 300 runs; over the
    # mutation profile's 90 (derandomized) at least one
    unsaturated = tally['law'] - tally['saturated']
    assert unsaturated >= (0.02 * tally['law'] if settings().max_examples >= 100 else 1), tally
    assert tally['stage2'] >= 0.01 * tally['law'], tally


def test_fix_blackout_in_stage1_safe_state_then_docks():
    """Check a 10 s fix blackout mid stage 1: safe state within usbl_timeout, then docks."""
    s = load_scenario('realistic.yaml', ['usbl.blackout_start=40.0',
                                         'usbl.blackout_duration=10.0'])
    r = simulate(s)
    t, stage = r.col('t'), r.col('stage')
    fault = t[(stage == 5) & (t >= 39.0) & (t < 60.0)]
    assert r.docked
    # the last fixes before the blackout are at most one ping period (1 s) old at 40 s
    assert len(fault) and 40.0 < fault[0] <= 40.0 + s.safety.usbl_timeout + 0.1
    assert fault[-1] < 51.5  # back to the law at the first fixes after the blackout
    assert np.all(stage[(t > 52.0) & (t < 60.0)] != 5)
    assert fault[-1] - fault[0] > 7.0  # the whole blackout was spent in the safe state


INVALID = [
    ('stage1.K1', -1.0), ('stage1.V_d', 0.0), ('stage2.K7', 'x'), ('stage2.psi_offset', -5.0),
    ('vehicle.M_u', 0.0), ('vehicle.D_vv', -1.0), ('actuation.tau_v_max', 0.0),
    ('actuation.filter_order', 'before'), ('station.t_l', [1.0]), ('station.t_r', 'here'),
    ('station.suite', 'three'), ('supervisor.dock_range', 30.0),
    ('supervisor.range_source', 'guess'), ('initial.yaw_deg', 720.0), ('noise.seed', -1),
    ('noise.enabled', 'yes'), ('sim.dt', 2.0), ('sim.control_rate_hz', 1000.0),
    ('usbl.rate_hz', -1.0), ('usbl.dropout_prob', 1.5), ('usbl.outlier_prob', -0.1),
    ('usbl.sound_speed', 0.0), ('usbl.max_rejects', 0), ('usbl.fix_gain', 0.0),
    ('safety.usbl_timeout', 0.0), ('safety.velocity_timeout', -1.0),
    ('safety.min_baseline_ratio', 2.0), ('safety.overshoot_margin', -1.0),
    ('safety.frame_id', 3), ('safety.no_such_key', 1.0), ('approach.mode', 'everywhere'),
]


@pytest.mark.parametrize('name, value', INVALID, ids=[n for n, _ in INVALID])
def test_invalid_parameter_is_rejected_naming_it(name, value):
    """Check each invalid parameter fails at load with a message naming it."""
    with pytest.raises(ParameterError) as e:
        load_scenario('realistic.yaml', [f'{name}={value!r}' if isinstance(value, str)
                                         else f'{name}={value}'])
    section, key = name.split('.')
    assert key in str(e.value) and (section in str(e.value) or name in str(e.value))
