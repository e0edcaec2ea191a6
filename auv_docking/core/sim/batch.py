"""
Batch closed loop compiled with numba: many runs of the continuous simulator at once.

The kernel `run_one` is `core.sim.loop.run`, the continuous loop `simulate()` runs as
Python, compiled with everything it calls (`jit.jitable`). Its helpers are inlined into
it at numba IR level (`inline='always'`), and the noise row and the estimates go as
tuples, not arrays (docs/design.md, "The compiled kernel"). It is compiled once per
value of estimator.enabled (the flag is in the tuple's type: jit.is_enabled,
jit.specialise), minutes of one core each from a cold cache, cached after. Numpy error
model: a division by zero gives inf, which ends the run as a fault, rather than raising.
Runs are spread over threads that release the GIL, one at a time to whichever is free
(`start_batch`). Parameters come in as `kernel_scenario(s)` (`jit.as_tuple`). Tests
check it against `simulate` run by run.

Per run it also counts crossings of the transponder baseline t_l-t_r (a vehicle that
passes between the transponders would hit the station) and records the position
every `rec_every` steps.
"""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
import hashlib
import math
import os
from pathlib import Path
import warnings

from numba import njit
from numba.core import config as numba_config
from numba.core.errors import NumbaIRAssumptionWarning
import numpy as np

from . import loop
from ..jit import as_tuple, load_numba
from ..laws.supervisor import EVENTS
from ..models.ocean import current_at, is_steady
from ..models.usbl import NOISE_COLS, noise_table
from ..params import resolve_plant

load_numba()  # the core's jitable functions registered before anything is compiled

# numba's cache checks the kernel's own file only, not the core modules compiled into
# it: cache them in a folder named after a hash of all the sources they are built from
# (a test checks that this lists every core module core.sim.loop imports, transitively).
# Paths below core/, without '.py'.
SOURCES = ('geometry', 'jit', 'params', 'laws/actuation', 'laws/approach', 'laws/current',
           'laws/observer', 'laws/stage1', 'laws/stage2', 'laws/supervisor', 'laws/terms',
           'models/fixes', 'models/ocean', 'models/usbl', 'models/vehicle', 'sim/batch',
           'sim/loop')


def _cache_dir() -> str:
    """Return the numba cache folder for the current core sources."""
    h = hashlib.sha1()
    for name in SOURCES:
        h.update((Path(__file__).parents[1] / f'{name}.py').read_bytes())
    base = Path(os.environ.get('XDG_CACHE_HOME', Path.home() / '.cache'))
    return str(base / 'auv_docking' / f'numba-{h.hexdigest()[:16]}')


_USER_CACHE_DIR = numba_config.CACHE_DIR
if not _USER_CACHE_DIR:  # NUMBA_CACHE_DIR, when set, wins
    numba_config.CACHE_DIR = _cache_dir()


def kernel_cached() -> bool:
    """
    Tell whether the kernels' cache folder holds a compiled run_batch (else it compiles).

    The folder is the one the kernels were bound to at import (KERNEL_CACHE_DIR), not
    numba's setting of now, which this module gives back to the user's value. The index
    is one file for both kernels (estimator on and off): one of them cached counts.
    """
    return any(Path(KERNEL_CACHE_DIR).glob('**/batch.run_batch-*.nbi'))


def noise_tables(noise, t_max: float, seeds) -> np.ndarray:
    """Return one `usbl.noise_table` per seed (a single zero row each when disabled)."""
    if not noise.enabled:
        return np.zeros((len(seeds), 1, NOISE_COLS))
    return np.stack([noise_table(replace(noise, seed=int(sd)), t_max) for sd in seeds])


def simulate_batch(s, x0s, seeds, rec_every: int = 100, workers: int = 1,
                   truths=((), None)) -> dict:
    """
    Simulate scenario s from each plant state x0s[i] (N x 6) with noise seed seeds[i].

    truths: (keys, values) of a plant truth per run (core.sim.vary.draw_truths: values
    N x len(keys), on top of s.truth), or ((), None) for s's plant in every run.
    Returns arrays: the EVENTS columns (NaN where an event did not happen; 'stage' as
    supervisor.STAGE_CODE), 'final' (N x 6 plant state at the stop or t_max) and 'traj'
    (N x n x 2 positions every rec_every steps, NaN after the end).
    """
    threads = max(1, min(workers, len(x0s)))
    if threads == 1:
        return start_batch(s, x0s, seeds, rec_every, truths=truths)()
    with ThreadPoolExecutor(threads) as pool:
        return start_batch(s, x0s, seeds, rec_every, pool.submit, truths)()


def start_batch(s, x0s, seeds, rec_every: int = 100, submit=None, truths=((), None)):
    """
    Start `simulate_batch`'s runs; return finish(), which waits for them and gives its dict.

    submit(fn, arg) (an executor's submit): each run goes to it on its own, so whichever
    thread is free takes the next run, of this batch or of one submitted after it (long
    and short runs balance; core.sim.campaign.in_process). Without submit the runs are
    simulated here, one after the other, before start_batch returns.
    """
    x0s = np.ascontiguousarray(x0s, dtype=float)
    n = x0s.shape[0]
    n_rec = int(math.ceil(s.sim.t_max / s.sim.dt / rec_every)) + 2
    traj = np.full((n, n_rec, 2), np.nan)
    events = np.full((n, len(EVENTS)), np.nan)
    final = np.full((n, 6), np.nan)
    tables = noise_tables(s.noise, s.sim.t_max, seeds)
    st = kernel_scenario(s)
    keys, values = truths

    def work(sl):
        ws, no_log = np.zeros((loop.WS, loop.state_size(s))), np.empty((0, len(loop.COLS)))
        si = st if values is None else run_plant(st, s, keys, values[sl.start])
        run_batch(x0s[sl], tables[sl], si, rec_every, traj[sl], events[sl], final[sl], ws,
                  no_log)
    if submit is None and values is None:
        work(slice(0, n))
        futures = []
    elif submit is None:
        for i in range(n):
            work(slice(i, i + 1))
        futures = []
    else:
        futures = [submit(work, slice(i, i + 1)) for i in range(n)]

    def finish() -> dict:
        for f in futures:
            f.result()
        out = {name: events[:, i] for i, name in enumerate(EVENTS)}
        out.update(final=final, traj=traj)
        return out
    return finish


def kernel_scenario(s):
    """
    Return scenario s as the kernel takes it (jit.as_tuple), with a steady current folded.

    current_at of a steady current (no rotation, no strength swing) adds speed times the
    direction's cos, sin to (x, y), several times per RK4 stage. Folded once here into
    (x, y) at speed 0 by the compiled current_at itself, it gives the same floats with no
    trigonometry in the loop.
    """
    st = as_tuple(s)
    c = st.current
    if is_steady(c) and c.speed != 0.0:
        x, y = _current_at(c, 0.0)
        st = st._replace(current=c._replace(x=x, y=y, speed=0.0))
    return st


def run_plant(st, s, keys, values):
    """Return kernel scenario st with the plant of one run's truth (keys, values)."""
    truth = {**dict(s.truth), **{k: float(v) for k, v in zip(keys, values)}}
    return st._replace(plant=as_tuple(resolve_plant(s.vehicle, s.actuation, truth)))


# loop.deriv is inlined (inline='always'); numba's SSA pass then flags the inlined
# variables the caller's scope does not list: a check of names only (docs/design.md).
warnings.filterwarnings('ignore', r"variable 'deriv_\S+' is not in scope",
                        NumbaIRAssumptionWarning)
run_one = njit(cache=True, error_model='numpy', _nrt=False)(loop.run)
_current_at = njit(cache=True, error_model='numpy')(current_at)


@njit(cache=True, nogil=True, error_model='numpy', _nrt=False)
def run_batch(x0s, tables, s, rec_every, traj, events, final, ws, no_log):
    """
    Simulate runs i = 0..N-1 from x0s[i] with noise tables[i] (core.sim.loop.run, no log).

    ws: loop.workspace's vectors as an array, no_log: a log of no rows. Compiled without
    numba's reference counting (_nrt=False: nothing is allocated; the arrays are the
    caller's; docs/design.md, "The compiled kernel").
    Releases the GIL, so threads can run disjoint slices of the arrays in parallel.
    """
    for i in range(x0s.shape[0]):
        run_one(x0s[i], tables[i], s, rec_every, traj[i], events[i], final[i], no_log, ws)


KERNEL_CACHE_DIR = numba_config.CACHE_DIR  # where run_one and run_batch are cached
numba_config.CACHE_DIR = _USER_CACHE_DIR  # the folder is bound when a kernel is defined
