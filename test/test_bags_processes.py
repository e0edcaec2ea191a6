"""
docking_scenario --processes --bag: the nodes' own publications in the bag (ros/tap).

Over DDS the harness's recorder missed bursts of 36-293 steps on a loaded machine
(keep-last writers of depth 1-10, best-effort fixes); with the taps a harness that
stops for a while only slows the graph down, and SIGTERM loses nothing.
"""

import json
import os
from pathlib import Path
import signal
import struct
import subprocess
import sys
import time

from auv_docking.bags.storage import Bag
import pytest
from ros_util import next_domain_id, wait_until

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parent.parent
LOCKSTEP = ('usbl/left', 'usbl/right', 'nav/twist', 'sim/odom', 'sim/usbl_ready', '/clock')
SETS = ['--set', 'sim.control_rate_hz=100.0']


def _scenario(bag, tmp_path, *extra):
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id()), ROS_LOG_DIR=str(tmp_path),
               PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, '-m', 'auv_docking.tools.scenario', '--processes',
                             '--bag', str(bag), '--json', *SETS, *extra], env=env, cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _bytes(folder: Path) -> int:
    total = 0
    for f in folder.iterdir() if folder.is_dir() else ():
        try:
            total += f.stat().st_size
        except FileNotFoundError:  # metadata.yaml's atomic rename
            pass
    return total


def _stamps(bag) -> tuple:
    """Return ({topic: set of header stamps [ns]}, damage line, open) of a bag."""
    out = {}
    with Bag(bag) as b:
        for c, _, raw in b.messages():
            if c.topic in LOCKSTEP + ('cmd/wrench', 'docking/errors'):
                # after CDR's 4 bytes: the header's stamp (Clock: the time itself)
                sec, nsec = struct.unpack_from('<iI', raw, 4)
                out.setdefault(c.topic, []).append(sec * 1_000_000_000 + nsec)
        return out, b.damage, b.open_recording


def _evaluate(bag, tmp_path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT), ROS_LOG_DIR=str(tmp_path))
    r = subprocess.run([sys.executable, '-m', 'auv_docking.tools.evaluate', str(bag),
                        '--expect-identical'], env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout[-500:] + r.stderr[-500:]
    return json.loads(r.stdout)


def _assert_every_step_whole(stamps: dict):
    """
    Every step that has a command has each lockstep message of its stamp.

    A step stalled for 0.5 s is sent again (the plant's watchdog, the controller's
    resent command): a stamp may come twice, never go missing.
    """
    steps = set(stamps['cmd/wrench'])
    assert len(steps) == len(stamps['docking/errors']) > 100
    for topic in LOCKSTEP:
        if topic in ('usbl/left', 'usbl/right'):
            continue  # measurement stamps (no delay in paper.yaml: the step's)
        missing = set(steps) - set(stamps[topic])
        if topic == '/clock':  # the plant's final odometry (past t_max, stepped too) has none
            missing.discard(max(steps))
        assert not missing, f'{topic}: {len(missing)} steps missing, e.g. {min(missing)}'
    for side in ('usbl/left', 'usbl/right'):
        assert len(stamps[side]) >= len(steps), side


def test_a_stopped_harness_loses_no_step(tmp_path):
    """
    SIGSTOP the harness for 1 s mid-run: the bag still holds every step, evaluate identical.

    Over DDS (the harness subscribing to every topic, as before ros/tap; broken on
    purpose once with the taps off, tapped=False in run_scenario) this failed: the
    steps of the stop were missing on every topic but docking/errors.
    """
    bag = tmp_path / 'bag'
    p = _scenario(bag, tmp_path, '--set', 'sim.t_max=30.0')
    try:
        wait_until(lambda: _bytes(bag) > 200_000 or p.poll() is not None, 120.0,
                   'the bag to fill')
        assert p.poll() is None, p.communicate()[1][-500:]
        p.send_signal(signal.SIGSTOP)
        time.sleep(1.0)  # the fault itself (a descheduled harness), not a synchronisation
        p.send_signal(signal.SIGCONT)
        out, err = p.communicate(timeout=300)
    finally:
        p.kill()
    assert p.returncode == 0, err[-500:]
    stamps, damage, still_open = _stamps(bag)
    assert not damage and not still_open
    _assert_every_step_whole(stamps)
    n = len(set(stamps['cmd/wrench']))
    assert n == 3002  # t = 0 ... 30 s at 100 Hz, and the plant's final odometry at 30.01 s
    ev = _evaluate(bag, tmp_path)
    assert ev['identical'] and ev['compared'] == n


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_sigterm_mid_run_keeps_every_step_published(tmp_path, storage):
    """
    SIGTERM of a --processes run: exit 143, the bag complete with every step up to the stop.

    The nodes exit first and the harness reads their streams to the end before it
    closes the bag. Broken on purpose once (Tap.close without writing what was
    pending): steps had a command but no odometry and the test failed. sqlite3: the
    connection refused writes from the harness's reader threads (check_same_thread)
    and the bag had no message; the test failed then.
    """
    bag = tmp_path / 'bag'
    p = _scenario(bag, tmp_path, '--storage', storage)
    try:
        # sqlite3: schema and WAL pages take ~0.3 MB before the first hundred steps
        fill = 300_000 if storage == 'mcap' else 1_000_000
        wait_until(lambda: _bytes(bag) > fill or p.poll() is not None, 120.0,
                   'the bag to fill')
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=120)
    finally:
        p.kill()
    assert p.returncode == 128 + signal.SIGTERM, err[-500:]
    assert 'Traceback' not in err
    stamps, damage, still_open = _stamps(bag)
    assert not damage and not still_open
    _assert_every_step_whole(stamps)
    # the plant had sent the step after the last command (or was stopped before it)
    assert max(stamps['sim/odom']) >= max(stamps['cmd/wrench'])
    ev = _evaluate(bag, tmp_path)
    assert ev['identical'] and ev['compared'] == len(set(stamps['cmd/wrench']))
