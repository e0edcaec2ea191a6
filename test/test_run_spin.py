"""
ros/run.spin: a node process's spin loop returns on a stop request, runs callbacks, idles.

Each case runs in a child process (a broken spin of the EventsExecutor cannot be
stopped from Python: it would hang pytest), with each executor run_node can use. A stop
is requested from another thread, as a signal's handler or the parent watch would (the
reason set directly: the request's exit watchdog is not the subject here). Broken on
purpose once: with the EventsExecutor spun without a timeout (as rclpy's own spin()
does), the child hangs with no callback run and the test fails on its timeout; with the
stop poll timer's period made 1e6 s, spin does not return until the context is shut
down under it (ExternalShutdownException) and the latency check fails.
"""

import json
import os
import subprocess
import sys

import pytest
from ros_util import next_domain_id

pytestmark = pytest.mark.ros

# A node in a Context of its own on the executor run_node would use, and a stop request
# without a harness parent: argv ends with the domain id and the executor kind.
GRAPH = r"""
import rclpy
from rclpy.context import Context
from auv_docking.ros.run import make_executor, spin, StopRequest, STOP_POLL_S
ctx = Context()
rclpy.init(context=ctx, domain_id=int(sys.argv[-2]),
           signal_handler_options=rclpy.SignalHandlerOptions.NO)
node = rclpy.create_node('spin_probe', context=ctx)
ex = make_executor(ctx, events=sys.argv[-1] == 'events')
ex.add_node(node)
stop = StopRequest()
stop.parent = None  # no harness parent here
"""

CHILD = r"""
import json, sys, threading, time
ask_after = float(sys.argv[1])
""" + GRAPH + r"""
ticks, asked, returned = [], [], threading.Event()
node.create_timer(0.02, lambda: ticks.append(time.monotonic()))
if ask_after == 0.0:
    stop.reason = 'SIGINT'  # requested before the spin (e.g. while the node was made)
def ask():
    if returned.wait(ask_after):
        return
    asked.append(time.monotonic())
    stop.reason = 'test'  # what request() records
    if not returned.wait(5.0):
        ctx.try_shutdown()  # spin missed the stop: end it so that the check fails
threading.Thread(target=ask, daemon=True).start()
c0, w0 = time.process_time(), time.monotonic()
err = None
try:
    spin(ex, node, stop)
except Exception as e:
    err = type(e).__name__
returned.set()
w1 = time.monotonic()
print(json.dumps({'wall': w1 - w0, 'cpu': time.process_time() - c0, 'ticks': len(ticks),
                  'latency': w1 - asked[0] if asked else None, 'error': err,
                  'poll': STOP_POLL_S}))
ex.shutdown(timeout_sec=1.0)
node.destroy_node()
ctx.try_shutdown()
"""


def _spin_child(kind: str, ask_after: float) -> dict:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    try:
        out = subprocess.run([sys.executable, '-c', CHILD, str(ask_after), str(next_domain_id()),
                              kind],
                             capture_output=True, text=True, env=env, timeout=30)
    except subprocess.TimeoutExpired:
        pytest.fail(f'{kind}: spin hung (no return within 30 s)')
    assert out.returncode == 0, out.stderr[-2000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize('kind', ['single', 'events'])
def test_spin_runs_callbacks_and_returns_on_a_stop_request(kind):
    """Check callbacks run, the spin idles, and it returns within the poll after a stop."""
    r = _spin_child(kind, 1.0)
    assert r['error'] is None, r
    assert r['latency'] is not None, f'spin returned before the stop request: {r}'
    assert r['latency'] < r['poll'] + 0.5, f'{r["latency"]:.2f} s to see the stop'
    assert r['ticks'] >= 10, f'{r["ticks"]} timer callbacks in {r["wall"]:.2f} s'
    assert r['cpu'] < 0.6 * r['wall'], f'{r["cpu"]:.2f} s CPU in {r["wall"]:.2f} s: busy'


@pytest.mark.parametrize('kind', ['single', 'events'])
def test_spin_returns_at_once_on_a_stop_requested_before(kind):
    """Check a stop requested before the spin is seen at once."""
    r = _spin_child(kind, 0.0)
    assert r['error'] is None, r
    assert r['wall'] < r['poll'] + 0.5, r


CALLBACKS = r"""
import json, sys, threading
from rclpy.task import Future
added = [0]
add = Future.add_done_callback
def counted(self, callback):
    added[0] += 1
    return add(self, callback)
Future.add_done_callback = counted
""" + GRAPH + r"""
ticks = [0]
def tick():
    ticks[0] += 1
    if ticks[0] == 2000:
        stop.reason = 'test'
node.create_timer(0.0005, tick)
threading.Timer(20.0, ctx.try_shutdown).start()  # a spin that never stops fails below
spin(ex, node, stop)
print(json.dumps({'ticks': ticks[0], 'added': added[0]}))
ex.shutdown(timeout_sec=1.0)
node.destroy_node()
ctx.try_shutdown()
import os; os._exit(0)
"""


@pytest.mark.parametrize('kind', ['single', 'events'])
def test_spin_keeps_nothing_per_callback(kind):
    """
    Check 2000 callbacks add at most a few done callbacks to the spin's future.

    rclpy's spin_until_future_complete of this Jazzy build adds one to the future at each
    callback it runs, so a node's memory grew by about 150 B a callback (134 MB in the
    fault campaign's 60 s flood). Broken on purpose once: with the SingleThreadedExecutor
    spun by spin_until_future_complete again, 'single' counts about 2000.
    """
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    out = subprocess.run([sys.executable, '-c', CALLBACKS, str(next_domain_id()), kind],
                         capture_output=True, text=True, env=env, timeout=60)
    assert out.returncode == 0, out.stderr[-2000:]
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r['ticks'] >= 2000, r
    assert r['added'] <= 5, r
