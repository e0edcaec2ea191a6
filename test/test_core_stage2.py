"""Stage-2 law, eqs. (29)-(33): our feed-forward derivatives, l and alpha_1 rates, V5_dot."""

import math

from auv_docking.core.geometry import rot, wrap_angle
from auv_docking.core.laws.stage1 import alpha_1
from auv_docking.core.laws.stage2 import (distances, initial_estimates, lyapunov_v5, Profile,
                                          stage2_law, v5_dot_paper)
from auv_docking.core.models.usbl import transponders_body
from auv_docking.core.models.vehicle import phi_v, phi_w, psi_v_true, psi_w_true
from auv_docking.core.params import Scenario
from core_loops import central_diff, H, rk4_path, stage2_path
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

PAPER = Scenario().with_values({'stage1.V_d': 1.6438})
PSI_V, PSI_W = psi_v_true(PAPER.vehicle), psi_w_true(PAPER.vehicle)
# Central differences, h = 1e-3 s: truncation error below 1e-6 of the largest |f'| on
# these paths (measured), so 2e-5 of that scale is the tolerance.
FD_RTOL = 2e-5
T_END = 8.0  # [s]
# Inside the 25 m circle, 15 deg off the path heading, with sway and yaw rate; the
# profile is mid-way (l_xd_ddot != 0) and 0.5 m behind l_x.
X0 = (1.5, 21.0, math.radians(-85.0), 0.3, 0.05, 0.02)
PROFILE = Profile(l0=24.0, t0=-20.0, T=80.0)
OFFSET = 0.3  # wrong initial estimates: +30 % of Table I


def stage2_run(gain):
    """Return (t, X, terms) of the unsaturated stage-2 loop with adaptation gain gamma."""
    s = PAPER.with_values({'stage2.adaptation_gain': gain})
    hv, hw = initial_estimates(PSI_V, PSI_W, OFFSET)
    return s, stage2_path(s, X0, hv, hw, PROFILE, T_END)


@pytest.fixture(scope='module', params=[1.0, 50.0], ids=['gamma1', 'gamma50'])
def run(request):
    """Return (scenario, (t, X, terms)) for one adaptation gain."""
    return stage2_run(request.param)


def assert_fd(values, analytic, atol=0.0, rtol=FD_RTOL):
    """Assert central differences of values match analytic derivatives along a path."""
    analytic = np.asarray(analytic, dtype=float)
    scale = np.abs(analytic).max()
    assert scale > 1e-3, 'the derivative under test is ~0 here: the check would be vacuous'
    np.testing.assert_allclose(central_diff(values), analytic[1:-1], rtol=0.0,
                               atol=atol + rtol * scale)


def test_profile_derivatives_match_finite_differences():
    """Check the l_xd profile's rate and acceleration and its rest-to-rest ends."""
    t0, t1 = PROFILE.t0, PROFILE.t0 + PROFILE.T
    # inside the blend only: the jerk jumps at both ends, where a central difference of
    # l_xd_dot is off by ~h |jerk| (the profile is C2, not C3)
    t = np.arange(t0 + 2 * H, t1 - 2 * H, H)
    lxd = np.array([PROFILE.at(tk) for tk in t])
    assert_fd(lxd[:, 0], lxd[:, 1])
    assert_fd(lxd[:, 1], lxd[:, 2])
    assert PROFILE.at(t0 - 5.0) == PROFILE.at(t0) == (24.0, 0.0, 0.0)
    assert PROFILE.at(t1) == PROFILE.at(t1 + 5.0) == (0.0, 0.0, 0.0)
    for end in (t0, t1):  # continuous up to the acceleration
        np.testing.assert_allclose(PROFILE.at(end + 1e-6), PROFILE.at(end), atol=1e-6)
        np.testing.assert_allclose(PROFILE.at(end - 1e-6), PROFILE.at(end), atol=1e-6)
    g = PAPER.stage2
    peak = np.abs(np.array([Profile.start(-20.0, 0.0, g).at(tk)[1]
                            for tk in np.linspace(0.0, 200.0, 2001)])).max()
    assert peak == pytest.approx(g.v_peak, rel=1e-4)


def test_v_d2_dot_matches_finite_differences(run):
    """Check our v_d2_dot equals d/dt v_d2 along the closed loop with l_xd running."""
    _, (t, _, terms) = run
    assert any(PROFILE.at(tk)[2] != 0.0 for tk in t)
    assert_fd([k.v_d2 for k in terms], [k.v_d2_dot for k in terms])


def test_omega_d2_dot_matches_finite_differences(run):
    """Check our omega_d2_dot = -K6 w equals d/dt omega_d2 along the closed loop."""
    _, (_, _, terms) = run
    assert_fd([k.omega_d2 for k in terms], [k.omega_d2_dot for k in terms])


def test_v5_dot_equals_eq_33(run):
    """Check d/dt V5 equals eq. (33) with +30 % initial estimates moved by (31)-(32)."""
    s, (_, X, terms) = run
    gain = s.stage2.adaptation_gain
    v5 = np.array([lyapunov_v5(k, PSI_V, PSI_W, x[6:10], x[10:12], gain)
                   for k, x in zip(terms, X)])
    v5_dot = np.array([v5_dot_paper(k, s.stage2) for k in terms])
    assert (v5_dot <= 0.0).all()
    assert np.abs(X[-1, 6:] - X[0, 6:]).max() > 1e-4 * gain  # the estimates do move
    # V5 carries |psi_tilde|^2 / (2 gamma) ~ 3e7 / gamma: rounding of V5 itself limits
    # its central difference to ~eps |V5| / h, which is added to the tolerance.
    eps_round = 20.0 * np.finfo(float).eps * np.abs(v5).max() / H
    assert_fd(v5, v5_dot, atol=eps_round)
    # Without the estimate term (the V4 of the paper) the identity fails: the check
    # sees the adaptation.
    v4 = [lyapunov_v5(k, PSI_V, PSI_W, PSI_V, PSI_W) for k in terms]
    with pytest.raises(AssertionError):
        assert_fd(v4, v5_dot, atol=eps_round)


@settings(max_examples=100, deadline=None)
@given(u=st.floats(-2.0, 2.0), v=st.floats(-2.0, 2.0), w=st.floats(-1.0, 1.0),
       gain=st.floats(0.0, 1e3), lxd=st.floats(-30.0, 30.0))
def test_estimate_rates_are_eqs_31_32(u, v, w, gain, lxd):
    """Check psi_hat rates equal -gamma phi_v M^-1 z8 and -(gamma/J) z9 phi_w."""
    s = PAPER.with_values({'stage2.adaptation_gain': gain})
    veh = s.vehicle
    hv, hw = initial_estimates(PSI_V, PSI_W, OFFSET)
    t_l, t_r = transponders_body((2.0, 15.0), -1.4, s.station)
    k = stage2_law(t_l, t_r, u, v, w, hv, hw, (lxd, -0.1, 0.01), s.stage2, veh)
    phi = np.array(phi_v(u, v))  # n_v x 2
    m_inv_z8 = np.array(k.z8) / (veh.M_u, veh.M_v)
    np.testing.assert_allclose(k.psi_hat_v_dot, -gain * phi @ m_inv_z8, rtol=1e-12,
                               atol=1e-15)
    np.testing.assert_allclose(k.psi_hat_w_dot, -gain / veh.J * k.z9 * np.array(phi_w(w)),
                               rtol=1e-12, atol=1e-15)


def body_velocity(t):
    """Return an arbitrary smooth (u, v, w) [m/s, m/s, rad/s] at time t [s]."""
    return (1.0 + 0.4 * math.sin(0.9 * t), 0.3 * math.cos(1.7 * t),
            0.2 * math.sin(0.5 * t) + 0.05)


def kinematics(t, x):
    """Return [p_dot, psi_dot] of eq. (1) for the prescribed body velocity."""
    u, v, w = body_velocity(t)
    c, s = math.cos(x[2]), math.sin(x[2])
    return np.array((c * u - s * v, s * u + c * v, w))


@pytest.mark.parametrize('x0', [(-30.0, 40.0, 0.3), (5.0, -12.0, 2.9), (0.5, 3.0, -1.6)])
def test_l_and_alpha_1_rates_along_kinematic_path(x0):
    """Check l_dot = -R_alpha1 v and alpha_1_dot = -omega along eq. (1) with any v, omega."""
    t, X = rk4_path(kinematics, np.array(x0), 6.0)
    fx = [transponders_body((x[0], x[1]), x[2], PAPER.station) for x in X]
    lx_ly = np.array([distances(*f) for f in fx])
    a1 = np.array([alpha_1(*f) for f in fx])
    rates = []
    for tk, ak in zip(t, a1):
        u, v, w = body_velocity(tk)
        c, s = math.cos(ak), math.sin(ak)
        rates.append((-(c * u + s * v), -(-s * u + c * v), -w))
    rates = np.array(rates)
    assert_fd(lx_ly, rates[:, :2])
    d_a1 = np.array([wrap_angle(d) for d in a1[2:] - a1[:-2]]) / (2.0 * H)
    np.testing.assert_allclose(d_a1, rates[1:-1, 2], rtol=0.0, atol=1e-7)


angle = st.floats(-math.pi, math.pi)


@settings(max_examples=200, deadline=None)
@given(px=st.floats(-80.0, 80.0), py=st.floats(-80.0, 80.0), psi=angle,
       u=st.floats(-2.0, 2.0), v=st.floats(-2.0, 2.0), w=st.floats(-1.0, 1.0))
def test_l_and_alpha_1_rates_on_exact_arcs(px, py, psi, u, v, w):
    """Check the rates at random poses on the exact arc of constant (u, v, omega)."""
    def pose(t):
        # p(t) = p0 + R(psi) int_0^t rot(w s) ds v
        a = w * t
        if abs(w) > 1e-9:
            A = np.array([[math.sin(a), math.cos(a) - 1.0],
                          [1.0 - math.cos(a), math.sin(a)]]) / w
        else:
            A = np.eye(2) * t
        p = np.array((px, py)) + rot(psi) @ A @ np.array((u, v))
        return transponders_body(p, psi + a, PAPER.station)
    h = 1e-4
    (lx_p, ly_p), (lx_m, ly_m) = distances(*pose(h)), distances(*pose(-h))
    a1 = alpha_1(*pose(0.0))
    c, s = math.cos(a1), math.sin(a1)
    scale = 1e-6 * (1.0 + math.hypot(px, py))
    assert (lx_p - lx_m) / (2 * h) == pytest.approx(-(c * u + s * v), abs=scale)
    assert (ly_p - ly_m) / (2 * h) == pytest.approx(-(-s * u + c * v), abs=scale)
    d_a1 = wrap_angle(alpha_1(*pose(h)) - alpha_1(*pose(-h))) / (2 * h)
    assert d_a1 == pytest.approx(-w, abs=1e-7)
