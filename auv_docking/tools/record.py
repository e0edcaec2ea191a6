"""
docking_record: record topics raw to a rosbag2 bag (mcap or sqlite3), like `ros2 bag record`.

Records the topics named (or, with none named, every topic it discovers, also those
that appear later) without deserialising them, keeping each topic's type and the QoS
its publishers offer (a latched topic is recorded transient-local). Ctrl-C or SIGTERM
stops it: messages already received are taken from the queues, then the bag is closed
with every one of them in it, and the exit code is 0.
"""

from datetime import datetime
from pathlib import Path
import sys
import threading
import time

from .common import run_cli, tool_node
from .options import add_domain_id, number, Parser
from .outputs import check_outputs


def build_parser():
    """Return the argument parser of docking_record."""
    p = Parser(prog='docking_record', description=__doc__)
    p.add_argument('topics', nargs='*', help='topics to record (default: every topic found)')
    p.add_argument('-o', '--output', metavar='DIR',
                   help='new bag folder (default: rosbag2_YYYY_MM_DD-HH_MM_SS)')
    p.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap',
                   help='bag storage (default mcap)')
    p.add_argument('--max-bag-size', type=number(0, 1 << 50, integer=True), default=0,
                   metavar='BYTES', help='split the bag into files of about BYTES each, as '
                   'ros2 bag record -b does (default 0: one file)')
    p.add_argument('--poll', type=number(0.01, 3600.0, unit='s'), default=0.5, metavar='S',
                   help='topic discovery interval [s] in [0.01, 3600] (default 0.5)')
    p.add_argument('--wait', type=number(0.0, 1e6, unit='s'), default=10.0, metavar='S',
                   help='warn when a named topic has not appeared after S [s] (default 10)')
    p.add_argument('--use-sim-time', action='store_true',
                   help='stamp messages with /clock instead of the wall clock')
    p.add_argument('--executor', choices=('events', 'single'), default='events',
                   help='rclpy executor: events (default: several times the throughput; '
                        'losses from DDS message-lost events) or single (also counts gaps '
                        "in the publishers' sequence numbers, which needs message info)")
    add_domain_id(p)
    return p


def _log(line: str):
    print(line, file=sys.stderr, flush=True)


def _drain(executor, recorder, quiet_s: float = 0.2, max_s: float = 2.0):
    """Take what is still queued or in flight: spin until nothing came for quiet_s."""
    deadline = time.monotonic() + max_s
    last, quiet_since = -1, time.monotonic()
    while time.monotonic() < deadline:
        n = sum(recorder.counts.values())
        if n != last:
            last, quiet_since = n, time.monotonic()
        elif time.monotonic() - quiet_since >= quiet_s:
            break
        executor.spin_once(timeout_sec=0.02)


def record(args) -> int:
    """Record until SIGINT/SIGTERM; return the exit code."""
    from rclpy.clock import Clock, ClockType
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from ..bags.recorder import BagRecorder, Discovery
    stop = threading.Event()
    overrides = [Parameter('use_sim_time', value=True)] if args.use_sim_time else []
    with tool_node('docking_record', args.domain_id, stop,
                   parameter_overrides=overrides) as (ctx, node):
        recorder = None
        try:
            events = args.executor == 'events'
            recorder = BagRecorder(node, args.output, args.storage, sequence_gaps=not events,
                                   max_file_bytes=args.max_bag_size)
            disc = Discovery(recorder, args.topics or None, log=_log)
            if events:
                from rclpy.experimental import EventsExecutor
                executor = EventsExecutor(context=ctx)
            else:
                executor = SingleThreadedExecutor(context=ctx)
            executor.add_node(node)
            disc.poll()
            node.create_timer(args.poll, disc.poll,
                              clock=Clock(clock_type=ClockType.STEADY_TIME))
            warn_at = time.monotonic() + args.wait
            while not stop.is_set() and ctx.ok():
                executor.spin_once(timeout_sec=0.1)
                if warn_at is not None and time.monotonic() > warn_at:
                    warn_at = None
                    if disc.missing():
                        _log(f'warning: not seen yet: {", ".join(disc.missing())}')
            if ctx.ok():
                _drain(executor, recorder)
        finally:
            if recorder is not None:
                recorder.close()
                n = sum(recorder.counts.values())
                _log(f'recorded {n} messages on {len(recorder.conns)} topics to '
                     f'{args.output}')
                lost = recorder.losses()
                if lost:
                    _log('warning: messages DDS could not deliver (message-lost events, '
                         'sequence gaps): '
                         + ', '.join(f'{t} {k}' for t, k in sorted(lost.items())))
    return 0


def main(argv=None):
    """Entry point of docking_record."""
    def _main():
        args = build_parser().parse_args(argv)
        if args.output is None:
            args.output = datetime.now().strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
        if Path(args.output).exists():
            raise ValueError(f'{args.output}: already exists (a bag is never overwritten)')
        check_outputs(args, new_folders=('output',))
        if args.poll <= 0.0:
            raise ValueError(f'--poll {args.poll}: must be > 0 s')
        try:
            return record(args)
        except RuntimeError as e:  # rclpy's RCLError: one line, not a traceback
            raise ValueError(f'ROS: {e}'.splitlines()[0]) from None
    return run_cli(_main)


if __name__ == '__main__':  # pragma: no cover
    raise SystemExit(main())
