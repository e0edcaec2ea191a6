"""
Compile the numba kernels into their cache before the suite runs (scripts/test.sh).

A cold cache costs 1.5-2.5 min of one core per kernel (estimator off and on), and the
first tests that run a campaign would wait for it one after the other. Here both are
compiled at once, one process each, so the suite starts with a warm cache. Nothing is
tested: a kernel already cached is loaded in a second.

    python test/warm_kernels.py
"""

from pathlib import Path
import subprocess
import sys
import time

ROOT = Path(__file__).resolve().parents[1]
CHILD = """
import sys
sys.path.insert(0, {root!r})
from auv_docking.config import load_scenario
from auv_docking.core.sim.batch import simulate_batch
s = load_scenario('paper.yaml', ['sim.t_max=1.0', 'estimator.enabled={on}'])
simulate_batch(s, [[-100.0, 10.0, 2.6, 1.0, 0.0, 0.0]], [0])
"""


def main() -> int:
    """Compile both kernels in parallel; return 0, or 1 if one failed."""
    t0 = time.perf_counter()
    procs = {on: subprocess.Popen([sys.executable, '-c', CHILD.format(root=str(ROOT), on=on)])
             for on in ('false', 'true')}
    codes = {on: p.wait() for on, p in procs.items()}
    print(f'warm_kernels: estimator off and on compiled or loaded in '
          f'{time.perf_counter() - t0:.0f} s', flush=True)
    return 0 if not any(codes.values()) else 1


if __name__ == '__main__':
    sys.exit(main())
