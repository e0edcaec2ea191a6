"""
Offline closed loop: fixed-step RK4, continuous or zero-order-hold control.

Continuous mode (sim.continuous): the law is evaluated inside every RK4 stage
and the damping estimates and actuation filter are integrated with the plant, as in the
paper. The switch and the stop are located inside the step (regula falsi on the step
length) to well below 1 ms. ZOH mode (sim.continuous false): the discrete controller of
`controller.step`, exactly what the ROS node runs, is called once per control period and
its command held for 1 / sim.control_rate_hz while the plant is integrated with RK4.
"""

from dataclasses import dataclass
import math
import time

import numpy as np

from . import actuation, approach, controller, observer
from .params import Scenario
from .runtime import ControllerRuntime
from .stage1 import alpha_1, stage1_law, Stage1Terms
from .stage2 import distances, stage2_law, Stage2Terms
from .supervisor import ACTIVE, Stage
from .usbl import baseline, dock_position, measure, noise_row, noise_table, range_to_dock
from .usbl_sim import UsblSimulator
from .vehicle import dynamics

COLS = ('t', 'x', 'y', 'psi', 'u', 'v', 'w', 'tau_u_cmd', 'tau_v_cmd', 'tau_w_cmd',
        'tau_u', 'tau_v', 'tau_w', 'stage', 'range', 'l_x', 'l_y', 'alpha_1',
        'z1', 'z2', 'z3x', 'z3y', 'z4', 'z6x', 'z6y', 'z7', 'z8x', 'z8y', 'z9', 'l_xd',
        'psi_hat_Du', 'psi_hat_Duu', 'psi_hat_Dv', 'psi_hat_Dvv', 'psi_hat_Dw', 'psi_hat_Dww')
COL = {name: i for i, name in enumerate(COLS)}
STAGE_CODE = {Stage.IDLE: 0, Stage.STAGE1: 1, Stage.STAGE2: 2, Stage.DOCKED: 3,
              Stage.ABORTED: 4, Stage.FAULT: 5, Stage.HOMING: 6}
NAN = math.nan
EVENT_TOL = 1e-5  # [s] event location tolerance


@dataclass(frozen=True)
class Result:
    """A run's history (one row per logged step, columns COLS) and its events."""

    log: np.ndarray
    t_switch: float | None
    t_dock: float | None
    final_stage: Stage
    wall_time_s: float
    scenario: Scenario

    def col(self, name: str) -> np.ndarray:
        """Return one column of the history by name."""
        return self.log[:, COL[name]]

    @property
    def docked(self) -> bool:
        """Whether the run ended docked."""
        return self.final_stage == Stage.DOCKED

    def summary(self) -> dict:
        """Return the machine-readable run report: the keys of `docking_sim --json`."""
        last = self.log[-1]
        x = (last[COL['x']], last[COL['y']], last[COL['psi']])
        fl = final_errors(x, self.scenario)

        def peak(name):
            return float(np.nanmax(np.abs(self.col(name))))
        return {
            't_switch': self.t_switch, 't_dock': self.t_dock, 'docked': self.docked,
            'stage': self.final_stage.value, 't_end': float(last[COL['t']]),
            'final': fl,
            'peak': {'tau_u': peak('tau_u_cmd'), 'tau_v': peak('tau_v_cmd'),
                     'tau_w': peak('tau_w_cmd')},
            'wall_time_s': self.wall_time_s,
        }


def final_errors(pose, s: Scenario) -> dict:
    """Return the true l_x, l_y [m] and alpha_1 [rad] at a pose (x, y, psi)."""
    from .usbl import transponders_body
    t_l, t_r = transponders_body((pose[0], pose[1]), pose[2], s.station)
    l_x, l_y = distances(t_l, t_r)
    return {'l_x': float(l_x), 'l_y': float(l_y), 'alpha_1': float(alpha_1(t_l, t_r))}


def log_row(t, x, tau_cmd, tau, stage, rng, terms, l_xd, pv, pw, m):
    """Return one history row."""
    l_x, l_y = distances(m.t_l, m.t_r)
    row = [t, *x[:6], *tau_cmd, *tau, STAGE_CODE[stage], rng, l_x, l_y,
           alpha_1(m.t_l, m.t_r)] + [NAN] * 12 + [*pv, *pw]
    if isinstance(terms, Stage1Terms):
        row[COL['z1']:COL['z4'] + 1] = [terms.z1, terms.z2, *terms.z3, terms.z4]
    elif isinstance(terms, Stage2Terms):
        row[COL['z6x']:COL['z9'] + 1] = [*terms.z6, terms.z7, *terms.z8, terms.z9]
        row[COL['l_xd']] = l_xd
    return row


class _Continuous:
    """
    The augmented ODE of continuous mode: plant, estimates, filters, station observer.

    X = [x (6), psi_hat_v (4), psi_hat_w (2), actuation filter y (3), l_x_bar, l_y_bar,
    observer c_x, c_y, b (core.observer; constant when it is off)].
    """

    def __init__(self, s: Scenario, noise):
        self.s = s
        self.noise = noise
        self.dock = dock_position(s.station)
        self.current = (s.current.x, s.current.y)
        self.filter_on = s.actuation.filter_cutoff > 0.0
        self.observer_on = observer.enabled(s.usbl)
        self.L_t = baseline(s.station)

    def sense(self, xl, nz):
        """Return (what the laws see, the raw measurement) at augmented state xl."""
        m = measure(xl, self.s, nz)
        if not self.observer_on:
            return m, m
        return observer.estimate(xl[17:20], m, self.s.usbl, self.L_t), m

    def range_of(self, X, nz) -> float:
        """Return the range the supervisor decides on."""
        if self.s.supervisor.range_source == 'true':
            return math.hypot(X[0] - self.dock[0], X[1] - self.dock[1])
        m = self.sense(X.tolist(), nz)[0]
        return range_to_dock(m.t_l, m.t_r)

    def deriv(self, X, t, stage, cs, nz):
        """Return (X_dot, tau_cmd, tau, terms, measurement) for augmented state X."""
        xl = X.tolist()
        s = self.s
        m, m_raw = self.sense(xl, nz)
        do = observer.rates(xl[17:20], m_raw, t, s.usbl) if self.observer_on else (0.0,) * 3
        dl = (0.0, 0.0)
        if stage is Stage.STAGE1:
            terms = stage1_law(m.t_l, m.t_r, m.u, m.v, m.w, s.stage1, s.vehicle)
            tau_cmd = (terms.tau_u, 0.0, terms.tau_w)
            dp = (0.0,) * 6
        elif stage is Stage.HOMING:
            terms = approach.homing_law(m.t_l, m.t_r, m.u, m.v, m.w, cs.side, s.stage1,
                                        s.vehicle, s.approach)
            tau_cmd = (terms.tau_u, 0.0, terms.tau_w)
            dp = (0.0,) * 6
            dl = approach.l_bar_rates(m.t_l, m.t_r, xl[15], xl[16], s.approach)
        elif stage is Stage.STAGE2:
            terms = stage2_law(m.t_l, m.t_r, m.u, m.v, m.w, xl[6:10], xl[10:12],
                               cs.profile.at(t), s.stage2, s.vehicle)
            tau_cmd = (terms.tau_u, terms.tau_v, terms.tau_w)
            dp = (*terms.psi_hat_v_dot, *terms.psi_hat_w_dot)
        else:
            terms, tau_cmd, dp = None, (0.0, 0.0, 0.0), (0.0,) * 6
        filtering = stage is Stage.STAGE2 and self.filter_on
        y = xl[12:15]
        tau = actuation.applied(tau_cmd, y, filtering, s.actuation)
        dx = dynamics(xl, tau, s.vehicle, self.current)
        dy = actuation.filter_rate(tau_cmd, y, s.actuation) if filtering else (0.0,) * 3
        return np.array((*dx, *dp, *dy, *dl, *do)), tau_cmd, tau, terms, m

    def range_from(self, X, m) -> float:
        """Return the supervisor's range given the state and its measurement."""
        if self.s.supervisor.range_source == 'true':
            return math.hypot(X[0] - self.dock[0], X[1] - self.dock[1])
        return range_to_dock(m.t_l, m.t_r)

    def rk4(self, X, t, h, stage, cs, nz, k1=None):
        """Return X after one RK4 step of h [s]; k1 may be passed in."""
        f = self.deriv
        if k1 is None:
            k1 = f(X, t, stage, cs, nz)[0]
        hh = 0.5 * h
        k2 = f(X + hh * k1, t + hh, stage, cs, nz)[0]
        k3 = f(X + hh * k2, t + hh, stage, cs, nz)[0]
        k4 = f(X + h * k3, t + h, stage, cs, nz)[0]
        k2 += k3
        k2 *= 2.0
        k2 += k1
        k2 += k4
        k2 *= h / 6.0
        return X + k2

    def locate(self, X, t, h, stage, cs, nz, k1, threshold):
        """Return (h*, X(t + h*)) where the range crosses threshold inside the step."""
        a, fa = 0.0, self.range_of(X, nz) - threshold
        b = h
        Xb = self.rk4(X, t, b, stage, cs, nz, k1)
        fb = self.range_of(Xb, nz) - threshold
        for _ in range(60):
            c = b - fb * (b - a) / (fb - fa) if fb != fa else 0.5 * (a + b)
            c = min(max(c, a + 1e-3 * (b - a)), b - 1e-3 * (b - a))
            Xc = self.rk4(X, t, c, stage, cs, nz, k1)
            fc = self.range_of(Xc, nz) - threshold
            if fc > 0.0:
                a, fa = c, fc
            else:
                b, fb, Xb = c, fc, Xc
            if b - a < EVENT_TOL:
                break
        return b, Xb


def _initial_x(s: Scenario):
    i = s.initial
    return [i.x, i.y, math.radians(i.yaw_deg), i.u, i.v, i.w]


def _new_log(n_rows: int):
    return np.full((n_rows, len(COLS)), NAN)


def simulate(s: Scenario) -> Result:
    """Run the scenario to docked or sim.t_max and return its Result."""
    wall0 = time.perf_counter()
    if not s.sim.continuous:
        log, cs, t_end = _run_zoh(s)
    else:
        log, cs, t_end = _run_continuous(s)
    return Result(log, cs.sup.t_switch, cs.sup.t_dock, cs.sup.stage,
                  time.perf_counter() - wall0, s)


def _run_continuous(s: Scenario):
    """Continuous-mode loop; returns (log, controller state, t_end)."""
    noise = noise_table(s.noise, s.sim.t_max)
    ode = _Continuous(s, noise)
    cs = controller.initial_state(s, started=True)
    x0 = _initial_x(s)
    nz0 = noise_row(noise, 0.0, s.noise.rate_hz) if s.noise.enabled else None
    m0 = measure(x0, s, nz0)
    X = np.array(x0 + list(cs.psi_hat_v) + list(cs.psi_hat_w) + [0.0] * 3
                 + [cs.l_x_bar, abs(distances(m0.t_l, m0.t_r)[1])]
                 + list(observer.from_fixes(m0.t_l, m0.t_r)))
    dt, t, rate = s.sim.dt, 0.0, s.noise.rate_hz
    log = _new_log(int(math.ceil(s.sim.t_max / dt)) + 4)
    k = 0
    prev = None  # (X, t, h, k1, nz) of the last step, for event location
    while True:
        nz = noise_row(noise, t, rate) if s.noise.enabled else None
        if cs.sup.stage == Stage.HOMING:  # side on the first fix; hand-over on step bounds
            m = ode.sense(X.tolist(), nz)[0]
            cs = controller.advance_homing(
                controller.replace(cs, l_x_bar=X[15], l_y_bar=X[16]), m, t, s)
        stage = cs.sup.stage
        k1, tau_cmd, tau, terms, m = ode.deriv(X, t, stage, cs, nz)
        rng = ode.range_from(X, m)
        thr = s.supervisor.switch_range if stage == Stage.STAGE1 else s.supervisor.dock_range
        if prev is not None and rng <= thr and stage != Stage.HOMING:
            Xp, tp, hp, k1p, nzp = prev
            h_e, X = ode.locate(Xp, tp, hp, stage, cs, nzp, k1p, thr)
            t = tp + h_e
            m_e = ode.sense(X.tolist(), nzp)[0]
            cs = controller.advance_stage(cs, thr, m_e, t, s)
            if cs.sup.stage == Stage.STAGE2:
                X[12:15] = cs.tau_last  # bumpless filter start
            prev = None
            continue
        l_xd = cs.profile.at(t)[0] if cs.profile is not None else NAN
        log[k] = log_row(t, X, tau_cmd, tau, stage, rng, terms, l_xd, X[6:10], X[10:12], m)
        k += 1
        cs = controller.replace(cs, tau_last=tau)
        if stage not in ACTIVE or t >= s.sim.t_max - 1e-9:
            break
        h = min(dt, s.sim.t_max - t)
        prev = (X, t, h, k1, nz)
        X, t = ode.rk4(X, t, h, stage, cs, nz, k1), t + h
    return log[:k], cs, t


def _run_zoh(s: Scenario):
    """
    ZOH-mode loop around the onboard runtime; returns (log, controller state, t_end).

    The same ControllerRuntime as the node (input checks, fix tracking, safe states)
    is fed by the USBL model of core.usbl_sim (ideal, or a real one with usbl.rate_hz).
    """
    noise = noise_table(s.noise, s.sim.t_max)
    Tc = 1.0 / s.sim.control_rate_hz
    n_sub = max(1, int(round(Tc / s.sim.dt)))
    h = Tc / n_sub
    current = (s.current.x, s.current.y)
    dock = dock_position(s.station)
    rt = ControllerRuntime(s, started=True)
    usim = UsblSimulator(s)
    frame = s.safety.frame_id
    x = tuple(_initial_x(s))
    x_prev, t_prev = x, 0.0
    n_ticks = int(math.ceil(s.sim.t_max / Tc)) + 2
    log = _new_log(n_ticks + 1)
    for k in range(n_ticks):
        t = k * Tc
        xl = x
        nz = noise_row(noise, t, s.noise.rate_hz) if s.noise.enabled else None
        m = measure(xl, s, nz)
        for f in usim.fixes(t_prev, x_prev, t, xl):
            rt.on_fix(f.side, f.t_stamp, f.p[0], f.p[1], frame)
        rt.on_twist(t, m.u, m.v, m.w, frame)
        rng = math.hypot(x[0] - dock[0], x[1] - dock[1]) \
            if s.supervisor.range_source == 'true' else None
        pv, pw = rt.cs.psi_hat_v, rt.cs.psi_hat_w
        res = rt.step(t, Tc, range_m=rng)
        cs = rt.cs
        l_xd = cs.profile.at(t)[0] if cs.profile is not None else NAN
        if res.out is not None:
            log[k] = log_row(t, x, res.out.tau_cmd, res.out.tau, cs.sup.stage,
                             res.out.range_m, res.out.terms, l_xd, pv, pw, res.measurement)
        else:
            log[k] = log_row(t, x, res.tau, res.tau, Stage.FAULT if res.faults
                             else cs.sup.stage, NAN, None, l_xd, pv, pw, m)
        if cs.sup.stage not in ACTIVE or t >= s.sim.t_max - 1e-9:
            return log[:k + 1], cs, t
        x_prev, t_prev = xl, t
        for _ in range(n_sub):
            x = rk4_plant(x, res.tau, h, s, current)
    return log[:n_ticks], rt.cs, t  # pragma: no cover


def rk4_plant(x, tau, h, s, current):
    """
    Return the plant state (a 6-tuple) after one RK4 step of h [s] with tau held.

    Plain floats: for a 6-vector, numpy's per-operation overhead costs more than the
    arithmetic (9 us against 5 us a step); the operations and their order are the same.
    """
    veh = s.vehicle
    hh = 0.5 * h
    k1 = dynamics(x, tau, veh, current)
    k2 = dynamics([a + hh * b for a, b in zip(x, k1)], tau, veh, current)
    k3 = dynamics([a + hh * b for a, b in zip(x, k2)], tau, veh, current)
    k4 = dynamics([a + h * b for a, b in zip(x, k3)], tau, veh, current)
    h6 = h / 6.0
    return tuple(a + h6 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                 for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4))
