"""
A/B of test/benchmarks/mutation.py against another version of it, interleaved.

    git show REV:test/benchmarks/mutation.py > test/benchmarks/_mutation_old.py
    nice -n 15 .venv/bin/python test/benchmarks/bench_mutation_ab.py \
        --other test/benchmarks/_mutation_old.py --module actuation --repeat 2

Each round runs the other script, then this tree's, on the same module (same tree,
same tests where the two agree on the module's test set), and prints the wall time,
the CPU time of the run and everything it forked (RUSAGE_CHILDREN), the score line
and the load average. On a loaded machine compare the CPU times.
"""

import argparse
import os
from pathlib import Path
import resource
import subprocess
import sys
import time

HERE = Path(__file__).resolve().parent


def run(script, module):
    """Run one mutation script on one module; return (wall, CPU, its score line)."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, str(script), '--module', module, '--quiet'],
                       capture_output=True, text=True, cwd=HERE.parents[1])
    wall = time.monotonic() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    done = [ln for ln in p.stdout.splitlines() if ln.startswith('# done')]
    return wall, cpu, (done[0] if done else f'exit {p.returncode}: {p.stderr[-200:]}')


def main():
    """Print the interleaved A/B figures."""
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    ap.add_argument('--other', required=True, help='the other mutation.py')
    ap.add_argument('--module', default='actuation')
    ap.add_argument('--repeat', type=int, default=2)
    a = ap.parse_args()
    for k in range(a.repeat):
        for name, script in (('other', a.other), ('this', HERE / 'mutation.py')):
            wall, cpu, done = run(script, a.module)
            print(f'round {k + 1} {name:<5}: {wall:6.1f} s wall, {cpu:6.1f} s CPU, load '
                  f'{os.getloadavg()[0]:.1f} | {done}', flush=True)


if __name__ == '__main__':
    main()
