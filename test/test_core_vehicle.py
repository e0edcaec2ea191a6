"""Vehicle model: eq. (3) reduces to eq. (2) for Table I, regressors of Sec. 2.2."""

import math

from auv_docking.core.models.vehicle import (dynamics, phi_v, phi_w, psi_v_true, psi_w_true,
                                             rk4, rk4_plant)
from auv_docking.core.params import Scenario
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

VEH = Scenario().vehicle
speed = st.floats(-3.0, 3.0)
force = st.floats(-5000.0, 5000.0)


@settings(max_examples=200, deadline=None)
@given(psi=st.floats(-math.pi, math.pi), u=speed, v=speed, w=st.floats(-1.0, 1.0),
       tau_u=force, tau_w=force)
def test_dynamics_is_eq_2_for_table_1(psi, u, v, w, tau_u, tau_w):
    """Check dynamics() equals eqs. (1)-(2) written out with Table I and tau_v = 0."""
    got = dynamics((5.0, -3.0, psi, u, v, w), (tau_u, 0.0, tau_w), VEH)
    M_u, M_v, J = VEH.M_u, VEH.M_v, VEH.J
    u_dot = -(VEH.D_u + VEH.D_uu * abs(u)) / M_u * u + v * w + tau_u / M_u
    v_dot = -(VEH.D_v + VEH.D_vv * abs(v)) / M_v * v - u * w
    w_dot = -(VEH.D_w + VEH.D_ww * abs(w)) / J * w + tau_w / J
    p_dot = np.array([[math.cos(psi), -math.sin(psi)], [math.sin(psi), math.cos(psi)]]) @ (u, v)
    want = (*p_dot, w, u_dot, v_dot, w_dot)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


@given(u=speed, v=speed, w=st.floats(-1.0, 1.0))
def test_regressors_give_the_damping(u, v, w):
    """Check phi_v^T psi_v and phi_w^T psi_w are the Table I damping force and torque."""
    pv, pw = psi_v_true(VEH), psi_w_true(VEH)
    force = np.array(phi_v(u, v)).T @ np.array(pv)
    assert force == pytest.approx((VEH.D_u * u + VEH.D_uu * abs(u) * u,
                                   VEH.D_v * v + VEH.D_vv * abs(v) * v))
    assert np.dot(phi_w(w), pw) == pytest.approx(VEH.D_w * w + VEH.D_ww * abs(w) * w)


def test_rk4_is_the_fourth_order_taylor_step():
    """
    Check one step of the one RK4 on x_dot = -a x is exp's Taylor polynomial to h^4.

    Classical RK4 is exact to fourth order on a linear system: x1 = x0 (1 - q + q^2/2 -
    q^3/6 + q^4/24), q = a h. A wrong stage weight or stage time breaks it (checked by
    weighting k3 by 1.0 instead of 2.0 once: this test failed).
    """
    def f(x, t, p, s, out):
        for i in range(len(x)):
            out[i] = -p * x[i]
    x0, a, h = [1.0, -2.0], 0.7, 0.3
    k1 = [0.0, 0.0]
    f(x0, 0.0, a, None, k1)
    w = [[0.0, 0.0] for _ in range(4)]
    x1 = rk4(f, x0, 0.0, h, a, None, k1, w, [0.0, 0.0])
    q = a * h
    poly = 1.0 - q + q ** 2 / 2 - q ** 3 / 6 + q ** 4 / 24
    assert x1 == pytest.approx([x0[0] * poly, x0[1] * poly], rel=1e-14)


def test_rk4_plant_converges_at_fourth_order():
    """Check rk4_plant's error over 2 s falls ~16x when h halves (RK4 is 4th order)."""
    x0, tau = (0.0, 0.0, 0.3, 1.0, 0.2, 0.05), (300.0, 50.0, 40.0)
    s = Scenario()

    def run(n):
        x = x0
        for _ in range(n):
            x = rk4_plant(x, tau, 2.0 / n, s, (0.1, -0.05))
        return np.array(x)
    ref = run(400)
    e1, e2 = np.abs(run(10) - ref).max(), np.abs(run(20) - ref).max()
    assert 12.0 < e1 / e2 < 20.0


def test_sway_force_and_unequal_masses_follow_eq_3():
    """Check tau_v and the Coriolis term -S(w) M v of eq. (3) with M_u != M_v."""
    veh = Scenario().with_values({'vehicle.M_v': 3000.0}).vehicle
    u, v, w, tau_v = 1.2, -0.3, 0.1, 250.0
    got = dynamics((0.0, 0.0, 0.0, u, v, w), (0.0, tau_v, 0.0), veh)
    dv = veh.D_v * v + veh.D_vv * abs(v) * v
    assert got[4] == pytest.approx((-w * veh.M_u * u - dv + tau_v) / veh.M_v)
    du = veh.D_uu * abs(u) * u
    assert got[3] == pytest.approx((w * veh.M_v * v - du) / veh.M_u)
