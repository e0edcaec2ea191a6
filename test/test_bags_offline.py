"""Bag tools without DDS: evaluation reproduces the commands, replay plans, both storages."""

import json

from auv_docking.bags.evaluate import evaluate, load_inputs
from auv_docking.bags.reader import read_topics
from auv_docking.bags.replay import clock_ticks, due_s, load_plan, parse_remaps
from auv_docking.config import load_scenario
from auv_docking.tools import evaluate as evaluate_cli
from bag_fixtures import write_closed_loop_bag
import numpy as np
import pytest

SETS = ['sim.control_rate_hz=20.0', 'initial.x=-40.0', 'initial.y=4.0', 'initial.yaw_deg=0.0']
SET_ARGS = sum((['--set', x] for x in SETS), [])


@pytest.fixture(scope='module')
def scenario():
    return load_scenario('paper.yaml', SETS)


@pytest.fixture(scope='module', params=['mcap', 'sqlite3'])
def bag(request, tmp_path_factory, scenario):
    path = tmp_path_factory.mktemp(request.param) / 'bag'
    write_closed_loop_bag(path, scenario, 4000, request.param)
    return path


def _run(capsys, argv):
    code = evaluate_cli.main(argv)
    return code, json.loads(capsys.readouterr().out)


def test_evaluate_reproduces_the_recorded_commands(bag, scenario, capsys):
    code, out = _run(capsys, [str(bag), '--expect-identical', *SET_ARGS])
    assert code == 0
    assert out['identical'] and out['compared'] == out['steps'] > 100
    assert out['max_abs_diff'] == {'tau_u': 0.0, 'tau_v': 0.0, 'tau_w': 0.0}
    assert [e['stage'] for e in out['evaluated']['timeline']] == ['stage1', 'stage2', 'docked']
    assert out['evaluated']['t_switch'] == out['recorded']['t_switch']
    assert out['evaluated']['t_dock'] == out['recorded']['t_dock']


def test_receive_order_equals_stamp_order_when_received_at_the_stamp(bag, scenario):
    a = evaluate(load_inputs(bag, 'stamp'), scenario)
    b = evaluate(load_inputs(bag, 'receive'), scenario)
    np.testing.assert_array_equal(a.tau, b.tau)


def test_other_gains_change_stage2_only(bag, scenario, capsys, tmp_path):
    csv = tmp_path / 'steps.csv'
    argv = [str(bag), '--csv', str(csv), *SET_ARGS,
            '--set', 'stage2.K6=3.0', '--expect-identical']
    code, out = _run(capsys, argv)
    assert code == 1 and not out['identical']
    assert max(out['rms_diff'].values()) > 0.0
    rows = np.genfromtxt(csv, delimiter=',', names=True)
    stage1 = rows['stage'] == 1
    assert stage1.sum() > 10
    np.testing.assert_array_equal(rows['tau_u'][stage1], rows['tau_u_rec'][stage1])
    assert any(np.any(rows[a][~stage1] != rows[a + '_rec'][~stage1])
               for a in ('tau_u', 'tau_v', 'tau_w'))


def test_resent_steps_are_skipped_like_the_node(bag, scenario):
    inp = load_inputs(bag)
    cmd = inp.series['cmd']
    dup = type(cmd)(np.repeat(cmd.key, 2), np.repeat(cmd.stamp, 2),
                    np.repeat(cmd.values, 2, axis=0))
    twice = type(inp)({**inp.series, 'cmd': dup}, inp.states, inp.n_messages)
    np.testing.assert_array_equal(evaluate(twice, scenario).tau, evaluate(inp, scenario).tau)


def test_replay_plan_keeps_order_remaps_and_selects(bag):
    plan = load_plan(bag, topics=['usbl/left', 'cmd/wrench'],
                     remap=parse_remaps(['cmd/wrench:=/recorded/cmd']))
    assert set(plan.topics) == {'/usbl/left', '/recorded/cmd'}
    assert list(plan.t_ns) == sorted(plan.t_ns)
    assert plan.types[plan.topics.index('/recorded/cmd')] == 'geometry_msgs/msg/WrenchStamped'
    data = read_topics(bag, names=['usbl/left'])
    n_left = sum(1 for i in plan.topic_index if plan.topics[i] == '/usbl/left')
    assert n_left == len(data['usbl/left'].messages)
    stamped = load_plan(bag, topics=['nav/twist'], use_header_stamps=True)
    assert list(stamped.t_ns) == [int(t * 1e9 + 0.5) for t in
                                  read_topics(bag, names=['nav/twist'])['nav/twist'].stamps()]


def test_replay_timing_helpers():
    assert due_s(3_000_000_000, 1_000_000_000, 2.0) == pytest.approx(1.0)
    assert list(clock_ticks(0, 35, 10)) == [10, 20, 30]
    assert list(clock_ticks(10, 20, 10)) == []
    assert parse_remaps(['a:=b', '/c:=/d']) == {'/a': '/b', '/c': '/d'}
    with pytest.raises(ValueError, match='expected from:=to'):
        parse_remaps(['a=b'])


def test_flush_names_the_topics_not_acknowledged_within_one_deadline(monkeypatch):
    """
    Check Player.flush: one deadline for all publishers; the late topics returned.

    Publishers stand in for rclpy's: 'b' never acknowledged (its wait takes the time
    left and says False), 'a' and 'c' acknowledged at once. The time each is given is
    what is left of timeout_s. Fails on: a timeout per publisher (c would get 10 s
    again), the result ignored (nothing returned), the topics not in plan order.
    """
    from types import SimpleNamespace
    from auv_docking.bags import replay
    clock = [100.0]
    monkeypatch.setattr(replay.time, 'monotonic', lambda: clock[0])
    given = {}

    class Pub:
        def __init__(self, name, acked):
            self.name, self.acked = name, acked

        def wait_for_all_acked(self, d):
            given[self.name] = d.nanoseconds * 1e-9
            if not self.acked:
                clock[0] += given[self.name]  # it waited the whole time left
            return self.acked

    p = object.__new__(replay.Player)
    p.plan = SimpleNamespace(topics=['/a', '/b', '/c'])
    p.pubs = [Pub('a', True), Pub('b', False), Pub('c', True)]
    assert p.flush(10.0) == ['/b']
    assert given == pytest.approx({'a': 10.0, 'b': 10.0, 'c': 0.0})
    assert replay.FLUSH_S >= 30.0  # a burst to a slow reliable subscriber has time
