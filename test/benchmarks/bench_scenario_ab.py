"""
Benchmark: the node graph of this tree against another tree (A/B), CPU time per lockstep step.

Not collected by pytest. On a loaded machine the wall time of a run swings 2-5x; the CPU
time the graph spends (this process's threads, and the node processes in processes
mode) does much less. Each measurement is a fresh process, run with the tree's own
Python (its venv: the node executables of processes mode are the tree's), of the paper
scenario at 100 Hz (ZOH) in one process or as processes, once to t_max = 600 s (docked
at 154 s: 15,406 steps) and once to a short t_max; the CPU per step is the difference
over the difference in steps (start-up and shut-down cancel; the harness's summary after
the run, which decodes every recorded docking/errors message, is timed apart and left
out). The trees alternate.

    git archive COMMIT | (mkdir -p /tmp/base && tar -x -C /tmp/base)
    (cd /tmp/base && bash scripts/setup.sh)
    nice -n 10 python test/benchmarks/bench_scenario_ab.py --other /tmp/base [--repeat 3]

--json prints, last, one JSON object with a row per mode (CPU per step, min of the
repeats; target: this/other at most 1.0, this tree at least as fast); --quick repeats 2.

--instructions counts instructions instead of CPU time: each run under valgrind's
callgrind (`--trace-children=yes`: the node processes too), to t_max 30 s and 10 s once
per tree, the harness's summary replaced by its step count alone. The count moves far
less with the machine's load than the CPU time, though not to nothing: the middleware's
timers run by the wall clock, which callgrind slows (repeated runs of one tree: within
about 2 % in one process, 6 % as processes). The instructions are user space only: a
system call counts its call, not the kernel's work, which the CPU time includes.
"""

import argparse
import json
import os
from pathlib import Path
import re
import shutil
import subprocess
import sys
import tempfile

HERE = Path(__file__).resolve().parents[2]
CHILD = """
import json, resource
from auv_docking import harness
from auv_docking.config import load_scenario
from auv_docking.core.params import ParameterError
sets = ['sim.control_rate_hz=100.0', 'sim.t_max={t_max}']
try:
    s = load_scenario('paper.yaml', sets + ['sim.continuous=false'])
except ParameterError:  # a tree before sim.continuous: rate 100 is ZOH there
    s = load_scenario('paper.yaml', sets)
def cpu():
    a, b = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return a.ru_utime + a.ru_stime + b.ru_utime + b.ru_stime
try:  # the run loop's module (harness/runner.py), or the harness module of an older tree
    from auv_docking.harness import runner as loop
    name = 'summary'
except ImportError:
    loop, name = harness, '_summary'
summary, spent = getattr(loop, name), [0.0]
def timed(*a):  # the summary after the run (decoding the recorded errors) is not a step
    c = cpu()
    r = summary(*a)
    spent[0] += cpu() - c
    return r
setattr(loop, name, timed)
if {count}:  # counting instructions: no summary (its decoding is not a step)
    setattr(loop, name, lambda monitor, live, *a: {{'steps': len(live.errors_raw), 'rtf': 0.0}})
c = cpu()
r = harness.run_scenario(s, processes={processes}, domain_id={domain})
print(json.dumps({{'cpu': cpu() - c - spent[0], 'summary': spent[0], 'steps': r['steps'],
                  'rtf': r['rtf']}}))
"""


def python_of(tree: Path) -> str:
    """Return the tree's venv Python (this one when it has none)."""
    py = tree / '.venv' / 'bin' / 'python'
    return str(py) if py.exists() else sys.executable


def measure(tree: Path, mode: str, t_max: float, domain: int, count: bool = False) -> dict:
    """
    Run one scenario of tree in a fresh process; return cpu [s], steps, rtf.

    count: under callgrind, with 'instructions' (every process of the run) added.
    """
    code = CHILD.format(t_max=t_max, processes=mode == 'processes', domain=domain,
                        count=count)
    # a TMPDIR of the run's own, removed after: a tree whose harness leaves its run
    # folders behind (0349a38's) leaves nothing in the machine's temp dir
    with tempfile.TemporaryDirectory(prefix='bench_scenario_ab_') as tmp:
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', TMPDIR=tmp)
        cmd = [python_of(tree), '-c', code]
        if count:
            cmd = ['valgrind', '--tool=callgrind', '--trace-children=yes',
                   f'--log-file={tmp}/vg.%p.log', f'--callgrind-out-file={tmp}/cg.%p', *cmd]
        out = subprocess.run(cmd, capture_output=True, text=True, cwd=tree, env=env)
        logs = ''.join(f.read_text() for f in Path(tmp).glob('vg.*.log'))
    if out.returncode != 0:
        raise SystemExit(f'{tree} {mode}: exit {out.returncode}\n{out.stderr[-2000:]}')
    r = json.loads(out.stdout.strip().splitlines()[-1])
    if count:
        r['instructions'] = sum(int(n.replace(',', ''))
                                for n in re.findall(r'Collected : ([\d,]+)', logs))
    return r


def count_rows(trees: dict, modes: list, domain: int, other: str) -> list:
    """Return a row per mode: instructions per step of each tree (callgrind, once each)."""
    rows = []
    for m, mode in enumerate(modes):
        per = {}
        for k, name in enumerate(('this', 'other')):
            full = measure(trees[name], mode, 30.0, domain + 2 * m + k, count=True)
            short = measure(trees[name], mode, 10.0, domain + 2 * m + k, count=True)
            per[name] = ((full['instructions'] - short['instructions'])
                         / (full['steps'] - short['steps']) / 1e3)
            print(f'{mode:10s} {name:5s}: {per[name]:8.1f} k instructions per step '
                  f'({full["steps"]} and {short["steps"]} steps)', flush=True)
        r = per['this'] / per['other']
        print(f'{mode}: this/other {r:.3f}', flush=True)
        rows.append({'key': f'node_graph_{mode}_instructions_per_step', 'label': f'node '
                     f'graph ({mode}), paper.yaml 100 Hz lockstep, instructions per step'
                     f'{", all processes" if mode == "processes" else ""} (callgrind)',
                     'value': per['this'], 'unit': 'k', 'baseline': per['other'],
                     'baseline_label': other, 'better': 'lower',
                     'target': 'at most 1.0x the baseline', 'met': r <= 1.0,
                     'detail': f'ratio {r:.3f}; user-space instructions, not kernel work'})
    return rows


def main():
    """Run the A/B benchmark and print its figures."""
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--other', required=True, help='the other source tree (baseline), set up')
    p.add_argument('--modes', default='inprocess,processes')
    p.add_argument('--repeat', type=int, default=3)
    p.add_argument('--short', type=float, default=20.0, help='t_max of the short run [s]')
    p.add_argument('--domain', type=int, default=100, help='first ROS_DOMAIN_ID (of 4)')
    p.add_argument('--quick', action='store_true', help='--repeat 2')
    p.add_argument('--json', action='store_true', help='print one JSON object last')
    p.add_argument('--instructions', action='store_true',
                   help='count instructions (valgrind callgrind) instead of CPU time')
    a = p.parse_args()
    if a.quick:
        a.repeat = 2
    rows = []
    trees = {'this': HERE, 'other': Path(a.other).resolve()}
    if a.instructions:
        if shutil.which('valgrind') is None:
            raise SystemExit('error: --instructions needs valgrind (callgrind) on PATH')
        rows = count_rows(trees, a.modes.split(','), a.domain, str(a.other))
        if a.json:
            print(json.dumps({'rows': rows}))
        return
    for m, mode in enumerate(a.modes.split(',')):
        per = {'this': [], 'other': []}
        for rep in range(a.repeat):
            for k, name in enumerate(('this', 'other') if rep % 2 == 0 else ('other', 'this')):
                dom = a.domain + 2 * m + k
                full = measure(trees[name], mode, 600.0, dom)
                short = measure(trees[name], mode, a.short, dom)
                us = (full['cpu'] - short['cpu']) / (full['steps'] - short['steps']) * 1e6
                per[name].append(us)
                print(f'{mode:10s} {name:5s}: {us:6.1f} us CPU per step  (run {full["cpu"]:.2f} s '
                      f'CPU, {full["steps"]} steps, {full["rtf"]:.1f}x real time, summary '
                      f'{full["summary"]:.2f} s CPU; load '
                      f'{os.getloadavg()[0]:.1f})', flush=True)
        t, o = sorted(per['this']), sorted(per['other'])
        r_min, r_med = t[0] / o[0], t[len(t) // 2] / o[len(o) // 2]
        print(f'{mode}: this median {t[len(t) // 2]:.1f} us (min {t[0]:.1f}), other median '
              f'{o[len(o) // 2]:.1f} us (min {o[0]:.1f}); this/other (min) {r_min:.3f}, '
              f'(median) {r_med:.3f}', flush=True)
        rows.append({'key': f'node_graph_{mode}_cpu_per_step', 'label': f'node graph '
                     f'({mode}), paper.yaml 100 Hz lockstep, CPU per step (min of '
                     f'{a.repeat})', 'value': t[0], 'unit': 'us', 'baseline': o[0],
                     'baseline_label': str(a.other), 'better': 'lower',
                     'target': 'at most 1.0x the baseline', 'met': r_min <= 1.0,
                     'detail': f'min ratio {r_min:.3f}, median {r_med:.3f}'})
    if a.json:
        print(json.dumps({'rows': rows}))


if __name__ == '__main__':
    main()
