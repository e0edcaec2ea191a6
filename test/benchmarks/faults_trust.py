"""
The fault campaign's areas of trust at the edges (fault_campaign.py runs them).

Each area is a function (c, fc): c the campaign's Campaign (c.check(area, name, fn)),
fc the fault_campaign module (its helpers: in_process, one_line, run, env, BIN, TMP,
domain). Areas:

- parsers: numbers outside the sentences' grammar, in both formats;
- timing: lines from another clock against the USBLLONG clock consensus;
- senders: UDP datagrams from other sockets against device_host (and a flood), the
  configure warnings, TCP resets counted;
- gate: forged and wild fixes against the controller's plausibility gate and the
  confirmed switch; the gate inert on paper.yaml's fixes;
- forged: the closed loop through the real UDP path with a second sender flooding,
  stages, switch time and commands compared with the run without it (test/forged_loop);
  over DDS, a second publisher of forged fixes on usbl/* (test/forged_dds);
- ctl: docking_ctl watch --timeout T within T + 1 s, a stopped controller, the
  lifecycle on docking/state, abort refused when inactive, bad names;
- params: parameter files and --set values that must be refused, bounds on rates and
  sizes, the same files given to a node;
- outputs: every tool's outputs checked before the work, records that cannot be
  written going to a named fallback;
- records: damaged records files given to --summarize;
- cluster: tls:// without its files, plain tcp:// off the machine, outsiders against
  --cluster local:N.
"""

from pathlib import Path
import socket
import subprocess
import time

ROOT = Path(__file__).resolve().parents[2]


def parsers(c, fc):
    """Every number text outside the grammar, in PSIMSSB and USBLLONG lines."""
    from auv_docking.drivers.fix import Rejection
    from auv_docking.drivers.lines import parse_line
    from test_usbl_parser_edges import fix_of, USBLLONG_BASE
    texts = {'1_0': 'bad_number', '0x10': 'bad_number', ' 1': 'bad_number',
             '1 ': 'bad_number', '1e': 'bad_number', '.': 'bad_number', '+-1': 'bad_number',
             '1.0.0': 'bad_number', 'NaN': 'nan', '-inf': 'nan', 'Infinity': 'nan',
             '1e999': 'nan', '9' * 400: 'nan', '0b1': 'bad_number', '1d3': 'bad_number'}
    for text, why in texts.items():
        for fmt, line in (('psimssb', fix_of(x=text)),
                          ('usbllong', USBLLONG_BASE.replace(',1.0,2.0,-3.0,1.0',
                                                             f',{text},2.0,-3.0,1.0', 1))):
            def case(fmt=fmt, line=line, why=why):
                r = parse_line(line, fmt)
                ok = isinstance(r, Rejection) and r.reason == why
                return ok, f'{getattr(r, "reason", r)}'
            c.check('parsers', f'{fmt} x={text[:20]!r}', case)


def timing(c, fc):
    """Lines from another clock: outliers, no stamp shifted; steps only when they agree."""
    from auv_docking.drivers.timing import ClockOffset

    def genuine(est, k):
        return est.update(1000.0 + k + 0.01 * (k % 3), 100.0 + k)

    def one_ahead(ahead, n_forged):
        est, shifted = ClockOffset(), 0
        for k in range(40):
            est = genuine(est, k)
            if est.accepted and abs(est.stamp(100.0 + k) - (1000.0 + k)) > 0.05:
                shifted += 1
            if k == 10:
                for _ in range(n_forged):
                    est = est.update(1000.0 + k, 100.0 + k + ahead)
        why = f'{shifted} genuine stamps shifted, {est.outliers} outliers, {est.steps} steps'
        return shifted == 0, why
    for ahead in (0.9, -5.0, 0.25, 3600.0):
        for n in (1, 2):
            c.check('timing', f'{n} forged line(s), clock {ahead:+g} s',
                    lambda a=ahead, n=n: one_ahead(a, n))

    def reboot():
        est = ClockOffset()
        for k in range(10):
            est = genuine(est, k)
        for k in range(3):
            est = est.update(1010.0 + k, 5.0 + k)
        return est.steps == 1 and est.accepted, f'steps {est.steps}, offset {est.offset}'
    c.check('timing', 'a device reboot (3 lines that agree): a step, taken', reboot)

    def interleaved():
        est = ClockOffset()
        for k in range(60):
            est = est.update(1000.0 + k, 100.0 + k + (7.0 if k % 2 else 0.0))
        return est.steps == 0 and abs(est.offset - 900.0) < 0.05, \
            f'steps {est.steps}, outliers {est.outliers}, offset {est.offset}'
    c.check('timing', 'a forged line after every genuine one', interleaved)


def senders(c, fc):
    """Datagrams from other sockets against device_host; warnings; TCP resets counted."""
    from auv_docking.drivers.sources import Source
    from auv_docking.drivers.transports import UdpTransport
    import test_usbl_sources as tus

    def foreign(kernel, n):
        dev, other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM), \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        dev.bind(('127.0.0.1', 0))
        other.bind(('127.0.0.1', 0))
        t = UdpTransport('127.0.0.1', 0, allow=(Source('127.0.0.1', dev.getsockname()[1]),))
        import auv_docking.drivers.transports as tr
        real = tr.attach_filter
        if not kernel:
            tr.attach_filter = lambda sock, allow: False
        try:
            t.open()
            for _ in range(n):
                other.sendto(b'$PSIMSSB,forged', t.address)
            dev.sendto(b'genuine', t.address)
            got = [t.read(0.2) for _ in range(3)]
            ok = got[0] == b'genuine' and got[1:] == [b'', b''] and t.foreign == n
            return ok, f'read {got[0]!r}, foreign {t.foreign}, kernel filter {t.kernel_filter}'
        finally:
            tr.attach_filter = real
            t.close()
            dev.close()
            other.close()
    for kernel, sizes in ((True, (1, 100, 2000)), (False, (1, 100))):
        for n in sizes:  # user space alone: a flood over the buffer also drops the device
            c.check('senders', f'{n} datagrams of another socket ({"kernel" if kernel else "user"}'
                    f' filter)', lambda k=kernel, n=n: foreign(k, n))

    def flood():
        try:
            tus.test_a_flood_from_another_socket_costs_the_device_no_datagram()
            return True, 'two flooding processes: no device datagram lost'
        except AssertionError as e:
            return False, str(e)[:120]
    c.check('senders', 'two processes flooding the port for 2.5 s', flood)
    from auv_docking.nodes.options import UsblDriverOptions
    from auv_docking.nodes.usbl_driver import udp_warnings
    for host, port, words in (('0.0.0.0', 7300, 'any host'), ('127.0.0.1', 9200, 'Fast DDS'),
                              ('127.0.0.1', 7400, 'multicast')):
        def warns(h=host, p=port, w=words):
            opts = UsblDriverOptions(transport='udp', host=h, port=p)
            return any(w in x for x in udp_warnings(opts, ())), w
        c.check('senders', f'configure warns: bind {host}:{port}', warns)
    for args, word in ((['transport:=tcp', 'device_host:=10.0.0.5'], 'is for transport udp'),
                       (['transport:=udp', 'device_host:=10.0.0.5:0'], 'port must be'),
                       (['transport:=udp', 'device_host:=no.such.host.invalid'],
                        'not an address'),
                       (['transport:=udp', 'device_host:=127.0.0.1,,10.0.0.1'], 'an empty entry')):
        def node_case(args=args, word=word):
            pargs = [x for a in args for x in ('-p', a)]
            r = fc.run([str(fc.BIN / 'usbl_driver'), '--ros-args', *pargs], env=fc.env(),
                       timeout=60)
            return fc.one_line(r.stderr, r.returncode, 2, (word,))
        c.check('senders', f'usbl_driver {" ".join(args)}', node_case)

    def resets():
        try:
            tus_transports = __import__('test_usbl_transports')
            tus_transports.test_every_tcp_reset_is_counted()
            return True, 'every reset counted (>= 10)'
        except AssertionError as e:
            return False, str(e)[:120]
    c.check('senders', 'a TCP peer resetting every connection', resets)


def gate(c, fc):
    """Forged and wild fixes against the plausibility gate; the confirmed switch."""
    from auv_docking.config import load_scenario
    from auv_docking.core.laws.supervisor import Stage
    from auv_docking.core.onboard.runtime import ControllerRuntime
    s = load_scenario('paper.yaml')

    def run(forge, sets=()):
        sc = load_scenario('paper.yaml', list(sets)) if sets else s
        runs = []
        for on in (False, True):
            rt = ControllerRuntime(sc, started=True)
            taus = []
            for k in range(300):
                t = 0.01 * k
                x = 40.8 - t
                rt.on_twist(t, 1.0, 0.0, 0.0, 'base_link')
                rt.on_fix('left', t, x, 1.0, 'base_link')
                rt.on_fix('right', t, x, -1.0, 'base_link')
                if on:
                    for side, p in forge(k, x):
                        rt.on_fix(side, t, p[0], p[1], 'base_link')
                taus.append(rt.step(t, 0.01).tau)
            runs.append((rt.stage, taus, rt.counts))
        same = runs[0][0] == runs[1][0] == Stage.STAGE1 and runs[0][1] == runs[1][1]
        return same, f'stage {runs[1][0].value}, counts {runs[1][2]}'
    forges = {
        'forged pairs: 5 m, every step for 3 s': lambda k, x: (('left', (5.0, 1.0)),
                                                               ('right', (5.0, -1.0))),
        'one spike at 5 m': lambda k, x: ((('left', (5.0, 1.0)), ('right', (5.0, -1.0)))
                                          if k == 150 else ()),
        'a 20 m jump every 10th step': lambda k, x: ((('left', (x - 20, 1.0)),)
                                                     if k % 10 == 0 else ()),
        'a 1000 m jump': lambda k, x: (('left', (x + 1000.0, 1.0)),),
        'the far side of the station': lambda k, x: (('left', (-x, 1.0)),
                                                     ('right', (-x, -1.0))),
        'a sideways 50 m shift': lambda k, x: (('left', (x, 51.0)), ('right', (x, 49.0))),
    }
    for name, forge in forges.items():
        c.check('gate', name, lambda f=forge: run(f))

    def inert():
        import numpy as np
        from auv_docking.core.sim.simulate import simulate
        a = simulate(load_scenario('paper.yaml', ['sim.continuous=false']))
        b = simulate(load_scenario('paper.yaml', ['sim.continuous=false',
                                                  'safety.plausibility=false']))
        return np.array_equal(a.log, b.log, equal_nan=True), \
            f'paper.yaml ZOH: switch {a.t_switch:.2f} s, docked {a.t_dock:.2f} s, gate ' \
            f'on = off to the bit'
    c.check('gate', 'paper.yaml ZOH with and without the gate', inert)

    def hold():
        from auv_docking.core.laws import supervisor as sup
        from auv_docking.core.params import Supervisor
        p = Supervisor(switch_range=25.0, switch_hold=2.0)
        st = sup.start(sup.SupervisorState(), 0.0)
        for k in range(10):  # a 1 s dip below, then back above
            st = sup.step(st, 5.0 if k < 10 else 40.0, 0.1 * k, p)
        st = sup.step(st, 40.0, 1.1, p)
        return st.stage == Stage.STAGE1, f'stage {st.stage.value} after a 1 s dip (hold 2 s)'
    c.check('gate', 'a 1 s dip below switch_range, switch_hold 2 s', hold)


def forged(c, fc, paced_seconds: float = 60.0):
    """Run the closed loop through the UDP path with a flooding second sender (forged_loop)."""
    import forged_loop
    d = fc.TMP / 'forged'
    d.mkdir()
    clean = forged_loop.run(d, cwd=ROOT)

    def flood():
        f = forged_loop.run(d, forger_seconds=600.0, cwd=ROOT)
        same = all(f[k] == clean[k] for k in ('stages', 't_switch', 'taus'))
        return same, f'{f["forged_sent"]} forged sent, {f["foreign"]} dropped; switch ' \
                     f'{f["t_switch"]:.2f} s as without ({clean["t_switch"]:.2f} s)'
    c.check('forged', 'a second sender at all it can, 70 s of sim time', flood)
    if paced_seconds > 0:
        def paced():
            a = forged_loop.run(d, cwd=ROOT, t_max=paced_seconds, paced=True)
            b = forged_loop.run(d, forger_seconds=paced_seconds + 30, cwd=ROOT,
                                t_max=paced_seconds, paced=True)
            same = (a['stages'], a['t_switch'], a['taus']) == (b['stages'], b['t_switch'],
                                                               b['taus'])
            c.figures['forged_paced'] = {'seconds': paced_seconds,
                                         'forged_sent': b['forged_sent'],
                                         'dropped': b['foreign'], 'identical': same}
            return same, f'{paced_seconds:g} s of wall time: {b["forged_sent"]} forged ' \
                         f'sent, {b["foreign"]} dropped, stages and commands identical: {same}'
        c.check('forged', f'a second sender for {paced_seconds:g} s in real time', paced)

    def published():
        import forged_dds
        (d / 'dds_clean').mkdir()
        (d / 'dds_forged').mkdir()
        a = forged_dds.run(d / 'dds_clean')
        b = forged_dds.run(d / 'dds_forged', forge=True)
        same = all(a[k] == b[k] for k in ('stages', 't_switch', 'taus'))
        n = b['counts'].get('left_implausible', 0) + b['counts'].get('right_implausible', 0)
        return same, f'over DDS, a second publisher on usbl/*: {n} forged fixes rejected as ' \
                     f'implausible; switch {b["t_switch"]} s as without ({a["t_switch"]} s)'
    c.check('forged', 'a second publisher of forged fixes: the gate rejects every one',
            published)


def _ctl(fc, e, *args, timeout=60):
    """Run docking_ctl with environment e; return (CompletedProcess, wall [s])."""
    t0 = time.monotonic()
    r = fc.run([str(fc.BIN / 'docking_ctl'), *args], env=e, timeout=timeout)
    return r, time.monotonic() - t0


def ctl(c, fc):
    """docking_ctl watch --timeout T within T + 1 s; a stopped controller; lifecycle."""
    e = fc.env()
    for t in (0.5, 1.0, 2.0, 4.0):
        def no_node(t=t):
            r, wall = _ctl(fc, e, 'watch', '--timeout', str(t))
            ok, detail = fc.one_line(r.stderr, r.returncode, 1, ('no docking_controller',))
            return ok and wall <= t + 1.0, f'{wall:.2f} s (T + 1 = {t + 1:g}); {detail}'
        c.check('ctl', f'watch --timeout {t:g}, no controller', no_node)
    from test_ctl import lone_controller
    tmp = fc.TMP / 'ctl'
    tmp.mkdir()
    with lone_controller(tmp, e, autostart=True):
        for t in (4.0, 8.0):  # from the program's start: at a load of 10, ~2 s of start-up
            def fault(t=t):
                r, wall = _ctl(fc, e, 'watch', '--count', '2', '--timeout', str(t), '--rate',
                               '10')
                ok = r.returncode == 0 and len(r.stdout.splitlines()) == 2 and wall <= t + 1
                return ok, f'{wall:.2f} s, {len(r.stdout.splitlines())} lines, exit ' \
                           f'{r.returncode}'
            c.check('ctl', f'watch --count 2 --timeout {t:g}, controller in a fault', fault)

        def count_not_reached():
            r, wall = _ctl(fc, e, 'watch', '--count', '1000', '--timeout', '8', '--rate', '1')
            ok, detail = fc.one_line(r.stderr, r.returncode, 1, ('updates within',))
            return ok and wall <= 9.0, f'{wall:.2f} s; {detail}'
        c.check('ctl', 'watch --count 1000 --timeout 8 (not reached)', count_not_reached)
        for cmd, words in ((['lifecycle', 'deactivate'], None), (['abort'], 'not active'),
                           (['status'], 'inactive'), (['lifecycle', 'shutdown'], None),
                           (['status'], 'finalized'), (['watch'], 'is finalized')):
            def lc(cmd=cmd, words=words):
                r, _ = _ctl(fc, e, *cmd, '--timeout', '10')
                text = r.stdout + r.stderr
                ok = (words is None and r.returncode == 0) or (words is not None and
                                                               words in text)
                return ok, text.strip().splitlines()[-1][:100] if text.strip() else ''
            c.check('ctl', f'docking_ctl {" ".join(cmd)} (lifecycle)', lc)
    with lone_controller(tmp, e) as p:
        w = subprocess.Popen([str(fc.BIN / 'docking_ctl'), 'watch'], env=e,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

        def killed():
            w.stdout.readline()
            p.kill()
            t0 = time.monotonic()
            _, err = w.communicate(timeout=30)
            wall = time.monotonic() - t0
            return w.returncode == 1 and 'liveliness lapsed' in err and wall < 3.0, \
                f'{wall:.2f} s after SIGKILL: {err.strip()[:90]}'
        c.check('ctl', 'watch (no --timeout), the controller SIGKILLed', killed)
    from auv_docking.tools import ctl as tool
    for ns in ('bad ns', 'a/', '1 2'):
        c.check('ctl', f'--namespace {ns!r}',
                lambda ns=ns: fc.in_process(tool, ['status', '--namespace', ns],
                                            ('not a ROS namespace',)))


def params(c, fc):
    """Parameter files and --set values refused in one line (tool and node); bounds."""
    from auv_docking.tools import montecarlo, sim
    from test_params_yaml import bomb, FILES
    d = fc.TMP / 'params'
    d.mkdir()
    for name, (text, words) in FILES.items():
        f = d / (''.join(ch if ch.isalnum() else '_' for ch in name) + '.yaml')
        f.write_text(text)

        def tool(f=f, words=words):
            t0 = time.monotonic()
            ok, detail = fc.in_process(sim, ['--config', str(f)], (words,))
            return ok and time.monotonic() - t0 < 10.0, detail
        c.check('params', f'docking_sim --config <{name}>', tool)

        def node(f=f, words=words):
            r = fc.run([str(fc.BIN / 'docking_controller'), '--ros-args', '--params-file',
                        str(f)], env=fc.env(), timeout=60)
            return fc.one_line(r.stderr, r.returncode, 2, (words,))
        c.check('params', f'docking_controller --params-file <{name}>', node)
    for value, words in ((bomb(), 'anchor'), ('[' * 3000, 'nested'), ('9' * 400, 'digits'),
                         ('{1: 2}', 'not a string'), ('x' * 100_000, 'expected a number')):
        c.check('params', f'--set stage1.V_d={value[:24]}...',
                lambda v=value, w=words: fc.in_process(sim, ['--set', f'stage1.V_d={v}'], (w,)))
    for sets, words in ((['sim.control_rate_hz=1000000.0'], 'out of range'),
                        (['sim.t_max=1e9'], 'out of range'), (['sim.dt=1e-5'], 'steps'),
                        (['noise.rate_hz=1e6'], 'out of range'),
                        (['sim.t_max=86400.0', 'sim.dt=1.0', 'sim.control_rate_hz=1.0',
                          'noise.rate_hz=1000.0'], 'noise samples'),
                        (['supervisor.switch_hold=2.0'], 'needs sim.continuous false')):
        c.check('params', f'--set {" ".join(sets)}', lambda s=sets, w=words: fc.in_process(
            sim, [x for a in s for x in ('--set', a)], (w,)))
    for argv, words in ((['--current-speeds', '0:0:4'], 'a step of 0'),
                        (['--current-speeds', '0.5:0:4'], 'A <= B'),
                        (['--current-speeds', '0:0.5:100000000'], 'N <='),
                        (['--current-speeds', '0:0.5:1000', '--current-directions', '3600'],
                         'more than'),
                        (['--cluster', 'local:100000'], 'expected local:N'),
                        (['--cluster', 'local:99999999999999999999'], 'expected local:N')):
        c.check('params', f'docking_montecarlo {" ".join(argv)}',
                lambda a=argv, w=words: fc.in_process(montecarlo, ['--config', 'currents.yaml',
                                                                   *a], (w,)))


def outputs(c, fc):
    """Every tool's outputs checked before the work; a fallback after a campaign."""
    import tempfile
    from auv_docking import records as rec
    from auv_docking.tools import montecarlo
    import test_outputs as to
    from test_records_bad import _campaign
    d = fc.TMP / 'outputs'
    d.mkdir()
    f = d / 'a_file'
    f.write_text('x')
    link = d / 'dangling'
    link.symlink_to(d / 'nowhere')
    for tool, argv, words in to.TOOL_CASES:
        args = [a.format(f=f, link=link, d=d) for a in argv]
        name = f'{tool.__name__.rsplit(".", 1)[1]} {" ".join(argv)}'
        c.check('outputs', name, lambda t=tool, a=args, w=words: fc.in_process(t, a, (w,)))
    for argv, words in ((['--out', str(f / 'rec.npz')], 'is a file'),
                        (['--out', str(to.UNWRITABLE / 'rec.npz')], 'cannot write in'),
                        (['--out', str(link)], 'dangling'), (['--plot', str(f)], '--plot')):
        def mc(argv=argv, words=words):
            t0 = time.monotonic()
            ok, detail = fc.in_process(montecarlo, ['--runs', '300', *argv], (words,))
            return ok and time.monotonic() - t0 < 10.0, detail + ' (before any run)'
        c.check('outputs', f'docking_montecarlo --runs 300 {" ".join(argv)}', mc)

    def fallback():
        out, real_sim, real_save = d / 'rec.npz', montecarlo._simulate, rec.save_records
        spare_dir = d / 'spare'
        spare_dir.mkdir()

        def fails_there(path, *a, **k):
            if Path(path) == out:
                raise PermissionError(13, 'Permission denied')
            return real_save(path, *a, **k)
        montecarlo._simulate = lambda args, s, vary: (_campaign(), {'backend': 'in-process',
                                                                    'workers': 1})
        rec.save_records, old_tmp = fails_there, tempfile.tempdir
        tempfile.tempdir = str(spare_dir)
        try:
            ok, detail = fc.in_process(montecarlo, ['--runs', '5', '--out', str(out),
                                                    '--json'], ('the records are in',))
        finally:
            montecarlo._simulate, rec.save_records = real_sim, real_save
            tempfile.tempdir = old_tmp
        spares = list(spare_dir.iterdir())
        whole = len(spares) == 1 and rec.load_records(spares[0])[0].outcome.size == 5
        return ok and whole, f'{detail}; fallback whole: {whole}'
    c.check('outputs', '--out unwritable after the campaign: the fallback', fallback)


def records(c, fc):
    """Damaged records files given to --summarize: one line each."""
    import numpy as np
    from auv_docking.config import load_scenario
    from auv_docking.records import save_records
    from auv_docking.tools import montecarlo
    import test_records_bad as trb
    d = fc.TMP / 'records'
    d.mkdir()
    good = save_records(d / 'good.npz', trb._campaign(), load_scenario('paper.yaml'),
                        {'seed': 1})
    for name, (kind, change, words) in trb.DAMAGE.items():
        bad = d / f'{len(list(d.iterdir()))}.npz'
        if kind == 'raw':
            bad.write_bytes(change(good.read_bytes()))
        else:
            trb._rewrite(good, bad, change)
        c.check('records', f'--summarize <{name}>',
                lambda b=bad, w=words: fc.in_process(montecarlo, ['--summarize', str(b)], (w,)))
    one = d / 'one.npz'
    with open(one, 'wb') as fh:
        np.save(fh, np.arange(3))
    c.check('records', '--summarize <one array>',
            lambda: fc.in_process(montecarlo, ['--summarize', str(one)], ('one array',)))


def cluster(c, fc):
    """tls:// without its files, tcp:// off the machine, outsiders against local:N."""
    from auv_docking import cluster as cl
    from auv_docking.tools import montecarlo
    import test_cluster_tls as tct
    d = fc.TMP / 'tls'
    d.mkdir()
    tls = tct._pki(d, 'ours')
    for argv, words in ((['--scheduler', 'tls://127.0.0.1:1'], 'tls:// needs'),
                        (['--scheduler', 'tcp://127.0.0.1:1', '--tls-ca-file', tls.ca_file,
                          '--tls-cert', tls.cert], 'is not tls://'),
                        (['--scheduler', 'tls://127.0.0.1:1', '--tls-cert', tls.cert],
                         'go together'),
                        (['--scheduler', 'tls://127.0.0.1:1', '--tls-ca-file',
                          str(d / 'none.pem'), '--tls-cert', tls.cert], 'no such file')):
        c.check('cluster', f'docking_montecarlo {" ".join(argv)}'.replace(str(d), 'D'),
                lambda a=argv, w=words: fc.in_process(montecarlo, ['--config',
                                                                   'realistic.yaml', *a], (w,)))

    def warned():
        said = []
        cl.security_of('tcp://192.0.2.1:8786', None, said.append)
        return len(said) == 1, said[0][:90] if said else 'no warning'
    c.check('cluster', 'plain tcp:// to a host off this machine', warned)

    def outsiders():
        try:
            tct.test_a_local_cluster_takes_no_outsider(d)
            return True, 'no credentials, plain tcp://, another CA: all refused'
        except AssertionError as e:
            return False, str(e)[:120]
    c.check('cluster', 'outsiders against --cluster local:2', outsiders)


AREAS = {'parsers': parsers, 'timing': timing, 'senders': senders, 'gate': gate,
         'forged': forged, 'ctl': ctl, 'params': params, 'outputs': outputs,
         'records': records, 'cluster': cluster}
