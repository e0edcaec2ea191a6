"""Stage-1 law, eqs. (4)-(16): identities and derivatives along closed-loop trajectories."""

import math

from auv_docking.core.laws.stage1 import lyapunov_v1, stage1_law, v1_dot_paper
from auv_docking.core.params import Scenario, Stage1
from core_loops import central_diff, fixes, stage1_path
from hypothesis import assume, given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

PAPER = Scenario().with_values({'stage1.V_d': 1.6438})
# Central differences with h = 1e-3 s carry a truncation error h^2/6 |f'''|; on these
# trajectories it stays below 6e-6 of the largest |f'| (measured), so 2e-5 of that scale
# is the tolerance. Omitting any term of the law's derivatives costs more than 1e-4.
FD_RTOL = 2e-5
T_END = 8.0  # [s]

# Plant states [p_x, p_y, psi, u, v, w]: the paper's start (Sec. 4, v = w = 0) and one
# with sway and yaw rate, so that every term of (6), (9) and the omega_d_dot
# expression is exercised.
STARTS = {
    'paper': (-100.0, 10.0, math.radians(150.0), 1.0, 0.0, 0.0),
    'sway': (20.0, 40.0, math.radians(-100.0), 0.8, 0.3, 0.05),
}

coord = st.floats(-200.0, 200.0)
speed = st.floats(-3.0, 3.0)


@pytest.fixture(scope='module', params=sorted(STARTS))
def path(request):
    """Return (t, X, terms) of the unsaturated stage-1 loop from one start."""
    return stage1_path(PAPER, STARTS[request.param], T_END)


def assert_fd(values, analytic, rtol=FD_RTOL):
    """Assert central differences of values match analytic derivatives along a path."""
    analytic = np.asarray(analytic, dtype=float)
    scale = np.abs(analytic).max()
    assert scale > 1e-3, 'the derivative under test is ~0 here: the check would be vacuous'
    np.testing.assert_allclose(central_diff(values), analytic[1:-1], rtol=0.0,
                               atol=rtol * scale)


@settings(max_examples=300, deadline=None)
@given(tlx=coord, tly=coord, trx=coord, try_=coord, u=speed, v=speed, w=speed,
       V_d=st.floats(0.05, 5.0), K1=st.floats(1e-4, 1.0))
def test_desired_velocity_norm_is_cruise_speed(tlx, tly, trx, try_, u, v, w, V_d, K1):
    """Check |v_d| = V_d, eq. (5), and cos(alpha_2) = 1/sqrt(1 + K1^2 z1^2) > 0."""
    dx, dy = tlx - trx, tly - try_
    L_t = math.hypot(dx, dy)
    assume(L_t >= 0.1)
    g = Stage1(V_d=V_d, K1=K1)
    terms = stage1_law((tlx, tly), (trx, try_), u, v, w, g, PAPER.vehicle)
    assert math.hypot(*terms.v_d) == pytest.approx(V_d, rel=1e-12)
    # component of v_d along the docking direction -S(1) delta / L_t = [dy, -dx] / L_t
    along = (terms.v_d[0] * dy - terms.v_d[1] * dx) / (L_t * V_d)
    assert along == pytest.approx(1.0 / math.sqrt(1.0 + (K1 * terms.z1) ** 2), rel=1e-9)
    assert terms.z1 == pytest.approx(tlx ** 2 + tly ** 2 - trx ** 2 - try_ ** 2)


def test_v_d_dot_matches_finite_differences(path):
    """Check eq. (6): v_d_dot equals d/dt v_d along the closed loop."""
    _, _, terms = path
    assert_fd([k.v_d for k in terms], [k.v_d_dot for k in terms])


def test_omega_d_dot_matches_finite_differences(path):
    """Check the omega_d_dot expression after (14) equals d/dt omega_d (no saturation)."""
    _, _, terms = path
    assert_fd([k.omega_d for k in terms], [k.omega_d_dot for k in terms])


def test_omega_d_dot_check_detects_a_missing_term(path):
    """Check the finite-difference test would fail without the 8 K1^3 z1 (.)^2 term."""
    _, X, terms = path
    K1 = PAPER.stage1.K1
    missing = []
    for x, k in zip(X, terms):
        t_l, t_r = fixes(x, PAPER)
        dTv = (t_l[0] - t_r[0]) * x[3] + (t_l[1] - t_r[1]) * x[4]
        missing.append(8.0 * K1 ** 3 * k.z1 * dTv ** 2 / (1.0 + (K1 * k.z1) ** 2) ** 2)
    odd = np.array([k.omega_d_dot for k in terms])
    with pytest.raises(AssertionError):
        assert_fd([k.omega_d for k in terms], odd + np.array(missing))


def test_z2_decays_as_minus_K2_z2(path):
    """Check z2_dot = -K2 z2 under eq. (9): z2(t) = z2(0) exp(-K2 t) and its FD."""
    t, _, terms = path
    z2 = np.array([k.z2 for k in terms])
    K2 = PAPER.stage1.K2
    assert abs(z2[0]) > 0.1
    np.testing.assert_allclose(z2, z2[0] * np.exp(-K2 * t), rtol=0.0, atol=1e-10)
    assert_fd(z2, -K2 * z2)


def test_v1_dot_equals_eq_16(path):
    """Check d/dt V1 along the closed loop equals eq. (16) and is never positive."""
    _, _, terms = path
    v1_dot = np.array([v1_dot_paper(k, PAPER.stage1) for k in terms])
    assert (v1_dot <= 0.0).all()
    assert_fd([lyapunov_v1(k) for k in terms], v1_dot)
