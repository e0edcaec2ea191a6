"""
Monte Carlo campaigns: random starts around the dock, batch runs, outcome statistics.

Starts are uniform in area over the annulus r_min..r_max [m] around the docking
position, with uniform heading and the scenario's initial body velocities. Each run
gets its own noise seed, and with variations (core.sim.vary) its own plant truth,
recorded per run as the result columns 'truth.<key>' [the key's unit]. Everything is
deterministic given the campaign seed.
"""

from collections import deque
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
import math
import signal

import numpy as np

from .batch import simulate_batch, start_batch
from .batch_py import needs_python_engine, simulate_runs
from .simulate import final_errors
from .vary import draw_truths
from ..laws import supervisor as sup
from ..models.usbl import dock_position
from ..params import Scenario

# Outcome codes of a run.
DOCKED, NEVER_SWITCHED, NOT_DOCKED, FAULT, DECLINED = 0, 1, 2, 3, 4
OUTCOMES = ('docked', 'never_switched', 'switched_not_docked', 'fault', 'declined')
PERCENTILES = (5, 25, 50, 75, 95)
N_TRAJ = 8  # trajectories kept per outcome: the campaign figure draws at most 8
TRUTH_COLUMN = 'truth.'  # + key: a result column of the plant's drawn values


@dataclass(frozen=True)
class Campaign:
    """Starts, seeds and per-run results of a campaign (arrays of length runs)."""

    x0: np.ndarray  # [m, m, rad, m/s, m/s, rad/s] initial plant states (runs x 6)
    seeds: np.ndarray  # noise seed of each run
    results: dict  # batch.simulate_batch output, less 'traj'
    outcome: np.ndarray  # OUTCOMES index of each run
    l_y: np.ndarray  # [m] true lateral error at the stop (or t_max)
    alpha_1: np.ndarray  # [rad] true heading error at the stop (or t_max)
    traj: dict = field(default_factory=dict)  # run index -> [m] positions (n x 2), kept runs
    runs: np.ndarray | None = None  # the runs' indices in their campaign when not all ran


class CampaignInterrupted(KeyboardInterrupt):
    """Ctrl-C during run_campaigns; `done` has, per campaign, the runs finished so far."""

    def __init__(self, done: list, planned: list, signum: int = signal.SIGINT):
        super().__init__('interrupted')
        self.done = done  # a Campaign of the finished tasks' runs (`runs` set), or None
        self.planned = planned  # runs of each campaign
        self.signum = int(signum)  # the signal that interrupted it (SIGTERM: exit 143)


@dataclass(frozen=True)
class Task:
    """
    One chunk of runs of one campaign: the unit an executor runs (in-process, a worker).

    The starts and seeds are drawn for the whole campaign before it is cut into tasks,
    so a run's result does not depend on the chunking nor on who runs it.
    """

    scenario: Scenario
    x0: np.ndarray  # [m, m, rad, m/s, m/s, rad/s] the chunk's initial states (n x 6)
    seeds: np.ndarray  # the chunk's noise seeds (n)
    first: int  # index of the chunk's first run in its campaign
    rec_every: int = 100  # trajectory sample every rec_every steps
    campaign: int = 0  # which campaign of a list (a sweep) the chunk belongs to
    truth_keys: tuple = ()  # the plant values drawn per run (vary.draw_truths), if any
    truths: np.ndarray | None = None  # [units] the chunk's drawn values (n x len(keys))

    @property
    def drawn(self):
        """Return (keys, values) of the chunk's plant truths, as the engines take them."""
        return self.truth_keys, self.truths


def sample_starts(s: Scenario, runs: int, seed: int, r_min: float, r_max: float):
    """Return (x0 (runs x 6), noise seeds) for a campaign; uniform in area and heading."""
    if not 0.0 <= r_min <= r_max:
        raise ValueError(f'ring {r_min},{r_max}: expected 0 <= RMIN <= RMAX [m]')
    if runs < 1:
        raise ValueError(f'runs = {runs}: expected at least 1')
    rng = np.random.default_rng(seed)
    r = np.sqrt(rng.uniform(r_min ** 2, r_max ** 2, runs))
    theta = rng.uniform(-math.pi, math.pi, runs)
    yaw = rng.uniform(-math.pi, math.pi, runs)
    seeds = rng.integers(0, 2 ** 31 - 1, runs)
    dx, dy = dock_position(s.station)
    i = s.initial
    x0 = np.column_stack([dx + r * np.cos(theta), dy + r * np.sin(theta), yaw,
                          np.full(runs, i.u), np.full(runs, i.v), np.full(runs, i.w)])
    return x0, seeds


def classify(res: dict) -> np.ndarray:
    """Return the outcome code of each run from the batch results."""
    out = np.full(res['stage'].shape, NEVER_SWITCHED)
    out[np.isfinite(res['t_switch'])] = NOT_DOCKED
    out[res['stage'] == sup.DOCKED] = DOCKED
    out[res['stage'] == sup.DECLINED] = DECLINED  # ended declined (core.laws.current): held off
    fault = (res['stage'] == sup.FAULT) | ~np.all(np.isfinite(res['final']), axis=1)
    out[fault] = FAULT
    return out


def campaign_tasks(s: Scenario, runs: int, seed: int, ring, chunk: int,
                   rec_every: int = 100, campaign: int = 0, vary=()) -> list:
    """Return a campaign as a list of Tasks of at most chunk runs each (vary: Vary items)."""
    if chunk < 1:
        raise ValueError(f'chunk = {chunk}: expected at least 1 run per task')
    x0, seeds = sample_starts(s, runs, seed, *ring)
    keys, values = draw_truths(s, vary, runs, seed)
    return [Task(s, x0[k:k + chunk], seeds[k:k + chunk], k, rec_every, campaign, keys,
                 None if values is None else values[k:k + chunk])
            for k in range(0, runs, chunk)]


def run_task(task: Task, threads: int = 1) -> dict:
    """
    Simulate a task's runs; return its per-run records and the trajectories it keeps.

    Keys: 'campaign', 'first', 'records' (the EVENTS columns, 'final', 'outcome', 'l_y',
    'alpha_1'), 'traj' {run index: positions} for the first N_TRAJ runs of each outcome
    (a superset of what the campaign figure draws).
    """
    s = task.scenario
    engine = simulate_runs if needs_python_engine(s) else simulate_batch
    return task_result(task, engine(s, task.x0, task.seeds, task.rec_every, threads,
                                    task.drawn))


def task_result(task: Task, res: dict) -> dict:
    """Return `run_task`'s result of a task from its engine's output res."""
    s = task.scenario
    traj = res.pop('traj')
    out = classify(res)
    err = [final_errors(f, s) if np.all(np.isfinite(f)) else
           {'l_y': math.nan, 'alpha_1': math.nan} for f in res['final']]
    res.update(outcome=out, l_y=np.array([e['l_y'] for e in err]),
               alpha_1=np.array([e['alpha_1'] for e in err]))
    res.update({f'{TRUTH_COLUMN}{k}': task.truths[:, j] for j, k in enumerate(task.truth_keys)})
    keep = [int(i) for code in range(len(OUTCOMES)) for i in np.flatnonzero(out == code)[:N_TRAJ]]
    return {'campaign': task.campaign, 'first': task.first, 'records': res,
            'traj': {task.first + i: traj[i] for i in sorted(keep)}}


AHEAD = 2  # tasks whose runs are queued behind the one in_process waits for


def in_process(threads: int = 1):
    """
    Return the default executor: the tasks in this process, on `threads` threads.

    The kernel's runs go one at a time to whichever thread is free, across tasks: the
    runs of the next AHEAD tasks are queued while the oldest task's last runs finish,
    so that a long run (a declined one holds to t_max) at the end of a task does not
    leave the other threads idle, and a task's records are put together on the calling
    thread while the threads run on. Results come in task order. A task of the ZOH
    engine (batch_py) runs on its own, with `threads` worker processes.
    """
    if threads <= 1:
        return lambda tasks: (run_task(t) for t in tasks)
    return lambda tasks: _pipelined(tasks, threads)


def _pipelined(tasks, threads: int):
    """Yield run_task's result of each task, its runs on a pool of threads (in_process)."""
    pool = ThreadPoolExecutor(threads, thread_name_prefix='campaign-run')
    pending = deque()  # finish() of the tasks started, oldest first
    try:
        for t in tasks:
            if needs_python_engine(t.scenario):
                while pending:
                    yield pending.popleft()()
                yield run_task(t, threads)
                continue
            finish = start_batch(t.scenario, t.x0, t.seeds, t.rec_every, pool.submit, t.drawn)
            pending.append(lambda t=t, finish=finish: task_result(t, finish()))
            while len(pending) > AHEAD:
                yield pending.popleft()()
        while pending:
            yield pending.popleft()()
    finally:  # also on Ctrl-C or when the caller stops early: no queued run starts
        pool.shutdown(wait=True, cancel_futures=True)


def run_campaigns(specs, chunk: int, executor=None, progress=None,
                  rec_every: int = 100) -> list:
    """
    Simulate several campaigns, specs = [(s, runs, seed, ring[, vary])], as one task list.

    executor(tasks) yields run_task results in any order (in_process(), or
    auv_docking.cluster's Dask executor); progress(n_done) is called after each task
    with the number of runs done over all campaigns. Returns one Campaign per spec.
    On Ctrl-C raises CampaignInterrupted with the runs finished so far.
    """
    tasks = [t for c, (s, runs, seed, ring, *vary) in enumerate(specs)
             for t in campaign_tasks(s, runs, seed, ring, chunk, rec_every, c,
                                     vary[0] if vary else ())]
    parts = [{} for _ in specs]
    n_done = 0
    results = (executor or in_process())(tasks)
    try:
        for r in results:
            parts[r['campaign']][r['first']] = r
            n_done += r['records']['outcome'].size
            if progress is not None:
                progress(n_done)
    except KeyboardInterrupt as e:  # interrupt.Interrupted (SIGINT, SIGTERM) too
        if hasattr(results, 'close'):  # a generator: its queued runs do not start
            results.close()
        done = [[t for t in tasks if t.campaign == c and t.first in parts[c]]
                for c in range(len(specs))]
        raise CampaignInterrupted([assemble(d, parts[c], partial=True) if d else None
                                   for c, d in enumerate(done)],
                                  [spec[1] for spec in specs],
                                  getattr(e, 'signum', signal.SIGINT)) from None
    return [assemble([t for t in tasks if t.campaign == c], parts[c])
            for c in range(len(specs))]


def assemble(tasks: list, parts: dict, partial: bool = False) -> Campaign:
    """
    Return the Campaign of one campaign's tasks and their results {first: result}.

    partial: the tasks are only some of the campaign's (`runs` then holds their runs'
    indices, and trajectories are keyed by the position in this Campaign).
    """
    missing = [t.first for t in tasks if t.first not in parts]
    if missing:
        raise RuntimeError(f'{len(missing)} of {len(tasks)} tasks have no result '
                           f'(first runs {missing[:5]})')
    runs = np.concatenate([np.arange(t.first, t.first + len(t.seeds)) for t in tasks])
    x0 = np.concatenate([t.x0 for t in tasks])
    seeds = np.concatenate([t.seeds for t in tasks])
    recs = [parts[t.first]['records'] for t in tasks]
    res = {key: np.concatenate([r[key] for r in recs]) for key in recs[0]}
    outcome, l_y, alpha_1 = res.pop('outcome'), res.pop('l_y'), res.pop('alpha_1')
    traj = {}
    for t in tasks:
        traj.update(parts[t.first]['traj'])
    keep = {int(i) for code in range(len(OUTCOMES))
            for i in np.flatnonzero(outcome == code)[:N_TRAJ]}
    return Campaign(x0, seeds, res, outcome, l_y, alpha_1,
                    {i: traj[int(runs[i])] for i in sorted(keep)}, runs if partial else None)


def run_campaign(s: Scenario, runs: int, seed: int, ring, workers: int = 1,
                 chunk: int = 0, progress=None, rec_every: int = 100,
                 executor=None, vary=()) -> Campaign:
    """
    Simulate a campaign; progress(n_done) is called after each chunk of runs.

    In this process with `workers` threads by default; executor: see run_campaigns;
    vary: core.sim.vary.Vary items, a plant truth drawn per run.
    """
    return run_campaigns([(s, runs, seed, ring, vary)], chunk or max(8 * workers, 16),
                         executor or in_process(workers), progress, rec_every)[0]


def _stats(x: np.ndarray) -> dict:
    """Return median, p95 and max of x (None when empty)."""
    if x.size == 0:
        return {'median': None, 'p95': None, 'max': None}
    return {'median': float(np.median(x)), 'p95': float(np.percentile(x, 95)),
            'max': float(np.max(x))}


def summarize(c: Campaign, estimator: bool = False) -> dict:
    """
    Return the campaign statistics (the keys of `docking_montecarlo --json`).

    With the current estimator on (estimator=True) `failures` gains `declined` (runs
    that ended declined) and `declined` gives the runs that ever declined and the
    smallest true range to the dock while declined [m]; without it (paper.yaml) there is
    neither failures.declined nor declined.
    """
    runs = int(c.outcome.size)
    ok = c.outcome == DOCKED
    docked = int(ok.sum())
    t_dock = c.results['t_dock'][ok]
    pct = {f'p{q}': (float(np.percentile(t_dock, q)) if docked else None)
           for q in PERCENTILES}
    crossing = c.results['crossings'] > 0
    homed = np.isfinite(c.results['t_handover'])
    out = {
        'runs': runs, 'docked': docked, 'success_rate': docked / runs,
        't_dock_median': pct['p50'], 't_dock_percentiles': pct,
        'failures': {name: int((c.outcome == i).sum())
                     for i, name in enumerate(OUTCOMES)
                     if i != DOCKED and (estimator or i != DECLINED)},
        'final_docked': {'l_y_abs_m': _stats(np.abs(c.l_y[ok])),
                         'alpha_1_abs_deg': _stats(np.degrees(np.abs(c.alpha_1[ok])))},
        'crossings': {'runs': int(crossing.sum()),
                      'total': int(c.results['crossings'].sum()),
                      'runs_docked': int((crossing & ok).sum()),
                      'runs_first_in_stage2': int((c.results['crossing_stage'] == 2).sum())},
        'handed_over': int(homed.sum()),
    }
    if estimator and 't_decline' in c.results:  # (not in records of older campaigns)
        ever = np.isfinite(c.results['t_decline'])
        r = c.results['min_range_declined'][ever]
        out['declined'] = {'runs_ever': int(ever.sum()),
                           'min_range_m': float(r.min()) if r.size else None}
    return out
