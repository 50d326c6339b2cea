"""The time integrator adds no damping: each mode's decay in the nonlinear simulation against its linearized
Floquet exponent (blade_sim.decay), the classical RK4's torsion damping against its closed-form amplitude error,
and the trajectory against scipy's DOP853 (blade_sim.integrators: ETDRK4, the default, and RK4)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from blade_sim.decay import mode_decay
from blade_sim.scenario import load_scenario
from blade_sim.simulate import Simulator, simulator_for
from blade_sim.stability import stability

RATED = Path(__file__).resolve().parents[1] / "scenarios" / "mod0_rated.toml"


def _setup(V_bar: float, n_modes: int, pitch_rate_terms: bool = False):
    """The rated scenario (untrimmed, precone 7 deg, x_A/l = 0.001, its shear and shadow) at V0/(Omega R) = V_bar."""
    sc = load_scenario(RATED)
    sc = replace(sc, options=replace(sc.options, n_modes=n_modes, pitch_rate_terms=pitch_rate_terms),
                 inputs=replace(sc.inputs, V0=V_bar * sc.turbine.tip_speed))
    sim = simulator_for(replace(sc, initial="rest"))
    if pitch_rate_terms:
        st = stability(sim.model, sim.inputs)
    else:
        with pytest.warns(RuntimeWarning, match="linear system is unstable"):  # torsion: zeta ~ +0.001 (x_A alone)
            st = stability(sim.model, sim.inputs)
    return sim.model, sim.inputs, st


@pytest.mark.parametrize("n_modes", [1, 3])
@pytest.mark.parametrize("V_bar", [0.10, 0.30])
def test_every_mode_decays_at_its_floquet_rate(n_modes, V_bar):
    """The issue's criterion: within 5 % of |zeta| + 0.0005, at the default step, every mode (flap, lag, torsion)."""
    model, inputs, st = _setup(V_bar, n_modes)
    res = mode_decay(model, inputs, st)
    assert len(res) == 3 * n_modes
    for lab, d in res.items():
        assert abs(d.error) < 0.05 * abs(d.zeta_floquet) + 0.0005, (lab, d)
    # the weakly unstable torsion stays unstable in the time domain (the sign the classical RK4 got wrong)
    assert res["torsion 1"].zeta_floquet > 0 and res["torsion 1"].zeta_time > 0
    assert abs(res["torsion 1"].error) < 1e-5  # measured 1.5e-7: the exponential takes the torsion exactly


@pytest.mark.parametrize("n_modes", [1, 3])
def test_decay_with_the_pitch_rate_terms(n_modes):
    """The same with the pitch-rate aerodynamics (torsion damped at zeta ~ -0.18, the damping in the remainder that
    the Runge-Kutta part steps): every mode within the criterion, torsion 1 within 1e-4."""
    model, inputs, st = _setup(0.10, n_modes, pitch_rate_terms=True)
    res = mode_decay(model, inputs, st)
    for lab, d in res.items():
        assert abs(d.error) < 0.05 * abs(d.zeta_floquet) + 0.0005, (lab, d)
    assert res["torsion 1"].zeta_floquet < -0.1
    assert abs(res["torsion 1"].error) < 1e-4


@pytest.mark.parametrize("shadow", [0.0, 0.3])
def test_trajectory_against_dop853(shadow):
    """One revolution of the nonlinear equations from the periodic start against scipy's DOP853 at rtol 1e-12.
    Smooth wind: the ETD error is fourth order in the step (halving it divides it by about 16). With the rated
    tower shadow (once differentiable at its edges) at 1 deg: below 1e-6 of the state, a hundredth of the
    classical RK4's error at the same step (its torsion phase and amplitude error)."""
    sc = load_scenario(RATED)
    base = simulator_for(replace(sc, options=replace(sc.options, shadow_amplitude=shadow)))
    T = 2 * math.pi / base.model.Omega
    ref = base.solve_ivp(T, rtol=1e-12, atol=1e-14).y[:, -1]

    def err(deg, method="etd"):
        s = Simulator(base.model, base.inputs, q0=base.q, max_substep=math.radians(deg), induced="fixed",
                      method=method)
        s.step(T)
        return np.max(np.abs(s.q - ref)) / np.max(np.abs(ref))

    e1 = err(1.0)
    if shadow == 0.0:
        assert e1 < 5e-8
        assert 12 < err(2.0) / e1 < 20
    else:
        assert e1 < 1e-6
        assert err(1.0, "rk4") > 100 * e1


def test_method_is_checked():
    sc = load_scenario(RATED)
    base = simulator_for(sc)
    from blade_sim.errors import InputError
    with pytest.raises(InputError, match="method"):
        Simulator(base.model, base.inputs, method="euler")
