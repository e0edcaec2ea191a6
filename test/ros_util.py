"""
Real-DDS test helpers: a private context per test, an executor in a daemon thread, waits.

Also what /proc says of a process (its children, alive, a signal caught) and a free UDP
port for the driver.

Every graph gets its own ROS_DOMAIN_ID (from a per-process range) and LOCALHOST
discovery; waits are on conditions with timeouts, never fixed sleeps.
"""

from contextlib import contextmanager
import itertools
import os
from pathlib import Path
import random
import socket
import threading
import time

from domains import domain_range
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
_IDS = itertools.count()
_LO, _HI = domain_range()


def next_domain_id() -> int:
    """Return a domain id for a new test graph (distinct within this process)."""
    return _LO + next(_IDS) % (_HI - _LO + 1)


def wait_until(predicate, timeout: float = 10.0, what: str = 'condition'):
    """Wait until predicate() is true, or fail after timeout [s]."""
    ev = threading.Event()
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f'timed out after {timeout} s waiting for {what}')
        ev.wait(0.005)


@contextmanager
def ros_graph(domain_id: int | None = None):
    """Yield (context, add_node) with an executor spinning in a daemon thread."""
    ctx = Context()
    did = next_domain_id() if domain_id is None else domain_id
    rclpy.init(context=ctx, domain_id=did)
    executor = SingleThreadedExecutor(context=ctx)
    nodes = []

    def add(node):
        nodes.append(node)
        executor.add_node(node)
        return node
    thread = threading.Thread(target=_spin, args=(executor,), daemon=True)
    thread.start()
    try:
        yield ctx, add
    finally:
        ctx.try_shutdown()
        executor.wake()
        thread.join(timeout=5.0)
        for n in nodes:
            n.destroy_node()


def _spin(executor):
    try:
        executor.spin()
    except Exception:  # noqa: B902 - shutdown ends spin with various exceptions
        pass


def collector(node, msg_type, topic, qos):
    """Subscribe and return the list that receives every message."""
    got = []
    node.create_subscription(msg_type, topic, got.append, qos)
    return got


def call(client, request, timeout: float = 10.0):
    """Call a service from a test thread and return its response."""
    wait_until(client.service_is_ready, timeout, f'service {client.srv_name}')
    fut = client.call_async(request)
    wait_until(fut.done, timeout, f'response of {client.srv_name}')
    return fut.result()


def free_udp_port() -> int:
    """
    Return a loopback UDP port in [6000, 7000) that was free a moment ago.

    Below 7000 it is no port Fast DDS uses (participants bind the first free one from
    7000 up, domains 7400 + 250 d on), so usbl_driver's configure warns of none. Raises
    RuntimeError when 200 ports tried at random are all taken.
    """
    for port in random.sample(range(6000, 7000), 200):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind(('127.0.0.1', port))
            except OSError:
                continue
            return port
    raise RuntimeError('no free UDP port in [6000, 7000)')


def catches_signal(pid: int, sig) -> bool:
    """Tell whether process pid has a handler for sig (SigCgt of /proc/PID/status)."""
    try:
        for ln in Path(f'/proc/{pid}/status').read_text().splitlines():
            if ln.startswith('SigCgt:'):
                return bool(int(ln.split()[1], 16) >> (int(sig) - 1) & 1)
    except OSError:
        pass
    return False


def child_pids(pid: int) -> list:
    """Return the pids whose parent is pid (from /proc)."""
    out = []
    for d in Path('/proc').iterdir():
        if d.name.isdigit():
            try:
                if int((d / 'stat').read_text().rsplit(')', 1)[1].split()[1]) == pid:
                    out.append(int(d.name))
            except (OSError, IndexError, ValueError):
                pass
    return out


def alive(pid: int) -> bool:
    """Tell whether process pid exists and is no zombie (from /proc/PID/stat)."""
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()[0]
    except OSError:
        return False
    return state != 'Z'
