"""The periodic machinery of the rotor on its tower (blade_sim.rotor) against the multi-blade (Coleman) transform:
three identical blades in axisymmetric inflow (no shear, shadow, inclination or gravity) on the tower. With
q_b = q_0 + q_c cos psi_b + q_s sin psi_b (psi_b = psi + 2 pi b / 3, every blade state, the tower's as they are)
z = T(psi) y and y' = T^-1 (A T - T') y has constant coefficients (sum_b cos^2 psi_b = 3/2, sum_b cos psi_b
sin psi_b = 0, ...: the rotor's periodic terms cancel for B >= 3, whatever the tower's two directions), so the
Floquet exponents of z' = A(psi) z are the eigenvalues of that constant matrix, modulo i times whole numbers
(T has the harmonics 0 and 1 only: the shifts are 0 and +-1). The transform is written here, independent of the
model; A(psi) is RotorTower.jacobian about the periodic solution."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import scipy.optimize

from blade_sim.rotor import RotorTower, rotor_stability
from blade_sim.tower import Tower

RATED = Path(__file__).resolve().parents[1] / "scenarios" / "mod0_rated.toml"
B = 3
STEPS = 192  # Magnus steps a revolution: the exponents' step error (h^4) about 4e-10 in zeta here
AZIMUTHS = (0.1, 1.0, 2.2, 4.0, 5.5)


def _coleman(system: RotorTower, psi: float):
    """T(psi) and T'(psi) of z = T y, y = [q_0, q_c, q_s, tower states]."""
    nb, n = system.nb, system.n_states
    T, dT = np.zeros((n, n)), np.zeros((n, n))
    I = np.eye(nb)
    for b in range(B):
        pb = psi + 2.0 * math.pi * b / B
        r = system.blade(b)
        T[r, :nb], T[r, nb:2 * nb], T[r, 2 * nb:3 * nb] = I, math.cos(pb) * I, math.sin(pb) * I
        dT[r, nb:2 * nb], dT[r, 2 * nb:3 * nb] = -math.sin(pb) * I, math.cos(pb) * I
    T[3 * nb:, 3 * nb:] = np.eye(n - 3 * nb)
    return T, dT


def _fixed_frame(system: RotorTower, z: np.ndarray, linear: bool, psi: float) -> np.ndarray:
    """T^-1 (A T - T') at psi, A the Jacobian of the linear (about 0) or nonlinear (about z) coupled system."""
    A = system.jacobian(psi, z, linear=linear)[1]
    T, dT = _coleman(system, psi)
    return np.linalg.solve(T, A @ T - dT)


def _match_modulo(exponents, eigenvalues):
    """Best one-to-one matching of two sets of exponents with the imaginary parts modulo whole numbers: the largest
    real-part difference, the largest imaginary difference modulo 1, and the whole-number shifts."""
    d = np.asarray(exponents)[:, None] - np.asarray(eigenvalues)[None, :]
    shift = np.round(d.imag)
    cost = np.abs(d.real) + np.abs(d.imag - shift)
    r, c = scipy.optimize.linear_sum_assignment(cost)
    return float(np.max(np.abs(d.real[r, c]))), float(np.max(np.abs(d.imag - shift)[r, c])), set(shift[r, c])


def _stability(system, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the torsion of x_A/l = 0.001 is (just) unstable
        return rotor_stability(system, **kw)


@pytest.mark.parametrize("tower", [Tower(9000.0, 2.0, 0.01, 9000.0, 2.0, 0.01),
                                   Tower(9000.0, 2.0, 0.01, 5000.0, 1.3, 0.03)], ids=["isotropic", "anisotropic"])
def test_three_blades_agree_with_the_coleman_transform(axisymmetric, tower):
    """The periodic solution is constant (the blades' equilibrium, the tower deflected fore-aft only and at rest);
    the transformed Jacobian is constant (1e-10) about it, linear and linearized; its eigenvalues are the Floquet
    exponents (real parts 1e-8, frequencies modulo 1/rev 5e-8) from either azimuth origin, the difference the
    Magnus steps' h^4 error (16 times larger at half the steps); Liouville to 1e-8."""
    model, inputs = axisymmetric
    system = RotorTower(model, inputs, tower, B)
    n, ix = system.n_states, system.i_x
    G0, A0 = system.jacobian(0.3, np.zeros(n), linear=True)
    z_eq = np.linalg.solve(A0, -G0)  # the linear system's constant solution A0 z + G0 = 0
    for psi in AZIMUTHS:
        G, A = system.jacobian(psi, np.zeros(n), linear=True)
        assert np.max(np.abs(G + A @ z_eq)) <= 1e-12 * np.max(np.abs(G)), psi
    for b in range(1, B):
        np.testing.assert_allclose(z_eq[system.blade(b)], z_eq[system.blade(0)], rtol=0, atol=1e-13)
    assert z_eq[ix] > 1e-3 and np.max(np.abs(z_eq[ix + 1:])) < 1e-12  # m, m/s: thrust deflects fore-aft only
    runs = {p0: _stability(system, n_steps=STEPS, psi0=p0) for p0 in (0.0, 1.234)}
    coarse = _stability(system, n_steps=STEPS // 2, linearized=False)
    for kind, z, linear in (("linear", np.zeros(n), True), ("linearized", z_eq, False)):
        M = [_fixed_frame(system, z, linear, psi) for psi in AZIMUTHS]
        assert max(np.max(np.abs(m - M[0])) for m in M) <= 1e-10 * np.max(np.abs(M[0])), kind
        mu = np.linalg.eigvals(M[0])
        for p0, st in runs.items():
            np.testing.assert_allclose(st.z0, z_eq, rtol=0, atol=1e-12 * np.max(np.abs(z_eq)))
            res = getattr(st, kind)
            assert res.liouville_error < 1e-8, (kind, p0)
            d_re, d_im, shifts = _match_modulo(res.exponents, mu)
            assert d_re < 1e-8 and d_im < 5e-8, (kind, p0, d_re, d_im)
            assert shifts <= {-1.0, 0.0, 1.0} and len(shifts) == 3, shifts  # collective 0, the cyclic whirls +-1
        if kind == "linear":
            fine = _match_modulo(runs[0.0].linear.exponents, mu)[0]
            ratio = _match_modulo(coarse.linear.exponents, mu)[0] / fine
            assert 10.0 < ratio < 24.0, ratio  # 2^4: the difference is the step error of fourth-order Magnus
