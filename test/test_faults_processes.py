"""
Processes and signals at the edges: orphans, interrupts, timeouts, temporary folders.

Each test runs the console scripts as a user would, in a temporary TMPDIR of its own, so
that the folders left behind can be counted. Broken on purpose once: without the
parent watch in ros/run (AUV_DOCKING_PARENT_PID, PR_SET_PDEATHSIG) the SIGKILL test
fails with the three nodes alive; without start_new_session in the harness the group
SIGINT gives 'a node process failed' and exit 1; with rclpy's signal handlers (ALL)
instead of ours, the ignored-SIGINT node still exits but the FATAL check fails in about
half the runs; without the monitor's steady timeout timer the in-process --timeout test
runs to the end with exit 0.
"""

import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest
from ros_util import alive, child_pids, next_domain_id, wait_until

pytestmark = pytest.mark.ros
BIN = Path(sys.executable).parent


def _env(tmp_path, **extra):
    env = dict(os.environ, TMPDIR=str(tmp_path / 'tmp'), ROS_DOMAIN_ID=str(next_domain_id()),
               ROS_LOG_DIR=str(tmp_path / 'roslog'), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env.update(extra)
    (tmp_path / 'tmp').mkdir(exist_ok=True)
    return env


def _tool(name):
    exe = BIN / name
    if not exe.is_file():
        pytest.skip(f'{name} is not installed next to {sys.executable}')
    return [str(exe)]


def _start(tmp_path, args, **env):
    return subprocess.Popen(_tool('docking_scenario') + args, env=_env(tmp_path, **env),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, cwd=tmp_path)


def _wait_for_commands(domain: int, p):
    """Wait until the graph of domain publishes commands (the run is under way)."""
    from auv_docking.ros import qos
    from geometry_msgs.msg import WrenchStamped
    from rclpy.node import Node
    from ros_util import collector, ros_graph
    with ros_graph(domain) as (ctx, add):
        probe = add(Node('probe', context=ctx))
        seen = collector(probe, WrenchStamped, 'cmd/wrench', qos.COMMAND)
        wait_until(lambda: len(seen) >= 10 or p.poll() is not None, 90.0, 'commands')
    assert p.poll() is None


def test_no_node_outlives_a_sigkill_of_the_harness(tmp_path):
    """Check SIGKILL of docking_scenario --processes: its nodes are gone within 2 s."""
    p = _start(tmp_path, ['--processes'])
    try:
        wait_until(lambda: len(child_pids(p.pid)) >= 3, 60.0, 'three node processes')
        kids = child_pids(p.pid)
        p.kill()
        p.wait()
        t0 = time.monotonic()
        wait_until(lambda: not any(alive(k) for k in kids), 2.0, 'the nodes to die')
        assert time.monotonic() - t0 <= 2.0
    finally:
        for k in child_pids(p.pid):
            os.kill(k, signal.SIGKILL)
    # the next run removes the killed harness's folder
    r = subprocess.run(_tool('docking_scenario') + ['--set', 'sim.t_max=1.0'],
                       env=_env(tmp_path), capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert list((tmp_path / 'tmp').iterdir()) == []


@pytest.mark.parametrize('sig, code', [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
@pytest.mark.parametrize('when', ['start-up', 'running'])
def test_a_signal_to_the_group_is_one_line_and_a_readable_bag(tmp_path, sig, code, when):
    """Check SIGINT/SIGTERM to the whole group: one line, 130/143, bag readable, no FATAL."""
    logs = tmp_path / 'logs'
    bag = tmp_path / 'bag'
    domain = next_domain_id()
    p = _start(tmp_path, ['--processes', '--bag', str(bag)], AUV_DOCKING_NODE_LOGS=str(logs),
               ROS_DOMAIN_ID=str(domain))
    if when == 'start-up':
        wait_until(lambda: len(child_pids(p.pid)) >= 1, 60.0, 'the first node process')
    else:
        _wait_for_commands(domain, p)
    os.killpg(p.pid, sig)
    out, err = p.communicate(timeout=60)
    assert p.returncode == code, err
    assert err == 'error: interrupted\n', err
    assert list((tmp_path / 'tmp').iterdir()) == []
    for log in logs.glob('*.log'):
        text = log.read_text()
        assert 'FATAL' not in text and 'Traceback' not in text, (log.name, text)
    if bag.exists():  # closed: it opens, and a run stopped mid-way has its messages
        from rosbags.rosbag2 import Reader
        with Reader(bag) as r:
            n = sum(1 for _ in r.messages())
        assert when == 'start-up' or n > 0


@pytest.mark.parametrize('mode', [[], ['--processes']])
def test_timeout_is_honoured_in_both_modes(tmp_path, mode):
    """
    Check --timeout ends the run with one line and exit 1, in-process and processes.

    From 400 m out the paper's law runs away along the line to t_max (600 s simulated,
    ~10 s in one process on an idle machine): from the paper's start the in-process run
    docked in 2.4 s, before the 3 s timeout, and the test failed on an idle machine.
    """
    t0 = time.monotonic()
    r = subprocess.run(_tool('docking_scenario') + mode + ['--timeout', '3', '--set',
                                                           'initial.x=-400.0'],
                       env=_env(tmp_path), capture_output=True, text=True, timeout=120)
    wall = time.monotonic() - t0
    assert r.returncode == 1, r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith('error: timed out after'), r.stderr
    assert wall < 3.0 + 30.0  # start-up of the interpreter and imports on a loaded machine
    assert list((tmp_path / 'tmp').iterdir()) == []


def test_a_node_started_with_sigint_ignored_still_stops_on_sigint(tmp_path):
    """Check a node whose parent left SIGINT ignored (cmd &, nohup) exits on SIGINT."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    env = _env(tmp_path)
    p = subprocess.Popen(_tool('docking_controller'), env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.STDOUT, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(env['ROS_DOMAIN_ID']))
    probe = Node('probe', context=ctx)
    try:
        wait_until(lambda: probe.count_publishers('docking/state') >= 1 or
                   p.poll() is not None, 60.0, 'the controller up')
        assert p.poll() is None, p.stdout.read()
        p.send_signal(signal.SIGINT)
        out, _ = p.communicate(timeout=10)
        assert p.returncode == 0, out
        assert 'Traceback' not in out and 'FATAL' not in out, out
    finally:
        if p.poll() is None:
            p.kill()
        probe.destroy_node()
        ctx.try_shutdown()


ENV_SH = Path(__file__).resolve().parent.parent / 'scripts' / 'env.sh'


def _bash(script: str, tmp_path, **extra):
    env = {k: v for k, v in os.environ.items() if k not in ('ROS_LOG_DIR', 'AUV_DOCKING_ROSLOG')}
    env.update(TMPDIR=str(tmp_path), **extra)
    r = subprocess.run(['bash', '-c', script], env=env, capture_output=True, text=True,
                       timeout=30)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


def test_env_sh_log_folder_goes_with_the_shell(tmp_path):
    """
    Check scripts/env.sh's ROS log folder is removed when the shell exits.

    A shell that sources it (and writes a log there) leaves nothing in its TMPDIR; a
    shell with an EXIT trap of its own keeps the trap (it runs first, then the folder,
    named in AUV_DOCKING_ROSLOG, goes too: it was left before, 126 of them in one day
    under a tool runner's shell); a ROS_LOG_DIR set before is used and kept. Broken on
    purpose once (the EXIT trap line removed): the folder was left and this failed.
    """
    logs = _bash(f'source "{ENV_SH}"; touch "$ROS_LOG_DIR/node.log"; echo "$ROS_LOG_DIR"',
                 tmp_path)
    assert logs.startswith(str(tmp_path)) and not Path(logs).exists()
    assert list(tmp_path.iterdir()) == []
    out = _bash(f'trap "echo own trap" EXIT; source "{ENV_SH}"; '
                f'[ "$AUV_DOCKING_ROSLOG" = "$ROS_LOG_DIR" ] && echo named', tmp_path)
    assert out.splitlines() == ['named', 'own trap']
    for d in tmp_path.iterdir():  # (none left now: env.sh's trap runs after the shell's)
        d.rmdir()
    mine = tmp_path / 'mine'
    mine.mkdir()
    assert _bash(f'source "{ENV_SH}"; echo "$ROS_LOG_DIR"', tmp_path,
                 ROS_LOG_DIR=str(mine)) == str(mine)
    assert mine.is_dir()
