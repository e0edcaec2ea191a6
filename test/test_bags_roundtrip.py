"""
Round trips on a live run of the lockstep graph (real nodes, Fast DDS, sim time).

The harness records the run; evaluating that bag offline reproduces its commands, and
replaying its fixes, velocities and step markers into a fresh docking_controller
makes the controller publish the same commands again.
"""

import json
import os
from pathlib import Path
import subprocess
import sys

from auv_docking.bags.reader import custom_data, read_topics, SCENARIO_KEY
from auv_docking.bags.replay import load_plan, Player, topic_info
from auv_docking.config import load_scenario, scenario_from_yaml
from auv_docking.harness import run_scenario, write_params_file
from auv_docking.nodes.docking_controller import DockingController
from auv_docking.tools import evaluate as evaluate_cli
from auv_docking.tools import plot as plot_cli
from geometry_msgs.msg import WrenchStamped
from mcap.reader import make_reader
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from ros_util import collector, next_domain_id, ros_graph, wait_until

ROOT = Path(__file__).resolve().parent.parent
SETS = ['sim.t_max=15.0', 'sim.control_rate_hz=100.0', 'initial.x=-35.0', 'initial.y=3.0',
        'initial.yaw_deg=0.0', 'noise.enabled=true']
INPUTS = ['usbl/left', 'usbl/right', 'nav/twist', 'sim/usbl_ready']


@pytest.fixture(scope='module')
def live(tmp_path_factory):
    bag = tmp_path_factory.mktemp('live') / 'bag'
    summary = run_scenario(load_scenario('paper.yaml', SETS), bag=bag,
                           domain_id=next_domain_id())
    return bag, summary


def _commands(bag):
    """Return {stamp [ns]: (tau_u, tau_v, tau_w)} of the first cmd/wrench of each stamp."""
    out = {}
    for m in read_topics(bag, names=['cmd/wrench'])['cmd/wrench'].messages:
        t = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        out.setdefault(t, (m.wrench.force.x, m.wrench.force.y, m.wrench.torque.z))
    return out


def test_evaluate_reproduces_the_live_commands(live, capsys):
    bag, summary = live
    assert summary['t_switch'] is not None  # both stages were exercised
    assert evaluate_cli.main([str(bag), '--expect-identical']) == 0
    out = json.loads(capsys.readouterr().out)
    assert out['scenario'] == 'bag' and out['identical']
    assert out['steps'] == len(_commands(bag)) == summary['steps']
    assert out['evaluated']['t_switch'] == pytest.approx(summary['t_switch'])


def test_our_recording_is_read_by_the_mcap_reader(live):
    bag, _ = live
    (f,) = Path(bag).glob('*.mcap')
    counts = {}
    with open(f, 'rb') as fh:
        for _, channel, _ in make_reader(fh).iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    ours = {t: len(d.messages) for t, d in read_topics(bag).items()}
    assert counts == {t: n for t, n in ours.items() if n}  # mcap lists topics with messages
    assert counts['cmd/wrench'] > 1000
    assert SCENARIO_KEY in custom_data(bag)


def test_plot_of_the_live_bag(live, tmp_path, capsys):
    bag, _ = live
    assert plot_cli.main([str(bag), '--out', str(tmp_path)]) == 0
    names = sorted(p.rsplit('/', 1)[-1] for p in capsys.readouterr().out.split())
    assert names == ['damping_estimates.png', 'fig10_inputs.png', 'fig11_errors.png',
                     'fig8_trajectory.png', 'fig9_velocities.png']


def _fresh_controller(ctx, add, bag, tmp_path):
    s = scenario_from_yaml(custom_data(bag)[SCENARIO_KEY])
    params = write_params_file(s, tmp_path / 'params.yaml', {
        'docking_controller': {'lockstep': True, 'autostart': True}})
    ctrl = add(DockingController(context=ctx,
                                 cli_args=['--ros-args', '--params-file', str(params)]))
    keep_all = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                          reliability=ReliabilityPolicy.RELIABLE)
    got = collector(add(Node('sink', context=ctx)), WrenchStamped, 'cmd/wrench', keep_all)
    wait_until(lambda: ctrl.cmd_pub.get_subscription_count() >= 1, 10.0, 'the sink')
    return got


def _first_per_stamp(msgs) -> dict:
    out = {}
    for m in msgs:
        out.setdefault(_ns(m), (m.wrench.force.x, m.wrench.force.y, m.wrench.torque.z))
    return out


def test_replay_into_a_fresh_controller_gives_the_same_commands(live, tmp_path):
    """In one process Fast DDS delivers in publishing order: the commands are exact."""
    bag, _ = live
    recorded = _commands(bag)
    plan = load_plan(bag, topics=INPUTS)
    info = topic_info(bag)
    with ros_graph() as (ctx, add):
        got = _fresh_controller(ctx, add, bag, tmp_path)
        player = Player(add(Node('replay', context=ctx)), plan, rate=100.0)
        player.handshake('sim/usbl_ready', 'cmd/wrench', *info['/cmd/wrench'], timeout_s=5.0)
        wait_until(lambda: player.subscribers_ready(1), 10.0, 'the controller to subscribe')
        assert player.play_once()
        wait_until(lambda: len({_ns(m) for m in got}) >= len(recorded), 20.0,
                   'a command for every recorded step')
    assert _first_per_stamp(got) == recorded


def test_docking_replay_cli_drives_a_controller_in_lockstep(live, tmp_path):
    """
    Across processes: every step is commanded, and every command is the recorded one.

    DDS orders messages per writer only, so a step marker can overtake a fix from
    another process; the marker lists the fixes of its step and the controller waits.
    """
    bag, _ = live
    recorded = _commands(bag)
    with ros_graph() as (ctx, add):
        got = _fresh_controller(ctx, add, bag, tmp_path)
        env = dict(os.environ, PYTHONPATH=str(ROOT), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
        r = subprocess.run([sys.executable, '-m', 'auv_docking.tools.replay', str(bag),
                            '--topics', *INPUTS, '--rate', '100', '--wait-for-subscribers',
                            '1', '--handshake', 'sim/usbl_ready:=cmd/wrench',
                            '--domain-id', str(ctx.get_domain_id())],
                           env=env, capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        wait_until(lambda: len({_ns(m) for m in got}) >= len(recorded), 20.0,
                   'a command for every recorded step')
    replayed = _first_per_stamp(got)
    assert set(replayed) == set(recorded)
    close = sum(np.allclose(replayed[t], recorded[t], rtol=1e-9, atol=1e-9) for t in recorded)
    assert close == len(recorded), f'{close} of {len(recorded)}'
    assert f'published {4 * len(recorded)} messages' in r.stderr


def _ns(m) -> int:
    return m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
