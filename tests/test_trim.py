"""Trim to constant power: the paper's trim-curve facts and the Betz bound of momentum theory."""

from __future__ import annotations

import math

import numpy as np
import pytest

from blade_sim.blade import BUILTIN_BLADES, load_blade
from blade_sim.constants import PAPER
from blade_sim.errors import InputError
from blade_sim.trim import trim, trim_curve

MOD0 = load_blade(BUILTIN_BLADES["mod0"])


def test_trim_passes_through_zero_pitch_at_the_design_point():
    """Paper, Results: "at V0 = 0.10, theta_GS = 0 deg" on the 133 kW trim curve (Fig. 4)."""
    p = trim(MOD0, 0.10 * PAPER.tip_speed)
    assert p.status == "trimmed"
    assert abs(math.degrees(p.theta_GS)) < 0.01
    assert p.power == pytest.approx(133e3, rel=1e-8)


def test_feather_branch_signs_and_monotonic():
    """theta_GS < 0 above V0 = 0.10 and > 0 below (paper, text around Fig. 7); decreasing with wind speed."""
    c = trim_curve(MOD0, np.linspace(0.09, 0.40, 14))
    assert all(s == "trimmed" for s in c.status)
    assert np.all(np.diff(c.theta_GS) < 0)
    assert c.theta_GS[0] > 0 and c.theta_GS[-1] < 0
    np.testing.assert_allclose(c.power, 133e3, rtol=1e-8)


def test_untrimmable_below_betz():
    """With momentum inflow the power cannot exceed 16/27 of the wind's power through the disc (Betz), so 133 kW
    is out of reach below V0 = (133 kW / (16/27 * rho A / 2))^(1/3), V0/(Omega R) = 0.086 for this rotor."""
    A = math.pi * (MOD0.hub_offset + MOD0.length) ** 2
    V_betz = (133e3 / (16 / 27 * 0.5 * PAPER.rho * A)) ** (1 / 3)
    assert V_betz / PAPER.tip_speed == pytest.approx(0.086, abs=0.001)
    for vb in (0.05, 0.07, 0.085):
        p = trim(MOD0, vb * PAPER.tip_speed)
        assert p.status == "untrimmable" and math.isnan(p.theta_GS)
        betz = 16 / 27 * 0.5 * PAPER.rho * A * (vb * PAPER.tip_speed) ** 3
        assert p.max_power < min(133e3, betz)
    # without induced velocity (the separately labelled comparison) the trim continues below
    q = trim(MOD0, 0.05 * PAPER.tip_speed, induced=False)
    assert q.status == "trimmed" and q.theta_GS > 0


def test_bad_trim_input():
    with pytest.raises(InputError, match="V0"):
        trim(MOD0, -1.0)
    with pytest.raises(InputError, match="power"):
        trim(MOD0, 0.3 * PAPER.tip_speed, power=0.0)
    with pytest.raises(InputError, match=r"^trim: V0 = 23.88 m/s: did not converge: power residual"):
        trim(MOD0, 0.3 * PAPER.tip_speed, rtol=1e-30)  # a tolerance below rounding: says where and how far
