"""
Stamps from the future and clocks going back: rejected, counted, and never a stuck safe state.

Broken on purpose once: without the `stamp_ahead` branch in runtime._check the first two
tests fail (the future fix becomes the latest stamp and every good fix after it is
`stamp_backwards`); without `_forget` the clock-back test fails; without the `maxlen` of
the velocity history the memory test fails; the lockstep test fails when the node
records the stamp of a rejected future twist as its latest input; without the
max_stamp_ahead <= timeouts check the last test fails.
"""

from auv_docking.core.models import fixes
from auv_docking.core.onboard.runtime import ControllerRuntime, SAFE_WRENCH
from auv_docking.core.params import Scenario
import pytest

PAPER = Scenario()
FRAME = 'base_link'


def started():
    """Return a started runtime on the paper's scenario."""
    rt = ControllerRuntime(PAPER)
    assert rt.start(0.0)
    return rt


def feed(rt, t, now, twist=True, fixes=True, stamp=None):
    """Give the runtime good inputs stamped `stamp` (default t) with the clock at now."""
    ts = t if stamp is None else stamp
    out = []
    if twist:
        out.append(rt.on_twist(ts, 1.0, 0.0, 0.0, FRAME, now=now))
    if fixes:
        out.append(rt.on_fix('left', ts, 50.0, 1.0, FRAME, now=now))
        out.append(rt.on_fix('right', ts, 50.0, -1.0, FRAME, now=now))
    return out


@pytest.mark.parametrize('which', ['twist', 'left', 'both fixes'])
def test_a_future_stamp_is_rejected_counted_and_never_the_latest(which):
    """Check one message stamped 1e6 s ahead: rejected, counted, good input goes on."""
    rt = started()
    for k in range(10):
        t = k * 0.01
        feed(rt, t, now=t)
        assert rt.step(t, 0.01).faults == ()
    t = 0.1
    if which == 'twist':
        assert rt.on_twist(1e6, 1.0, 0.0, 0.0, FRAME, now=t) == 'stamp_ahead'
    else:
        for side in (['left'] if which == 'left' else ['left', 'right']):
            assert rt.on_fix(side, 1e6, 50.0, 1.0, FRAME, now=t) == 'stamp_ahead'
    assert 'stamp_ahead' in rt.step(t, 0.01).faults
    assert rt.step(t, 0.01).tau == SAFE_WRENCH
    key = 'twist' if which == 'twist' else 'left'
    assert rt.counts[f'{key}_stamp_ahead'] == 1
    assert rt.last_stamp[key] < 1.0
    t = 0.11  # good input again: taken at once, commands resume on the next step
    assert feed(rt, t, now=t) == [None, None, None]
    res = rt.step(t, 0.01)
    assert res.faults == () and res.tau != SAFE_WRENCH


def test_the_tolerance_lets_a_slightly_early_stamp_through():
    """Check a stamp 0.5 s ahead of the clock is within safety.max_stamp_ahead (1 s)."""
    rt = started()
    assert PAPER.safety.max_stamp_ahead == 1.0
    assert feed(rt, 0.0, now=0.0, stamp=0.5) == [None, None, None]
    assert rt.on_twist(2.01, 1.0, 0.0, 0.0, FRAME, now=1.0) == 'stamp_ahead'


def test_without_a_clock_nothing_is_checked_against_it():
    """Check the offline callers (now=None) keep their behaviour: any stamp order works."""
    rt = started()
    assert feed(rt, 1e6, now=None) == [None, None, None]


def test_a_clock_going_back_is_not_a_stuck_safe_state():
    """Check stamps accepted at 100-110 s, then the clock restarting at 0 s: resumes."""
    rt = started()
    for k in range(100):
        t = 100.0 + 0.1 * k
        feed(rt, t, now=t)
        assert rt.step(t, 0.1).faults == ()
    usbl_timeout = PAPER.safety.usbl_timeout
    resumed = None
    for k in range(100):  # the clock went back to 0 s, inputs are good again
        t = 0.1 * k
        feed(rt, t, now=t)
        if rt.step(t, 0.1).faults == ():
            resumed = t
            break
    assert resumed is not None and resumed <= usbl_timeout, resumed
    assert rt.counts['twist_clock_back'] == 1 and rt.counts['left_clock_back'] == 1


def test_the_velocity_history_is_bounded_by_count():
    """Check 5 kHz velocities for 40 s keep at most HISTORY_N samples."""
    tr = fixes.FixTracker(PAPER.usbl)
    for k in range(200_000):
        tr.add_velocity(k * 2e-4, 1.0, 0.0, 0.0)
    assert len(tr.vel) == fixes.HISTORY_N
    assert tr.vel[-1][0] == pytest.approx(199_999 * 2e-4)


def test_lockstep_node_does_not_take_a_future_twist_as_a_step():
    """Check the lockstep controller node: a twist 1e6 s ahead neither steps nor sticks."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter
    from auv_docking.nodes.docking_controller import DockingController
    from auv_docking.ros import convert
    from ros_util import next_domain_id
    ctx = Context()
    rclpy.init(context=ctx, domain_id=next_domain_id())
    node = None
    try:
        node = DockingController(context=ctx, parameter_overrides=[
            Parameter('lockstep', value=True), Parameter('autostart', value=True)])
        period = 10_000_000  # 100 Hz

        def step(k, twist_ns=None):
            t = k * period
            node.on_twist(convert.twist_cdr(1.0, 0.0, 0.0, t if twist_ns is None else twist_ns))
            node.on_fix('left', convert.point_cdr((50.0, 1.0), t, FRAME))
            node.on_fix('right', convert.point_cdr((50.0, -1.0), t, FRAME))
        for k in range(5):
            step(k)
        assert node.gate.last_ns == 4 * period
        node.on_twist(convert.twist_cdr(1.0, 0.0, 0.0, 10 ** 15))  # 1e6 s ahead
        assert node.gate.twist_ns == 4 * period and node.gate.last_ns == 4 * period
        assert node.health.counts.get('rejected_twist_stamp_ahead') == 1
        for k in range(5, 8):
            step(k)
        assert node.gate.last_ns == 7 * period
        assert node.rt.faults == ()
    finally:
        if node is not None:
            node.destroy_node()
        ctx.try_shutdown()


def test_the_tolerance_cannot_outlast_the_timeouts():
    """Check safety.max_stamp_ahead above a timeout is refused (resume within a timeout)."""
    from auv_docking.core.params import ParameterError
    with pytest.raises(ParameterError, match='max_stamp_ahead'):
        PAPER.with_values({'safety.velocity_timeout': 0.5})
    s = PAPER.with_values({'safety.velocity_timeout': 0.5, 'safety.max_stamp_ahead': 0.5})
    assert s.safety.max_stamp_ahead == 0.5


@pytest.mark.ros
def test_the_node_on_its_clock_rejects_a_twist_from_the_future_and_resumes():
    """Check the real-time controller node (sim clock): a twist 1 h ahead, then good input."""
    from ros_util import ros_graph, wait_until
    from test_robustness_nodes import Bench, GOOD, healthy, NS
    with ros_graph() as (ctx, add):
        b = Bench(ctx, add)
        healthy(b)
        b.tick(**GOOD, twist_stamp=b.t_ns + 3600 * NS)
        wait_until(lambda: 'stamp_ahead' in b.state()[1], 10.0, 'stamp_ahead')
        assert b.last_cmd() == (0.0, 0.0, 0.0)
        healthy(b)  # resumes at once: the future stamp never became the latest
        for _ in range(30):  # /diagnostics comes once per second of sim time
            b.tick(**GOOD)
            if int(b.counters().get('rejected_twist_stamp_ahead', 0)) >= 1:
                break
        assert int(b.counters()['rejected_twist_stamp_ahead']) == 1
