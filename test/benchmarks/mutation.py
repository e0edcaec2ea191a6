"""
Mutation testing of the safety-critical modules with the fast non-ROS tests.

    nice -n 15 .venv/bin/python test/benchmarks/mutation.py [--module NAME] [--list]

A small AST mutator of our own, not mutmut: mutmut 3.8 (tried on this tree) leaves
every decorated function unmutated (mutmut/mutation/file_mutation.py: "ignore
decorated functions"), and the laws, the actuation and the measurement model are
@jitable (numba's register_jitable), so actuation.py got 2 mutants and most of
usbl.py and observer.py none; its trampolines also need the whole package copied
into mutants/ and a first run of the whole suite there. Here each mutant is one
change of the module's syntax tree:

- arithmetic operator swapped (+ -, * /, ** *), unary minus dropped;
- comparison swapped (< <=, > >=, == !=, is / is not, in / not in);
- and / or swapped, `not` dropped;
- number constant changed (0 -> 1, n -> n + 1, x -> 2 x), True / False swapped;
- a statement (assignment, call, raise) replaced by `pass`.

Docstrings, strings, f-strings and annotations are left alone. How the mutants run
(a fork server per module, code objects swapped in the children, per-test line
coverage, cheapest and last-killing tests first, stop at the first failure, CPU-time
limits) is in mutation_engine.py. The run is under NUMBA_DISABLE_JIT=1: @jitable code
runs as the Python it is (as in the node), nothing is compiled, and no mutant can reach
numba's on-disk kernel cache (core.sim.batch keys it by the sources on disk, which a
mutant served from memory would not change). Property tests run under the 'mutation'
hypothesis profile of test/conftest.py (30 examples, no shrinking, no deadline).

Equivalent mutants (no input can tell them from the original) are listed in
EQUIVALENT with the reason, keyed by (module, the original source line, the change),
so that they survive refactors that move lines. The score is killed / (mutants -
equivalent) per module; the survivors that are not equivalent are printed.
"""

import argparse
import importlib
import os
from pathlib import Path
import resource
import sys
import time

from mutation_engine import code_of, dependents, find_mutants, run_module

ROOT = Path(__file__).resolve().parents[2]
TEST = ROOT / 'test'

SAFETY = 'test/test_safety_core.py'
ROBUST = 'test/test_robustness_core.py'
EDGES = 'test/test_safety_edges.py'
STAMPS = ['test/test_faults_stamps.py::' + t for t in (
    'test_a_future_stamp_is_rejected_counted_and_never_the_latest',
    'test_the_tolerance_lets_a_slightly_early_stamp_through',
    'test_without_a_clock_nothing_is_checked_against_it',
    'test_a_clock_going_back_is_not_a_stuck_safe_state',
    'test_the_velocity_history_is_bounded_by_count',
    'test_the_tolerance_cannot_outlast_the_timeouts')]
CURRENT = 'test/test_current_core.py'
PARSERS = ['test/test_usbl_parser_edges.py', 'test/test_usbl_parsers.py',
           'test/test_usbl_body_fixes.py']
NOT_ROS = ('not qos and not replay and not recorder and not invalid_parameter and not '
           'real_usbl and not blackout')
# module -> (its file, the fast non-ROS tests that cover it, pytest -k or None,
#            the functions mutated (None: the whole module))
MODULES = {
    'runtime': ('auv_docking/core/onboard/runtime.py', [EDGES, SAFETY, ROBUST, *STAMPS],
                NOT_ROS + ' and not propagation and not delayed', None),
    'fixes': ('auv_docking/core/models/fixes.py',
              [EDGES, SAFETY, ROBUST, *STAMPS, 'test/test_plausibility.py'],
              NOT_ROS + ' and not supervisor and not filter and not saturation', None),
    'actuation': ('auv_docking/core/laws/actuation.py', [SAFETY, ROBUST],
                  'saturation or filter or numerical or every_command', None),
    'supervisor': ('auv_docking/core/laws/supervisor.py', [EDGES, SAFETY, ROBUST],
                   'supervisor or overshoot or each_bad_input or stale or every_command or '
                   'crosses or homing or stage_code or declined', None),
    'usbl': ('auv_docking/core/models/usbl.py',
             [EDGES, SAFETY, 'test/test_core_usbl.py', 'test/test_observer.py'],
             'current or overshoot_geometry or station_vectors or round_trip or suite or '
             'noise_is or rates_are or decay or discrete or one_rate or zero_rate or test_usbl_',
             None),
    'observer': ('auv_docking/core/laws/observer.py', ['test/test_observer.py'],
                 'rates_are or decay or discrete or start_gain or zero_rate or one_rate or '
                 'restarts or side_follows or validated or wrap', None),
    'qosmap': ('auv_docking/bags/qosmap.py', [SAFETY], 'qos or replay or recorder', None),
    'psimssb': ('auv_docking/drivers/psimssb.py', PARSERS, None, None),
    'usbllong': ('auv_docking/drivers/usbllong.py', PARSERS, None, None),
    # the decline: its decision in the controller, its rules and the limit
    'decline': ('auv_docking/core/onboard/controller.py', [EDGES, SAFETY, CURRENT],
                'declin or decide or authority', ('decline_step',)),
    'current': ('auv_docking/core/laws/current.py', [EDGES, SAFETY, CURRENT],
                'declin or decide or authority or hold_point',
                ('authority_limit', 'decide', 'decline_update')),
}

PRELOAD = ('numpy', 'numba', 'numba.extending', 'hypothesis', 'hypothesis.strategies',
           'pytest', 'yaml', 'rclpy', 'rclpy.qos', 'rclpy.serialization', 'rosbags.interfaces',
           'rosbags.typesys', 'scipy', 'matplotlib')

# (module, original source line stripped, change) -> why no input can kill it
EQUIVALENT = {
    ('supervisor', '@dataclass(frozen=True)', 'True -> False'):
        'frozen only makes an assignment to a field raise; no code assigns to a '
        'SupervisorState field (every change is a dataclasses.replace)',
    ('runtime', 'if len(f) > 1:', '> -> >='):
        'de-duplicating a list of one fault leaves it as it is',
    ('fixes', 'if abs(a) > 1e-6:', '> -> >='):
        'at |a| = 1e-6 exactly the closed form and its series agree to ~1e-19 relative, '
        'far below the rounding of either',
    ('actuation', 'return (la if a > la else (-la if a < -la else a),', '< -> <='):
        'at equality the clipped value is the input itself: the same number either way',
    ('actuation', 'return (la if a > la else (-la if a < -la else a),', '> -> >='):
        'at equality the clipped value is the input itself: the same number either way',
    ('actuation', 'lb if b > lb else (-lb if b < -lb else b),', '> -> >='):
        'at equality the clipped value is the input itself: the same number either way',
    ('actuation', 'lb if b > lb else (-lb if b < -lb else b),', '< -> <='):
        'at equality the clipped value is the input itself: the same number either way',
    ('actuation', 'lc if c > lc else (-lc if c < -lc else c))', '> -> >='):
        'at equality the clipped value is the input itself: the same number either way',
    ('actuation', 'lc if c > lc else (-lc if c < -lc else c))', '< -> <='):
        'at equality the clipped value is the input itself: the same number either way',
    ('fixes', 'if abs(a) > 1e-6:', '1e-06 -> 2e-06'):
        'for 1e-6 <= |a| < 2e-6 the series (next term a^4/120 ~ 1e-25 relative) and the '
        'closed form agree to the last bit',
    ('fixes', 'if end > a:  # a sample at or after hi (newer than the interval) adds nothing',
     '> -> >='):
        'at end == a the extra piece has h = 0, and propagate(p, 0, ...) returns p',
    ('fixes', 'if end > lo:  # before the oldest sample: hold the oldest velocity', '> -> >='):
        'at end == lo the extra piece has h = 0, and propagate(p, 0, ...) returns p',
    ('fixes', 'if t_n <= lo:  # the whole interval after the newest sample: one piece',
     '<= -> <'):
        'at t_n == lo the loop below makes the same single piece, of length hi - lo',
    ('fixes', 'if t_i <= lo:', '<= -> <'):
        'at t_i == lo the loop goes on over older samples, each giving a piece of length 0 '
        '(end = lo already): nothing is added',
    ('fixes', 'if t1 > t0:', '> -> >='):
        't1 == t0 returned earlier (|t1 - t0| < TIME_EPS): the two differ only there',
    ('fixes', 'while len(self.vel) > 2 and self.vel[1][0] < t - HISTORY_S:', '> -> >='):
        'with two samples vel[1] is the one just added at t, never older than t - HISTORY_S',
    ('psimssb', '@dataclass(frozen=True)', 'True -> False'):
        'frozen only makes an assignment to a field raise; no code assigns to a config field',
    ('usbllong', '@dataclass(frozen=True)', 'True -> False'):
        'frozen only makes an assignment to a field raise; no code assigns to a config field',
    ('psimssb', 'if star >= 0:', '>= -> >'):
        'the sentence starts with PSIMSSB (its header was found), so * is never at index 0',
    ('psimssb', 'if star >= 0:', '0 -> 1'):
        'the sentence starts with PSIMSSB (its header was found), so * is never at index 0',
    ('psimssb', "raise ParseError('truncated' if len(f) < N_FIELDS else 'garbage', "
                "f'{len(f)} fields')", '< -> <='):
        'reached only when len(f) != N_FIELDS: the two differ only at len(f) == N_FIELDS',
    ('usbllong', "reason = 'truncated' if len(tokens) < N_TOKENS else 'garbage'", '< -> <='):
        'reached only when len(tokens) != N_TOKENS: they differ only at equality',
    ('usbllong', "if payload[:1].isalpha() and payload.split(',', 1)[0].isupper():",
     '1 -> 2'):
        "split(',', 2)[0] is split(',', 1)[0] (the other 1 -> 2, payload[:2], is killed: "
        'both are listed under this key, the killed one as killed)',
    ('usbl', 'n = int(math.ceil(t_max * noise.rate_hz)) + 2', '2 -> 3'):
        'one spare row more at the end of the noise table: never read for t <= t_max',
}


def _children_cpu():
    """Return the CPU time [s] of every finished descendant (the servers and mutants)."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _spec(name, check=False):
    """
    Return (spec for mutation_engine.run_module, mutants, tests, -k) of one module.

    check: every "mutant" is the unmutated source, compiled again and put in place the
    same way (the self-check of the machinery: every one must survive).
    """
    rel, tests, k, only = MODULES[name]
    path = str(ROOT / rel)
    modname = rel[:-3].replace('/', '.')
    tree, mutants = find_mutants(name, Path(path).read_text(), only)
    jobs = []
    for i, m in enumerate(mutants):
        try:
            code = compile(tree if check else m.apply(tree), path, 'exec')
        except (SyntaxError, ValueError, TypeError):
            m.status, m.note = 'killed', 'does not compile'
            continue
        # a function body: swap that function's code object in the child
        fcode = code_of(code, m.function) if m.function is not None else None
        jobs.append({'i': i, 'line': m.line, 'lines': m.lines, 'function': m.function,
                     'swap': fcode is not None, 'code': code, 'fcode': fcode})
    spec = {'modname': modname, 'path': path, 'mutants': jobs,
            'reload': dependents(ROOT, modname)}
    return spec, mutants, [str(ROOT / t) for t in tests], k


def mutate_module(name, workers=2, verbose=True, check=False, lines=None, tests=None):
    """Run every mutant of one module; return (mutants, baseline CPU seconds)."""
    spec, mutants, tests_, k = _spec(name, check)
    if tests:
        tests_, k = [str(ROOT / t) for t in tests], None
    tests = tests_
    if lines:
        keep = {i for i, m in enumerate(mutants) if m.line in lines}
        spec['mutants'] = [j for j in spec['mutants'] if j['i'] in keep]
        mutants = [m if i in keep else None for i, m in enumerate(mutants)]
    base = {}

    def on(msg):
        if msg['kind'] == 'baseline':
            base.update(msg)
            if verbose and msg['ok']:
                print(f'{name}: {len(mutants)} mutants, {msg["n"]} tests, '
                      f'{msg["cpu"]:.1f} s CPU unmutated (traced)', file=sys.stderr, flush=True)
            return
        m = mutants[msg['i']]
        m.status, m.note, m.n_tests = msg['status'], msg['note'], msg['n']
        m.killer = msg.get('killer')
        if verbose:
            print(f'  {name}:{m.line} {m.change:<22} {m.status:<8} {msg["dt"]:5.1f} s '
                  f'{m.n_tests:3d} t  {m.source_line[:50]}  {m.killer or ""}',
                  file=sys.stderr, flush=True)
    run_module(spec, tests, k, workers, on)
    if not base.get('ok'):
        raise SystemExit(f'{name}: the tests fail on the unmutated code '
                         f'({base.get("failed")})')
    mutants = [m for m in mutants if m is not None]
    errors = [m for m in mutants if m.status == 'error']
    if errors:
        raise SystemExit(f'{name}: the runner failed on {len(errors)} mutants, e.g. '
                         f'{errors[0].line} {errors[0].change}: {errors[0].killer}')
    missing = [m for m in mutants if m.status is None]
    if missing:
        raise SystemExit(f'{name}: {len(missing)} mutants got no result (the server died)')
    return mutants, base['cpu']


def main(argv=None):
    """Run the mutation campaign and print the score table."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--module', action='append', choices=sorted(MODULES),
                    help='only these modules (repeatable); default all')
    ap.add_argument('--list', action='store_true', help='list the mutants, run nothing')
    ap.add_argument('--quiet', action='store_true', help='no line per mutant on stderr')
    ap.add_argument('--workers', type=int, default=2, help='mutants run at a time (2)')
    ap.add_argument('--line', type=int, action='append',
                    help='only the mutants on these source lines (repeatable)')
    ap.add_argument('--tests', nargs='+', help="run these tests instead of the module's "
                    '(with --line: see that a new test kills its mutants)')
    ap.add_argument('--check', action='store_true',
                    help='self-check: run the unmutated code as each mutant (all must survive)')
    args = ap.parse_args(argv)
    os.environ['HYPOTHESIS_PROFILE'] = 'mutation'
    os.environ['NUMBA_DISABLE_JIT'] = '1'  # before numba is imported (module docstring)
    os.environ.setdefault('ROS_LOG_DIR', '/tmp/roslog_mutation')
    sys.path.insert(0, str(TEST))
    sys.path.insert(0, str(ROOT))
    os.chdir(ROOT)
    names = args.module or list(MODULES)
    if args.list:
        for name in names:
            _, ms = find_mutants(name, (ROOT / MODULES[name][0]).read_text(), MODULES[name][3])
            for m in ms:
                eq = ' (equivalent)' if m.key() in EQUIVALENT else ''
                print(f'{name}:{m.line} {m.change}: {m.source_line}{eq}')
        return 0
    for mod in PRELOAD:
        try:
            importlib.import_module(mod)
        except ImportError:
            pass
    t_all = time.monotonic()
    rows, survivors, equivalents = [], [], []
    for name in names:
        t0, c0 = time.monotonic(), _children_cpu()
        ms, base = mutate_module(name, args.workers, verbose=not args.quiet, check=args.check,
                                 lines=args.line, tests=args.tests)
        eq = [m for m in ms if m.key() in EQUIVALENT]
        for m in eq:
            equivalents.append((m, EQUIVALENT[m.key()], m.status))
        live = [m for m in ms if m.key() not in EQUIVALENT]
        killed = sum(m.status in ('killed', 'timeout') for m in live)
        survivors += [m for m in live if m.status == 'survived']
        score = 100.0 * killed / len(live) if live else 100.0
        rows.append((name, len(ms), len(eq), killed, len(live) - killed, score,
                     time.monotonic() - t0, _children_cpu() - c0, base))
        print(f'# done {name}: {killed}/{len(live)} killed ({score:.1f}%), {len(eq)} '
              f'equivalent, {time.monotonic() - t0:.0f} s wall, '
              f'{_children_cpu() - c0:.0f} s CPU, load {os.getloadavg()[0]:.1f}', flush=True)
        for m in live:
            if m.status == 'survived':
                print(f'#   survived {m.module}:{m.line} {m.change} in {m.source_line}'
                      f'{" (" + m.note + ")" if m.note else ""}', flush=True)
    print('\nmutation score per module (killed / non-equivalent mutants)')
    print(f'{"module":<11} {"mutants":>7} {"equiv":>5} {"killed":>6} {"survived":>8} '
          f'{"score":>7} {"wall":>7} {"CPU":>7} {"tests CPU":>9}')
    for name, n, ne, kl, sv, score, dt, cpu, base in rows:
        print(f'{name:<11} {n:>7} {ne:>5} {kl:>6} {sv:>8} {score:>6.1f}% {dt:>6.0f}s '
              f'{cpu:>6.0f}s {base:>8.1f}s')
    print(f'total {time.monotonic() - t_all:.0f} s wall, {_children_cpu():.0f} s CPU '
          f'(all the forks), load average at the end {os.getloadavg()}')
    print(f'\nsurviving non-equivalent mutants ({len(survivors)}):')
    for m in survivors:
        print(f'  {m.module}:{m.line}  {m.change}  in  {m.source_line}'
              f'{"  (" + m.note + ")" if m.note else ""}')
    print(f'\nequivalent mutants ({len(equivalents)}):')
    for m, why, status in equivalents:
        print(f'  {m.module}:{m.line}  {m.change}  in  {m.source_line}  [{status}]: {why}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
