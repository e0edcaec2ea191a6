"""
Campaign records on disk: one row per run, columns as numpy arrays in one `.npz`.

Why `.npz`: docs/cluster.md (Records). The columns load straight into pandas or
polars: with `z = np.load(f)`,
`pandas.DataFrame({k: z[k] for k in z.files if z[k].shape == z['run'].shape})`.
The file is written to a temporary name and renamed, so it is whole or absent; it is
read with allow_pickle=False, so a file from elsewhere cannot run code.

Columns (length runs): run (index in the campaign; the file of an interrupted
campaign has the finished runs only, meta complete false), x0_x, x0_y [m],
x0_psi [rad], x0_u, x0_v [m/s], x0_w [rad/s], seed, outcome (campaign.OUTCOMES
index), the batch EVENTS (t_handover, t_switch, t_dock, t_end [s] NaN if not
reached, stage code, crossings, crossing_stage), final_x .. final_w (plant state at
the stop), l_y [m], alpha_1 [rad] (true, at the stop). Also traj_runs (k, rows of
the above) and traj (k x n x 2 [m]): the trajectories the campaign kept
(campaign.N_TRAJ of each outcome), and meta: one JSON string (format, the scenario
as a parameter file, seed, ring, how it was run).
"""

import json
import os
from pathlib import Path
import zipfile
import zlib

import numpy as np

from .config import scenario_from_yaml, scenario_yaml
from .core.laws.supervisor import EVENTS
from .core.params import shown
from .core.sim.campaign import Campaign, OUTCOMES

FORMAT = 'auv_docking.campaign_records/1'
STATE = ('x', 'y', 'psi', 'u', 'v', 'w')
# the per-run columns of a file (what record_columns writes; EVENTS as the batch has them)
COLUMNS = (('run',) + tuple(f'x0_{k}' for k in STATE) + ('seed', 'outcome') + EVENTS
           + tuple(f'final_{k}' for k in STATE) + ('l_y', 'alpha_1'))


def record_columns(c: Campaign) -> dict:
    """Return the per-run columns of a campaign {name: array of length runs}."""
    cols = {'run': np.arange(c.outcome.size) if c.runs is None else np.asarray(c.runs)}
    cols.update({f'x0_{k}': c.x0[:, j] for j, k in enumerate(STATE)})
    cols.update(seed=np.asarray(c.seeds), outcome=np.asarray(c.outcome, dtype=np.int8))
    cols.update({k: v for k, v in c.results.items() if k != 'final'})
    cols.update({f'final_{k}': c.results['final'][:, j] for j, k in enumerate(STATE)})
    cols.update(l_y=c.l_y, alpha_1=c.alpha_1)
    return cols


def save_records(path, c: Campaign, s, meta: dict) -> Path:
    """Write a campaign's records to path (.npz); meta must be JSON-able. Return the path."""
    path = Path(path)
    if path.suffix != '.npz':
        raise ValueError(f'{path}: records are written as .npz (numpy), give a .npz name')
    runs = sorted(c.traj)
    n_rec = next(iter(c.traj.values())).shape[0] if runs else 0
    head = dict(meta, format=FORMAT, outcomes=list(OUTCOMES), scenario=scenario_yaml(s))
    tmp = path.with_name(f'.{path.name}.{os.getpid()}.tmp.npz')
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        np.savez_compressed(tmp, meta=np.array(json.dumps(head)), **record_columns(c),
                            traj_runs=np.array(runs, dtype=np.int64),
                            traj=np.array([c.traj[i] for i in runs]).reshape(len(runs), n_rec, 2))
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _columns(path: Path) -> dict:
    """Return the arrays of a records file, or raise ValueError (one line) if unreadable."""
    try:
        z = np.load(path, allow_pickle=False)
        if not isinstance(z, np.lib.npyio.NpzFile):
            raise ValueError('one array, not an archive of columns')
        with z:
            return {k: z[k] for k in z.files}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile,
            zlib.error) as e:  # a truncated or bad archive, a pickle, no such member
        raise ValueError(f'{path}: not a campaign records file ({shown(str(e), 120)})') from None


def check_columns(path, cols: dict, meta) -> None:
    """
    Raise ValueError (one line) unless cols and meta are a whole records file.

    Every column present, one-dimensional, numeric and of one length (the runs); the
    outcome codes those of campaign.OUTCOMES; traj_runs indices of those runs with one
    (n x 2) trajectory each; meta a mapping with the format and the scenario text.
    """
    if not isinstance(meta, dict) or meta.get('format') != FORMAT:
        raise ValueError(f'{path}: not a campaign records file of format {FORMAT}')
    if not isinstance(meta.get('scenario'), str):
        raise ValueError(f'{path}: meta holds no scenario')
    missing = [k for k in COLUMNS if k not in cols]
    if missing:
        raise ValueError(f'{path}: columns missing: {", ".join(missing)}')
    n = cols['run'].shape[0] if cols['run'].ndim == 1 else -1
    for k in COLUMNS:
        a = cols[k]
        if a.ndim != 1 or a.shape[0] != n or not np.issubdtype(a.dtype, np.number):
            raise ValueError(f'{path}: column {k} is {a.dtype} of shape {a.shape}, expected '
                             f'{n} numbers (one per run, as column run)')
    bad = np.setdiff1d(np.unique(cols['outcome']), np.arange(len(OUTCOMES)))
    if bad.size:
        raise ValueError(f'{path}: outcome codes {shown(bad.tolist())} are none of 0-'
                         f'{len(OUTCOMES) - 1} ({", ".join(OUTCOMES)})')
    tr, traj = cols['traj_runs'], cols['traj']
    if tr.ndim != 1 or not np.issubdtype(tr.dtype, np.integer) or traj.ndim != 3 or \
            traj.shape[0] != tr.shape[0] or traj.shape[2] != 2:
        raise ValueError(f'{path}: traj_runs {tr.shape} and traj {traj.shape} do not match '
                         f'(k indices, k x n x 2 positions)')
    if tr.size and (tr.min() < 0 or tr.max() >= max(n, int(cols['run'].max(initial=-1)) + 1)):
        raise ValueError(f'{path}: traj_runs hold indices outside the {n} runs')


def load_records(path):
    """Return (Campaign, Scenario, meta) from a records file; ValueError if it is not one."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f'{path}: no such records file')
    cols = _columns(path)
    try:
        meta = json.loads(str(cols.pop('meta')))
    except (KeyError, ValueError) as e:
        raise ValueError(f'{path}: not a campaign records file (meta: '
                         f'{shown(str(e), 80)})') from None
    check_columns(path, cols, meta)
    try:
        s = scenario_from_yaml(meta.pop('scenario'))
    except ValueError as e:  # ParameterError: the stored scenario, in one line
        raise ValueError(f'{path}: {e}') from None
    x0 = np.column_stack([cols.pop(f'x0_{k}') for k in STATE])
    final = np.column_stack([cols.pop(f'final_{k}') for k in STATE])
    traj = dict(zip((int(i) for i in cols.pop('traj_runs')), cols.pop('traj')))
    seeds, outcome = cols.pop('seed'), cols.pop('outcome').astype(int)
    l_y, alpha_1 = cols.pop('l_y'), cols.pop('alpha_1')
    runs = cols.pop('run')
    cols['final'] = final
    whole = meta.get('complete', True)
    return Campaign(x0, seeds, cols, outcome, l_y, alpha_1, traj, None if whole else runs), s, meta
