"""
The paper's figures (Figs. 4-7, or 8-11 with noise) from a history of named columns.

The history is any mapping name -> 1-D array with the columns of
`core.simulate.COLS` that it has (an offline run, or a bag read back): a figure is
drawn from what is there, a missing column is left out of it.
"""

from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

NAMES = ('trajectory', 'velocities', 'inputs', 'errors')


def _has(h, *names):
    return all(n in h and len(h[n]) for n in names)


def _switch_line(ax, t_switch):
    if t_switch is not None:
        ax.axvline(t_switch, color='0.5', ls=':', lw=1)


def plot_trajectory(ax, h, station, t_switch):
    """Fig. 4: trajectory, transponders (red crosses), start, switch and end."""
    ax.plot(h['x'], h['y'], lw=1.2, label='vehicle')
    tl, tr = station
    ax.plot([tl[0], tr[0]], [tl[1], tr[1]], 'rx', ms=8, mew=2, label='transponders')
    ax.plot(h['x'][0], h['y'][0], 'go', label='start')
    if t_switch is not None and _has(h, 't'):
        k = int(np.searchsorted(h['t'], t_switch))
        k = min(k, len(h['t']) - 1)
        ax.plot(h['x'][k], h['y'][k], 'ks', mfc='none', label='stage switch')
    ax.plot(h['x'][-1], h['y'][-1], 'k*', label='end')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_aspect('equal', adjustable='datalim')
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)


def _series(fig, h, rows, t_switch, t_key='t'):
    axes = fig.subplots(len(rows), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (ylabel, names) in zip(axes, rows):
        for n in names:
            if _has(h, n):
                ax.plot(h[t_key], h[n], lw=1, label=n)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if sum(_has(h, n) for n in names) > 1:
            ax.legend(fontsize=7, loc='upper right')
        _switch_line(ax, t_switch)
    axes[-1].set_xlabel('t [s]')
    return axes


def write_figures(h, out_dir, station, t_switch=None, noisy=False, title=''):
    """Write the four figures as PNG files into out_dir; return their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    first = 8 if noisy else 4
    paths = []
    specs = {
        'velocities': [('u [m/s]', ['u']), ('v [m/s]', ['v']), ('w [rad/s]', ['w'])],
        'inputs': [('tau_u [N]', ['tau_u']), ('tau_v [N]', ['tau_v']),
                   ('tau_w [N m]', ['tau_w'])],
        'errors': [('stage 1', ['z1_scaled', 'z2', 'z3x', 'z3y', 'z4']),
                   ('stage 2', ['z6x', 'z6y', 'z7', 'z8x', 'z8y', 'z9']),
                   ('l [m], alpha_1 [rad]', ['l_x', 'l_y', 'alpha_1'])],
    }
    h = dict(h)
    if 'z1' in h:
        h['z1_scaled'] = np.asarray(h['z1']) / 100.0  # z1/100 [m^2] fits the other axes
    for i, name in enumerate(NAMES):
        fig = plt.figure(figsize=(7, 6 if name != 'trajectory' else 6))
        if name == 'trajectory':
            if not _has(h, 'x', 'y'):
                plt.close(fig)
                continue
            plot_trajectory(fig.add_subplot(1, 1, 1), h, station, t_switch)
        else:
            if not _has(h, 't'):
                plt.close(fig)
                continue
            _series(fig, h, specs[name], t_switch)
        fig.suptitle(f'Fig. {first + i}: {name}' + (f' ({title})' if title else ''))
        fig.tight_layout()
        p = out / f'fig{first + i}_{name}.png'
        fig.savefig(p, dpi=110)
        plt.close(fig)
        paths.append(p)
    return paths


OUTCOME_STYLE = (('docked', 'tab:green'), ('never reached the switch range', 'tab:red'),
                 ('switched, not docked', 'tab:orange'), ('fault', 'k'))


def write_campaign_figure(c, s, out_dir, n_traj: int = 8):
    """
    Write the campaign figure (starts by outcome, a few trajectories); return its path.

    c is a `core.campaign.Campaign`, s its Scenario. The trajectories shown are the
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
