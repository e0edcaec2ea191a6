"""USBL model and the Section 2.3 suite (one transponder and a direction of arrival)."""

import math

from auv_docking.core.laws.stage1 import stage1_law
from auv_docking.core.laws.stage2 import initial_estimates, Profile, stage2_law
from auv_docking.core.models.usbl import (baseline, direction_of_arrival, dock_position,
                                          from_single, measure, noise_table, to_single)
from auv_docking.core.models.vehicle import psi_v_true, psi_w_true
from auv_docking.core.params import Scenario
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

PAPER = Scenario().with_values({'stage1.V_d': 1.6438})
SUITE = PAPER.with_values({'station.suite': 'transponder_and_direction'})

coord = st.floats(-150.0, 150.0)
angle = st.floats(-math.pi, math.pi)
speed = st.floats(-2.0, 2.0)


def flat(terms):
    """Return every number of a Stage1Terms/Stage2Terms as one array."""
    out = []
    for item in tuple(terms):
        out.extend(item if isinstance(item, tuple) else (item,))
    return np.array(out, dtype=float)


def test_station_vectors_of_section_2_3():
    """Check I_t_s and I_d of Sec. 2.3 for the Sec. 4 station (dock at 0, arrival -y)."""
    st_ = PAPER.station
    assert dock_position(st_) == (0.0, 0.0)
    assert direction_of_arrival(st_) == pytest.approx((0.0, 1.0))  # S(1)[2, 0] / 2
    assert baseline(st_) == 2.0


@settings(max_examples=200, deadline=None)
@given(tlx=coord, tly=coord, ang=angle, L_t=st.floats(0.2, 20.0))
def test_single_transponder_round_trip(tlx, tly, ang, L_t):
    """Check from_single(to_single(t_l, t_r)) returns both fixes (Sec. 2.3 equivalence)."""
    t_l = (tlx, tly)
    t_r = (tlx - L_t * math.cos(ang), tly - L_t * math.sin(ang))
    t_s, d = to_single(t_l, t_r)
    assert math.hypot(*d) == pytest.approx(1.0)
    assert d[0] * (t_l[0] - t_r[0]) + d[1] * (t_l[1] - t_r[1]) == pytest.approx(0.0, abs=1e-9)
    l2, r2 = from_single(t_s, d, L_t)
    np.testing.assert_allclose(l2 + r2, t_l + t_r, rtol=0.0, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(px=coord, py=coord, psi=angle, u=speed, v=speed, w=st.floats(-0.5, 0.5))
def test_suite_gives_the_same_commands_noise_free(px, py, psi, u, v, w):
    """Check both suites give equal fixes and equal stage-1 and stage-2 law outputs."""
    x = (px, py, psi, u, v, w)
    m2, m1 = measure(x, PAPER), measure(x, SUITE)
    np.testing.assert_allclose(m1.t_l + m1.t_r, m2.t_l + m2.t_r, rtol=0.0, atol=1e-9)
    assert (m1.u, m1.v, m1.w) == (m2.u, m2.v, m2.w)
    s1 = [flat(stage1_law(m.t_l, m.t_r, m.u, m.v, m.w, PAPER.stage1, PAPER.vehicle))
          for m in (m1, m2)]
    np.testing.assert_allclose(s1[0], s1[1], rtol=1e-9, atol=1e-9)
    hv, hw = initial_estimates(psi_v_true(PAPER.vehicle), psi_w_true(PAPER.vehicle), 0.1)
    l_d = Profile(20.0, -5.0, 100.0).at(0.0)
    s2 = [flat(stage2_law(m.t_l, m.t_r, m.u, m.v, m.w, hv, hw, l_d, PAPER.stage2,
                          PAPER.vehicle)) for m in (m1, m2)]
    np.testing.assert_allclose(s2[0], s2[1], rtol=1e-9, atol=1e-9)


def test_noise_is_seeded_and_zero_mean():
    """Check seeded noise repeats, differs across seeds and has the Sec. 4 stds."""
    on = PAPER.with_values({'noise.enabled': True}).noise
    a, b = noise_table(on, 2000.0), noise_table(on, 2000.0)
    np.testing.assert_array_equal(a, b)
    c = noise_table(PAPER.with_values({'noise.enabled': True, 'noise.seed': 1}).noise, 2000.0)
    assert not np.array_equal(a, c)
    std = a.std(axis=0)
    np.testing.assert_allclose(std[:4], 1.0, rtol=0.03)
    np.testing.assert_allclose(std[4:6], 0.1, rtol=0.03)
    assert std[6] == pytest.approx(math.radians(0.5), rel=0.03)
    assert not noise_table(PAPER.noise, 10.0).any()
