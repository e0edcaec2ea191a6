"""Geometry and frames (PAPER_NOTES conventions): alpha_1, l_x, l_y in the world frame."""

import math

from auv_docking.core.geometry import (body_to_world, quaternion_of_yaw, rot, skew,
                                       world_to_body, wrap_angle, yaw_of_quaternion)
from auv_docking.core.laws.stage1 import alpha_1
from auv_docking.core.laws.stage2 import distances
from auv_docking.core.models.usbl import transponders_body
from auv_docking.core.params import Scenario
from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

PAPER = Scenario()
coord = st.floats(-100.0, 100.0)
angle = st.floats(-math.pi, math.pi)


def test_vehicle_on_the_docking_path_heading_to_the_dock():
    """Check the PAPER_NOTES example: at (0, 10) heading -y, l = (10, 0), alpha_1 = 0."""
    t_l, t_r = transponders_body((0.0, 10.0), -math.pi / 2, PAPER.station)
    assert t_l == pytest.approx((10.0, 1.0)) and t_r == pytest.approx((10.0, -1.0))
    assert distances(t_l, t_r) == pytest.approx((10.0, 0.0), abs=1e-12)
    assert alpha_1(t_l, t_r) == pytest.approx(0.0, abs=1e-12)


def test_offsets_from_the_path_have_the_expected_signs():
    """Check l_y, l_x and alpha_1 signs for a vehicle beside, past and turned from the path."""
    # 3 m to world +x (the left transponder's side) of the path, heading -y
    t_l, t_r = transponders_body((3.0, 10.0), -math.pi / 2, PAPER.station)
    assert distances(t_l, t_r) == pytest.approx((10.0, -3.0))
    # past the dock along the path (y < 0): l_x < 0
    t_l, t_r = transponders_body((0.0, -4.0), -math.pi / 2, PAPER.station)
    assert distances(t_l, t_r) == pytest.approx((-4.0, 0.0), abs=1e-12)
    # turned 30 deg counter-clockwise from the docking direction: alpha_1 = -30 deg
    t_l, t_r = transponders_body((0.0, 10.0), -math.pi / 2 + math.radians(30.0),
                                 PAPER.station)
    assert alpha_1(t_l, t_r) == pytest.approx(-math.radians(30.0))


@settings(max_examples=300, deadline=None)
@given(px=coord, py=coord, psi=angle, sx=coord, sy=coord, beta=angle,
       L_t=st.floats(0.5, 10.0))
def test_alpha_1_and_l_agree_with_world_geometry(px, py, psi, sx, sy, beta, L_t):
    """Check alpha_1 = atan2(-dx, dy), eq. (18), and l_x, l_y as world projections."""
    half = 0.5 * L_t * np.array((math.cos(beta), math.sin(beta)))
    dock = np.array((sx, sy))
    s = PAPER.with_values({'station.t_l': list(dock + half), 'station.t_r': list(dock - half)})
    t_l, t_r = transponders_body((px, py), psi, s.station)
    dx, dy = t_l[0] - t_r[0], t_l[1] - t_r[1]
    a1 = alpha_1(t_l, t_r)
    assert a1 == pytest.approx(math.atan2(-dx, dy))
    assert (math.cos(a1), math.sin(a1)) == pytest.approx((dy / L_t, -dx / L_t))  # (18)
    # docking direction -S(1)(I_t_l - I_t_r) in the world: angle beta - pi/2
    err = wrap_angle(a1 - (beta - math.pi / 2 - psi))
    assert err == pytest.approx(0.0, abs=1e-9)
    e_path = np.array((math.sin(beta), -math.cos(beta)))  # unit docking direction
    e_lr = np.array((math.cos(beta), math.sin(beta)))  # unit right-to-left
    rel = dock - np.array((px, py))
    l_x, l_y = distances(t_l, t_r)
    tol = 1e-9 * (1.0 + np.abs(rel).max())
    assert l_x == pytest.approx(rel @ e_path, abs=tol)  # distance to go along the path
    assert l_y == pytest.approx(rel @ e_lr, abs=tol)  # signed offset from the path
    assert math.hypot(l_x, l_y) == pytest.approx(np.linalg.norm(rel), abs=tol)


@settings(max_examples=200, deadline=None)
@given(px=coord, py=coord, qx=coord, qy=coord, psi=angle)
def test_frames_round_trip_and_rotation_derivative(px, py, qx, qy, psi):
    """Check world_to_body inverts body_to_world and R_dot = R S(omega)."""
    p, q = (px, py), (qx, qy)
    assert body_to_world(world_to_body(q, p, psi), p, psi) == pytest.approx(q, abs=1e-9)
    h, w = 1e-6, 0.7
    R_dot = (rot(psi + h * w) - rot(psi - h * w)) / (2 * h)
    np.testing.assert_allclose(R_dot, rot(psi) @ skew(w), atol=1e-8)


@given(a=st.floats(-50.0, 50.0))
def test_wrap_angle_range(a):
    """
    Check wrap_angle lands in (-pi, pi], keeps the angle modulo 2 pi, and is exact inside.

    An angle already in (-pi, pi] comes back to the bit: the observer's wrap was on
    [-pi, pi) before, and the two agree bit for bit except at -pi itself.
    """
    w = wrap_angle(a)
    assert -math.pi < w <= math.pi
    assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-9)
    assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-9)
    if -math.pi < a <= math.pi:
        assert w == a
    assert wrap_angle(-math.pi) == math.pi and wrap_angle(math.pi) == math.pi
    assert wrap_angle(3.0 * math.pi) == pytest.approx(math.pi)


@pytest.mark.parametrize('yaw', [0.0, 0.4, -2.0, math.pi, 3.0])
def test_yaw_of_quaternion(yaw):
    """Check yaw_of_quaternion inverts the planar quaternion (0, 0, sin(yaw/2), cos(yaw/2))."""
    got = yaw_of_quaternion(0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))
    assert wrap_angle(got - yaw) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize('yaw', [0.0, 0.4, -2.0, math.pi, 3.0, -3.0])
def test_quaternion_of_yaw(yaw):
    """
    quaternion_of_yaw gives the unit (z, w) whose yaw is yaw, wrapped.

    It is the one home of yaw -> quaternion (odometry, its CDR bytes, the vehicle marker).
    Broken on purpose once: with sin(psi) instead of sin(psi / 2) every case but 0 failed.
    """
    z, w = quaternion_of_yaw(yaw)
    assert z * z + w * w == pytest.approx(1.0, abs=1e-15)
    assert wrap_angle(yaw_of_quaternion(0.0, 0.0, z, w) - yaw) == pytest.approx(0.0, abs=1e-12)
