"""
Benchmark of the bags' crash safety, losslessness and size limits.

    PYTHONPATH=. python test/benchmarks/bench_bags.py kill-record [--rates 1000 4000]
    PYTHONPATH=. python test/benchmarks/bench_bags.py kill-scenario [--after 3] [--processes]
    PYTHONPATH=. python test/benchmarks/bench_bags.py processes [--runs 10]
    PYTHONPATH=. python test/benchmarks/bench_bags.py big [--messages 1000000]

kill-record: a publisher in this process sends PointStamped at RATE; docking_record
(mcap and sqlite3) records it; after 4 s it is SIGKILLed. Published is counted here, on
the publisher's side, at the kill; recovered is what the tools read from the bag. The
baseline is the same run stopped with SIGTERM (which loses nothing).

kill-scenario: docking_scenario --bag in a child process that mirrors, in a shared
memory page, the sim time of the latest odometry its harness received (the plant
publishes one of each lockstep topic per step); SIGKILL after --after wall seconds.
Published = the steps up to that sim time; recovered = the bag's cmd/wrench count.
--processes: the nodes as processes (their publications tapped into the harness's bag,
ros/tap; they die with the harness).

processes: docking_scenario --processes --bag on paper.yaml, then docking_evaluate
--expect-identical on the bag, --runs times; the in-process run is the baseline.

big: a 1M-message bag (closed loop at 1 kHz, our writer); docking_evaluate,
docking_replay (--rate 1e6, no subscriber) and docking_plot as child processes, each
with its peak RSS (ru_maxrss), wall time and CPU time (user + system: what the tool
costs whatever the load). The baseline is reading every message raw with no
decoding, one at a time (Bag.messages), in the same run.

--json: the last line is one JSON object of rows for test/benchmarks/report.py;
--quick: a smaller run (1 kHz only, one run, 200,000 messages).
"""

import argparse
import json
import mmap
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import textwrap
import threading
import time

ROOT = Path(__file__).resolve().parent.parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / 'test')]


ROWS = []  # report.py rows of this run (--json)


def _row(key, label, value, unit, baseline, baseline_label, target, met, detail,
         better='lower'):
    ROWS.append({'key': key, 'label': label, 'value': value, 'unit': unit,
                 'baseline': baseline, 'baseline_label': baseline_label, 'better': better,
                 'target': target, 'met': met, 'detail': detail})


def _env(domain: int) -> dict:
    return dict(os.environ, PYTHONPATH=str(ROOT), ROS_DOMAIN_ID=str(domain),
                ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')


def _count(bag) -> tuple:
    """Return ({topic: messages read}, damage line) of a bag, by our reader."""
    from auv_docking.bags.storage import Bag
    with Bag(bag) as b:
        for _ in b.messages():
            pass
        return {c.topic: b.counts.get(c.id, 0) for c in b.connections}, b.damage


def kill_record(args):
    """SIGKILL (and SIGTERM, the baseline) of docking_record at each rate."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from geometry_msgs.msg import PointStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    tmp = Path(tempfile.mkdtemp(prefix='bench_bags_'))
    lost = {}
    for rate in args.rates:
        for storage in ('mcap', 'sqlite3'):
            for sig in (signal.SIGKILL, signal.SIGTERM):
                ctx = Context()
                rclpy.init(context=ctx, domain_id=args.domain)
                node = Node('talker', context=ctx)
                pub = node.create_publisher(PointStamped, 'bench/points', QoSProfile(
                    depth=1000, reliability=ReliabilityPolicy.RELIABLE))
                bag = tmp / f'{storage}_{rate}_{sig.name}'
                proc = subprocess.Popen(
                    [sys.executable, '-m', 'auv_docking.tools.record', '-o', str(bag),
                     '--storage', storage, '--poll', '0.1', 'bench/points'],
                    env=_env(args.domain), stderr=subprocess.PIPE, text=True)
                deadline = time.monotonic() + 30.0
                while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
                    time.sleep(0.01)  # benchmark: waiting on a count, not synchronising
                published, stop = [0], threading.Event()

                def talk(pub=pub, published=published, stop=stop, rate=rate):
                    msg, t0, k = PointStamped(), time.perf_counter(), 0
                    while not stop.is_set():
                        due = t0 + k / rate
                        now = time.perf_counter()
                        if now < due:
                            time.sleep(min(due - now, 0.001))
                            continue
                        msg.header.stamp.nanosec = k % 1_000_000_000
                        msg.point.x = float(k)
                        pub.publish(msg)
                        k += 1
                        published[0] = k
                th = threading.Thread(target=talk)
                th.start()
                time.sleep(args.seconds)
                proc.send_signal(sig)
                at_kill = published[0]
                stop.set()
                th.join()
                _, err = proc.communicate(timeout=30)
                node.destroy_node()
                ctx.try_shutdown()
                counts, damage = _count(bag)
                got = counts.get('/bench/points', 0)
                lost_s = (at_kill - got) / rate
                print(f'{storage:7s} {rate:5d} Hz {sig.name:7s}: published {at_kill:6d} at the '
                      f'signal, recovered {got:6d}, short by {at_kill - got:5d} = {lost_s:.3f} s '
                      f'of publishing ({"within 1 s" if lost_s <= 1.0 else "NOT within 1 s"})'
                      + (f'; reader: {damage[:90]}' if damage else ''), flush=True)
                lost[storage, rate, sig.name] = lost_s
            kill, term = lost[storage, rate, 'SIGKILL'], lost[storage, rate, 'SIGTERM']
            _row(f'bags.kill_record.{storage}.{rate}', f'SIGKILL of docking_record '
                 f'({storage}, {rate} Hz): publishing lost', round(kill, 3), 's', round(term, 3),
                 'SIGTERM, same run', '<= 1 s', kill <= 1.0, f'killed after {args.seconds:g} s')


_SCENARIO_CHILD = textwrap.dedent("""
    import mmap, struct, sys
    from auv_docking.harness.monitor import Monitor
    f = open(sys.argv[1], 'r+b')
    page = mmap.mmap(f.fileno(), 8)
    old = Monitor.on_sim_time
    def on_sim_time(self, t_ns, old=old):
        page[:8] = struct.pack('<q', t_ns)
        old(self, t_ns)
    Monitor.on_sim_time = on_sim_time
    from auv_docking.tools.scenario import main
    sys.exit(main(sys.argv[2:]))
""")


def kill_scenario(args):
    """SIGKILL of docking_scenario --bag after --after s; published from the shared page."""
    import struct
    tmp = Path(tempfile.mkdtemp(prefix='bench_bags_'))
    worst = {}
    for run in range(args.runs):
        for storage in ('mcap', 'sqlite3'):
            page_file = tmp / f'page_{storage}_{run}'
            page_file.write_bytes(bytes(8))
            bag = tmp / f'scenario_{storage}_{run}'
            t0 = time.monotonic()
            proc = subprocess.Popen([sys.executable, '-c', _SCENARIO_CHILD, str(page_file),
                                     '--bag', str(bag), '--storage', storage]
                                    + (['--processes'] if args.processes else []),
                                    env=_env(args.domain), stdout=subprocess.DEVNULL,
                                    stderr=subprocess.PIPE, text=True)
            with open(page_file, 'r+b') as f:
                page = mmap.mmap(f.fileno(), 8)
                while struct.unpack('<q', page[:8])[0] == 0 and proc.poll() is None:
                    time.sleep(0.01)  # benchmark: wait for the run to start
                t_start = time.monotonic()
                s0 = struct.unpack('<q', page[:8])[0]
                time.sleep(args.after)
                proc.send_signal(signal.SIGKILL)
                proc.wait()
                s1 = struct.unpack('<q', page[:8])[0]
            rate_steps = (s1 - s0) * 1e-9 * 100.0 / (time.monotonic() - t_start)
            published = int(round(s1 * 1e-9 * 100.0)) + 1  # 100 Hz steps from t = 0
            counts, _ = _count(bag)
            got = counts.get('cmd/wrench', 0)
            lost_s = (published - got) / rate_steps
            print(f'{storage:7s} run {run}: sim time {s1 * 1e-9:7.2f} s at the kill '
                  f'({time.monotonic() - t0:.1f} s after start), {published} steps published,'
                  f' {got} cmd/wrench recovered, short by {published - got} = {lost_s:.3f} s '
                  f'at {rate_steps:.0f} steps/s ({"within 1 s" if lost_s <= 1.0 else "NOT"})',
                  flush=True)
            worst[storage] = max(worst.get(storage, 0.0), lost_s)
    mode = 'processes' if args.processes else 'in_process'
    for storage, lost_s in worst.items():
        _row(f'bags.kill_scenario.{mode}.{storage}', f'SIGKILL of docking_scenario --bag '
             f'({mode.replace("_", " ")}, {storage}): steps lost, worst of {args.runs}',
             round(lost_s, 3), 's', None, '', '<= 1 s', lost_s <= 1.0,
             f'killed {args.after:g} s into the run')


def processes(args):
    """docking_evaluate --expect-identical on --processes harness bags."""
    tmp = Path(tempfile.mkdtemp(prefix='bench_bags_'))
    ok, base = 0, None
    for run in range(-1, args.runs):
        bag = tmp / f'proc_{run}'
        cmd = [sys.executable, '-m', 'auv_docking.tools.scenario', '--bag', str(bag), '--json']
        if run >= 0:
            cmd.insert(3, '--processes')
        t0 = time.perf_counter()
        r = subprocess.run(cmd, env=_env(args.domain), capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if r.returncode != 0:
            print(f'run {run}: scenario failed: {r.stderr.strip()[-300:]}')
            continue
        e = subprocess.run([sys.executable, '-m', 'auv_docking.tools.evaluate', str(bag),
                            '--expect-identical'], env=_env(args.domain),
                           capture_output=True, text=True)
        out = json.loads(e.stdout) if e.stdout else {}
        counts, _ = _count(bag)
        steps = counts.get('docking/errors', 0)
        lockstep = ('usbl/left', 'usbl/right', 'nav/twist', 'cmd/wrench', 'sim/usbl_ready')
        # fewer than the steps is loss; more is the final odometry's step and resent steps
        short = {t: steps - n for t, n in counts.items() if t in lockstep and n < steps}
        extra = {t: n - steps for t, n in counts.items() if t in lockstep and n > steps}
        name = 'in-process (baseline)' if run < 0 else f'processes run {run}'
        ok += run >= 0 and bool(out.get('identical'))
        base = bool(out.get('identical')) if run < 0 else base
        print(f'{name:22s}: {wall:5.1f} s (load {os.getloadavg()[0]:.1f}), identical: '
              f'{out.get("identical")}, steps '
              f'{out.get("steps")}, docking/errors {steps}, '
              + (f'lockstep topics short by {short}' if short else 'no lockstep topic short')
              + (f', more (final step, resent steps): {extra}' if extra else ''), flush=True)
    print(f'identical: true in {ok} of {args.runs} --processes runs')
    _row('bags.processes_identical', 'docking_evaluate --expect-identical on --processes '
         'harness bags (paper.yaml): runs identical', ok, f'of {args.runs}', float(base),
         'the in-process run (1: identical)', f'{args.runs} of {args.runs}', ok == args.runs,
         'each run a fresh docking_scenario --processes --bag', better='higher')


_BIG_TARGETS = {'docking_evaluate': 8.0, 'docking_plot': 10.0, 'docking_replay': None}  # [s]


def big(args):
    """Evaluate, replay and plot a bag of --messages messages: peak RSS and wall time."""
    from auv_docking.config import load_scenario
    from bag_fixtures import write_closed_loop_bag
    tmp = Path(tempfile.mkdtemp(prefix='bench_bags_'))
    bag = tmp / 'big'
    sets = ['sim.control_rate_hz=1000.0', 'sim.dt=0.001', 'initial.x=-300.0',
            'initial.y=40.0', 'initial.yaw_deg=0.0']
    s = load_scenario('paper.yaml', sets)
    t0 = time.perf_counter()
    if args.bag:
        bag = Path(args.bag)
        n = sum(_count(bag)[0].values())
    else:
        n = write_closed_loop_bag(bag, s, args.messages // 4, 'mcap', 'ours')
    size = sum(f.stat().st_size for f in bag.iterdir()) / 1e6
    print(f'bag: {n} messages, {size:.0f} MB, written in {time.perf_counter() - t0:.0f} s',
          flush=True)
    set_args = sum((['--set', x] for x in sets), [])
    env = _env(args.domain)
    rows = [('raw read (baseline)', [sys.executable, '-c', textwrap.dedent(f"""
                from auv_docking.bags.storage import Bag
                with Bag({str(bag)!r}) as b:
                    n = sum(1 for _ in b.messages())
                """)]),
            ('docking_evaluate', [sys.executable, '-m', 'auv_docking.tools.evaluate',
                                  str(bag), *set_args]),
            ('docking_plot', [sys.executable, '-m', 'auv_docking.tools.plot', str(bag),
                              '--out', str(tmp / 'figs'), *set_args]),
            ('docking_replay', [sys.executable, '-m', 'auv_docking.tools.replay', str(bag),
                                '--rate', '1e6'])]
    got = {}
    for name, cmd in rows:
        wrapped = [sys.executable, '-c', textwrap.dedent("""
            import resource, subprocess, sys, time
            t0 = time.perf_counter()
            r = subprocess.run(sys.argv[1:], stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)
            wall = time.perf_counter() - t0
            ru = resource.getrusage(resource.RUSAGE_CHILDREN)
            print(f'{wall:.2f} {ru.ru_maxrss / 1024:.0f} {r.returncode} '
                  f'{ru.ru_utime + ru.ru_stime:.2f}')
            sys.stderr.write(r.stderr[-300:])
        """), *cmd]
        r = subprocess.run(wrapped, env=env, capture_output=True, text=True)
        wall, rss, code, cpu = r.stdout.split()
        print(f'{name:22s}: {float(wall):6.2f} s wall, {float(cpu):6.2f} s CPU, peak RSS '
              f'{float(rss):5.0f} MB, exit {code}, load {os.getloadavg()[0]:.1f}'
              + (f'  [{r.stderr.strip()[-120:]}]' if code != '0' else ''), flush=True)
        got[name] = (float(wall), float(cpu), float(rss), code)
    raw = got.pop('raw read (baseline)')
    for name, (wall, cpu, rss, code) in got.items():
        limit = _BIG_TARGETS[name] if n >= 1_000_000 else None  # wall targets: for 1M
        _row(f'bags.big.{name}', f'{name} on a {n}-message bag: CPU time', round(cpu, 2), 's',
             round(raw[1], 2), 'reading every message raw, same run',
             f'{limit} s wall, peak RSS <= 500 MB' if limit else 'peak RSS <= 500 MB',
             code == '0' and rss <= 500 and (not limit or wall <= limit),
             f'{wall:.1f} s wall, peak RSS {rss:.0f} MB, exit {code}, {size:.0f} MB bag',
             better=None)  # the raw read is a floor to compare with, not an alternative


def main():
    """Run one of the benchmarks."""
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('what', choices=('kill-record', 'kill-scenario', 'processes', 'big'))
    p.add_argument('--rates', type=int, nargs='+', default=[1000, 4000])
    p.add_argument('--seconds', type=float, default=4.0, help='kill-record: record for S s')
    p.add_argument('--after', type=float, default=3.0, help='kill-scenario: kill after S s')
    p.add_argument('--runs', type=int, default=None)
    p.add_argument('--messages', type=int, default=1_000_000)
    p.add_argument('--bag', help='big: use this bag instead of writing one')
    p.add_argument('--processes', action='store_true', help='kill-scenario: nodes as processes')
    p.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', '0')))
    p.add_argument('--quick', action='store_true',
                   help='1 kHz only, 1 run (2 for processes), 200,000 messages')
    p.add_argument('--json', action='store_true', help='print one JSON object last')
    args = p.parse_args()
    if args.runs is None:
        args.runs = (2 if args.quick else 10) if args.what == 'processes' else \
            (1 if args.quick else 2)
    if args.quick:
        args.rates = args.rates[:1]
        args.messages = min(args.messages, 200_000)
    {'kill-record': kill_record, 'kill-scenario': kill_scenario, 'processes': processes,
     'big': big}[args.what](args)
    if args.json:
        print(json.dumps({'rows': ROWS}))


if __name__ == '__main__':
    main()
