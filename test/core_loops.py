"""
Closed-loop trajectories for the core's derivative checks (a helper, not collected).

Each helper integrates the true plant (eqs. (1) and (3), Table I) with a fixed-step RK4
and NO saturation, so the paper's assumptions (u_dot = -K2 z2 in stage 1, the exact
cancellations of (29)-(30) in stage 2) hold along the trajectory. The law is evaluated
on noise-free fixes inside every RK4 stage, as in the paper's continuous-time analysis.
Derivatives along a trajectory are then checked with central differences
(f(t + h) - f(t - h)) / 2h of the logged samples.
"""

from auv_docking.core.laws.stage1 import stage1_law
from auv_docking.core.laws.stage2 import stage2_law
from auv_docking.core.models.usbl import transponders_body
from auv_docking.core.models.vehicle import dynamics
import numpy as np

H = 1e-3  # [s] RK4 step and finite-difference spacing


def rk4_path(f, x0, t_end: float, h: float = H):
    """Return (t, X): RK4 samples of x_dot = f(t, x) from x0 at t = 0, step h [s]."""
    n = int(round(t_end / h))
    X = np.empty((n + 1, len(x0)))
    X[0] = x0
    for k in range(n):
        t, x = k * h, X[k]
        k1 = f(t, x)
        k2 = f(t + 0.5 * h, x + 0.5 * h * k1)
        k3 = f(t + 0.5 * h, x + 0.5 * h * k2)
        k4 = f(t + h, x + h * k3)
        X[k + 1] = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return np.arange(n + 1) * h, X


def central_diff(values, h: float = H):
    """Return (f[k+1] - f[k-1]) / 2h for samples f (first axis is time), k = 1..n-1."""
    values = np.asarray(values, dtype=float)
    return (values[2:] - values[:-2]) / (2.0 * h)


def fixes(x, scenario):
    """Return the noise-free body-frame transponder fixes t_l, t_r at plant state x."""
    return transponders_body((x[0], x[1]), x[2], scenario.station)


def stage1_terms(x, scenario):
    """Return the Stage1Terms of the law at plant state x (noise-free fixes)."""
    t_l, t_r = fixes(x, scenario)
    return stage1_law(t_l, t_r, x[3], x[4], x[5], scenario.stage1, scenario.vehicle)


def stage1_path(scenario, x0, t_end: float, h: float = H):
    """Return (t, X, terms): the unsaturated stage-1 closed loop from x0."""
    veh = scenario.vehicle

    def f(_t, x):
        terms = stage1_terms(x, scenario)
        return np.array(dynamics(x, (terms.tau_u, 0.0, terms.tau_w), veh))
    t, X = rk4_path(f, np.asarray(x0, dtype=float), t_end, h)
    return t, X, [stage1_terms(x, scenario) for x in X]


def stage2_terms(X, t, profile, scenario):
    """Return the Stage2Terms at augmented state X = [x (6), psi_hat_v (4), psi_hat_w (2)]."""
    t_l, t_r = fixes(X, scenario)
    g = scenario.stage2
    return stage2_law(t_l, t_r, X[3], X[4], X[5], X[6:10], X[10:12], profile.at(t),
                      g, scenario.vehicle)


def stage2_path(scenario, x0, psi_hat_v0, psi_hat_w0, profile, t_end: float, h: float = H):
    """
    Return (t, X, terms): the unsaturated stage-2 loop with estimates from (31)-(32).

    X rows are [p_x, p_y, psi, u, v, w, psi_hat_v (4), psi_hat_w (2)].
    """
    veh = scenario.vehicle

    def f(t, X):
        terms = stage2_terms(X, t, profile, scenario)
        dx = dynamics(X[:6], (terms.tau_u, terms.tau_v, terms.tau_w), veh)
        return np.array((*dx, *terms.psi_hat_v_dot, *terms.psi_hat_w_dot))
    X0 = np.array((*x0, *psi_hat_v0, *psi_hat_w0), dtype=float)
    t, X = rk4_path(f, X0, t_end, h)
    return t, X, [stage2_terms(Xk, tk, profile, scenario) for tk, Xk in zip(t, X)]
