"""
The paper's figures (Figs. 4-7, or 8-11 with noise) from a history of named columns.

Fig. 4 trajectory (headings, switch circle, docking path), Fig. 5 velocities, Fig. 6
inputs (applied, unsaturated command, limits), Fig. 7 errors (units on every panel,
alpha_1 in degrees, l_xd against l_x), and a figure the paper does not have: the
stage-2 damping estimates against their true values. Each file's title (and its PNG
Title metadata) names the paper figure it reproduces.

The history is any mapping name -> 1-D array with the columns of
`core.sim.simulate.COLS` that it has (an offline run, or a bag read back): a figure is
drawn from what is there, a missing column is left out of it.
"""

from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

NAMES = ('trajectory', 'velocities', 'inputs', 'errors')
PAPER_FIG = {'trajectory': 4, 'velocities': 5, 'inputs': 6, 'errors': 7}  # 8-11 noisy
# vehicle.<name>, its unit; the estimate is the column psi_hat_<name without '_'>
DAMPING = (('D_u', 'kg/s'), ('D_uu', 'kg/m'), ('D_v', 'kg/s'), ('D_vv', 'kg/m'),
           ('D_w', 'kg m^2/s'), ('D_ww', 'kg m^2'))
OFF_SCALE = 3.0  # an input axis shows up to this many times the saturation limit


def _has(h, *names):
    return all(n in h and len(h[n]) for n in names)


def _switch_line(ax, t_switch):
    if t_switch is not None:
        ax.axvline(t_switch, color='0.5', ls=':', lw=1)


def plot_trajectory(ax, h, station, t_switch, switch_range=None):
    """
    Fig. 4: trajectory with headings, transponders, docking path, switch circle, events.

    station is (t_l, t_r) [m]; switch_range [m] draws the circle of the stage switch.
    """
    from .core.params import Station
    from .core.models import scene
    st = Station(t_l=tuple(station[0]), t_r=tuple(station[1]))
    x, y = np.asarray(h['x'], float), np.asarray(h['y'], float)
    ax.plot(x, y, lw=1.2, label='vehicle')
    if _has(h, 'psi'):
        k = scene.arrow_points(x, y, 14)
        psi = np.asarray(h['psi'], float)[k]
        ext = max(np.nanmax(x) - np.nanmin(x), np.nanmax(y) - np.nanmin(y), 1.0)
        ax.quiver(x[k], y[k], np.cos(psi), np.sin(psi), angles='xy', scale_units='xy',
                  scale=1.0 / (0.045 * ext), width=0.004, color='tab:blue',
                  label='heading (body x)')
    tp = scene.transponders(st)
    ax.plot(tp[:, 0], tp[:, 1], 'rx', ms=8, mew=2, label='transponders')
    if switch_range is not None:
        c = scene.switch_circle(st, switch_range)
        ax.plot(c[:, 0], c[:, 1], '--', color='0.45', lw=1,
                label=f'switch circle ({switch_range:g} m)')
        path = scene.docking_path(st, 1.5 * switch_range)
        ax.plot(path[:, 0], path[:, 1], '-', color='tab:green', lw=1, alpha=0.7,
                label='docking path (l_y = 0)')
    ax.plot(x[0], y[0], 'go', label='start')
    if t_switch is not None and _has(h, 't'):
        k = int(np.searchsorted(h['t'], t_switch))
        k = min(k, len(h['t']) - 1)
        ax.plot(x[k], y[k], 'ks', mfc='none', label='stage switch')
    ax.plot(x[-1], y[-1], 'k*', label='end')
    ax.set_xlabel('x [m] (world frame)')
    ax.set_ylabel('y [m]')
    ax.set_aspect('equal', adjustable='datalim')
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)


def _series(fig, h, rows, t_switch, t_key='t'):
    """Draw one panel per row (ylabel, [(column, label, style)...]) against t."""
    axes = fig.subplots(len(rows), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (ylabel, series) in zip(axes, rows):
        drawn = 0
        for item in series:
            n, label, style = item if isinstance(item, tuple) else (item, item, {})
            if _has(h, n):
                ax.plot(h[t_key], h[n], label=label, **{'lw': 1, **style})
                drawn += 1
        ax.set_ylabel(ylabel, fontsize=8)
        ax.grid(True, alpha=0.3)
        if drawn > 1:
            ax.legend(fontsize=7, loc='upper right')
        _switch_line(ax, t_switch)
    axes[-1].set_xlabel('t [s]')
    return axes


def _inputs(fig, h, t_switch, limits):
    """
    Fig. 6: applied tau (saturated) and the law's unsaturated command, with the limits.

    The unsaturated command of the paper's scenario peaks at tens of kN, 100 times the
    limits; the axis stops at OFF_SCALE times the limit and the peak is written in.
    """
    rows = [('tau_u [N]', 'tau_u'), ('tau_v [N]', 'tau_v'), ('tau_w [N m]', 'tau_w')]
    axes = _series(fig, h, [(label, [(n, f'{n} applied', {})]) for label, n in rows],
                   t_switch)
    for ax, (_, n), lim in zip(axes, rows, limits or (None,) * 3):
        cmd = n + '_cmd'
        if _has(h, cmd):
            c = np.asarray(h[cmd], float)
            ax.plot(h['t'], c, lw=0.8, ls='--', color='tab:orange',
                    label=f'{n}_cmd (law, before saturation)')
            peak = np.nanmax(np.abs(c)) if np.isfinite(c).any() else 0.0
            if lim is not None and peak > OFF_SCALE * lim:
                ax.set_ylim(-OFF_SCALE * lim, OFF_SCALE * lim)
                ax.text(0.01, 0.04, f'{cmd} peaks at {peak:,.0f} (off scale)',
                        transform=ax.transAxes, fontsize=7, color='tab:orange')
        if lim is not None:
            for sgn in (1, -1):
                ax.axhline(sgn * lim, color='tab:red', lw=0.8, ls=':',
                           label=f'limit +/-{lim:g}' if sgn > 0 else None)
        if len(ax.get_lines()) > 1:
            ax.legend(fontsize=6, loc='upper right')


ERROR_ROWS = [
    ('z1 [m^2]', [('z1', 'z1 = |t_l|^2 - |t_r|^2 (stage 1)', {})]),
    ('velocity errors [m/s]', [('z2', 'z2 (stage 1)', {}), ('z3x', 'z3x (stage 1)', {}),
                               ('z3y', 'z3y (stage 1)', {}), ('z8x', 'z8x (stage 2)', {}),
                               ('z8y', 'z8y (stage 2)', {})]),
    ('yaw-rate errors [rad/s]', [('z4', 'z4 (stage 1)', {}), ('z9', 'z9 (stage 2)', {})]),
    ('distances [m]', [('l_x', 'l_x', {}), ('l_xd', 'l_xd (desired l_x, stage 2)',
                                            {'ls': '--'}),
                       ('l_y', 'l_y', {}), ('z6x', 'z6x = l_x - l_xd', {'lw': 0.8})]),
    ('alpha_1 [deg]', [('alpha_1_deg', 'alpha_1 (= z7 in stage 2)', {})]),
]


def _damping(fig, h, t_switch, true):
    """Draw the stage-2 damping estimates psi_hat, eqs. (31)-(32), against the true values."""
    axes = fig.subplots(3, 2, sharex=True).ravel()
    for ax, (name, unit) in zip(axes, DAMPING):
        col = 'psi_hat_' + name.replace('_', '')
        if _has(h, col):
            ax.plot(h['t'], h[col], lw=1, label='estimate')
        if true is not None:
            ax.axhline(true[name], color='k', ls='--', lw=0.8, label='true (vehicle)')
        ax.set_ylabel(f'{name} [{unit}]', fontsize=8)
        ax.grid(True, alpha=0.3)
        _switch_line(ax, t_switch)
    axes[0].legend(fontsize=7)
    for ax in axes[-2:]:
        ax.set_xlabel('t [s]')


def _save(fig, path, title, description):
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110, metadata={'Title': title, 'Description': description})
    plt.close(fig)
    return path


def write_figures(h, out_dir, station, t_switch=None, noisy=False, title='', scenario=None):
    """
    Write the figures as PNG files into out_dir; return their paths.

    Figs. 4-7 of the paper (8-11 with noise), each titled with the figure it reproduces,
    and the damping estimates (not a figure of the paper). With the scenario, Fig. 4
    has the switch circle and docking path, Fig. 6 the saturation limits, and the
    damping figure the true values.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    first = 8 if noisy else 4
    what = 'noisy, Section 4' if noisy else 'noise-free, Section 4'
    extra = f' ({title})' if title else ''
    h = dict(h)
    if 'alpha_1' in h:
        h['alpha_1_deg'] = np.degrees(np.asarray(h['alpha_1'], float))
    a = scenario.actuation if scenario is not None else None
    limits = (a.tau_u_max, a.tau_v_max, a.tau_w_max) if a is not None else None
    paths = []
    for name in NAMES:
        num = PAPER_FIG[name] - 4 + first
        path = out / f'fig{num}_{name}.png'
        head = f'Fig. {num} of the paper ({what}): {name}{extra}'
        if name == 'trajectory':
            if not _has(h, 'x', 'y'):
                continue
            fig = plt.figure(figsize=(7, 6))
            rng = scenario.supervisor.switch_range if scenario is not None else None
            plot_trajectory(fig.add_subplot(1, 1, 1), h, station, t_switch, rng)
        elif not _has(h, 't'):
            continue
        elif name == 'velocities':
            fig = plt.figure(figsize=(7, 6))
            _series(fig, h, [('u [m/s]', ['u']), ('v [m/s]', ['v']), ('w [rad/s]', ['w'])],
                    t_switch)
        elif name == 'inputs':
            fig = plt.figure(figsize=(7, 6))
            _inputs(fig, h, t_switch, limits)
        else:
            fig = plt.figure(figsize=(7, 9))
            _series(fig, h, ERROR_ROWS, t_switch)
        paths.append(_save(fig, path, head, f'auv_docking: reproduces Fig. {num} of the '
                                            f'paper (two-step AUV docking, 2014)'))
    if _has(h, 't') and any(_has(h, 'psi_hat_' + n.replace('_', '')) for n, _ in DAMPING):
        v = scenario.vehicle if scenario is not None else None
        true = {n: getattr(v, n) for n, _ in DAMPING} if v is not None else None
        fig = plt.figure(figsize=(8, 6))
        _damping(fig, h, t_switch, true)
        paths.append(_save(fig, out / 'damping_estimates.png',
                           'Stage-2 damping estimates, eqs. (31)-(32) (no figure of the '
                           f'paper){extra}',
                           'auv_docking: the adaptation of stage 2; the paper has no '
                           'figure of it'))
    return paths


OUTCOME_STYLE = (('docked', 'tab:green'), ('never reached the switch range', 'tab:red'),
                 ('switched, not docked', 'tab:orange'), ('fault', 'k'))


def write_campaign_figure(c, s, out_dir, n_traj: int = 8):
    """
    Write the campaign figure (starts by outcome, a few trajectories); return its path.

    c is a `core.sim.campaign.Campaign`, s its Scenario. The trajectories shown are the
    first failures of each kind and the first docked runs, up to n_traj in all (at most
    campaign.N_TRAJ of each kind: the trajectories a Campaign keeps).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7.5, 7))
    shown = []
    for code in (1, 2, 3, 0):
        idx = np.flatnonzero(c.outcome == code)
        shown += list(idx[:max(1, n_traj // 4) if code else n_traj])
    shown = shown[:n_traj] if len(shown) > n_traj else shown
    for i in shown:
        tr = c.traj[int(i)]
        ax.plot(tr[:, 0], tr[:, 1], lw=0.8, color=OUTCOME_STYLE[c.outcome[i]][1], alpha=0.7)
    for code, (label, color) in enumerate(OUTCOME_STYLE):
        sel = c.outcome == code
        if sel.any():
            ax.scatter(c.x0[sel, 0], c.x0[sel, 1], s=6, color=color,
                       label=f'{label} ({int(sel.sum())})')
    tl, tr_ = s.station.t_l, s.station.t_r
    ax.plot([tl[0], tr_[0]], [tl[1], tr_[1]], 'b-', lw=2)
    ax.plot([tl[0], tr_[0]], [tl[1], tr_[1]], 'rx', ms=8, mew=2, label='transponders')
    ax.add_patch(plt.Circle(((tl[0] + tr_[0]) / 2, (tl[1] + tr_[1]) / 2),
                            s.supervisor.switch_range, fill=False, ls='--', color='0.5'))
    r = np.hypot(c.x0[:, 0], c.x0[:, 1]).max() * 1.3
    ax.set_xlim(-r, r)
    ax.set_ylim(-r, r)
    ax.set_aspect('equal')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc='lower left')
    ax.set_title(f'approach.mode {s.approach.mode}, noise {"on" if s.noise.enabled else "off"}:'
                 f' {int((c.outcome == 0).sum())}/{c.outcome.size} docked')
    fig.tight_layout()
    p = out / f'montecarlo_{s.approach.mode}.png'
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p
