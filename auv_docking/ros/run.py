"""Run one node as a program: the demo_nodes_py main(), with start-up errors as one line."""

import os
import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from ..core.params import ParameterError


def make_executor(context=None):
    """
    Return the executor named by AUV_DOCKING_EXECUTOR: 'single' (default) or 'events'.

    The EventsExecutor (rclpy.experimental) is several times faster for lockstep
    simulation; the SingleThreadedExecutor is the conservative choice on a vehicle.
    """
    kind = os.environ.get('AUV_DOCKING_EXECUTOR', 'single')
    if kind == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    if kind != 'single':
        raise ValueError(f'AUV_DOCKING_EXECUTOR={kind!r}: expected single or events')
    return SingleThreadedExecutor(context=context)


def set_scheduling():
    """
    Apply the CPU scheduling policy named by AUV_DOCKING_SCHED: 'normal' (default) or 'batch'.

    The harness runs lockstep nodes as processes with 'batch': a step is a chain of
    short bursts (plant, USBL simulator, controller), and with the kernel's wake-up
    preemption each message sent woke its reader into preempting the sender before the
    step's next message went out. SCHED_BATCH (Linux, no privilege needed) only turns
    that preemption off; a woken node runs as soon as a core is free. It must be set
    before rclpy.init(), so that the middleware's threads inherit it.
    """
    kind = os.environ.get('AUV_DOCKING_SCHED', 'normal')
    if kind not in ('normal', 'batch'):
        raise ValueError(f'AUV_DOCKING_SCHED={kind!r}: expected normal or batch')
    if kind == 'batch' and hasattr(os, 'SCHED_BATCH'):
        os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))


def spin(executor, context):
    """
    Spin until shutdown (Ctrl-C, SIGTERM or rclpy.shutdown()).

    The EventsExecutor's own spin() does not return on shutdown in this rclpy build and
    keeps a core busy; spin_once with a timeout in a loop does neither.
    """
    if isinstance(executor, SingleThreadedExecutor):
        executor.spin()
        return
    while context.ok():
        executor.spin_once(timeout_sec=0.1)


def run_node(node_cls, args=None):
    """Create node_cls, spin it until Ctrl-C/SIGTERM, shut down cleanly; return exit code."""
    try:
        set_scheduling()
    except ValueError as e:
        print(f'error: {e}', file=sys.stderr)
        return 2
    try:
        rclpy.init(args=args)
    except _rclpy.RCLError as e:  # a params file rcl cannot parse fails here
        print(f'error: bad --ros-args or params file: {_first_line(e)}', file=sys.stderr)
        return 2
    node = executor = None
    try:
        node = node_cls()
        executor = make_executor()
        executor.add_node(node)
        spin(executor, node.context)
    except (ParameterError, ValueError) as e:
        print(f'error: {e}', file=sys.stderr)
        return 2
    except _rclpy.RCLInvalidROSArgsError as e:
        print(f'error: bad --ros-args or params file: {_first_line(e)}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if executor is not None:  # detach the node first (as rclpy.spin does), so no
            try:                  # middleware callback runs into a node being destroyed
                executor.shutdown(timeout_sec=1.0)
            except _rclpy.RCLError:  # pragma: no cover
                pass
        if node is not None:
            if hasattr(node, 'close'):
                node.close()
            node.destroy_node()
        try:
            rclpy.try_shutdown()
        except _rclpy.RCLError:  # rclpy's SIGINT handler shut the context down meanwhile
            pass
    return 0


def _first_line(e: Exception) -> str:
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__
