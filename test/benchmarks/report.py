"""
Write docs/benchmarks.md: run the benchmark set, each against a baseline measured in the same run.

    python test/benchmarks/report.py            # every benchmark, full size
    python test/benchmarks/report.py --quick    # the quick ones; the others from stored results
    python test/benchmarks/report.py --stored   # no benchmark run: the table from stored results
    python test/benchmarks/report.py --only paper_command --only campaign

Each benchmark is a script of test/benchmarks/ run with `--json` (and `--quick`): its
last stdout line is one JSON object {"rows": [...]}, each row with key, label, value,
unit, baseline, baseline_label, better ("lower", "higher", or null: a baseline that
is a reference, never flagged), target, met and detail.
A benchmark that compares trees gets `--other TREE`: the baseline commit, pinned in
BASELINES, checked out by this script into a temporary worktree (with its own venv
where the benchmark starts the tree's console scripts), removed at the end. Others
compare against a baseline of their own inside the same run (one file against split
files, the paper's gains against tuned ones).

Every run's output is stored in test/benchmarks/results/KEY.json; --quick and --stored
take the rows of the benchmarks they do not run from there, and the table marks them.
A row whose ratio is more than REGRESSION worse than its baseline is flagged.
"""

import argparse
from dataclasses import dataclass, field
import datetime
import json
import math
import os
from pathlib import Path
import platform
import shutil
import subprocess
import sys
import tempfile
import time

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
RESULTS = HERE / 'results'
OUT = ROOT / 'docs' / 'benchmarks.md'
README = ROOT / 'README.md'
# The README's "Results at a glance": these rows, written between the two markers.
README_ROWS = ('docking_sim_paper_wall', 'node_graph_inprocess_cpu_per_step',
               'node_graph_processes_cpu_per_step', 'campaign_cpu', 'identical_all',
               'tune_sirene_vs_paper', 'fault_campaign_behaved', 'forged_udp_60s')
README_BEGIN = '<!-- results: written by test/benchmarks/report.py -->'
README_END = '<!-- end of results -->'
REGRESSION = 0.10  # a ratio more than 10 % worse than the baseline is flagged
# the first of the 4 DDS domain ids the ROS benchmarks use (AUV_DOCKING_BENCH_DOMAIN)
DOMAIN = int(os.environ.get('AUV_DOCKING_BENCH_DOMAIN', '90'))

# Baseline trees, pinned: name -> (commit, what it is).
BASELINES = {
    'reference': ('0349a387d5dc834bb7c96089510bd5f4014be293',
                  'the tree of 2026-12-13, the speed reference of the package'),
    'v0.1': ('2fbf603b08e9c1d50a2780be20b76b5a53504164',
             'the last tree before 0.2 (2026-12-24)'),
}


@dataclass(frozen=True)
class Bench:
    """One benchmark script: its arguments, full and quick, and the tree it compares with."""

    key: str
    area: str
    script: str
    args: tuple = ()
    quick_args: tuple | None = None  # None: not run by --quick (stored result used)
    baseline: str | None = None  # a BASELINES name: run with --other TREE
    venv: bool = False  # the baseline tree needs its own venv (console scripts, nodes)
    timeout: float = 3600.0  # [s]
    pass_quick: bool = field(default=True)  # add --quick to quick_args


BENCHES = (
    Bench('paper_run', 'Offline simulation', 'bench_sim.py', ('--repeat', '10'), (),
          baseline='reference', venv=True, timeout=1200.0),
    Bench('node_graph', 'Node graph', 'bench_scenario_ab.py',
          ('--domain', '{domain}', '--repeat', '5'),
          ('--domain', '{domain}', '--modes', 'inprocess'), baseline='reference', venv=True),
    Bench('node_graph_instructions', 'Node graph', 'bench_scenario_ab.py',
          ('--domain', '{domain}', '--instructions'), None, baseline='reference', venv=True),
    Bench('campaign', 'Campaigns', 'bench_campaign_ab.py', (), (), baseline='v0.1'),
    Bench('identical', 'Offline simulation', 'bench_identical.py', (), (), baseline='v0.1',
          timeout=1800.0),
    Bench('tune', 'Your vehicle', 'bench_tune.py', (), (), timeout=7200.0),
    Bench('model_error', 'Your vehicle', 'bench_model_error.py',
          ('--plot', 'docs/model_error.png'), ()),
    Bench('fault_campaign', 'Trust', 'fault_campaign.py', (), ()),
    Bench('forged', 'Trust', 'forged_fixes_60s.py', ('--publisher',), ('--publisher',)),
    Bench('gate', 'Trust', 'gate_compare.py', ()),
    Bench('bags_split', 'Bags', 'bench_bags_split.py', (), ()),
    Bench('bags_big', 'Bags', 'bench_bags.py', ('big',)),
    Bench('bags_kill_record', 'Bags', 'bench_bags.py', ('kill-record', '--domain', '{domain}'),
          ('kill-record', '--domain', '{domain}')),
    Bench('bags_kill_scenario', 'Bags', 'bench_bags.py',
          ('kill-scenario', '--domain', '{domain}')),
    Bench('bags_processes', 'Bags', 'bench_bags.py', ('processes', '--domain', '{domain}')),
)


def git(*args, cwd=ROOT) -> str:
    """Return the stripped stdout of a git command in the repository."""
    return subprocess.run(['git', *args], cwd=cwd, check=True, capture_output=True,
                          text=True).stdout.strip()


class Trees:
    """Baseline trees checked out into temporary worktrees, set up on first use."""

    def __init__(self, keep: bool):
        """Make the holder; keep: leave the worktrees (and venvs) for a later run."""
        self.keep = keep
        self.base = Path(os.environ.get('AUV_DOCKING_BENCH_TREES') or
                         tempfile.mkdtemp(prefix='auv_docking_bench_'))
        self.made = {}

    def get(self, name: str, venv: bool) -> Path:
        """Return the worktree of a baseline (with its venv when asked)."""
        commit, _ = BASELINES[name]
        path = self.base / commit[:12]
        if not (path / '.git').exists():
            print(f'report: checking out {commit[:12]} into {path}', file=sys.stderr)
            git('worktree', 'add', '--detach', str(path), commit)
        self.made[name] = path
        if venv and not (path / '.venv' / 'bin' / 'python').exists():
            print(f'report: setting up the venv of {path}', file=sys.stderr)
            subprocess.run(['bash', 'scripts/setup.sh'], cwd=path, check=True,
                           stdout=subprocess.DEVNULL)
        return path

    def close(self):
        """Remove the worktrees made (unless kept)."""
        if self.keep:
            return
        for path in self.made.values():
            subprocess.run(['git', 'worktree', 'remove', '--force', str(path)], cwd=ROOT,
                           capture_output=True)
        shutil.rmtree(self.base, ignore_errors=True)


def bench_env(log_dir: str) -> dict:
    """Return the environment of a benchmark: local DDS, a domain of its own, logs apart."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_LOG_DIR=log_dir)
    env['ROS_DOMAIN_ID'] = str(DOMAIN)
    env['AUV_DOCKING_TEST_DOMAINS'] = f'{DOMAIN}-{DOMAIN + 7}'  # the fault campaign's graphs
    return env


def run_bench(b: Bench, quick: bool, trees: Trees, log_dir: str) -> dict:
    """Run one benchmark; return its stored record (rows, command, seconds, or error)."""
    args = [a.replace('{domain}', str(DOMAIN)) for a in (b.quick_args if quick else b.args)]
    if quick and b.pass_quick:
        args.insert(0, '--quick')
    other = ''
    if b.baseline:
        other = str(trees.get(b.baseline, b.venv))
        args = ['--other', other, *args]
    cmd = [sys.executable, str(HERE / b.script), '--json', *args]  # options before a --
    shown = ' '.join(['python', f'test/benchmarks/{b.script}',
                      *['BASELINE' if other and x == other else x for x in args]])
    print(f'report: {b.key}: {shown}', file=sys.stderr, flush=True)
    t0 = time.perf_counter()
    try:
        out = subprocess.run(cmd, cwd=ROOT, env=bench_env(log_dir), capture_output=True,
                             text=True, timeout=b.timeout)
    except subprocess.TimeoutExpired:
        return {'command': shown, 'error': f'timed out after {b.timeout:.0f} s'}
    seconds = time.perf_counter() - t0
    record = {'command': shown, 'seconds': round(seconds, 1), 'quick': quick,
              'baseline': b.baseline}
    try:
        record['rows'] = json.loads(out.stdout.strip().splitlines()[-1])['rows']
        for row in record['rows']:  # the tree's temporary path shown as its name
            label = row.get('baseline_label') or ''
            if other and other in label:
                row['baseline_label'] = label.replace(other, f'`{b.baseline}` tree')
    except (IndexError, ValueError, KeyError, TypeError):
        tail = (out.stderr.strip().splitlines() or ['no output'])[-1]
        record['error'] = f'exit {out.returncode}: {tail[:200]}'
    return record


def ratio(row) -> float | None:
    """Return value / baseline, or None when there is no baseline."""
    v, b = row.get('value'), row.get('baseline')
    if v is None or b is None or not b:
        return None
    return v / b


def regressed(row) -> bool:
    """Tell whether the row is more than REGRESSION worse than its baseline."""
    r = ratio(row)
    if r is None or row.get('better', 'lower') is None:  # None: a reference, never flagged
        return False
    return r > 1.0 + REGRESSION if row.get('better', 'lower') == 'lower' \
        else r < 1.0 / (1.0 + REGRESSION)


def baseline_of(b: Bench, row) -> str:
    """Return what the row's baseline is: its own label, the pinned tree, or the same run."""
    return row.get('baseline_label') or (f'`{b.baseline}` tree' if b.baseline else 'same run')


def fmt(x, unit: str = '') -> str:
    """Return a number with about 3 significant digits and its unit."""
    if x is None:
        return '–'
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    a = abs(x)
    text = (f'{x:,.0f}' if a >= 1000 else f'{x:.1f}' if a >= 100 else f'{x:.2f}' if a >= 10
            else f'{x:.3f}' if a >= 0.01 or a == 0 else f'{x:.2e}')
    if isinstance(x, int) or (float(x).is_integer() and a >= 1000):
        text = f'{int(x):,}'
    return f'{text} {unit}'.strip()


def machine() -> str:
    """Return one line describing the machine."""
    model = ''
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    return (f'{os.cpu_count()} cores{", " + model if model else ""}, '
            f'{platform.system()} {platform.machine()}, Python {platform.python_version()}')


def table(records: dict, ran: set) -> list:
    """Return the lines of the results table."""
    lines = ['| area | benchmark | this tree | baseline | ratio | target | command |',
             '|---|---|---|---|---|---|---|']
    for b in BENCHES:
        rec = records.get(b.key)
        if rec is None:
            continue
        mark = '' if b.key in ran else ' †'
        cmd = f'`{rec["command"]}`'
        if 'error' in rec:
            lines.append(f'| {b.area} | {b.key}{mark} | **failed**: {rec["error"]} | – | – '
                         f'| – | {cmd} |')
            continue
        for row in rec['rows']:
            r = ratio(row)
            rtext = '–' if r is None else f'{r:.2f}x'
            if regressed(row):  # against a tree a regression; else a worse alternative
                rtext = f'**{rtext} {"regressed" if b.baseline else "worse"}**'
            base = fmt(row.get('baseline'), row.get('unit', ''))
            if row.get('baseline') is not None:
                base += f' ({baseline_of(b, row)})'
            target = row.get('target') or '–'
            if row.get('met') is not None:
                target += ': met' if row['met'] else ': **not met**'
            value = fmt(row.get('value'), row.get('unit', ''))
            detail = row.get('detail')
            label = row.get('label', row['key']) + mark
            lines.append(f'| {b.area} | {label} | {value}{"<br>" + detail if detail else ""} '
                         f'| {base} | {rtext} | {target} | {cmd} |')
    return lines


def readme_table(records: dict) -> list:
    """Return the lines of the README's results table (README_ROWS found in records)."""
    rows = {row['key']: (b, row) for b in BENCHES for row in records.get(b.key, {}).get(
        'rows', ())}
    lines = ['| benchmark | this tree | against its baseline | target |', '|---|---|---|---|']
    for key in README_ROWS:
        if key not in rows:
            continue
        b, row = rows[key]
        r = ratio(row)
        base = '–'
        if r is not None:
            base = f'{r:.2f}x ({baseline_of(b, row)})'
        met = '–' if row.get('met') is None else 'met' if row['met'] else '**not met**'
        lines.append(f'| {row.get("label", key)} | {fmt(row.get("value"), row.get("unit", ""))} '
                     f'| {base} | {met} |')
    return lines


def write_readme(records: dict):
    """Rewrite the README's results table between README_BEGIN and README_END."""
    text = README.read_text()
    head, sep, rest = text.partition(README_BEGIN)
    _, sep2, tail = rest.partition(README_END)
    if not sep or not sep2:
        print(f'report: {README} has no results markers; not written', file=sys.stderr)
        return
    lines = [head + README_BEGIN, *readme_table(records), README_END + tail]
    README.write_text('\n'.join(lines))


def stored() -> dict:
    """Return {benchmark key: its stored record} from RESULTS (the benchmarks that have one)."""
    return {b.key: json.loads(p.read_text()) for b in BENCHES
            if (p := RESULTS / f'{b.key}.json').exists()}


def write(records: dict, ran: set):
    """Write docs/benchmarks.md from the records."""
    commit = git('rev-parse', '--short=12', 'HEAD')
    dirty = ' (with uncommitted changes)' if git('status', '--porcelain', '--untracked-files=no') \
        else ''
    today = datetime.date.today().isoformat()
    lines = [
        '# Benchmarks', '',
        'Written by `python test/benchmarks/report.py` (do not edit by hand) on '
        f'{today}, at commit {commit}{dirty}, on {machine()}.', '',
        'Each figure is measured on this tree and, in the same run, on a baseline: a pinned '
        "tree checked out into a temporary worktree, or a baseline of the benchmark's own "
        'named in the row. The ratio is this tree over the baseline; a ratio more than '
        f'{REGRESSION:.0%} the worse way is flagged: **regressed** against a tree, **worse** '
        'against an alternative of the same run. Timings on a shared '
        'machine vary from run to run; only the ratios of one run are compared. Figures '
        'are minima over repeats unless the row says otherwise.', '',
        'Baseline trees:', '']
    for name, (sha, what) in BASELINES.items():
        lines.append(f'- `{name}`: {sha[:12]}, {what}.')
    lines += ['']
    if ran != {b.key for b in BENCHES if b.key in records}:
        lines += ['Rows marked † were not run this time (`--only` or `--stored`): they '
                  'are the stored result of an earlier run, whose command (with `--quick` '
                  'where it was quick) the row gives.', '']
    lines += table(records, ran)
    lines += ['', 'To reproduce one row, run its command from the repository root in a '
              'set-up venv (`bash scripts/setup.sh`, `source scripts/env.sh`); '
              '`BASELINE` is a worktree of the baseline commit (`git worktree add --detach '
              '/tmp/base COMMIT`, then `bash scripts/setup.sh` in it).', '']
    OUT.write_text('\n'.join(lines))
    write_readme(records)
    print(f'report: wrote {OUT}', file=sys.stderr)


def main():
    """Run the benchmarks asked for and write docs/benchmarks.md."""
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    how = p.add_mutually_exclusive_group()
    how.add_argument('--quick', action='store_true', help='run the quick benchmarks only')
    how.add_argument('--stored', action='store_true', help='run nothing: stored results')
    p.add_argument('--only', action='append', metavar='KEY',
                   help='run this benchmark only (repeatable): '
                        + ', '.join(b.key for b in BENCHES))
    p.add_argument('--keep-trees', action='store_true',
                   help='keep the baseline worktrees (AUV_DOCKING_BENCH_TREES names a folder '
                        'to keep and reuse them in)')
    a = p.parse_args()
    unknown = set(a.only or ()) - {b.key for b in BENCHES}
    if unknown:
        p.error(f'unknown benchmark {", ".join(sorted(unknown))}')
    RESULTS.mkdir(exist_ok=True)
    sys.path.insert(0, str(ROOT))
    from auv_docking.interrupt import Interrupted, raise_on_signals
    raise_on_signals()  # SIGTERM too ends in the finally: worktrees and log folder go
    records = stored()
    ran = set()
    todo = [] if a.stored else [b for b in BENCHES if (not a.only or b.key in a.only)
                                and (not a.quick or b.quick_args is not None)]
    trees = Trees(keep=a.keep_trees or bool(os.environ.get('AUV_DOCKING_BENCH_TREES')))
    log_dir = tempfile.mkdtemp(prefix='auv_docking_bench_log_')
    t0 = time.perf_counter()
    try:
        for b in todo:
            rec = run_bench(b, a.quick, trees, log_dir)
            records[b.key] = rec
            ran.add(b.key)
            (RESULTS / f'{b.key}.json').write_text(json.dumps(rec, indent=1) + '\n')
            print(f'report: {b.key}: {rec.get("error") or "ok"} '
                  f'({rec.get("seconds", "?")} s)', file=sys.stderr, flush=True)
    except Interrupted as e:
        print(f'report: interrupted ({e}); docs/benchmarks.md not written', file=sys.stderr)
        sys.exit(e.exit_code)
    finally:
        trees.close()
        shutil.rmtree(log_dir, ignore_errors=True)
    write(records, ran)
    print(f'report: {len(ran)} benchmarks run in {time.perf_counter() - t0:.0f} s',
          file=sys.stderr)


if __name__ == '__main__':
    main()
