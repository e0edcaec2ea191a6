"""
Batch closed loop compiled with numba: many runs of the continuous simulator at once.

The loop is `simulate._run_continuous` written out for numba (same RK4, same event
location of the switch and the stop, same hand-over on step boundaries); the laws,
measurement, actuation and plant are the very functions the Python path runs
(`jit.jitable`), compiled into the one kernel `run_one`. The helpers here are inlined
into it at numba IR level (`inline='always'`): a call copies the scenario tuple, which
cost a third of the run time; the cold compile takes ~17 s, cached after. Numpy error
model: a division by zero gives inf, which ends the run as a fault, rather than
raising. Runs are spread over threads that release the GIL. Parameters come in as
`jit.as_tuple(scenario)`. Tests check it against `simulate` run by run.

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

from numba import njit
from numba.core import config as numba_config
import numpy as np

from .actuation import applied, filter_rate
from .approach import choose_side, hand_over, homing_law, l_bar_rates
from .jit import as_tuple, is_choice, jitable
from .observer import enabled as observer_on, estimate, from_fixes, rates as observer_rates
from .stage1 import stage1_law
from .stage2 import distances, profile_at, profile_duration, stage2_law
from .usbl import baseline, dock_position, measure, NOISE_COLS, noise_table, range_to_dock
from .vehicle import dynamics

# numba's cache checks this file only, not the core modules compiled into the kernels:
# cache them in a folder named after a hash of all the sources they are built from.
SOURCES = ('actuation', 'approach', 'batch', 'fixes', 'geometry', 'jit', 'observer',
           'params', 'stage1', 'stage2', 'usbl', 'vehicle')


def _cache_dir() -> str:
    """Return the numba cache folder for the current core sources."""
    h = hashlib.sha1()
    for name in SOURCES:
        h.update((Path(__file__).parent / f'{name}.py').read_bytes())
    base = Path(os.environ.get('XDG_CACHE_HOME', Path.home() / '.cache'))
    return str(base / 'auv_docking' / f'numba-{h.hexdigest()[:16]}')


_USER_CACHE_DIR = numba_config.CACHE_DIR
if not _USER_CACHE_DIR:  # NUMBA_CACHE_DIR, when set, wins
    numba_config.CACHE_DIR = _cache_dir()


def kernel_cached() -> bool:
    """Tell whether numba's cache holds a compiled run_batch (else the first call compiles)."""
    return any(Path(numba_config.CACHE_DIR).glob('**/batch.run_batch-*.nbi'))


# Stage codes, as simulate.STAGE_CODE.
STAGE1, STAGE2, DOCKED, FAULT, HOMING = 1, 2, 3, 5, 6
NX = 20  # augmented state, as simulate._Continuous
EVENT_TOL = 1e-5  # [s] as simulate.EVENT_TOL
EVENTS = ('t_handover', 't_switch', 't_dock', 't_end', 'stage', 'crossings',
          'crossing_stage')


def noise_tables(noise, t_max: float, seeds) -> np.ndarray:
    """Return one `usbl.noise_table` per seed (a single zero row each when disabled)."""
    if not noise.enabled:
        return np.zeros((len(seeds), 1, NOISE_COLS))
    return np.stack([noise_table(replace(noise, seed=int(sd)), t_max) for sd in seeds])


def simulate_batch(s, x0s, seeds, rec_every: int = 100, workers: int = 1) -> dict:
    """
    Simulate scenario s from each plant state x0s[i] (N x 6) with noise seed seeds[i].

    Returns arrays: the EVENTS columns (NaN where an event did not happen; 'stage' as
    simulate.STAGE_CODE), 'final' (N x 6 plant state at the stop or t_max) and 'traj'
    (N x n x 2 positions every rec_every steps, NaN after the end).
    """
    x0s = np.ascontiguousarray(x0s, dtype=float)
    n = x0s.shape[0]
    n_rec = int(math.ceil(s.sim.t_max / s.sim.dt / rec_every)) + 2
    traj = np.full((n, n_rec, 2), np.nan)
    events = np.full((n, len(EVENTS)), np.nan)
    final = np.full((n, 6), np.nan)
    tables = noise_tables(s.noise, s.sim.t_max, seeds)
    st = as_tuple(s)
    parts = np.array_split(np.arange(n), max(1, min(workers, n)))

    def work(idx):
        sl = slice(idx[0], idx[-1] + 1)
        run_batch(x0s[sl], tables[sl], st, rec_every, traj[sl], events[sl], final[sl])
    if len(parts) == 1:
        work(parts[0])
    else:
        with ThreadPoolExecutor(len(parts)) as pool:
            list(pool.map(work, parts))
    out = {name: events[:, i] for i, name in enumerate(EVENTS)}
    out.update(final=final, traj=traj)
    return out


@njit(inline='always', error_model='numpy')
def _sense(X, s, nz):
    """Return (what the laws see, the raw measurement) (simulate._Continuous.sense)."""
    m = measure(X, s, nz)
    if not observer_on(s.usbl):
        return m, m
    return estimate((X[17], X[18], X[19]), m, s.usbl, baseline(s.station)), m


@njit(inline='always', error_model='numpy')
def _deriv(X, t, stage, side, prof, nz, s, out):
    """Write the augmented X_dot into out; return (tau, measurement) (simulate._Continuous)."""
    m, m_raw = _sense(X, s, nz)
    out[:] = 0.0
    if observer_on(s.usbl):
        out[17], out[18], out[19] = observer_rates((X[17], X[18], X[19]), m_raw, t, s.usbl)
    tau_cmd = (0.0, 0.0, 0.0)
    if stage == STAGE1:
        a = stage1_law(m.t_l, m.t_r, m.u, m.v, m.w, s.stage1, s.vehicle)
        tau_cmd = (a.tau_u, 0.0, a.tau_w)
    elif stage == HOMING:
        a = homing_law(m.t_l, m.t_r, m.u, m.v, m.w, side, s.stage1, s.vehicle, s.approach)
        tau_cmd = (a.tau_u, 0.0, a.tau_w)
        out[15], out[16] = l_bar_rates(m.t_l, m.t_r, X[15], X[16], s.approach)
    elif stage == STAGE2:
        b = stage2_law(m.t_l, m.t_r, m.u, m.v, m.w, X[6:10], X[10:12],
                       profile_at(prof[0], prof[1], prof[2], t), s.stage2, s.vehicle)
        tau_cmd = (b.tau_u, b.tau_v, b.tau_w)
        out[6], out[7], out[8], out[9] = b.psi_hat_v_dot
        out[10], out[11] = b.psi_hat_w_dot
    filtering = stage == STAGE2 and s.actuation.filter_cutoff > 0.0
    y = (X[12], X[13], X[14])
    tau = applied(tau_cmd, y, filtering, s.actuation)
    out[0], out[1], out[2], out[3], out[4], out[5] = dynamics(
        X, tau, s.vehicle, (s.current.x, s.current.y))
    if filtering:
        out[12], out[13], out[14] = filter_rate(tau_cmd, y, s.actuation)
    return tau, m


@njit(inline='always', error_model='numpy')
def _range(X, m, s):
    """Return the supervisor's range [m] (simulate._Continuous.range_from)."""
    if is_choice(s.supervisor.range_source, 'true'):
        d = dock_position(s.station)
        return math.hypot(X[0] - d[0], X[1] - d[1])
    return range_to_dock(m.t_l, m.t_r)


@njit(inline='always', error_model='numpy')
def _rk4(X, t, h, stage, side, prof, nz, s, k1, w, Xn):
    """Write X after one RK4 step of h [s] into Xn, return it; w: 4 x NX work."""
    hh = 0.5 * h
    xt, k2, k3, k4 = w[0], w[1], w[2], w[3]
    for i in range(NX):
        xt[i] = X[i] + hh * k1[i]
    _deriv(xt, t + hh, stage, side, prof, nz, s, k2)
    for i in range(NX):
        xt[i] = X[i] + hh * k2[i]
    _deriv(xt, t + hh, stage, side, prof, nz, s, k3)
    for i in range(NX):
        xt[i] = X[i] + h * k3[i]
    _deriv(xt, t + h, stage, side, prof, nz, s, k4)
    for i in range(NX):
        Xn[i] = X[i] + (((k2[i] + k3[i]) * 2.0 + k1[i]) + k4[i]) * (h / 6.0)
    return Xn


@jitable
def _locate(X, t, h, stage, side, prof, nz, s, k1, thr, w):
    """Return (h*, X(t + h*)) where the range crosses thr (simulate._Continuous.locate)."""
    a, fa = 0.0, _range(X, _sense(X, s, nz)[0], s) - thr
    b = h
    Xb = _rk4(X, t, b, stage, side, prof, nz, s, k1, w, np.empty(NX))
    fb = _range(Xb, _sense(Xb, s, nz)[0], s) - thr
    for _ in range(60):
        c = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
        c = min(max(c, a + 1e-3 * (b - a)), b - 1e-3 * (b - a))
        Xc = _rk4(X, t, c, stage, side, prof, nz, s, k1, w, np.empty(NX))
        fc = _range(Xc, _sense(Xc, s, nz)[0], s) - thr
        if fc > 0.0:
            a, fa = c, fc
        else:
            b, fb, Xb = c, fc, Xc
        if b - a < EVENT_TOL:
            break
    return b, Xb


@njit(inline='always', error_model='numpy')
def _crosses(p0, p1, s) -> bool:
    """Return whether the segment p0-p1 [m] crosses the transponder baseline t_l-t_r."""
    (ax, ay), (bx, by) = s.station.t_l, s.station.t_r
    ex, ey = bx - ax, by - ay
    d0 = ex * (p0[1] - ay) - ey * (p0[0] - ax)
    d1 = ex * (p1[1] - ay) - ey * (p1[0] - ax)
    if (d0 > 0.0) == (d1 > 0.0):
        return False
    r = d0 / (d0 - d1)  # crossing point of the baseline's line, along p0-p1
    qx, qy = p0[0] + r * (p1[0] - p0[0]), p0[1] + r * (p1[1] - p0[1])
    f = ((qx - ax) * ex + (qy - ay) * ey) / (ex * ex + ey * ey)
    return 0.0 <= f <= 1.0


@njit(inline='always', error_model='numpy')
def _noise_at(table, t, rate):
    """Return the noise row held at t [s] (usbl.noise_row)."""
    k = min(int(t * rate + 1e-9), table.shape[0] - 1)
    return table[k]


@njit(cache=True, error_model='numpy')
def run_one(x0, table, s, rec_every, traj, events, final):
    """
    Simulate one run from plant state x0 (6) with noise table `table`.

    Writes traj[j] = (x, y) every rec_every steps (NaN after the end), events =
    (t_handover, t_switch, t_dock, t_end, stage code, crossings, stage
    at the first crossing) and final = plant state.
    """
    X = np.zeros(NX)
    X[0:6] = x0
    k_psi = 1.0 + s.stage2.psi_offset  # stage2.initial_estimates
    X[6], X[7], X[8], X[9] = (k_psi * s.vehicle.D_u, k_psi * s.vehicle.D_uu,
                              k_psi * s.vehicle.D_v, k_psi * s.vehicle.D_vv)
    X[10], X[11] = k_psi * s.vehicle.D_w, k_psi * s.vehicle.D_ww
    m0 = measure(X, s, table[0])
    X[16] = abs(distances(m0.t_l, m0.t_r)[1])  # l_y_bar(0): the first fix
    X[17], X[18], X[19] = from_fixes(m0.t_l, m0.t_r)
    stage = HOMING if is_choice(s.approach.mode, 'anywhere') else STAGE1
    side, prof = 0.0, (0.0, 0.0, 1.0)
    t_hand, t_switch, t_dock = np.nan, np.nan, np.nan
    dt, t, rate, t_max = s.sim.dt, 0.0, s.noise.rate_hz, s.sim.t_max
    tau_last = (0.0, 0.0, 0.0)
    have_prev, Xp, tp, hp, k1p, nzp = False, X, 0.0, 0.0, X, table[0]
    p_last = (X[0], X[1])
    crossings, k, j = 0, 0, 0
    work = np.empty((4, NX))
    kbuf, xbuf, nb = np.empty((2, NX)), np.empty((2, NX)), 0  # alternating, no allocation
    while True:
        nz = _noise_at(table, t, rate)
        if stage == HOMING:
            m = _sense(X, s, nz)[0]
            settling = t < s.approach.side_settle
            if side == 0.0 or settling:
                side = choose_side(m.t_l, m.t_r)
            if not settling and hand_over(X[15], X[16], s.approach):
                stage, t_hand = STAGE1, t
        k1 = kbuf[nb]  # kbuf[1 - nb] holds k1p
        tau, m = _deriv(X, t, stage, side, prof, nz, s, k1)
        rng = _range(X, m, s)
        thr = s.supervisor.switch_range if stage == STAGE1 else s.supervisor.dock_range
        if have_prev and rng <= thr and stage != HOMING:
            h_e, X = _locate(Xp, tp, hp, stage, side, prof, nzp, s, k1p, thr, work)
            t = tp + h_e
            m_e = _sense(X, s, nzp)[0]
            if stage == STAGE1:
                stage, t_switch = STAGE2, t
                l0 = distances(m_e.t_l, m_e.t_r)[0]
                prof = (l0, t, profile_duration(l0, s.stage2))
                X[12], X[13], X[14] = tau_last  # bumpless filter start
            else:
                stage, t_dock = DOCKED, t
            have_prev = False
            p_last = (X[0], X[1])
            continue
        for i in range(NX):
            if not math.isfinite(X[i]):
                stage = FAULT
        p_new = (X[0], X[1])
        if _crosses(p_last, p_new, s):
            crossings += 1
            if crossings == 1:
                events[6] = stage
        p_last = p_new
        if k % rec_every == 0 and j < traj.shape[0]:
            traj[j, 0], traj[j, 1] = X[0], X[1]
            j += 1
        k += 1
        tau_last = tau
        if stage == DOCKED or stage == FAULT or t >= t_max - 1e-9:
            break
        h = min(dt, t_max - t)
        have_prev, Xp, tp, hp, k1p, nzp = True, X, t, h, k1, nz
        X, t = _rk4(X, t, h, stage, side, prof, nz, s, k1, work, xbuf[nb]), t + h
        nb = 1 - nb  # X is xbuf[old nb]; Xp (still needed) is the X before it
    if j < traj.shape[0]:
        traj[j, 0], traj[j, 1] = X[0], X[1]
    events[0], events[1], events[2], events[3] = t_hand, t_switch, t_dock, t
    events[4], events[5] = stage, crossings
    final[:] = X[0:6]


@njit(cache=True, nogil=True, error_model='numpy')
def run_batch(x0s, tables, s, rec_every, traj, events, final):
    """
    Simulate runs i = 0..N-1 from x0s[i] with noise tables[i] (see run_one).

    Releases the GIL, so threads can run disjoint slices of the arrays in parallel.
    """
    for i in range(x0s.shape[0]):
        run_one(x0s[i], tables[i], s, rec_every, traj[i], events[i], final[i])


numba_config.CACHE_DIR = _USER_CACHE_DIR  # the folder is bound when a kernel is defined
