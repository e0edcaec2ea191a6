"""End to end over real DDS: the three nodes dock on sim time, in-process and as processes."""

import os
from pathlib import Path
import signal
import subprocess
import sys

from auv_docking.bags.reader import read_topics
from auv_docking.config import load_scenario
from auv_docking.core.simulate import simulate
from auv_docking.harness import GRAPH_TOPICS, run_scenario
import pytest
from ros_util import next_domain_id, wait_until

pytestmark = pytest.mark.ros
RATE = 100.0  # [Hz]
PERIOD = 1.0 / RATE  # [s]


def paper(*extra, cfg='paper.yaml'):
    """Return the paper scenario at the nodes' control rate."""
    return load_scenario(cfg, [f'sim.control_rate_hz={RATE}', 'sim.continuous=false', *extra])


@pytest.fixture(scope='module')
def offline():
    """Return the offline ZOH run at the same control rate (the reference)."""
    return simulate(paper()).summary()


def assert_agrees(summ, ref):
    """Check switch and dock times within two control periods of the reference."""
    assert summ['docked'], summ
    assert summ['t_switch'] == pytest.approx(ref['t_switch'], abs=2 * PERIOD)
    assert summ['t_dock'] == pytest.approx(ref['t_dock'], abs=2 * PERIOD)


def test_in_process_docks_and_agrees_with_offline(offline, tmp_path):
    """Check the in-process graph docks like the offline simulator at the same rate."""
    summ = run_scenario(paper(), bag=tmp_path / 'bag', domain_id=next_domain_id())
    assert_agrees(summ, offline)
    assert abs(summ['final']['l_y']) < 0.6 and abs(summ['final']['alpha_1']) < 0.01
    assert summ['steps'] == pytest.approx(summ['t_dock'] / PERIOD + 1, abs=2)


def test_processes_dock_and_agree_with_offline(offline, tmp_path):
    """Check the graph of three OS processes (console scripts) docks the same way."""
    summ = run_scenario(paper(), processes=True, domain_id=next_domain_id())
    assert_agrees(summ, offline)


def test_same_config_and_seed_give_the_same_run_twice():
    """Check lockstep determinism with noise on: two runs, identical results."""
    s = paper('sim.t_max=200.0', cfg='paper_noisy.yaml')
    a = run_scenario(s, domain_id=next_domain_id())
    b = run_scenario(s, domain_id=next_domain_id())
    for key in ('t_switch', 't_dock', 'docked', 'final', 'peak', 'steps'):
        assert a[key] == b[key], key
    assert a['t_switch'] is not None


def test_bag_holds_every_topic_with_types_and_counts(tmp_path):
    """Check the recorded bag: all graph topics, their types, consistent counts."""
    bag = tmp_path / 'bag'
    summ = run_scenario(paper('sim.t_max=10.0'), bag=bag, domain_id=next_domain_id())
    data = read_topics(bag)
    assert set(GRAPH_TOPICS) <= set(data)
    for topic, (type_name, _) in GRAPH_TOPICS.items():
        assert data[topic].type_name == type_name
    n = {t: len(d.messages) for t, d in data.items()}
    steps = summ['steps']
    assert steps >= 1000
    assert n['cmd/wrench'] >= steps and n['docking/errors'] == steps
    assert n['usbl/left'] == n['usbl/right'] == n['sim/usbl_ready'] >= steps
    assert n['sim/odom'] >= steps and n['nav/twist'] >= steps and n['/clock'] >= steps
    states = [m.message for m in data['docking/state'].messages]
    assert states[:2] == ['idle', 'stage1']
    stamps = data['cmd/wrench'].stamps()
    assert (stamps[1:] - stamps[:-1] > 0).all()  # one command per step, in order


def _folder_bytes(folder: Path) -> int:
    """
    Return the bytes in folder's files (0 before it exists).

    A file renamed away between the listing and its stat (the recorder's atomic
    metadata.yaml write) counts 0: the stat raised FileNotFoundError in CI.
    """
    total = 0
    for f in folder.iterdir() if folder.is_dir() else ():
        try:
            total += f.stat().st_size
        except FileNotFoundError:
            pass
    return total


@pytest.mark.parametrize('sig', [signal.SIGTERM, signal.SIGINT])
def test_signal_mid_run_closes_the_bag(tmp_path, sig):
    """Check SIGTERM/SIGINT mid-run: exit 143/130, no traceback, the bag complete, readable."""
    bag = tmp_path / 'bag'
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id()), ROS_LOG_DIR=str(tmp_path))
    p = subprocess.Popen([sys.executable, '-m', 'auv_docking.tools.scenario', '--bag',
                          str(bag), '--set', f'sim.control_rate_hz={RATE}'],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                         cwd=Path(__file__).parent.parent)
    try:
        wait_until(lambda: _folder_bytes(bag) > 100_000, 60.0, 'the bag to fill')
        p.send_signal(sig)
        out, err = p.communicate(timeout=60)
    finally:
        p.kill()
    assert p.returncode == 128 + sig, err
    assert 'Traceback' not in err and 'error: interrupted' in err
    data = read_topics(bag)
    assert len(data['cmd/wrench'].messages) > 100


@pytest.mark.parametrize('cfg', ['anywhere.yaml', 'anywhere_noisy.yaml'])
def test_anywhere_mode_docks_through_the_nodes_like_offline(cfg):
    """Check mode anywhere (homing, station observer with noise) through the nodes, vs ZOH."""
    s = load_scenario(cfg, ['sim.control_rate_hz=20.0', 'sim.continuous=false'])
    ref = simulate(s).summary()
    summ = run_scenario(s, domain_id=next_domain_id())
    assert ref['docked'] and summ['docked'], summ
    assert summ['t_switch'] == pytest.approx(ref['t_switch'], abs=0.1)
    assert summ['t_dock'] == pytest.approx(ref['t_dock'], abs=0.1)
