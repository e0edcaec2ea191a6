"""
The mutator and the fork server of test/benchmarks/mutation.py (see its docstring).

`find_mutants` makes the mutants of one module's syntax tree. `run_module` runs them:
a server process (forked from the caller, which has the third-party modules imported)
starts one pytest session over the module's tests, collects them once, and in its
run loop forks one child per mutant (two at a time). A mutant inside a function body
is put in place by swapping that function's code object (`func.__code__`) in the
child: nothing is imported or collected again, so a child costs its tests' time only.
A mutant of module-level code (constants, decorators, defaults, class bodies) runs
at import: its child drops the module and everything that imports it (by a static
import graph of the package and the tests), serves the mutated module through an
import hook and runs a nested pytest on the chosen tests.

Each child runs only the tests that execute the mutated lines (a traced baseline run
of the server's items records the lines and the CPU time of each test), cheapest
first, the tests that killed a mutant of the same line before all others, and stops
at the first failure. A child is killed (and the mutant counted 'timeout') when its
CPU time passes 3 x its tests' traced baseline CPU + 3 s, or its wall time 20 x + 60 s.
"""

import ast
import copy
import importlib
import importlib.abc
import importlib.util
import json
import os
from pathlib import Path
import select
import shutil
import signal
import sys
import tempfile
import time

BINOP_SWAP = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult,
              ast.Pow: ast.Mult, ast.FloorDiv: ast.Div, ast.Mod: ast.FloorDiv}
CMP_SWAP = {ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt,
            ast.Eq: ast.NotEq, ast.NotEq: ast.Eq, ast.Is: ast.IsNot, ast.IsNot: ast.Is,
            ast.In: ast.NotIn, ast.NotIn: ast.In}
SYMBOL = {ast.Add: '+', ast.Sub: '-', ast.Mult: '*', ast.Div: '/', ast.Pow: '**',
          ast.FloorDiv: '//', ast.Mod: '%', ast.Lt: '<', ast.LtE: '<=', ast.Gt: '>',
          ast.GtE: '>=', ast.Eq: '==', ast.NotEq: '!=', ast.Is: 'is', ast.IsNot: 'is not',
          ast.In: 'in', ast.NotIn: 'not in', ast.And: 'and', ast.Or: 'or'}
OURS = ('auv_docking', 'conftest', 'core_loops', 'ros_util', 'bag_fixtures')
TICK = os.sysconf('SC_CLK_TCK')


class Mutant:
    """One change of a module's tree: where, what, and the mutated tree."""

    def __init__(self, module, node, change, apply):
        self.module, self.line, self.change = module, node.lineno, change
        self.apply = apply  # tree -> mutated tree (works on a deep copy)
        self.status = None  # 'killed', 'timeout', 'survived'
        self.source_line = ''
        self.function = None  # qualname of the outermost function whose body holds it
        self.note, self.n_tests, self.killer = '', 0, None
        self.lines = set()

    def key(self):
        """Return the key of EQUIVALENT for this mutant."""
        return (self.module, self.source_line, self.change)


def _is_docstring(node, parents):
    p = parents.get(id(node))
    return (isinstance(p, ast.Expr) and isinstance(node, ast.Constant)
            and isinstance(node.value, str))


def _owners(tree):
    """Return {id(node): qualname of the outermost def whose body holds it}."""
    owner = {}

    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                q = prefix + child.name
                for b in child.body:
                    for x in ast.walk(b):
                        owner[id(x)] = q
            elif isinstance(child, ast.ClassDef):
                visit(child, prefix + child.name + '.')
    visit(tree, '')
    return owner


def _mutations(n):
    """Return [(change, fn or 'pass' or None)] for one node."""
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
        muts.append(('not dropped' if isinstance(n.op, ast.Not) else 'unary - dropped', None))
    elif isinstance(n, ast.Constant):
        v = n.value
        if isinstance(v, bool):
            muts.append((f'{v} -> {not v}', lambda x, ns: setattr(x, 'value', not x.value)))
        elif isinstance(v, (int, float)):
            new = (1 if v == 0 else v + 1) if isinstance(v, int) else \
                (1.0 if v == 0.0 else 2.0 * v)
            muts.append((f'{v!r} -> {new!r}', lambda x, ns, new=new: setattr(x, 'value', new)))
    if isinstance(n, (ast.Assign, ast.AugAssign, ast.Raise)) or (
            isinstance(n, ast.Expr) and isinstance(n.value, ast.Call)):
        muts.append(('statement -> pass', 'pass'))
    return muts


def find_mutants(module: str, src: str, only=None):
    """Return (tree, every Mutant of a module's source); only: function names to keep."""
    tree = ast.parse(src)
    lines = src.splitlines()
    # number the nodes in walk order: a mutant finds its node again in a copy by index
    nodes = list(ast.walk(tree))
    index = {id(n): i for i, n in enumerate(nodes)}
    parents, skip = {}, set()
    for n in nodes:
        for c in ast.iter_child_nodes(n):
            parents[id(c)] = n
        for attr in ('annotation', 'returns'):  # annotations: not code
            a = getattr(n, attr, None)
            if a is not None:
                skip.update(id(x) for x in ast.walk(a))
        if isinstance(n, ast.JoinedStr):  # f-strings: messages
            skip.update(id(x) for x in ast.walk(n))
    owner = _owners(tree)
    out = []

    def at(i, fn):
        def apply(tree):
            t = copy.deepcopy(tree)
            ns = list(ast.walk(t))
            fn(ns[i], ns)
            return ast.fix_missing_locations(t)
        return apply

    for n in nodes:
        if id(n) in skip or not hasattr(n, 'lineno') or _is_docstring(n, parents):
            continue
        if only is not None and owner.get(id(n), '').split('.')[-1] not in only:
            continue
        i = index[id(n)]
        for change, fn in _mutations(n):
            if fn is None:  # drop the unary operator: replace the node by its operand
                def fn(x, ns):
                    _replace(ns, x, x.operand)
            elif fn == 'pass':
                def fn(x, ns):
                    _replace(ns, x, ast.copy_location(ast.Pass(), x))
            m = Mutant(module, n, change, at(i, fn))
            m.source_line = lines[n.lineno - 1].strip()
            m.function = owner.get(id(n))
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


def code_of(code, qualname):
    """Return the code object of qualname among the constants of a module's code."""
    for c in code.co_consts:
        if hasattr(c, 'co_qualname'):
            if c.co_qualname == qualname:
                return c
            found = code_of(c, qualname)
            if found is not None:
                return found
    return None


def live_function(module, qualname):
    """Return the function object of qualname in a loaded module, or None."""
    obj = module
    for part in qualname.split('.'):
        d = getattr(obj, '__dict__', {})
        if part not in d:
            return None
        obj = d[part]
        if isinstance(obj, (staticmethod, classmethod)):
            obj = obj.__func__
        elif isinstance(obj, property):
            obj = obj.fget
    return obj if hasattr(obj, '__code__') else None


# ----- which modules import which (static): what a module-level mutant must reload ----

def _imports(path: Path, name: str, known):
    """Return the module names (of `known`) that the file imports anywhere."""
    tree = ast.parse(path.read_text())
    pkg = name.split('.')[:-1] if path.name != '__init__.py' else name.split('.')
    out = set()
    for n in ast.walk(tree):
        names = []
        if isinstance(n, ast.Import):
            names = [a.name for a in n.names]
        elif isinstance(n, ast.ImportFrom):
            base = n.module or ''
            if n.level:
                up = pkg[:len(pkg) - (n.level - 1)] if n.level > 1 else pkg
                base = '.'.join(up + ([base] if base else []))
            names = [base] + [f'{base}.{a.name}' for a in n.names]
        for m in names:
            while m:
                if m in known:
                    out.add(m)
                m = m.rpartition('.')[0]
    return out


def dependents(root: Path, target: str):
    """Return the modules of the package and test/ that import target, transitively."""
    files = {}
    for p in (root / 'auv_docking').rglob('*.py'):
        rel = p.relative_to(root).with_suffix('')
        parts = list(rel.parts)
        if parts[-1] == '__init__':
            parts = parts[:-1]
        files['.'.join(parts)] = p
    for p in (root / 'test').glob('*.py'):
        files[p.stem] = p
    rev = {}
    for name, p in files.items():
        for m in _imports(p, name, files):
            rev.setdefault(m, set()).add(name)
    out, todo = {target}, [target]
    while todo:
        for d in rev.get(todo.pop(), ()):
            if d not in out:
                out.add(d)
                todo.append(d)
    return out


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


# ----- the server: one pytest session per module, one fork per mutant ----------------

class _Trace:
    """Record the lines of one file that run (sys.settrace)."""

    def __init__(self, path):
        self.path, self.current = path, set()

    def __call__(self, frame, event, arg):
        if frame.f_code.co_filename != self.path:
            return None  # no line events for other files
        if event in ('line', 'call'):
            self.current.add(frame.f_lineno)
        return self


def _run_items(items, trace=None):
    """Run pytest items in order, stop at the first failure; return (failed id, info)."""
    from _pytest.runner import runtestprotocol
    info = {}
    for k, item in enumerate(items):
        nxt = items[k + 1] if k + 1 < len(items) else None
        t0 = time.process_time()
        if trace is not None:
            trace.current = set()
            sys.settrace(trace)
        try:
            reports = runtestprotocol(item, nextitem=nxt, log=False)
        finally:
            sys.settrace(None)
        info[item.nodeid] = (time.process_time() - t0,
                             sorted(trace.current) if trace is not None else [])
        if any(r.failed for r in reports):
            return item.nodeid, info
    return None, info


def _cpu(pid):
    """Return the CPU time [s] of a process so far (0 if gone)."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            fields = f.read().rpartition(')')[2].split()
        return (int(fields[11]) + int(fields[12])) / TICK
    except (OSError, IndexError, ValueError):
        return 0.0


class Server:
    """pytest plugin: in the run loop, the baseline and then one fork per mutant."""

    def __init__(self, spec, out, workers):
        self.spec, self.out, self.workers = spec, out, workers

    def send(self, **msg):
        os.write(self.out, (json.dumps(msg) + '\n').encode())

    def pytest_runtestloop(self, session):
        """Replace pytest's loop: nothing here runs a test in this process."""
        sp = self.spec
        items = {it.nodeid: it for it in session.items}
        base = self._fork(lambda: _run_items(list(items.values()), _Trace(sp['path'])))
        (failed, info), = [r for _, r in self._run([(None, base, 1e9, 1e9)])]
        if failed is not None or info is None:
            self.send(kind='baseline', ok=False, failed=failed)
            return True
        cpu = sum(c for c, _ in info.values())
        self.send(kind='baseline', ok=True, cpu=cpu, n=len(info))
        cover = {n: set(lines) for n, (_, lines) in info.items()}
        cost = {n: c for n, (c, _) in info.items()}
        killers = {}  # source line -> the tests that killed a mutant on it, newest first
        jobs = []
        for m in sp['mutants']:
            ids = [n for n in items if m['lines'] & cover[n]] if m['function'] else list(items)
            if not ids:
                self.send(kind='result', i=m['i'], status='survived', note='not run by any test',
                          dt=0.0, n=0)
                continue
            jobs.append((m, ids))
        pending = list(jobs)

        def order(m, ids):
            first = [n for n in killers.get(m['line'], []) if n in ids]
            return first + sorted((n for n in ids if n not in first), key=lambda n: cost[n])

        def start(m, ids):
            ids = order(m, ids)
            expect = sum(cost[n] for n in ids)
            if m['swap']:
                run = (lambda m=m, ids=ids: self._swap_run(m, [items[n] for n in ids]))
            else:
                run = (lambda m=m, ids=ids: self._import_run(m, ids))
                expect += 1.0
            return (m, ids), self._fork(run), 3.0 * expect + 3.0, 20.0 * expect + 60.0

        def starts():
            while pending:
                yield start(*pending.pop(0))
        for (m, ids), (failed, status, dt) in self._run(starts(), with_time=True):
            if failed:
                killers.setdefault(m['line'], [])
                if failed in killers[m['line']]:
                    killers[m['line']].remove(failed)
                killers[m['line']].insert(0, failed)
            self.send(kind='result', i=m['i'], status=status, dt=dt, n=len(ids),
                      killer=failed, note='')
        return True

    def _fork(self, fn):
        """Start fn() in a child that sends back its (failed id, info) as JSON."""
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(r)
            tmp = tempfile.mkdtemp(prefix=f'mutant-{os.getpid()}-')  # _reap finds it
            data = {'failed': '<crash>', 'info': None}
            try:
                devnull = os.open(os.devnull, os.O_WRONLY)
                os.dup2(devnull, 1)
                os.dup2(devnull, 2)
                self._session_tmp(tmp)
                failed, info = fn()
                data = {'failed': failed, 'info': info}
            except BaseException as e:  # noqa: B902 - the machinery failed: say so
                data = {'failed': f'<error {type(e).__name__}: {e}>'[:300], 'info': None}
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
            os.write(w, json.dumps(data).encode())
            os._exit(0)
        os.close(w)
        return pid, r

    def _session_tmp(self, tmp):
        """Give tmp_path and friends a folder of this child's own (removed at its end)."""
        cfg = self.session.config
        f = getattr(cfg, '_tmp_path_factory', None)
        if f is not None:
            f._given_basetemp = Path(tmp)
            f._basetemp = None

    def pytest_sessionstart(self, session):
        """Keep the session (the children need its config)."""
        self.session = session

    def _swap_run(self, m, items):
        fn = live_function(importlib.import_module(self.spec['modname']), m['function'])
        try:
            fn.__code__ = m['fcode']
        except (AttributeError, ValueError):  # not found, or its free variables differ
            return self._import_run(m, [it.nodeid for it in items])
        return _run_items(items)

    def _import_run(self, m, ids):
        for name in list(sys.modules):
            if name in self.spec['reload']:
                del sys.modules[name]
        sys.meta_path.insert(0, _Serve(self.spec['modname'], self.spec['path'], m['code']))
        # the mutant, then the test modules that import it: an error there kills it
        names = [self.spec['modname']] + [
            s for s in dict.fromkeys(Path(n.split('::')[0]).stem for n in ids)
            if s in self.spec['reload']]
        for name in names:
            try:
                importlib.import_module(name)
            except Exception as e:  # noqa: B902 - a mutant that cannot be imported is killed
                return f'<import of {name}: {type(e).__name__}>', None
        import pytest
        rc = pytest.main([*ids, '-x', '-q', '-s', '-p', 'no:cacheprovider', '-W', 'ignore'])
        rc = int(rc)  # 1: a test failed, 2: a test module did not import: killed
        if rc in (0, 1, 2):
            return (None if rc == 0 else f'<pytest exit {rc}>'), None
        return f'<error pytest exit {rc}>', None

    def _run(self, starts, with_time=False):
        """Run the children of an iterable of (tag, (pid, pipe), cpu limit, wall limit)."""
        starts, running = iter(starts), {}
        exhausted = False
        while True:
            while not exhausted and len(running) < self.workers:
                try:
                    tag, (pid, r), cpu_lim, wall_lim = next(starts)
                except StopIteration:
                    exhausted = True
                    break
                running[r] = (tag, pid, time.monotonic(), cpu_lim, wall_lim)
            if not running:
                return
            ready, _, _ = select.select(list(running), [], [], 0.2)
            for r in ready:
                tag, pid, t0, _, _ = running.pop(r)
                data = b''
                while True:
                    chunk = os.read(r, 1 << 16)
                    if not chunk:
                        break
                    data += chunk
                os.close(r)
                os.waitpid(pid, 0)
                d = json.loads(data) if data else {'failed': '<no answer>', 'info': None}
                dt = time.monotonic() - t0
                if with_time:
                    f = d['failed']
                    yield tag, (f, 'survived' if f is None else
                                'error' if f.startswith('<error') else 'killed', dt)
                else:
                    yield tag, (d['failed'], d['info'])
            now = time.monotonic()
            for r, (tag, pid, t0, cpu_lim, wall_lim) in list(running.items()):
                if _cpu(pid) > cpu_lim or now - t0 > wall_lim:
                    os.kill(pid, signal.SIGKILL)
                    os.waitpid(pid, 0)
                    for d in Path(tempfile.gettempdir()).glob(f'mutant-{pid}-*'):
                        shutil.rmtree(d, ignore_errors=True)  # its tmp_path folder
                    os.close(r)
                    del running[r]
                    if with_time:
                        yield tag, ('<timeout>', 'timeout', now - t0)
                    else:
                        yield tag, ('<timeout>', None)


def run_module(spec, tests, k, workers, on_result):
    """
    Run one module's mutants in a server process; call on_result(msg) per message.

    spec: modname, path, reload (module names), mutants (dicts: i, line, lines,
    function, swap, code).
    """
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(r)
        rc = 0
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 1)
            os.dup2(devnull, 2)
            import pytest
            args = [*tests, '-q', '-s', '-p', 'no:cacheprovider', '-W', 'ignore']
            if k:
                args += ['-k', k]
            pytest.main(args, plugins=[Server(spec, w, workers)])
        except BaseException:  # noqa: B902 - reported to the caller as a missing baseline
            rc = 1
        os._exit(rc)
    os.close(w)
    buf = b''
    while True:
        chunk = os.read(r, 1 << 16)
        if not chunk:
            break
        buf += chunk
        while b'\n' in buf:
            line, buf = buf.split(b'\n', 1)
            on_result(json.loads(line))
    os.close(r)
    os.waitpid(pid, 0)
