"""
The tuning campaign and its score: what `docking_tune` maximises over the gains.

A campaign (`campaign_specs`) is one Monte Carlo campaign per current direction, every
`360/directions` deg, at `current_ratio` times the vehicle's authority limit
(core.laws.current.authority_limit of the controller's model), from anywhere starts on
the ring, with the base scenario's noise and estimator. Every cell has the same starts
and noise seeds (common random numbers), and every trial the same campaign seed, so
two gain sets are compared on the same runs.

The score (`score`) is lexicographic in one number, to maximise:

    value = (n_ok - runs n_cross) / runs - max(0, p95 - LY_MARGIN) / 1 m
            - HALF_RUN / runs * t_dock_median / t_max

n_ok: runs docked without passing between the transponders; n_cross: runs that did
pass (each costs a whole campaign: any crossing ranks a gain set below every gain set
without one); p95: the docked runs' true final |l_y| p95 [m], whose excess over
LY_MARGIN costs its metres (a centimetre over, a hundredth of the campaign): the margin
is below the target LY_P95, since a trial campaign's p95 is itself a noisy estimate;
t_dock_median [s] over the docked runs (t_max when none). The time term is below half
a run, so the docked count decides first and the time to dock second.
"""

import numpy as np

from ..laws.current import authority_limit
from ..params import Scenario
from ..sim.vary import parse_vary

LY_P95 = 0.3  # [m] the target: docked final |l_y| p95 at most this (docs/tuning.md)
LY_MARGIN = 0.25  # [m] the p95 beyond which a trial pays: a margin below LY_P95
HALF_RUN = 0.5  # [-] the time term's weight, in runs: it never outweighs one docked run
MASSES = ('vehicle.M_u', 'vehicle.M_v', 'vehicle.J')  # varied by the mass error
DAMPING = ('vehicle.D_u', 'vehicle.D_v', 'vehicle.D_w', 'vehicle.D_uu', 'vehicle.D_vv',
           'vehicle.D_ww')  # varied by the damping error


def model_error(mass_pct: float, damping_pct: float) -> tuple:
    """
    Return the Vary items of a model error: the masses and inertia, and the damping.

    The masses and inertia are drawn within +-mass_pct %, the six damping terms within
    +-damping_pct %, each
    relative uniform around the plant's value (core.sim.vary); a 0 % error leaves
    its keys out. docking_tune's default is model_error(20, 30).
    """
    groups = ((MASSES, mass_pct), (DAMPING, damping_pct))
    return tuple(parse_vary(f'{k}={pct:g}%') for keys, pct in groups if pct > 0.0
                 for k in keys)


def directions(n_dir: int) -> list:
    """Return n_dir current directions [deg], every 360/n_dir from world +x."""
    return [360.0 * k / n_dir for k in range(n_dir)]


def split_runs(runs: int, cells: int) -> list:
    """Return the runs of each of `cells` campaigns: runs in all, as even as can be."""
    if runs < cells:
        raise ValueError(f'{runs} runs for {cells} current directions: give at least one '
                         f'run a direction')
    return [runs // cells + (1 if k < runs % cells else 0) for k in range(cells)]


def campaign_specs(s: Scenario, runs: int, seed: int, ring, n_dir: int,
                   current_ratio: float, vary=()) -> list:
    """
    Return run_campaigns specs [(scenario, runs, seed, ring, vary)], one per direction.

    runs in all over the n_dir cells; the current's speed is current_ratio times the
    authority limit of s's vehicle and actuation (the controller's model) [m/s], its
    direction the cell's (the current's x/y zeroed, its rotation and strength swing
    kept). vary: Vary items (`model_error`), a plant truth drawn per run; every cell has
    the same seed, so the same starts, noise and truths.
    """
    speed = current_ratio * authority_limit(s.vehicle, s.actuation)
    return [(s.with_values({'current.x': 0.0, 'current.y': 0.0, 'current.speed': speed,
                            'current.direction_deg': d}), n, seed, ring, tuple(vary))
            for d, n in zip(directions(n_dir), split_runs(runs, n_dir))]


def score(campaigns: list, t_max: float) -> dict:
    """
    Return the score of a tuning campaign (module doc) and what it is made of.

    Keys: value, runs, docked (without crossing), crossing_runs, t_dock_median [s] (None
    when none docked), l_y_p95 [m] (true final |l_y| of the docked runs, None when none),
    docked_by_cell, crossing_by_cell.
    """
    ok_all, cross_all, t_all, ly_all = [], [], [], []
    for c in campaigns:
        cross = c.results['crossings'] > 0
        ok = (c.outcome == 0) & ~cross
        ok_all.append(ok)
        cross_all.append(cross)
        t_all.append(c.results['t_dock'][ok])
        ly_all.append(np.abs(c.l_y[ok]))
    runs = sum(o.size for o in ok_all)
    n_ok = int(sum(o.sum() for o in ok_all))
    n_cross = int(sum(x.sum() for x in cross_all))
    t = np.concatenate(t_all)
    ly = np.concatenate(ly_all)
    t_med = float(np.median(t)) if t.size else None
    frac = (t_med if t_med is not None else t_max) / t_max
    p95 = float(np.percentile(ly, 95)) if ly.size else None
    value = ((n_ok - runs * n_cross) / runs - max(0.0, (p95 or 0.0) - LY_MARGIN)
             - HALF_RUN / runs * min(frac, 1.0))
    return {'value': value, 'runs': runs, 'docked': n_ok, 'crossing_runs': n_cross,
            't_dock_median': t_med, 'l_y_p95': p95,
            'docked_by_cell': [int(o.sum()) for o in ok_all],
            'crossing_by_cell': [int(x.sum()) for x in cross_all]}
