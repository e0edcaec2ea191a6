"""
docking_ctl: start, abort, check and watch docking on a live docking_controller.

  docking_ctl status             the stage on docking/state (latched), one line
  docking_ctl start              call docking/start (idle -> stage 1, or homing)
  docking_ctl abort              call docking/abort (one zero wrench, then silence)
  docking_ctl watch              stage, range, l_x, l_y, alpha_1, commands and faults as
                                 they change: refreshed in place on a terminal, one line
                                 per update when piped
  docking_ctl lifecycle [TRANSITION] [--node NAME]
                                 the managed node's lifecycle state, or drive a transition:
                                 configure, activate, deactivate, cleanup, shutdown

With a ROS install the same is `ros2 service call /docking/start std_srvs/srv/Trigger`,
`ros2 service call /docking/abort std_srvs/srv/Trigger`, `ros2 topic echo
/docking/state` and `ros2 lifecycle get|set /docking_controller [TRANSITION]`. Exit
code 0 on success; 1 when the node does not answer within --timeout or refuses (one
line on stderr saying so); 2 for bad arguments (one line). Ctrl-C ends `watch` with
exit 0; SIGINT or SIGTERM otherwise ends it with `error: interrupted`, exit 130 or 143.

`watch --timeout S` watches for S seconds at most, counted from the start of the
program (exit 0; 1 with one line if --count N updates did not come by then); without
it, until Ctrl-C, --count or --until-end. Either way it ends with one error line and
exit 1 when the controller's state stops: no docking/state within S (5 s by default),
the writer's liveliness lapsed (qos.STATE: within about a second of a kill), the
writer gone, or the lifecycle finalized.
"""

import argparse
import math
import os
import signal
import sys
import time

from .options import domain_id, HelpFormatter, number, Parser, ros_namespace
from .watch import run_watch, Stopped
from ..interrupt import raise_on_signals, restore


def process_start() -> float:
    """
    Return when this process started [s, time.monotonic], else now (not Linux).

    From /proc/self/stat's start time (clock ticks since boot, CLOCK_BOOTTIME), so that
    watch --timeout counts the interpreter's start-up too.
    """
    now = time.monotonic()
    try:
        with open('/proc/self/stat') as f:
            fields = f.read().rpartition(')')[2].split()
        started = int(fields[19]) / os.sysconf('SC_CLK_TCK')  # field 22: starttime
        age = time.clock_gettime(time.CLOCK_BOOTTIME) - started
    except (OSError, ValueError, IndexError, AttributeError):  # pragma: no cover
        return now
    return now - age if 0.0 <= age < 3600.0 else now


T_START = process_start()  # [s] watch --timeout counts from here

END_STAGES = ('docked', 'aborted', 'declined')
LIFECYCLE_STATES = ('inactive', 'unconfigured', 'finalized')  # shown instead of a stage
IDLE_STAGES = ('idle',) + END_STAGES + LIFECYCLE_STATES  # no step, no docking/errors
DEFAULT_TIMEOUT = 5.0  # [s]
TRANSITIONS = ('configure', 'activate', 'deactivate', 'cleanup', 'shutdown')  # rcl's labels


def _common(suppress: bool):
    """Return the options every command takes (before or after it: suppress in the latter)."""
    c = argparse.ArgumentParser(add_help=False)

    def d(v):
        return argparse.SUPPRESS if suppress else v
    c.add_argument('--timeout', type=number(0.0, 1e6, lo_open=True, unit='s'), default=d(None),
                   metavar='S', help='wait at most S [s] for the node (default 5); watch: '
                                     'watch S seconds at most (default: until Ctrl-C)')
    c.add_argument('--namespace', type=ros_namespace, default=d(''), metavar='NS',
                   help='namespace of the docking_controller (default: none)')
    c.add_argument('--domain-id', type=domain_id, default=d(None), metavar='ID',
                   help='ROS_DOMAIN_ID (default: environment)')
    return c


def build_parser():
    """Return the argument parser of docking_ctl."""
    p = Parser(prog='docking_ctl', description=__doc__, parents=[_common(False)],
               formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest='command', required=True, metavar='COMMAND')
    kw = {'formatter_class': HelpFormatter, 'parents': [_common(True)]}
    sub.add_parser('status', help='print the stage on docking/state and exit', **kw)
    sub.add_parser('start', help='call docking/start', **kw)
    sub.add_parser('abort', help='call docking/abort', **kw)
    w = sub.add_parser('watch', help='follow the docking as it goes (Ctrl-C to stop)', **kw)
    w.add_argument('--rate', type=number(0.0, 1e4, lo_open=True, unit='Hz'), default=2.0,
                   metavar='HZ', help='updates per second at most (default 2); a stage '
                                      'change is shown at once')
    w.add_argument('--count', type=number(0, 10 ** 9, integer=True), default=0, metavar='N',
                   help='stop after N updates (default 0: never)')
    w.add_argument('--until-end', action='store_true',
                   help='stop when the stage is docked, aborted or declined')
    lc = sub.add_parser('lifecycle', help="print a managed node's lifecycle state, or drive "
                                          'a transition', **kw)
    lc.add_argument('transition', nargs='?', choices=TRANSITIONS,
                    help='the transition to drive (default: print the state)')
    lc.add_argument('--node', default='docking_controller',
                    help='the managed node (default docking_controller; or usbl_driver)')
    return p


class CtlError(Exception):
    """The node is not there or refused: one line for the user."""


def _topic(ns: str, name: str) -> str:
    ns = ns.strip('/')
    return f'/{ns}/{name}' if ns else name


def _where() -> str:
    return (f'ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID", "0")}, '
            f'ROS_AUTOMATIC_DISCOVERY_RANGE='
            f'{os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")}')


def state_line(msg) -> str:
    """Return docking/state (a DiagnosticStatus) as one line."""
    kv = {v.key: v.value for v in msg.values}
    parts = [msg.message]
    if kv.get('fault'):
        parts.append(f'fault: {kv["fault"]} (stage {kv.get("latched_stage", "?")} latched)')
    if msg.message and kv.get('reason') and not kv.get('fault'):
        parts.append(f'({kv["reason"]})')
    for key in ('t_start', 't_switch', 't_dock'):
        if kv.get(key):
            parts.append(f'{key} {float(kv[key]):.3f} s')
    return '  '.join(parts)


def _num(x, fmt='{:8.2f}'):
    return '     n/a' if x is None or not math.isfinite(x) else fmt.format(x)


def watch_line(stage: str, fault: str, errors: dict, t: float, tau) -> str:
    """Return one update of watch: stage, range, l_x, l_y, alpha_1, commands, faults."""
    e = errors
    a1 = e.get('alpha_1')
    cmd = '/'.join(_num(e.get(k), '{:.0f}').strip()
                   for k in ('tau_u_cmd', 'tau_v_cmd', 'tau_w_cmd'))
    applied = '/'.join(f'{x:.0f}' for x in tau) if tau is not None else 'n/a'
    return (f't {_num(t)} s  {stage:<8} range {_num(e.get("range"))} m  '
            f'l_x {_num(e.get("l_x"))} m  l_y {_num(e.get("l_y"))} m  '
            f'alpha_1 {_num(math.degrees(a1) if a1 is not None else None, "{:7.1f}")} deg  '
            f'tau {applied} (law {cmd}) [N, N, N m]  fault {fault or "-"}')


class Ctl:
    """A short-lived rclpy node in a private context: clients and subscriptions."""

    def __init__(self, args):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        self.args = args
        self.wait_s = DEFAULT_TIMEOUT if args.timeout is None else args.timeout  # [s]
        self.ctx = Context()
        rclpy.init(args=[], context=self.ctx, domain_id=args.domain_id,
                   signal_handler_options=rclpy.SignalHandlerOptions.NO)
        self.node = Node(f'docking_ctl_{os.getpid()}', context=self.ctx,
                         start_parameter_services=False, enable_rosout=False)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)

    def close(self):
        """Destroy the node and shut the private context down."""
        self.executor.shutdown(timeout_sec=0.2)
        self.node.destroy_node()
        self.ctx.try_shutdown()

    def spin_until(self, predicate, timeout_s: float) -> bool:
        """Spin until predicate() or timeout_s [s]; return predicate()."""
        deadline = time.monotonic() + timeout_s
        while not predicate() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, deadline -
                                                              time.monotonic())))
        return predicate()

    def trigger(self, name: str) -> str:
        """Call a std_srvs/Trigger service; return its message or raise CtlError."""
        from std_srvs.srv import Trigger
        srv = _topic(self.args.namespace, name)
        client = self.node.create_client(Trigger, srv)
        res = self.call(client, Trigger.Request(), srv, 'docking_controller')
        if not res.success:
            raise CtlError(f'{srv} refused: {res.message}')
        return res.message

    def lifecycle(self, node: str, transition):
        """Drive transition (a label) on node, or None: return its lifecycle state label."""
        from lifecycle_msgs.srv import ChangeState, GetState
        base = _topic(self.args.namespace, node)
        if transition is not None:
            client = self.node.create_client(ChangeState, f'{base}/change_state')
            req = ChangeState.Request()
            req.transition.label = transition
            if not self.call(client, req, f'{base}/change_state', f'managed {node}').success:
                raise CtlError(f'{node} refused {transition} from {self.lifecycle(node, None)} '
                               '(see its log)')
        client = self.node.create_client(GetState, f'{base}/get_state')
        res = self.call(client, GetState.Request(), f'{base}/get_state', f'managed {node}')
        return res.current_state.label

    def call(self, client, request, name: str, who: str):
        """Return the response of service name to request; raise CtlError naming a timeout."""
        from ..ros.service import call, ServiceTimeout
        t = self.wait_s
        try:
            return call(client, request, self.spin_until, t)
        except ServiceTimeout as e:
            if e.what == 'server':
                raise CtlError(f'{name}: no {who} answered within {t:g} s '
                               f'(is it running? {_where()})') from None
            raise CtlError(f'{name}: no response within {t:g} s') from None

    @staticmethod
    def where() -> str:
        """Return the DDS settings a missing node may be hiding behind."""
        return _where()

    def state_sub(self, got: list):
        """Subscribe to docking/state (latched) into got; return the topic name."""
        from diagnostic_msgs.msg import DiagnosticStatus
        from ..ros import qos
        topic = _topic(self.args.namespace, 'docking/state')
        self.node.create_subscription(DiagnosticStatus, topic, got.append, qos.LATCHED)
        return topic

    def first_state(self, got: list, topic: str):
        """Wait for the latched docking/state; raise CtlError naming why it did not come."""
        t = self.wait_s
        if not self.spin_until(lambda: got, t):
            who = 'no docking_controller' if not self.node.count_publishers(topic) else \
                'the docking_controller has published no state'
            raise CtlError(f'{topic}: {who} within {t:g} s (is it running? {_where()})')
        return got[-1]


def _status(ctl):
    got = []
    msg = ctl.first_state(got, ctl.state_sub(got))
    print(state_line(msg))


def main(argv=None):
    """
    Entry point of docking_ctl.

    SIGINT and SIGTERM raise Interrupted once the arguments are parsed (tools/__init__
    defers them during the imports and the parsing). A Ctrl-C during the start-up of
    `watch` stops it as one during the watch does. Run as the program (argv None),
    `watch` ends with os._exit once its node and context are shut down and its output
    flushed, so that --timeout bounds it (docs/design.md, "Tools").
    """
    args = build_parser().parse_args(argv)
    old = {}
    try:
        old = raise_on_signals()
        code = _run(args)
    except KeyboardInterrupt as e:  # interrupt.Interrupted: SIGINT or SIGTERM
        code = _interrupted(args, e)
    finally:
        restore(old)
    if argv is None and args.command == 'watch':
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        except BrokenPipeError:
            pass
        os._exit(code)
    return code


def _interrupted(args, e) -> int:
    """Return the exit code of a signal: 0 for Ctrl-C of watch, else 128 + the signal."""
    signum = getattr(e, 'signum', signal.SIGINT)
    if args.command == 'watch' and signum == signal.SIGINT:  # Ctrl-C is how watch stops
        if sys.stdout.isatty():
            print()
        return 0
    print('error: interrupted', file=sys.stderr)
    return 128 + signum


def _run(args):
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    ctl = None
    try:
        if args.domain_id is None and os.environ.get('ROS_DOMAIN_ID', '').strip():
            domain_id(os.environ['ROS_DOMAIN_ID'].strip(), 'ROS_DOMAIN_ID')  # 0-232
        ctl = Ctl(args)
        if args.command == 'status':
            _status(ctl)
        elif args.command == 'watch':
            run_watch(ctl, args, sys.stdout, lambda name: _topic(args.namespace, name),
                      ctl.wait_s, T_START, watch_line, END_STAGES, IDLE_STAGES)
        elif args.command == 'lifecycle':
            print(f'{args.node}: {ctl.lifecycle(args.node, args.transition)}')
        else:
            print(f'{_topic(args.namespace, "docking/" + args.command)}: ok, '
                  f'{ctl.trigger("docking/" + args.command)}')
        return 0
    except (CtlError, Stopped) as e:
        print(f'error: {e}', file=sys.stderr)
        return 1
    except ValueError as e:
        print(f'error: {e}', file=sys.stderr)
        return 2
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    finally:
        if ctl is not None:
            ctl.close()


if __name__ == '__main__':  # pragma: no cover
    raise SystemExit(main())
