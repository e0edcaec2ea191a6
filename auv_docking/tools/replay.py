"""
docking_replay: publish a bag's messages with their recorded timing, like `ros2 bag play`.

Messages are published raw (never deserialised) with the QoS recorded for each topic,
at --rate times the recorded speed, optionally looping. --clock publishes /clock from
the bag time (the bag's own /clock is then not replayed), so nodes with use_sim_time
follow the bag: enough to drive docking_controller from a recorded sea trial.
"""

import sys
import threading
import time

from .bagargs import add_follow_symlinks
from .common import run_cli, tool_node
from .options import add_domain_id, number, Parser, ros_remap


def build_parser():
    """Return the argument parser of docking_replay."""
    p = Parser(prog='docking_replay', description=__doc__)
    p.add_argument('bag', help='rosbag2 bag folder, or a .mcap/.db3 file')
    p.add_argument('--rate', type=number(0.0, 1e6, lo_open=True), default=1.0,
                   help='speed factor (default 1.0)')
    p.add_argument('--loop', action='store_true', help='start again at the end')
    p.add_argument('--clock', type=number(0.0, 1e4, unit='Hz'), nargs='?', const=100.0,
                   default=0.0, metavar='HZ',
                   help='publish /clock from the bag time at HZ of bag time (default 100)')
    p.add_argument('--topics', nargs='+', metavar='TOPIC', help='replay only these topics')
    p.add_argument('--exclude', nargs='+', default=[], metavar='TOPIC',
                   help='do not replay these topics')
    p.add_argument('--remap', nargs='+', default=[], metavar='FROM:=TO', type=ros_remap,
                   help='publish topic FROM as TO')
    p.add_argument('--header-stamps', action='store_true',
                   help='schedule on header stamps instead of the recorded receive times')
    p.add_argument('--wait-for-subscribers', type=number(0, 10_000, integer=True),
                   default=0, metavar='N',
                   help='start once every replayed topic has N subscriptions')
    p.add_argument('--wait-timeout', type=number(0.0, 1e6, unit='s'), default=30.0, metavar='S',
                   help='give up waiting for subscribers after S [s] (default 30)')
    p.add_argument('--handshake', metavar='TRIGGER:=RESPONSE',
                   help='lockstep: after each TRIGGER message wait for a RESPONSE with the same '
                        'header stamp, e.g. sim/usbl_ready:=cmd/wrench (RESPONSE must be in '
                        'the bag, for its type)')
    p.add_argument('--handshake-timeout', type=number(0.0, 3600.0, lo_open=True, unit='s'),
                   default=1.0, metavar='S',
                   help='stop the handshake when a response takes longer than S [s] (1.0)')
    add_follow_symlinks(p)
    add_domain_id(p)
    return p


def _wait_for(player, n, timeout_s, stop):
    idle = threading.Event()
    deadline = time.monotonic() + timeout_s
    while not player.subscribers_ready(n):
        if stop():
            return False
        if time.monotonic() > deadline:
            short = player.short_of_subscribers(n)
            raise ValueError(f'--wait-for-subscribers {n}: after {timeout_s:g} s, fewer than '
                             f'{n} subscriptions on ' + ', '.join(short))
        idle.wait(0.01)
    return True


def _handshake(player, executor, args, info):
    trigger, sep, response = (args.handshake or '').partition(':=')
    if not sep or not trigger or not response:
        raise ValueError(f'--handshake {args.handshake!r}: expected TRIGGER:=RESPONSE')
    key = response if response.startswith('/') else '/' + response
    if key not in info:
        raise ValueError(f'--handshake: {response} is not in the bag (its type is unknown)')
    player.handshake(trigger, response, info[key][0], info[key][1],
                     lambda t: executor.spin_once(timeout_sec=t), args.handshake_timeout,
                     warn=lambda line: print(f'warning: {line}', file=sys.stderr))


def replay(args, plan, info) -> int:
    """Publish plan as the arguments say; return the exit code."""
    from ..bags.replay import FLUSH_S, Player
    stop_ev = threading.Event()
    with tool_node('docking_replay', args.domain_id, stop_ev) as (ctx, node):
        player = Player(node, plan, args.rate, args.clock)
        if args.handshake:
            from rclpy.executors import SingleThreadedExecutor
            executor = SingleThreadedExecutor(context=ctx)
            executor.add_node(node)
            _handshake(player, executor, args, info)

        def stop():
            return stop_ev.is_set() or not ctx.ok()
        loops = 0
        if _wait_for(player, args.wait_for_subscribers, args.wait_timeout, stop):
            while player.play_once(stop):
                loops += 1
                if not args.loop:
                    break
            late = player.flush()
            if late:
                print(f'warning: not acknowledged by their subscribers within '
                      f'{FLUSH_S:.0f} s, the last messages may not have arrived: '
                      f'{", ".join(late)}', file=sys.stderr)
        print(f'published {player.published} messages on {len(plan.topics)} topics '
              f'({loops} pass{"es" if loops != 1 else ""})', file=sys.stderr)
    return 0


def main(argv=None):
    """Entry point of docking_replay."""
    def _main():
        from ..bags.reader import BagError, discard_pending, warn_pending, with_damage
        discard_pending()
        from ..bags.replay import CLOCK_TOPIC, load_plan, parse_remaps, topic_info
        args = build_parser().parse_args(argv)
        if not args.rate > 0.0:
            raise ValueError(f'--rate {args.rate}: must be > 0')
        exclude = list(args.exclude) + ([CLOCK_TOPIC] if args.clock else [])
        try:
            plan = load_plan(args.bag, args.topics, parse_remaps(args.remap), exclude,
                             args.header_stamps, stream=True,
                             follow_symlinks=args.follow_symlinks)
            info = topic_info(args.bag, args.follow_symlinks) if args.handshake else {}
        except BagError as e:
            raise ValueError(with_damage(str(e))) from None
        warn_pending()
        if plan.skipped:
            print(f'warning: {args.bag}: not replayed ({len(plan.skipped)} topics): '
                  + '; '.join(plan.skipped), file=sys.stderr)
        try:
            return replay(args, plan, info)
        except RuntimeError as e:  # rclpy's RCLError: one line, not a traceback
            raise ValueError(f'ROS: {e}'.splitlines()[0]) from None
    return run_cli(_main)


if __name__ == '__main__':  # pragma: no cover
    raise SystemExit(main())
