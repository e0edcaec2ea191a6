"""
Fault campaign: every fault at the edges, tried as a user and a network would.

    nice -n 10 .venv/bin/python test/benchmarks/fault_campaign.py [--rss-seconds 60]

Areas: options (every bad value of every tool: one line, exit 2), configs (files that
say nothing for the node, folder paths, big files), stamps (future stamps and clocks
going back: rejected, counted, resumed), driver (exclusive UDP port, kernel drops, TCP
errors, silent peer, unusable host/URL), processes (SIGKILL of the harness, signals to
the process and its group from start-up to the end, --timeout in both modes, a node
with SIGINT ignored, temporary folders after 20 runs of mixed exits), memory (the
controller under 5 kHz on each of its three topics: RSS growth and command rate, next to
a same-run baseline without the flood), bags (every bag tool on a bag whose
relative_file_paths lead out of it, by .., an absolute path or a symlink, and on
malformed metadata.yaml: one line, exit 2, the input unchanged, no output made); and
the areas of faults_trust.py (parsers, timing, senders, gate, forged, ctl, params,
outputs, records, cluster: forged fixes, device timing, docking_ctl, parameter files,
outputs, records files and clusters; see its docstring), and those of faults_edges.py
(names, dds: ROS names given every way, SROS2 start errors, extra cmd/wrench
publishers, UDP ports that Fast DDS may use). `--paced-seconds S` is how long the
forged area floods a real-time run (60 s; 0 skips it).
Prints one line per fault and a table of tried / behaved per area; exit 1 if any
fault misbehaved; with --json also one JSON object as the last line (rows per area and
in all; test/benchmarks/report.py). Uses ROS_DOMAIN_ID from
AUV_DOCKING_TEST_DOMAINS (LO-HI) or 140-149, and a TMPDIR of its own.
"""

import argparse
import contextlib
import io
import json
import os
from pathlib import Path
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / 'test'))

import faults_edges  # noqa: E402
import faults_trust  # noqa: E402
from ros_util import alive, catches_signal, child_pids  # noqa: E402

BIN = Path(sys.executable).parent
LO, _, HI = os.environ.get('AUV_DOCKING_TEST_DOMAINS', '140-149').partition('-')
DOMAINS = list(range(int(LO), int(HI or LO) + 1))
_next = [0]
TMP = None  # the campaign's temporary folder: made by main(), removed when it ends


def domain() -> int:
    """Return the next domain id of the range."""
    _next[0] += 1
    return DOMAINS[_next[0] % len(DOMAINS)]


def env(**extra):
    """Return the environment of a child: own TMPDIR, domain, log folder."""
    e = dict(os.environ, TMPDIR=str(TMP / 'tmp'), ROS_DOMAIN_ID=str(domain()),
             ROS_LOG_DIR=str(TMP / 'roslog'), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    e.pop('AUV_DOCKING_NODE_LOGS', None)
    e.update(extra)
    return e


class Campaign:
    """Faults tried and behaved, per area."""

    def __init__(self):
        self.rows = {}
        self.figures = {}

    def check(self, area: str, name: str, fn):
        """Run fn() -> (behaved, detail); record and print it (an exception misbehaves)."""
        t0 = time.monotonic()
        try:
            ok, detail = fn()
        except Exception as e:  # noqa: B902 - a campaign records, it does not stop
            ok, detail = False, f'{type(e).__name__}: {e}'
        tried, good = self.rows.get(area, (0, 0))
        self.rows[area] = (tried + 1, good + bool(ok))
        mark = 'ok ' if ok else 'BAD'
        print(f'{mark} {area:10s} {name:58s} {time.monotonic() - t0:6.1f} s  {detail}',
              flush=True)
        return ok

    def table(self) -> str:
        """Return the tried/behaved table."""
        lines = ['| area | tried | behaved |', '|---|---|---|']
        for area, (t, g) in self.rows.items():
            lines.append(f'| {area} | {t} | {g} |')
        t = sum(v[0] for v in self.rows.values())
        g = sum(v[1] for v in self.rows.values())
        lines.append(f'| all | {t} | {g} |')
        return '\n'.join(lines)


def one_line(err: str, code, want_code=2, words=()):
    """Return (behaved, detail) for an expected one-line error."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    ok = (code == want_code and len(lines) == 1 and lines[0].startswith('error: ')
          and 'Traceback' not in err and all(w in err for w in words))
    return ok, f'exit {code}: {lines[0][:90] if lines else "(nothing)"}'


def in_process(mod, argv, words=()):
    """Run a tool's main in this process; return (behaved, detail)."""
    err = io.StringIO()
    code = 0
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = mod.main(argv)
        except SystemExit as e:
            code = e.code
    return one_line(err.getvalue(), code, 2, words)


def run(cmd, timeout=120, **kw):
    """Run a command; return CompletedProcess."""
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **kw)


# --- options ---------------------------------------------------------------------------

def options(c: Campaign):
    from auv_docking.tools import (ctl, evaluate, montecarlo, plot, record, replay, scenario,
                                   sim)
    out = str(TMP / 'never_made')
    cases = [
        (montecarlo, ['--ring', '0,inf']), (montecarlo, ['--ring', 'nan,1']),
        (montecarlo, ['--ring', '150,60']), (montecarlo, ['--ring', '1e300,1e301']),
        (montecarlo, ['--runs', '0']), (montecarlo, ['--runs', 'nan']),
        (montecarlo, ['--seed', '-1']), (montecarlo, ['--workers', '0']),
        (montecarlo, ['--workers', '1e9']),
        (replay, ['b', '--wait-timeout', 'nan']), (replay, ['b', '--wait-timeout', 'inf']),
        (replay, ['b', '--clock', 'nan']), (replay, ['b', '--clock', '-5']),
        (replay, ['b', '--rate', '0']), (replay, ['b', '--rate', 'inf']),
        (replay, ['b', '--rate', 'nan']), (replay, ['b', '--handshake-timeout', '0']),
        (replay, ['b', '--wait-for-subscribers', '-1']), (replay, ['b', '--domain-id', '300']),
        (record, ['-o', out, '--poll', '1e-9']), (record, ['-o', out, '--poll', 'nan']),
        (record, ['-o', out, '--poll', 'inf']), (record, ['-o', out, '--wait', 'nan']),
        (record, ['-o', out, '--domain-id', '300']), (record, ['-o', out, '--domain-id', 'x']),
        (scenario, ['--timeout', 'nan']), (scenario, ['--timeout', '-1']),
        (scenario, ['--domain-id', '300']), (scenario, ['--storage', 'tape']),
        (sim, ['--set', 'stage1.V_d=nan']), (sim, ['--set', 'stage1.V_d=inf']),
        (sim, ['--set', 'safety.frame_id=']), (sim, ['--set', 'safety.frame_id=" "']),
        (sim, ['--set', 'safety.max_stamp_ahead=-1']),
        (sim, ['--set', 'nonsense']), (sim, ['--bogus']),
        (evaluate, ['/no/such/bag']), (plot, ['/no/such/bag', '--out', out]),
        (montecarlo, ['--timeout', 'nan']), (montecarlo, ['--chunk', '-1']),
        (montecarlo, ['--cluster', 'local:0']),
        (ctl, ['status', '--timeout', 'inf']), (ctl, ['status', '--timeout', 'nan']),
        (ctl, ['watch', '--rate', '0']), (ctl, ['watch', '--count', '-1']),
        (ctl, ['start', '--domain-id', '300']), (ctl, ['abort', '--domain-id', 'x']),
    ]
    for mod, argv in cases:
        name = f'{mod.__name__.rsplit(".", 1)[1]} {" ".join(argv)}'.replace(out, 'OUT')

        def case(mod=mod, argv=argv):
            ok, detail = in_process(mod, argv)
            return ok and not Path(out).exists(), detail
        c.check('options', name, case)
    c.check('options', 'docking_scenario with ROS_DOMAIN_ID=300 in the environment',
            lambda: one_line(*_cp(run([str(BIN / 'docking_scenario')],
                                      env=env(ROS_DOMAIN_ID='300')))))


def _cp(r):
    return r.stderr, r.returncode


# --- configs ---------------------------------------------------------------------------

def configs(c: Campaign):
    from auv_docking.tools import sim
    d = TMP / 'cfg'
    d.mkdir()
    files = {'empty': '', 'comment only': '# nothing\n',
             'other node only': 'plant_simulator:\n  ros__parameters:\n    lockstep: true\n',
             'empty /** block': '/**:\n  ros__parameters: {}\n',
             'not a mapping': '- 1\n- 2\n',
             'big (2 MB)': '/**:\n  ros__parameters:\n    stage1:\n      V_d: 1.0\n'
                           + '#' * 2_000_000}
    for name, text in files.items():
        f = d / (''.join(ch if ch.isalnum() else '_' for ch in name) + '.yaml')
        f.write_text(text)
        c.check('configs', f'docking_sim --config <{name}>',
                lambda f=f: in_process(sim, ['--config', str(f)], (str(f),)))
    c.check('configs', 'docking_sim --config usbl_driver_example.yaml',
            lambda: in_process(sim, ['--config', 'usbl_driver_example.yaml'],
                               ('no scenario',)))
    c.check('configs', 'docking_sim --config /no/such/dir/anywhere.yaml (no swap)',
            lambda: in_process(sim, ['--config', '/no/such/dir/anywhere.yaml'],
                               ('no such file',)))
    ctl = str(BIN / 'docking_controller')
    node_cases = {
        'empty params file': (['--params-file', str(d / 'empty.yaml')], 'no parameters'),
        'params of another node': (['--params-file', str(d / 'other_node_only.yaml')],
                                   'only plant_simulator'),
        'usbl_driver_example.yaml': (['--params-file',
                                      str(ROOT / 'config' / 'usbl_driver_example.yaml')],
                                     'only usbl_driver'),
        '2 MB params file': (['--params-file', str(d / 'big__2_MB_.yaml')], 'larger than'),
        '-p use_sim_time:=maybe': (['-p', 'use_sim_time:=maybe'], 'use_sim_time'),
        "-p safety.frame_id:=' '": (['-p', 'safety.frame_id:=" "'], 'must not be empty'),
        '-p safety.max_stamp_ahead:=nan': (['-p', 'safety.max_stamp_ahead:=.nan'],
                                           'max_stamp_ahead'),
    }
    for name, (args, word) in node_cases.items():
        def case(args=args, word=word):
            t0 = time.monotonic()
            r = run([ctl, '--ros-args', *args], env=env(), timeout=60)
            ok, detail = one_line(r.stderr, r.returncode, 2, (word,))
            return ok, f'{detail} ({time.monotonic() - t0:.1f} s)'
        c.check('configs', f'docking_controller {name}', case)


# --- stamps ----------------------------------------------------------------------------

def stamps(c: Campaign):
    from auv_docking.core.params import Scenario
    from auv_docking.core.onboard.runtime import ControllerRuntime, SAFE_WRENCH
    s = Scenario()
    tmo = s.safety.usbl_timeout

    def feed(rt, t, now, stamp=None):
        ts = t if stamp is None else stamp
        rt.on_twist(ts, 1.0, 0.0, 0.0, 'base_link', now=now)
        rt.on_fix('left', ts, 50.0, 1.0, 'base_link', now=now)
        rt.on_fix('right', ts, 50.0, -1.0, 'base_link', now=now)

    def resume_after(bad):
        """Good input 10 s, `bad` at 10 s, good again: time to the law resuming [s]."""
        rt = ControllerRuntime(s)
        rt.start(0.0)
        for k in range(1000):
            feed(rt, k * 0.01, k * 0.01)
            rt.step(k * 0.01, 0.01)
        bad(rt, 10.0)
        for k in range(1000, 2000):
            t = k * 0.01
            feed(rt, t, t)
            res = rt.step(t, 0.01)
            if res.faults == () and res.tau != SAFE_WRENCH:
                return t - 10.0, rt
        return None, rt

    bads = {
        'a fix 1e6 s ahead': lambda rt, t: rt.on_fix('left', 1e6, 50, 1, 'base_link', now=t),
        'a twist 1 h ahead': lambda rt, t: rt.on_twist(t + 3600, 1, 0, 0, 'base_link', now=t),
        'both fixes 2 s ahead': lambda rt, t: [rt.on_fix(sd, t + 2, 50, y, 'base_link', now=t)
                                               for sd, y in (('left', 1), ('right', -1))],
        'a twist stamped 1e300': lambda rt, t: rt.on_twist(1e300, 1, 0, 0, 'base_link', now=t),
    }
    for name, bad in bads.items():
        def case(bad=bad):
            dt, rt = resume_after(bad)
            ok = dt is not None and dt <= tmo and any('stamp_ahead' in k for k in rt.counts)
            return ok, f'resumed after {dt} s (<= usbl_timeout {tmo} s), counts {rt.counts}'
        c.check('stamps', name, case)

    def clock_back():
        rt = ControllerRuntime(s)
        rt.start(0.0)
        for k in range(100):
            feed(rt, 100 + k * 0.1, 100 + k * 0.1)
            rt.step(100 + k * 0.1, 0.1)
        for k in range(100):
            t = k * 0.1
            feed(rt, t, t)
            if rt.step(t, 0.1).faults == ():
                return t <= tmo, f'resumed {t:.1f} s after the clock went back 110 s'
        return False, 'never resumed'
    c.check('stamps', 'the clock going back 110 s', clock_back)
    c.check('stamps', 'lockstep: a twist 1e6 s ahead of the step', lambda: _lockstep(
        lambda node, conv: node.on_twist(conv.twist_cdr(1.0, 0.0, 0.0, 10 ** 15))))
    c.check('stamps', 'lockstep: a marker 1e6 s ahead of the step', lambda: _lockstep(
        lambda node, conv: node.on_ready(conv.header_cdr(10 ** 15, 'left=1;right=1'))))
    c.check('stamps', 'lockstep: a fix 1e6 s ahead of the step', lambda: _lockstep(
        lambda node, conv: node.on_fix('left', conv.point_cdr((50.0, 1.0), 10 ** 15,
                                                              'base_link'))))


def _lockstep(bad):
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter
    from auv_docking.nodes.docking_controller import DockingController
    from auv_docking.ros import convert
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain())
    node = None
    try:
        node = DockingController(context=ctx, parameter_overrides=[
            Parameter('lockstep', value=True), Parameter('autostart', value=True)])
        per = 10_000_000

        def step(k):
            node.on_twist(convert.twist_cdr(1.0, 0.0, 0.0, k * per))
            node.on_fix('left', convert.point_cdr((50.0, 1.0), k * per, 'base_link'))
            node.on_fix('right', convert.point_cdr((50.0, -1.0), k * per, 'base_link'))
        for k in range(5):
            step(k)
        bad(node, convert)
        for k in range(5, 10):
            step(k)
        ok = node.gate.last_ns == 9 * per and node.rt.faults == ()
        counts = {k: v for k, v in node.health.counts.items() if 'ahead' in k}
        return ok and bool(counts), f'last step {node.gate.last_ns / 1e9:.2f} s, {counts}'
    finally:
        if node is not None:
            node.destroy_node()
        ctx.try_shutdown()


# --- driver ----------------------------------------------------------------------------

def driver(c: Campaign):
    from auv_docking.drivers.transports import Backoff, TcpClientTransport, UdpTransport
    line = b'$PSIMSSB,,B01,A,,C,H,M,1.0,2.0,3.0,0.1,T,0.1,*00\r\n'

    def second_binder():
        a = UdpTransport('127.0.0.1', 0)
        a.open()
        try:
            b = UdpTransport('127.0.0.1', a.address[1])
            try:
                b.open()
            except OSError as e:
                return True, f'second bind: {e.strerror}'
            b.close()
            return False, 'the second socket bound'
        finally:
            a.close()
    c.check('driver', 'a second UDP socket on the port', second_binder)

    def second_driver():
        a = UdpTransport('127.0.0.1', 0)
        a.open()
        try:
            r = run([str(BIN / 'usbl_driver'), '--ros-args', '-p', 'transport:=udp', '-p',
                     f'port:={a.address[1]}'], env=env(), timeout=60)
            return one_line(r.stderr, r.returncode, 2, ('cannot bind UDP',))
        finally:
            a.close()
    c.check('driver', 'a second usbl_driver on the UDP port', second_driver)

    def drops():
        t = UdpTransport('127.0.0.1', 0)
        t.open()
        t._sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            n = 10_000
            for _ in range(n):
                tx.sendto(line, t.address)
            got = 0
            while t.read(0.05):
                got += 1
            tx.sendto(line, t.address)
            got += bool(t.read(1.0))
            return got + t.kernel_drops == n + 1, f'{n} sent: {got} read, ' \
                                                  f'{t.kernel_drops} counted dropped'
        finally:
            tx.close()
            t.close()
    c.check('driver', 'a 10,000-datagram flood into a small buffer', drops)

    def refused():
        s = socket.socket()
        s.bind(('127.0.0.1', 0))
        port = s.getsockname()[1]
        s.close()
        cl = TcpClientTransport('127.0.0.1', port, Backoff(0.0, 1.0, 0.0))
        cl.open()
        cl.read(0.01)
        cl.close()
        return cl.failed_connects >= 2 and 'refused' in cl.last_error.lower(), \
            f'{cl.failed_connects} failed: {cl.last_error}'
    c.check('driver', 'a TCP peer refusing connections', refused)
    c.check('driver', 'TCP refused and a silent peer on /diagnostics', _driver_diag)
    for name, args, word in (
            ('an unresolvable UDP host', ['transport:=udp', 'host:=no.such.host.invalid'],
             'host'),
            ('a UDP host 999.1.1.1', ['transport:=udp', 'host:=999.1.1.1'], 'host'),
            ('a TCP host with a space', ['transport:=tcp', 'host:=a b'], 'host'),
            ('a serial URL of no scheme', ['serial_port:=carrier://pigeon'], 'serial_port'),
            ('an empty safety.frame_id', ['safety.frame_id:=" "'], 'frame_id')):
        def case(args=args, word=word):
            pargs = [x for a in args for x in ('-p', a)]
            r = run([str(BIN / 'usbl_driver'), '--ros-args', *pargs], env=env(), timeout=60)
            return one_line(r.stderr, r.returncode, 2, (word,))
        c.check('driver', name, case)


def _driver_diag():
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from auv_docking.nodes.usbl_driver import UsblDriver
    from ros_util import collector, ros_graph, wait_until
    s = socket.socket()
    s.bind(('127.0.0.1', 0))
    port = s.getsockname()[1]
    s.close()
    with ros_graph(domain()) as (ctx, add):
        drv = add(UsblDriver(context=ctx, parameter_overrides=[
            Parameter(k, value=v) for k, v in {
                'transport': 'tcp', 'port': port, 'reconnect_backoff_s': 0.05,
                'reconnect_backoff_max_s': 0.1, 'stale_after_s': 0.5,
                'diagnostics_period_s': 0.1}.items()]))
        probe = add(Node('probe', context=ctx))
        diags = collector(probe, DiagnosticArray, '/diagnostics', 10)

        def last():
            for d in reversed(diags):
                for st in d.status:
                    if st.name.startswith('usbl_driver'):
                        return st
            return None
        wait_until(lambda: last() is not None and last().level == DiagnosticStatus.ERROR
                   and 'refused' in last().message.lower(), 20.0, 'ERROR')
        refused = last().message
        srv = socket.socket()
        srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        srv.bind(('127.0.0.1', port))
        srv.listen(1)
        try:
            wait_until(lambda: drv.link.connected, 20.0, 'connected')
            wait_until(lambda: last().level == DiagnosticStatus.WARN
                       and 'no line' in last().message, 20.0, 'stale WARN')
            return True, f'ERROR "{refused}", then WARN "{last().message}"'
        finally:
            srv.close()


# --- processes -------------------------------------------------------------------------

def _wait(pred, timeout):
    ev = threading.Event()
    end = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > end:
            return False
        ev.wait(0.01)
    return True


def _scenario(args, e=None):
    return subprocess.Popen([str(BIN / 'docking_scenario'), *args], env=e or env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True, cwd=TMP)


def _leftover():
    return [p.name for p in (TMP / 'tmp').iterdir()]


def processes(c: Campaign):
    def sigkill():
        p = _scenario(['--processes'])
        if not _wait(lambda: len(child_pids(p.pid)) >= 3, 90):
            p.kill()
            return False, 'nodes never started'
        kids = child_pids(p.pid)
        t0 = time.monotonic()
        p.kill()
        p.communicate()
        gone = _wait(lambda: not any(alive(k) for k in kids), 5.0)
        dt = time.monotonic() - t0
        c.figures['orphans_gone_s'] = dt
        for k in kids:
            if alive(k):
                os.kill(k, signal.SIGKILL)
        return gone and dt <= 2.0, f'3 nodes gone {dt:.2f} s after SIGKILL of the harness'
    c.check('processes', 'SIGKILL of docking_scenario --processes', sigkill)

    def signal_case(sig, group, when, processes_mode, bag=True):
        def case():
            logs = TMP / f'logs_{time.monotonic_ns()}'
            bagdir = TMP / f'bag_{time.monotonic_ns()}'
            dom = domain()
            args = (['--processes'] if processes_mode else []) + (['--bag', str(bagdir)]
                                                                  if bag else [])
            p = _scenario(args, env(AUV_DOCKING_NODE_LOGS=str(logs), ROS_DOMAIN_ID=str(dom)))
            if when == 'start-up':
                # processes: the first node started; in-process: the tool has taken the
                # signals (tools/__init__, before the imports: SIGTERM's SigCgt; SIGINT's
                # is Python's own from before its site import, where a KeyboardInterrupt
                # is a fatal start-up error). Before that the interpreter itself is
                # starting (~50 ms) and no Python program can catch it.
                ok = _wait(lambda: p.poll() is not None or
                           (processes_mode and len(child_pids(p.pid)) >= 1) or
                           (not processes_mode and catches_signal(p.pid, signal.SIGTERM)), 60)
            else:
                ok = _wait_commands(dom, p)
            if not ok:
                p.kill()
                return False, 'did not get there'
            (os.killpg if group else os.kill)(p.pid, sig)
            _, err = p.communicate(timeout=60)
            fatal = [f.name for f in logs.glob('*.log')
                     if 'FATAL' in f.read_text() or 'Traceback' in f.read_text()]
            readable = True
            if bagdir.exists():
                from rosbags.rosbag2 import Reader
                with Reader(bagdir) as r:
                    n = sum(1 for _ in r.messages())
                readable = when == 'start-up' or n > 0
            ok = (p.returncode == 128 + sig and err == 'error: interrupted\n' and not fatal
                  and readable and not _leftover())
            return ok, f'exit {p.returncode}, stderr {err.strip()!r}, FATAL/Traceback in ' \
                       f'{fatal or "no log"}, bag readable {readable}, left {_leftover()}'
        return case
    for sig in (signal.SIGINT, signal.SIGTERM):
        for group in (True, False):
            for when in ('start-up', 'running'):
                for pm in (True, False):
                    name = f'{signal.Signals(sig).name} to the {"group" if group else "process"}' \
                           f' at {when}, {"processes" if pm else "in-process"}'
                    c.check('processes', name, signal_case(sig, group, when, pm))

    for pm in (False, True):
        def timeout(pm=pm):  # from 400 m out the run lasts to t_max (the default docks in ~2.4 s)
            t0 = time.monotonic()
            r = run([str(BIN / 'docking_scenario'), *(['--processes'] if pm else []),
                     '--timeout', '3', '--set', 'initial.x=-400.0'], env=env(), timeout=120)
            ok, detail = one_line(r.stderr, r.returncode, 1, ('timed out',))
            return ok and not _leftover(), f'{detail} after {time.monotonic() - t0:.1f} s'
        c.check('processes', f'--timeout 3 {"--processes" if pm else "in-process"}', timeout)

    def ignored_sigint():
        import rclpy
        from rclpy.context import Context
        from rclpy.node import Node
        e = env()
        p = subprocess.Popen([str(BIN / 'docking_controller')], env=e, text=True,
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
        ctx = Context()
        rclpy.init(context=ctx, domain_id=int(e['ROS_DOMAIN_ID']))
        probe = Node('probe', context=ctx)
        try:
            up = _wait(lambda: probe.count_publishers('docking/state') >= 1, 60)
            t0 = time.monotonic()
            p.send_signal(signal.SIGINT)
            out, _ = p.communicate(timeout=15)
            dt = time.monotonic() - t0
            return up and p.returncode == 0 and dt < 5 and 'Traceback' not in out, \
                f'exit {p.returncode} {dt:.2f} s after SIGINT (started with SIGINT ignored)'
        finally:
            if p.poll() is None:
                p.kill()
            probe.destroy_node()
            ctx.try_shutdown()
    c.check('processes', 'a node started with SIGINT ignored, then SIGINT', ignored_sigint)

    def sigint_during_node_import():
        e = env()
        p = subprocess.Popen([str(BIN / 'plant_simulator')], env=e, text=True,
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        time.sleep(0.3)  # inside the imports: there is no event to wait for
        p.send_signal(signal.SIGINT)
        out, _ = p.communicate(timeout=30)
        return p.returncode in (0, -2) and 'Traceback' not in out, \
            f'exit {p.returncode}, output {out.strip()[:80]!r}'
    c.check('processes', 'SIGINT to a node during its imports', sigint_during_node_import)

    def ctl_signal(cmd, sig, code):
        def case():
            p = subprocess.Popen([str(BIN / 'docking_ctl'), cmd, '--timeout', '120'], env=env(),
                                 text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 stdin=subprocess.DEVNULL)
            try:  # tools/__init__'s handlers (SIGTERM's SigCgt) take SIGINT too
                if not _wait(lambda: catches_signal(p.pid, signal.SIGTERM) or p.poll() is not None,
                             60):
                    return False, 'never took SIGTERM'
                t0 = time.monotonic()
                p.send_signal(sig)
                out, err = p.communicate(timeout=30)
            finally:
                if p.poll() is None:
                    p.kill()
                    p.wait()
            want = '' if code == 0 else 'error: interrupted'
            return p.returncode == code and err.strip() == want, \
                f'exit {p.returncode} {time.monotonic() - t0:.2f} s after, {err.strip()!r}'
        return case
    for cmd, sig, code in (('watch', signal.SIGINT, 0), ('status', signal.SIGINT, 130),
                           ('watch', signal.SIGTERM, 143)):
        c.check('processes', f'docking_ctl {cmd} with no node, then {signal.Signals(sig).name}',
                ctl_signal(cmd, sig, code))

    mixed = ['ok', 'timeout', 'sigint', 'sigterm', 'badcfg', 'sigkill', 'ok-processes',
             'sigint-processes', 'sigterm-processes', 'timeout-processes'] * 2
    before = len(_leftover())
    for i, kind in enumerate(mixed):
        c.check('tempfiles', f'run {i + 1:2d}/20: {kind}', _mixed(kind))
    after = _leftover()
    c.figures['temp_left'] = len(after)
    c.check('tempfiles', '0 temporary folders after the 20 mixed runs',
            lambda: (len(after) == 0, f'{before} before, {len(after)} after: {after}'))

    def env_sh():
        d = Path(tempfile.mkdtemp(dir=TMP))
        e = {k: v for k, v in env().items() if k not in ('ROS_LOG_DIR', 'AUV_DOCKING_ROSLOG')}
        r = run(['bash', '-c', f'source "{ROOT / "scripts" / "env.sh"}"; '
                 f'touch "$ROS_LOG_DIR/x.log"; echo "$ROS_LOG_DIR"'], env=dict(e, TMPDIR=str(d)))
        left = list(d.iterdir())
        return r.returncode == 0 and not left, f'{r.stdout.strip()} made, left: {left}'
    c.check('tempfiles', 'scripts/env.sh: its log folder goes with the shell', env_sh)


def _wait_commands(dom, p):
    from geometry_msgs.msg import WrenchStamped
    from rclpy.node import Node
    from auv_docking.ros import qos
    from ros_util import collector, ros_graph
    with ros_graph(dom) as (ctx, add):
        probe = add(Node('probe', context=ctx))
        seen = collector(probe, WrenchStamped, 'cmd/wrench', qos.COMMAND)
        return _wait(lambda: len(seen) >= 10 or p.poll() is not None, 90) and p.poll() is None


def _mixed(kind):
    def case():
        pm = kind.endswith('-processes')
        k = kind.replace('-processes', '')
        args = ['--processes'] if pm else []
        if k == 'ok':
            args += ['--set', 'sim.t_max=5.0']
        if k == 'timeout':
            args += ['--timeout', '1']
        if k == 'badcfg':
            args = ['--config', str(TMP / 'cfg' / 'empty.yaml')]
        dom = domain()
        p = _scenario(args, env(ROS_DOMAIN_ID=str(dom)))
        if k in ('sigint', 'sigterm', 'sigkill'):
            if not _wait_commands(dom, p):
                ended = p.poll()
                p.kill()
                _, err = p.communicate()
                last = (err.strip().splitlines() or [''])[-1][:120]
                return False, (f'did not start: no cmd/wrench seen; harness exit {ended}, '
                               f'stderr {last!r}')
            os.killpg(p.pid, {'sigint': signal.SIGINT, 'sigterm': signal.SIGTERM,
                              'sigkill': signal.SIGKILL}[k])
        _, err = p.communicate(timeout=120)
        want = {'ok': 0, 'timeout': 1, 'sigint': 130, 'sigterm': 143, 'badcfg': 2,
                'sigkill': -9}[k]
        left = _leftover()
        if k == 'sigkill':  # nothing can clean up after SIGKILL: the next run sweeps it
            return p.returncode == want, f'exit {p.returncode}, left {left} (swept next run)'
        return p.returncode == want and not left, f'exit {p.returncode}, left {left}'
    return case


# --- memory ----------------------------------------------------------------------------

def memory(c: Campaign, seconds: float, rate: float):
    """Measure the controller RSS and command rate under `rate` Hz per input, and a baseline."""
    base = _flood(seconds=min(20.0, seconds), rate=0.0)
    flood = _flood(seconds=seconds, rate=rate)
    c.figures['memory'] = (base, flood)
    nominal = 100.0
    print(f'--- memory baseline (same run, no flood, {base["seconds"]:.0f} s; not a fault): '
          f'{base["cmd_hz"]:.2f} Hz commands, RSS {base["rss0"]:.1f} -> {base["rss1"]:.1f} MB, '
          f'controller CPU {100 * base["cpu"]:.0f} % of a core', flush=True)
    c.check('memory', f'{rate:.0f} Hz on each of 3 topics for {flood["seconds"]:.0f} s',
            lambda: (flood['rss1'] - flood['rss0'] <= 5.0
                     and abs(flood['cmd_hz'] - nominal) <= 0.02 * nominal,
                     f'sent {flood["sent_hz"]:.0f} Hz per topic, RSS {flood["rss0"]:.1f} -> '
                     f'{flood["rss1"]:.1f} MB (+{flood["rss1"] - flood["rss0"]:.2f}), '
                     f'commands {flood["cmd_hz"]:.2f} Hz (nominal {nominal:.0f}), controller '
                     f'CPU {100 * flood["cpu"]:.0f} % of a core (baseline '
                     f'{100 * base["cpu"]:.0f} %)'))


def _cpu_s(pid):
    """Return the CPU time [s] a process used (user + system)."""
    f = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(f[11]) + int(f[12])) / os.sysconf('SC_CLK_TCK')


def _rss_mb(pid):
    for ln in Path(f'/proc/{pid}/status').read_text().splitlines():
        if ln.startswith('VmRSS:'):
            return int(ln.split()[1]) / 1024.0
    return float('nan')


COUNTER = """
import sys, threading, time
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from geometry_msgs.msg import WrenchStamped
from auv_docking.ros import qos
ctx = Context()
rclpy.init(context=ctx)
node = Node('cmd_counter', context=ctx)
n = [0]
node.create_subscription(WrenchStamped, 'cmd/wrench', lambda raw: n.__setitem__(0, n[0] + 1),
                         qos.COMMAND, raw=True)
ex = SingleThreadedExecutor(context=ctx)
ex.add_node(node)
threading.Thread(target=lambda: [ex.spin_once(0.05) for _ in iter(int, 1)], daemon=True).start()
for line in sys.stdin:
    print(n[0], time.monotonic(), flush=True)
"""


class _Counter:
    """Count cmd/wrench in a process of its own (no GIL shared with the flood)."""

    def __init__(self, e):
        self.p = subprocess.Popen([sys.executable, '-c', COUNTER], env=e, text=True,
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE)

    def mark(self):
        """Return (commands so far, monotonic time of the count)."""
        self.p.stdin.write('\n')
        self.p.stdin.flush()
        n, t = self.p.stdout.readline().split()
        return int(n), float(t)

    def close(self):
        """Stop the counter."""
        self.p.kill()
        self.p.wait()


def _flood(seconds: float, rate: float) -> dict:
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from geometry_msgs.msg import PointStamped, TwistStamped, WrenchStamped
    from auv_docking.ros import convert, qos
    e = env()
    ctl = subprocess.Popen([str(BIN / 'docking_controller'), '--ros-args', '-p',
                            'autostart:=true'], env=e, stdout=subprocess.DEVNULL,
                           stderr=subprocess.STDOUT)
    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(e['ROS_DOMAIN_ID']))
    node = Node('flood', context=ctx)
    from rclpy.executors import SingleThreadedExecutor
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    cmds = []
    node.create_subscription(WrenchStamped, 'cmd/wrench', lambda raw: cmds.append(
        time.monotonic()), qos.COMMAND, raw=True)
    counter = _Counter(e)
    pubs = [node.create_publisher(PointStamped, 'usbl/left', qos.SENSOR),
            node.create_publisher(PointStamped, 'usbl/right', qos.SENSOR),
            node.create_publisher(TwistStamped, 'nav/twist', qos.SENSOR)]
    stop = threading.Event()
    spin = threading.Thread(target=lambda: [ex.spin_once(0.05) for _ in iter(
        lambda: stop.is_set(), True)], daemon=True)
    spin.start()
    sent = [0]
    try:
        _wait(lambda: all(p.get_subscription_count() for p in pubs) and len(cmds) > 50, 60)
        _wait(lambda: counter.mark()[0] > 50, 60)
        clock = node.get_clock()

        def publish_all():
            t = clock.now().nanoseconds
            pubs[0].publish(convert.point_cdr((50.0, 1.0), t, 'base_link'))
            pubs[1].publish(convert.point_cdr((50.0, -1.0), t, 'base_link'))
            pubs[2].publish(convert.twist_cdr(1.0, 0.0, 0.0, t))
            sent[0] += 1
        warm = time.monotonic() + 5.0
        low = threading.Event()
        while time.monotonic() < warm:  # good input at 50 Hz (or the flood) to warm up
            publish_all()
            low.wait(1.0 / rate if rate > 0 else 0.02)
        rss0 = _rss_mb(ctl.pid)
        cpu0 = _cpu_s(ctl.pid)
        s0 = sent[0]
        n0, c0 = counter.mark()
        t0 = time.monotonic()
        end = t0 + seconds
        k = 0
        while time.monotonic() < end:
            if rate > 0:
                due = t0 + k / rate
                while k < (time.monotonic() - t0) * rate:  # catch up in bursts
                    publish_all()
                    k += 1
                low.wait(max(0.0, min(0.001, due - time.monotonic())))
            else:
                publish_all()
                low.wait(0.02)
        t1 = time.monotonic()
        n1, c1 = counter.mark()
        rss1 = _rss_mb(ctl.pid)
        cpu = (_cpu_s(ctl.pid) - cpu0) / (t1 - t0)
        return {'seconds': t1 - t0, 'rss0': rss0, 'rss1': rss1, 'cpu': cpu,
                'cmd_hz': (n1 - n0) / (c1 - c0), 'sent_hz': (sent[0] - s0) / (t1 - t0)}
    finally:
        counter.close()
        stop.set()
        spin.join(2)
        ctl.send_signal(signal.SIGINT)
        try:
            ctl.wait(15)
        except subprocess.TimeoutExpired:
            ctl.kill()
        node.destroy_node()
        ctx.try_shutdown()


# --- bags: files outside the bag, malformed metadata ---------------------------------

def _bag_digest(folder: Path) -> dict:
    import hashlib
    return {str(f.relative_to(folder)): hashlib.sha256(f.read_bytes()).hexdigest()
            for f in sorted(folder.rglob('*')) if f.is_file() or f.is_symlink()}


def bags(c: Campaign):
    """Every bag tool on bags reaching outside themselves or with malformed metadata."""
    from auv_docking.bags.writer import BagWriter
    from auv_docking.ros import cdr
    from auv_docking.tools import bag_repair, evaluate, plot, replay
    from test_bags_inside import LEAVING, MALFORMED, RAW, with_metadata, write_raw
    good = TMP / 'bags' / 'good' / 'bag'
    w = BagWriter(good)
    cid = w.add_connection('usbl/left', 'geometry_msgs/msg/PointStamped')
    for k in range(50):
        w.write(cid, k, cdr.POINT_STAMPED.template('base_link').pack(k, 1.0, 2.0, 0.0))
    w.close()
    cases = {f'{name}: {words}': (lambda d, e=edit: with_metadata(good, d, e), words)
             for name, (edit, words) in sorted(LEAVING.items()) + sorted(MALFORMED.items())}
    cases.update({f'metadata.yaml {name}': (lambda d, t=text: write_raw(good, d, t), words)
                  for name, (text, words) in sorted(RAW.items())})
    k = 0
    for name, (make, words) in cases.items():
        for tool, mod, extra in (('repair', bag_repair, ['-o', 'OUT']),
                                 ('reindex', bag_repair, ['--reindex']),
                                 ('evaluate', evaluate, []), ('plot', plot, ['--out', 'OUT']),
                                 ('replay', replay, ['--topics', 'usbl/left'])):
            k += 1
            d = TMP / 'bags' / str(k)
            d.mkdir(parents=True)

            def case(make=make, words=words, d=d, mod=mod, extra=extra):
                bag = make(d)
                before = _bag_digest(d)
                argv = [str(bag)] + [str(d / 'out') if x == 'OUT' else x for x in extra]
                ok, detail = in_process(mod, argv, [w for w in (words,) if w])
                same = _bag_digest(d) == before and not (d / 'out').exists()
                return ok and same, detail + ('' if same else '; THE INPUT CHANGED')
            c.check('bags', f'{tool} {name}'[:58], case)


def main():
    """Run the campaign and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--rss-seconds', type=float, default=60.0)
    ap.add_argument('--rate', type=float, default=5000.0, help='flood rate per topic [Hz]')
    ap.add_argument('--skip', nargs='*', default=[], help='areas to skip')
    ap.add_argument('--only', nargs='*', default=None, help='run only these areas')
    ap.add_argument('--paced-seconds', type=float, default=60.0,
                    help='forged: a real-time run with a flooding second sender [s]')
    ap.add_argument('--json', action='store_true', help='one JSON object as the last line')
    ap.add_argument('--quick', action='store_true',
                    help='skip the slow parts: memory, processes, the paced forged run')
    args = ap.parse_args()
    if args.quick:
        args.skip = list(args.skip) + ['memory', 'processes']
        args.paced_seconds = 0.0
    global TMP
    TMP = Path(tempfile.mkdtemp(prefix='fault_campaign_'))
    try:
        return campaign(args)
    finally:
        shutil.rmtree(TMP, ignore_errors=True)


def campaign(args) -> int:
    """Run the areas args asks for in TMP; print the table; return the exit status."""
    (TMP / 'tmp').mkdir()
    c = Campaign()
    t0 = time.monotonic()
    me = sys.modules[__name__]
    areas = [('options', options), ('configs', configs), ('stamps', stamps),
             ('driver', driver), ('processes', processes), ('bags', bags)]
    areas += [(name, (lambda c, fn=fn: fn(c, me)) if name != 'forged' else
               (lambda c, fn=fn: fn(c, me, args.paced_seconds)))
              for name, fn in faults_trust.AREAS.items()]
    areas += [(name, (lambda c, fn=fn: fn(c, me))) for name, fn in faults_edges.AREAS.items()]
    areas.append(('memory', lambda c: memory(c, args.rss_seconds, args.rate)))
    for area, fn in areas:
        if area not in args.skip and (args.only is None or area in args.only):
            fn(c)
    wall = time.monotonic() - t0
    print()
    print(c.table())
    print(f'\nwall time {wall:.0f} s; figures: {c.figures}')
    bad = sum(t - g for t, g in c.rows.values())
    if args.json:
        print(json.dumps({'rows': json_rows(c, wall)}))
    return 1 if bad else 0


def json_rows(c: 'Campaign', wall: float) -> list:
    """Return the report rows: faults tried and behaved in all (target: >= 300, all)."""
    tried = sum(t for t, _ in c.rows.values())
    good = sum(g for _, g in c.rows.values())
    per_area = ', '.join(f'{a} {g}/{t}' for a, (t, g) in c.rows.items())
    return [{'key': 'fault_campaign_behaved', 'label': 'fault campaign: faults behaved',
             'value': float(good), 'unit': 'faults', 'baseline': float(tried),
             'baseline_label': 'faults tried', 'better': 'higher',
             'target': '>= 300 faults, all behaved', 'met': tried >= 300 and good == tried,
             'detail': f'{per_area}; {wall:.0f} s wall'}]


if __name__ == '__main__':
    raise SystemExit(main())
