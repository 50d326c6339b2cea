"""The inflow and the frames: Eq. 35's tower shadow, the Taylor form of Eq. 13, the ground <-> blade rotation and
the point position the recorders draw."""

from __future__ import annotations

import math

import numpy as np
import pytest

from blade_sim.model.frames import blade_to_ground, ground_to_blade, position
from blade_sim.model.inflow import shadow, shear


def test_shadow_is_eq35_for_15_deg():
    psi = np.radians(np.linspace(-14.9, 14.9, 61))
    for A in (0.0, 0.4, 1.0):
        got = [shadow(p, A, math.radians(15)) for p in psi]
        np.testing.assert_allclose(got, 1 - A / 2 * (1 + np.cos(12 * psi)), atol=1e-14)
    assert shadow(0.0, 1.0, math.radians(15)) == 0.0
    assert shadow(math.radians(20), 1.0, math.radians(15)) == 1.0
    assert shadow(2 * math.pi + 0.01, 0.5, math.radians(15)) == pytest.approx(
        shadow(0.01, 0.5, math.radians(15)))  # wrapped to (-pi, pi]


def test_taylor_form_is_the_three_term_series():
    """shear(r, cos psi, alpha, H, taylor) at psi = 0: the depth below the hub is d = r."""
    H, a = 30.0, 0.15
    d = np.linspace(-19, 19, 9)
    exact = np.array([shear(x, 1.0, a, H, False) for x in d])
    taylor = np.array([shear(x, 1.0, a, H, True) for x in d])
    s = d / H
    np.testing.assert_allclose(taylor, 1 - a * s + a * (a - 1) / 2 * s**2)
    np.testing.assert_allclose(exact, (1 - s) ** a, rtol=1e-15)
    # the difference is the neglected series tail, led by the cubic term -a(a-1)(a-2)/6 s^3 for small s
    small = (np.abs(s) > 0) & (np.abs(s) < 0.2)
    ratio = (exact - taylor)[small] / s[small] ** 3
    np.testing.assert_allclose(ratio, -a * (a - 1) * (a - 2) / 6, rtol=0.15)
    assert np.max(np.abs(exact - taylor)) < 0.02  # under 2 % of V0 across the Mod-0 disc
    assert shear(0.0, 1.0, a, H, False) == 1.0


def _g2b(v, psi, b):
    return ground_to_blade(*v, math.cos(psi), math.sin(psi), math.cos(b), math.sin(b))


def test_frames():
    # psi = 0: the blade points down (X); the rotation moves it toward +Y; precone tilts e_x toward +Z
    assert _g2b((1.0, 0.0, 0.0), 0.0, 0.0) == (1.0, 0.0, 0.0)
    assert _g2b((0.0, 1.0, 0.0), 0.0, 0.0)[1] == 1.0
    b = math.radians(7)
    ex, ey, ez = _g2b((0.0, 0.0, 1.0), 0.3, b)
    assert ex == pytest.approx(math.sin(b)) and ez == pytest.approx(math.cos(b)) and ey == 0.0
    # a rotation, and blade_to_ground is its inverse
    v = np.array([0.3, -1.2, 2.0])
    w = _g2b(v, 1.1, b)
    assert np.linalg.norm(w) == pytest.approx(np.linalg.norm(v))
    back = blade_to_ground(*w, math.cos(1.1), math.sin(1.1), math.cos(b), math.sin(b))
    np.testing.assert_allclose(back, v, rtol=0, atol=1e-15)


def test_position_of_a_deflected_point():
    """By hand: at psi = 90 deg the blade points along +Y; a point at x on a preconed axis sits at e1 + x cos(bp)
    along Y and x sin(bp) downwind; its lag v (along the rotation, -X there) and flap w (along e_z) move it."""
    b, e1, x, v, w = math.radians(7), 1.2, 10.0, 0.3, 0.5
    X, Y, Z = position(x, v, w, 0.0, 1.0, math.cos(b), math.sin(b), e1)
    assert X == pytest.approx(-v, abs=1e-15)
    assert Y == pytest.approx(e1 + x * math.cos(b) - w * math.sin(b), rel=1e-15)
    assert Z == pytest.approx(x * math.sin(b) + w * math.cos(b), rel=1e-15)
