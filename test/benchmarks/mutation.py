"""
Mutation testing of the safety-critical modules with the fast non-ROS tests (#17).

    nice -n 10 .venv/bin/python test/benchmarks/mutation.py [--module NAME] [--list]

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

Docstrings, strings, f-strings and annotations are left alone. The parent process
imports the heavy third-party modules once (numpy, numba, hypothesis, pytest, rclpy,
rosbags); each mutant runs in a fork, which drops auv_docking and the test modules,
installs an import hook that serves the mutated module from the mutated tree, and
runs the module's tests with `pytest -x` (property tests under the 'mutation'
hypothesis profile of test/conftest.py: no shrinking). A mutant is killed when a test
fails (or it times out); it survives when all pass. @jitable functions run as Python
here: the tests chosen do not use the numba batch kernel.

Equivalent mutants (no input can tell them from the original) are listed in
EQUIVALENT with the reason, keyed by (module, the original source line, the change),
so that they survive refactors that move lines. The score is killed / (mutants -
equivalent) per module; the survivors that are not equivalent are printed.
"""

import argparse
import ast
import copy
import importlib.abc
import importlib.util
import json
import os
from pathlib import Path
import select
import signal
import sys
import time

ROOT = Path(__file__).resolve().parents[2]
TEST = ROOT / 'test'

# module -> (its file, the fast non-ROS tests that cover it, pytest -k or None)
SAFETY = 'test/test_safety_core.py'
ROBUST = 'test/test_robustness_core.py'
MODULES = {
    'runtime': ('auv_docking/core/runtime.py', [SAFETY, ROBUST],
                'not qos and not replay and not recorder and not invalid_parameter and not '
                'real_usbl and not blackout and not propagation and not delayed'),
    'fixes': ('auv_docking/core/fixes.py', [SAFETY, ROBUST],
              'not qos and not replay and not recorder and not invalid_parameter and not '
              'real_usbl and not blackout and not supervisor and not filter and not '
              'saturation'),
    'actuation': ('auv_docking/core/actuation.py', [SAFETY, ROBUST],
                  'saturation or filter or numerical or every_command'),
    'supervisor': ('auv_docking/core/supervisor.py', [SAFETY, ROBUST],
                   'supervisor or overshoot or each_bad_input or stale or every_command'),
    'usbl': ('auv_docking/core/usbl.py',
             [SAFETY, 'test/test_core_usbl.py', 'test/test_observer.py'],
             'current or overshoot_geometry or station_vectors or round_trip or suite or '
             'noise_is or rates_are or decay or discrete or one_rate or zero_rate'),
    'observer': ('auv_docking/core/observer.py', ['test/test_observer.py'],
                 'rates_are or decay or discrete or start_gain or zero_rate or one_rate or '
                 'restarts or side_follows or validated or wrap'),
    'qosmap': ('auv_docking/bags/qosmap.py', [SAFETY], 'qos or replay or recorder'),
    'psimssb': ('auv_docking/drivers/psimssb.py',
                ['test/test_usbl_parsers.py', 'test/test_usbl_body_fixes.py'], None),
    'usbllong': ('auv_docking/drivers/usbllong.py',
                 ['test/test_usbl_parsers.py', 'test/test_usbl_body_fixes.py'], None),
}

PRELOAD = ('numpy', 'numba', 'numba.extending', 'hypothesis', 'hypothesis.strategies',
           'pytest', 'yaml', 'rclpy', 'rclpy.qos', 'rclpy.serialization', 'rosbags.interfaces',
           'rosbags.typesys', 'scipy', 'matplotlib')

# (module, original source line stripped, change) -> why no input can kill it
EQUIVALENT = {
    ('supervisor', '@dataclass(frozen=True)', 'True -> False'):
        'frozen only makes an assignment to a field raise; no code assigns to a '
        'SupervisorState field (every change is a dataclasses.replace)',
    ('runtime', '@dataclass(frozen=True)', 'True -> False'):
        'frozen only makes an assignment to a field raise; no code assigns to a '
        'StepResult field',
    ('runtime', 'if len(f) > 1:', '> -> >='):
        'de-duplicating a list of one fault leaves it as it is',
    ('fixes', '@dataclass(frozen=True)', 'True -> False'):
        'frozen only makes an assignment to a field raise; no code assigns to a Track '
        'field (a new Track is made instead)',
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
}

BINOP_SWAP = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult,
              ast.Pow: ast.Mult, ast.FloorDiv: ast.Div, ast.Mod: ast.FloorDiv}
CMP_SWAP = {ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt,
            ast.Eq: ast.NotEq, ast.NotEq: ast.Eq, ast.Is: ast.IsNot, ast.IsNot: ast.Is,
            ast.In: ast.NotIn, ast.NotIn: ast.In}
SYMBOL = {ast.Add: '+', ast.Sub: '-', ast.Mult: '*', ast.Div: '/', ast.Pow: '**',
          ast.FloorDiv: '//', ast.Mod: '%', ast.Lt: '<', ast.LtE: '<=', ast.Gt: '>',
          ast.GtE: '>=', ast.Eq: '==', ast.NotEq: '!=', ast.Is: 'is', ast.IsNot: 'is not',
          ast.In: 'in', ast.NotIn: 'not in', ast.And: 'and', ast.Or: 'or'}


class Mutant:
    """One change of a module's tree: where, what, and the mutated tree."""

    def __init__(self, module, node, change, apply):
        self.module, self.line, self.change = module, node.lineno, change
        self.apply = apply  # tree -> mutated tree (works on a deep copy)
        self.status = None  # 'killed', 'timeout', 'survived'
        self.source_line = ''
        self.in_function = False  # module-level code runs at import: every test
        self.note, self.n_tests = '', 0

    def key(self):
        """Return the key of EQUIVALENT for this mutant."""
        return (self.module, self.source_line, self.change)


def _is_docstring(node, parents):
    p = parents.get(id(node))
    return (isinstance(p, ast.Expr) and isinstance(node, ast.Constant)
            and isinstance(node.value, str))


def find_mutants(module: str, src: str):
    """Return every Mutant of a module's source."""
    tree = ast.parse(src)
    lines = src.splitlines()
    # number the nodes in walk order: a mutant finds its node again in a copy by index
    nodes = list(ast.walk(tree))
    index = {id(n): i for i, n in enumerate(nodes)}
    parents = {}
    skip = set()
    for n in nodes:
        for c in ast.iter_child_nodes(n):
            parents[id(c)] = n
        for attr in ('annotation', 'returns'):  # annotations: not code
            a = getattr(n, attr, None)
            if a is not None:
                skip.update(id(x) for x in ast.walk(a))
        if isinstance(n, ast.JoinedStr):  # f-strings: messages
            skip.update(id(x) for x in ast.walk(n))
    in_body = set()  # nodes inside a function body (run when called, not at import)
    for n in nodes:
        if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            for b in (n.body if isinstance(n.body, list) else [n.body]):
                in_body.update(id(x) for x in ast.walk(b))
    out = []

    def at(i):
        """Return apply(tree): replace node i via fn(node) -> new node or in place."""
        def make(fn):
            def apply(tree):
                t = copy.deepcopy(tree)
                ns = list(ast.walk(t))
                fn(ns[i], ns)
                return ast.fix_missing_locations(t)
            return apply
        return make

    for n in nodes:
        if id(n) in skip or not hasattr(n, 'lineno'):
            continue
        i = index[id(n)]
        muts = []
        if isinstance(n, ast.BinOp) and type(n.op) in BINOP_SWAP:
            new = BINOP_SWAP[type(n.op)]
            muts.append((f'{SYMBOL[type(n.op)]} -> {SYMBOL[new]}',
                         lambda x, ns, new=new: setattr(x, 'op', new())))
        elif isinstance(n, ast.Compare):
            for k, op in enumerate(n.ops):
                new = CMP_SWAP[type(op)]
                muts.append((f'{SYMBOL[type(op)]} -> {SYMBOL[new]}',
                             lambda x, ns, k=k, new=new: x.ops.__setitem__(k, new())))
        elif isinstance(n, ast.BoolOp):
            new = ast.Or if isinstance(n.op, ast.And) else ast.And
            muts.append((f'{SYMBOL[type(n.op)]} -> {SYMBOL[new]}',
                         lambda x, ns, new=new: setattr(x, 'op', new())))
        elif isinstance(n, ast.UnaryOp) and isinstance(n.op, (ast.Not, ast.USub)):
            what = 'not' if isinstance(n.op, ast.Not) else 'unary -'
            muts.append((f'{what} dropped', None))
        elif isinstance(n, ast.Constant) and not _is_docstring(n, parents):
            v = n.value
            if isinstance(v, bool):
                muts.append((f'{v} -> {not v}', lambda x, ns: setattr(x, 'value', not x.value)))
            elif isinstance(v, (int, float)):
                new = (1 if v == 0 else v + 1) if isinstance(v, int) else \
                    (1.0 if v == 0.0 else 2.0 * v)
                muts.append((f'{v!r} -> {new!r}',
                             lambda x, ns, new=new: setattr(x, 'value', new)))
        if isinstance(n, (ast.Assign, ast.AugAssign, ast.Raise)) or (
                isinstance(n, ast.Expr) and isinstance(n.value, ast.Call)):
            muts.append(('statement -> pass', 'pass'))
        for change, fn in muts:
            if fn is None:  # drop the unary operator: replace the node by its operand
                def fn(x, ns, i=i):
                    _replace(ns, x, x.operand)
            elif fn == 'pass':
                def fn(x, ns):
                    _replace(ns, x, ast.copy_location(ast.Pass(), x))
            m = Mutant(module, n, change, at(i)(fn))
            m.source_line = lines[n.lineno - 1].strip()
            m.in_function = id(n) in in_body
            m.lines = set(range(n.lineno, (n.end_lineno or n.lineno) + 1))
            out.append(m)
    return tree, out


def _replace(nodes, old, new):
    """Put new where old is in its parent (a field or a list field)."""
    for p in nodes:
        for field, value in ast.iter_fields(p):
            if value is old:
                setattr(p, field, new)
                return
            if isinstance(value, list):
                for k, v in enumerate(value):
                    if v is old:
                        value[k] = new
                        return
    raise RuntimeError('node not found')  # pragma: no cover


class _Serve(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Import hook: serve one module from a code object (the mutant)."""

    def __init__(self, name, path, code):
        self.name, self.path, self.code = name, path, code

    def find_spec(self, fullname, path, target=None):
        if fullname != self.name:
            return None
        return importlib.util.spec_from_loader(fullname, self, origin=self.path)

    def create_module(self, spec):
        return None

    def exec_module(self, module):
        module.__file__ = self.path
        exec(self.code, module.__dict__)


OURS = ('auv_docking', 'conftest', 'core_loops', 'ros_util', 'bag_fixtures')


class _Coverage:
    """pytest plugin: the lines of one file that each test executes (sys.settrace)."""

    def __init__(self, path):
        self.path, self.lines, self.current = path, {}, None

    def _trace(self, frame, event, arg):
        if frame.f_code.co_filename != self.path:
            return None  # no line events for other files
        if event in ('line', 'call'):
            self.current.add(frame.f_lineno)
        return self._trace

    def pytest_runtest_call(self, item):
        self.current = self.lines.setdefault(item.nodeid, set())
        sys.settrace(self._trace)

    def pytest_runtest_teardown(self, item):
        sys.settrace(None)


def spawn(tests, k, modname=None, path=None, code=None, cover=None):
    """
    Start the tests in a fork (with the mutant served if given); return (pid, pipe).

    cover: a file path whose lines each test executes are sent back (the baseline run).
    """
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # child
        os.close(r)
        out = b''
        try:
            for name in list(sys.modules):
                if name.split('.')[0] in OURS or name.startswith('test_'):
                    del sys.modules[name]
            if code is not None:
                sys.meta_path.insert(0, _Serve(modname, path, code))
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)
            os.dup2(devnull, 2)
            import pytest
            args = [*tests, '-x', '-q', '-p', 'no:cacheprovider', '-p', 'no:cov',
                    '-p', 'no:rerunfailures', '-p', 'no:repeat', '-W', 'ignore']
            if k:
                args += ['-k', k]
            plugins = [_Coverage(cover)] if cover else []
            rc = pytest.main(args, plugins=plugins)
            if cover:
                out = json.dumps({n: sorted(v) for n, v in plugins[0].lines.items()}).encode()
        except BaseException:  # noqa: B902 - an import error of the mutant kills it
            rc = 99
        os.write(w, bytes([min(int(rc), 255)]) + out)
        os._exit(0)
    os.close(w)
    return pid, r


def run_all(jobs, workers, timeout, on_done=None):
    """
    Run jobs [(key, spawn args)] with up to `workers` forks at a time.

    Return {key: (status, seconds)}: 'survived' (the tests passed), 'killed' (a test
    failed or the mutant did not import) or 'timeout' (killed after timeout seconds).
    """
    pending, running, done = list(jobs), {}, {}
    extra = run_all.extra = {}
    while pending or running:
        while pending and len(running) < workers:
            key, a = pending.pop(0)
            pid, r = spawn(*a)
            running[r] = (key, pid, time.monotonic())
        now = time.monotonic()
        wait = max(0.0, min(t0 + timeout - now for _, _, t0 in running.values()))
        ready, _, _ = select.select(list(running), [], [], wait)
        for r in ready:
            key, pid, t0 = running.pop(r)
            data = b''
            while True:
                chunk = os.read(r, 1 << 16)
                if not chunk:
                    break
                data += chunk
            os.close(r)
            os.waitpid(pid, 0)
            rc = data[0] if data else 98
            done[key] = ('survived' if rc == 0 else 'killed', time.monotonic() - t0)
            extra[key] = data[1:]
            if on_done:
                on_done(key, *done[key])
        now = time.monotonic()
        for r, (key, pid, t0) in list(running.items()):
            if now - t0 > timeout:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                os.close(r)
                del running[r]
                done[key] = ('timeout', now - t0)
                if on_done:
                    on_done(key, *done[key])
    return done


def mutate_module(name, workers=2, verbose=True):
    """Run every mutant of one module; return (mutants, baseline seconds)."""
    rel, tests, k = MODULES[name]
    path = str(ROOT / rel)
    modname = rel[:-3].replace('/', '.')
    src = Path(path).read_text()
    tree, mutants = find_mutants(name, src)
    tests = [str(ROOT / t) for t in tests]
    (status, base), = run_all([(0, (tests, k, None, None, None, path))], 1, 900.0).values()
    if status != 'survived':
        raise SystemExit(f'{name}: the tests fail on the unmutated code ({status})')
    cover = json.loads(run_all.extra[0])  # test node id -> lines of the module it runs
    order = list(cover)  # as collected: the targeted test files first
    jobs = []
    for i, m in enumerate(mutants):
        try:
            code = compile(m.apply(tree), path, 'exec')
        except (SyntaxError, ValueError, TypeError):
            m.status = 'killed'  # does not compile: cannot ship
            continue
        # the tests that run the mutated line (all of them for module-level code, which
        # runs at import, before any test)
        ids = [n for n in order if m.lines & set(cover[n])] if m.in_function else order
        if not ids:
            m.status = 'survived'  # no test runs it
            m.note = 'not run by any test'
            continue
        m.n_tests = len(ids)
        jobs.append((i, ([str(ROOT / n) for n in ids], None, modname, path, code)))

    def done(i, status, dt):
        m = mutants[i]
        m.status = status
        if verbose:
            print(f'  {name}:{m.line} {m.change:<22} {m.status:<8} {dt:5.1f} s  '
                  f'{m.source_line[:60]}', file=sys.stderr, flush=True)
    if verbose:
        print(f'{name}: {len(mutants)} mutants, tests {base:.1f} s unmutated',
              file=sys.stderr, flush=True)
    run_all(jobs, workers, max(30.0, 4.0 * base), done)
    return mutants, base


def main(argv=None):
    """Run the mutation campaign and print the score table."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--module', action='append', choices=sorted(MODULES),
                    help='only these modules (repeatable); default all')
    ap.add_argument('--list', action='store_true', help='list the mutants, run nothing')
    ap.add_argument('--quiet', action='store_true', help='no line per mutant on stderr')
    ap.add_argument('--workers', type=int, default=2, help='mutants run at a time (2)')
    args = ap.parse_args(argv)
    os.environ['HYPOTHESIS_PROFILE'] = 'mutation'
    os.environ.setdefault('ROS_LOG_DIR', '/tmp/roslog_mutation')
    sys.path.insert(0, str(TEST))
    sys.path.insert(0, str(ROOT))
    os.chdir(ROOT)
    names = args.module or list(MODULES)
    if args.list:
        for name in names:
            _, ms = find_mutants(name, (ROOT / MODULES[name][0]).read_text())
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
        t0 = time.monotonic()
        ms, base = mutate_module(name, args.workers, verbose=not args.quiet)
        eq = [m for m in ms if m.key() in EQUIVALENT]
        for m in eq:
            equivalents.append((m, EQUIVALENT[m.key()], m.status))
        live = [m for m in ms if m.key() not in EQUIVALENT]
        killed = sum(m.status in ('killed', 'timeout') for m in live)
        survivors += [m for m in live if m.status == 'survived']
        score = 100.0 * killed / len(live) if live else 100.0
        rows.append((name, len(ms), len(eq), killed, len(live) - killed, score,
                     time.monotonic() - t0, base))
        print(f'# done {name}: {killed}/{len(live)} killed ({score:.1f}%), {len(eq)} '
              f'equivalent, {time.monotonic() - t0:.0f} s', flush=True)
        for m in live:
            if m.status == 'survived':
                print(f'#   survived {m.module}:{m.line} {m.change} in {m.source_line}'
                      f'{" (" + m.note + ")" if m.note else ""}', flush=True)
    print('\nmutation score per module (killed / non-equivalent mutants)')
    print(f'{"module":<11} {"mutants":>7} {"equiv":>5} {"killed":>6} {"survived":>8} '
          f'{"score":>7} {"time":>7} {"tests":>6}')
    for name, n, ne, kl, sv, score, dt, base in rows:
        print(f'{name:<11} {n:>7} {ne:>5} {kl:>6} {sv:>8} {score:>6.1f}% {dt:>6.0f}s '
              f'{base:>5.1f}s')
    print(f'total {time.monotonic() - t_all:.0f} s')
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
