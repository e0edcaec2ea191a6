"""
Run one node as a program: the demo_nodes_py main(), with start-up errors as one line.

Signals: SIGINT and SIGTERM are ours from the first line of run_node (whatever the
parent left them as: `cmd &` and nohup start a program with SIGINT ignored), and rclpy
installs none. A signal only asks the spin loop to stop between callbacks; the node is
then detached, destroyed and the context shut down, so no callback runs into a context
shut down under it (no FATAL line), and the exit code is 0. A node started by the
harness (AUV_DOCKING_PARENT_PID) exits at once when that parent is gone: the harness
sets PR_SET_PDEATHSIG (SIGKILL) for it (child_setup) and the spin loop watches the
pid. A node of a lockstep simulation (`lockstep`) spins on the EventsExecutor, any other
on the SingleThreadedExecutor (`make_executor`). Parameter files are checked before rcl
parses them (ros/paramfiles).
"""

import os
import signal
import sys
import threading

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import NameValidationException, ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.task import Future

from .names import remap_problem
from .paramfiles import check_node_blocks, check_scenario_keys, params_files_of
from .params import parameter_overrides
from .tap import tapped_class
from ..config import check_file_size
from ..core.params import ParameterError
from ..interrupt import install, PENDING

EXIT_GRACE_S = 5.0  # [s] longest clean-up after a stop request before exiting anyway


def make_executor(context=None, events: bool = False):
    """
    Return an executor for context: the SingleThreadedExecutor, or the EventsExecutor.

    events: rclpy.experimental's EventsExecutor (lockstep simulation); otherwise the
    SingleThreadedExecutor (a vehicle). Why: docs/design.md, "Executors".
    """
    if events:
        from rclpy.experimental import EventsExecutor
        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _libc_prctl():
    try:
        import ctypes
        return ctypes.CDLL(None, use_errno=True).prctl
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        return None


_PRCTL = _libc_prctl()  # resolved once here: a forked child only calls it


def set_parent_death_signal(sig) -> bool:
    """Ask Linux to send sig to this process when its parent dies; return whether set."""
    return _PRCTL is not None and _PRCTL(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0


def child_setup(parent_pid: int):
    """
    Return a Popen preexec_fn: die with parent_pid, default SIGINT/SIGTERM, SCHED_BATCH.

    Runs between fork and exec: PR_SET_PDEATHSIG = SIGKILL, the scheduling policy
    SCHED_BATCH where Linux has it (docs/design.md, "Node processes"), SIGINT and
    SIGTERM to SIG_DFL; os._exit(1) if the parent is already gone. It only calls prctl,
    sched_setscheduler and signal.signal.
    """
    def setup():
        set_parent_death_signal(signal.SIGKILL)
        if hasattr(os, 'SCHED_BATCH'):
            os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
        for s in (signal.SIGINT, signal.SIGTERM):
            signal.signal(s, signal.SIG_DFL)
        if os.getppid() != parent_pid:
            os._exit(1)
    return setup


class StopRequest:
    """SIGINT/SIGTERM, or the parent gone: ask the spin loop to stop (never raise)."""

    def __init__(self):
        self.reason = None
        parent = os.environ.get('AUV_DOCKING_PARENT_PID', '')
        self.parent = int(parent) if parent.isdigit() else None

    def install(self):
        """Take SIGINT and SIGTERM (an inherited 'ignore' included); die with the parent."""
        install(self._on_signal)
        if PENDING:  # taken while the console script imported (nodes/__init__)
            self.request(signal.Signals(PENDING[0]).name)
        if self.parent is not None:
            set_parent_death_signal(signal.SIGKILL)  # (again: also without child_setup)
            self.stopped()  # the parent may have died before the prctl: then exit now

    def _on_signal(self, signum, frame):
        self.request(signal.Signals(signum).name)

    def request(self, reason: str):
        """Record the first reason and arm the exit watchdog."""
        if self.reason is None:
            self.reason = reason
            t = threading.Timer(EXIT_GRACE_S, os._exit, (1,))
            t.daemon = True
            t.start()

    def stopped(self) -> bool:
        """Tell whether the node must stop; exit at once if the harness parent is gone."""
        if self.parent is not None and os.getppid() != self.parent:
            os._exit(1)  # as PR_SET_PDEATHSIG would: nobody is left to stop cleanly for
        return self.reason is not None


STOP_POLL_S = 0.1  # [s] how often the spin looks at a stop request (steady clock)
SPIN_SLICE_S = 3600.0  # [s] the EventsExecutor's spin timeout (see spin)


def spin(executor, node, stop: StopRequest):
    """
    Spin until a stop request or shutdown, returning between callbacks.

    A steady-clock timer of node completes a future every STOP_POLL_S [s] once a stop
    is requested or the context is shut down; the executor spins until that future is
    done, so a stop is seen within STOP_POLL_S. The EventsExecutor spins with the finite
    timeout SPIN_SLICE_S [s], the SingleThreadedExecutor with spin_once() and no timeout
    (docs/design.md, "The spin loop").
    """
    done = Future()
    context = node.context

    def poll():
        if not done.done() and (stop.stopped() or not context.ok()):
            done.set_result(stop.reason)

    timer = node.create_timer(STOP_POLL_S, poll, clock=Clock(clock_type=ClockType.STEADY_TIME))
    try:
        poll()  # a stop requested before the first spin
        single = isinstance(executor, SingleThreadedExecutor)
        while not done.done() and context.ok():
            if single:
                executor.spin_once()
            else:
                executor.spin_until_future_complete(done, timeout_sec=SPIN_SLICE_S)
    finally:
        node.destroy_timer(timer)


def run_node(node_cls, args=None):
    """Create node_cls, spin it until Ctrl-C/SIGTERM, shut down cleanly; return exit code."""
    stop = StopRequest()
    stop.install()
    try:
        argv = sys.argv[1:] if args is None else list(args)
        files = params_files_of(argv)
        for f in files:
            check_file_size(f)
        check_scenario_keys(files)  # a bad scenario key: its file named, before rcl merges
        why = remap_problem(argv)  # before rcl, which logs its own line first
        if why:
            raise ValueError(why)
    except (ParameterError, ValueError) as e:
        print(f'error: {e}', file=sys.stderr)
        return 2
    if stop.stopped():
        return 0
    try:
        rclpy.init(args=args, signal_handler_options=rclpy.SignalHandlerOptions.NO)
    except _rclpy.RCLError as e:  # a params file rcl cannot parse fails here
        print(f'error: {_init_error(e)}', file=sys.stderr)
        return 2
    except _rclpy.UnknownROSArgsError as e:  # a word after --ros-args that is none
        print(f'error: unknown ROS arguments: {_first_line(e)}', file=sys.stderr)
        return 2
    node = executor = None
    try:
        node = tapped_class(node_cls)()  # the harness's bag, in --processes mode
        check_node_blocks(files, node.get_fully_qualified_name())
        executor = make_executor(events=lockstep(node))
        executor.add_node(node)
        spin(executor, node, stop)
    except (ParameterError, ValueError) as e:
        print(f'error: {e}', file=sys.stderr)
        return 2
    except (ParameterException, NameValidationException) as e:  # e.g. use_sim_time:=maybe
        print(f'error: bad parameter or name: {_first_line(e)}', file=sys.stderr)
        return 2
    except _rclpy.RCLInvalidROSArgsError as e:
        print(f'error: bad --ros-args or params file: {_first_line(e)}', file=sys.stderr)
        return 2
    except _rclpy.UnknownROSArgsError as e:  # a word after --ros-args that is none
        print(f'error: unknown ROS arguments: {_first_line(e)}', file=sys.stderr)
        return 2
    except _rclpy.RCLError as e:  # e.g. a middleware without the DDS-Security plugins
        print(f'error: rcl: {_first_line(e)}', file=sys.stderr)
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
        except _rclpy.RCLError:  # pragma: no cover
            pass
    return 0


def lockstep(node) -> bool:
    """
    Tell whether node runs in a lockstep simulation: its `lockstep` option.

    A managed node reads it at configure: until then, the value it was started with
    (false when none was given, as the controller's default).
    """
    opts = getattr(node, 'opts', None)
    if opts is not None:
        return bool(getattr(opts, 'lockstep', False))
    return parameter_overrides(node).get('lockstep') is True


def _init_error(e: Exception) -> str:
    """Return the line for an rclpy.init failure: the ROS arguments, or SROS2's settings."""
    if os.environ.get('ROS_SECURITY_ENABLE', '').lower() == 'true':
        keys = ', '.join(f'{k}={os.environ[k]!r}' for k in (
            'ROS_SECURITY_STRATEGY', 'ROS_SECURITY_KEYSTORE', 'ROS_SECURITY_ENCLAVE_OVERRIDE')
            if k in os.environ)
        return (f'cannot start ROS with ROS_SECURITY_ENABLE=true ({keys or "no keystore"}; '
                f'is the enclave in the keystore?): {_first_line(e)}')
    return f'bad --ros-args or params file: {_first_line(e)}'


def _first_line(e: Exception) -> str:
    text = str(e).strip()
    return text.splitlines()[0] if text else type(e).__name__
