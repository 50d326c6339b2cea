"""Floquet analysis against systems with exactly known or published answers.

Sources:
- constant coefficients: Phi(T) = expm(A T) and the exponents are the eigenvalues of A (Floquet theory, e.g.
  Nayfeh & Mook, "Nonlinear Oscillations", Wiley 1979, sec. 5.2).
- Liouville's formula det Phi(T) = exp(int_0^T tr A dt) (same, and any ODE text).
- Mathieu x'' + (delta + eps cos t) x = 0, transition curves from delta = 1/4 (period 4 pi):
  delta = 1/4 +- eps/2 - eps^2/8 -+ eps^3/32 - eps^4/384 + ... (R. H. Rand, "Lecture Notes on Nonlinear
  Vibrations", Cornell, ch. "Mathieu's equation"; in Nayfeh & Mook's form u'' + (d + 2 e cos 2t) u = 0 the same
  series reads d = 1 +- e - e^2/8 -+ e^3/64, sec. 5.3).
- damped Mathieu x'' + c x' + (delta + eps cos t) x = 0, c = O(eps): delta = 1/4 +- (1/2) sqrt(eps^2 - c^2) + O(eps^2)
  (Rand, same notes; Kovacic, Rand & Sah, "Mathieu's equation and its generalizations", Appl. Mech. Rev. 70,
  020802, 2018; with c the full coefficient of x'). Check of the scaling by two-term harmonic balance,
  x = a cos(t/2) + b sin(t/2): a (delta - 1/4 + eps/2) + (c/2) b = 0 and -(c/2) a + b (delta - 1/4 - eps/2) = 0,
  determinant zero <=> (delta - 1/4)^2 = (eps^2 - c^2)/4. (Nayfeh & Mook's u'' + 2 e mu u' + (d + 2 e cos 2t) u = 0
  maps to it by t -> t/2: c = e mu, eps = e/2, delta = d/4, i.e. d = 1 +- e sqrt(1 - 4 mu^2).)
- rigid flapping blade, time psi, T = 2 pi: hover beta'' + (gamma/8) beta' + nu^2 beta = 0; forward flight
  beta'' + (gamma/8)(1 + (4/3) mu sin psi) beta' + [nu^2 + (gamma/8)((4/3) mu cos psi + mu^2 sin 2 psi)] beta = 0
  (W. Johnson, "Helicopter Theory", Princeton 1980, flap equation without reverse flow or tip loss, M_beta' =
  1/8 + mu sin(psi)/6, M_beta = mu cos(psi)/6 + mu^2 sin(2 psi)/8; D. A. Peters & K. H. Hohenemser, "Application
  of the Floquet transition matrix to problems of lifting rotor stability", JAHS 16(2), 1971). Its damping
  integrates to (gamma/8) 2 pi per revolution, so by Liouville |Lambda_1 Lambda_2| = exp(-gamma pi/4) exactly:
  zeta = -gamma/16 whenever the multipliers are a complex pair.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize

from blade_sim.errors import InputError
from blade_sim.floquet import FloquetResult, floquet, floquet_of, monodromy, track

TWO_PI = 2 * math.pi


def matched(found, exact):
    """found reordered to match exact (Hungarian on the distance)."""
    found, exact = np.asarray(found), np.asarray(exact)
    r, c = scipy.optimize.linear_sum_assignment(np.abs(exact[:, None] - found[None, :]))
    return found[c[np.argsort(r)]]


def mathieu(c, delta, eps):
    return lambda t: np.array([[0.0, 1.0], [-(delta + eps * math.cos(t)), -c]])


def oscillator(freq, c):
    """x'' + c x' + k x with k chosen so that the damped frequency is exactly freq: lambda = -c/2 +- i freq."""
    return np.array([[0.0, 1.0], [-(freq**2 + c**2 / 4), -c]])


def known_system():
    """A = S B S^-1 with eigenvalues -0.3, 0.2, -0.1 +- 5i by construction (S a fixed random matrix)."""
    B = scipy.linalg.block_diag([[-0.3]], [[0.2]], [[-0.1, 5.0], [-5.0, -0.1]])
    S = np.random.default_rng(7).standard_normal((4, 4)) + 2 * np.eye(4)
    return S @ B @ np.linalg.inv(S), np.array([-0.3, 0.2, -0.1 + 5j, -0.1 - 5j])


# ----------------------------------------------------------------------------------------- constant coefficients

def test_constant_system_monodromy_is_expm_and_exponents_are_eigenvalues():
    A, lam = known_system()
    T = 1.7  # 2 pi/T = 3.70: the frequency 5 lies beyond pi/T = 1.85, so the principal branch aliases it
    Phi = monodromy(lambda t: A, T)
    assert np.max(np.abs(Phi - scipy.linalg.expm(A * T))) < 1e-9 * np.max(np.abs(Phi))

    r = floquet_of(lambda t: A, T, frequency_hint=[0.0, 4.8])  # the set of expected frequencies
    ex = matched(r.exponents, lam)
    assert np.max(np.abs(ex - lam)) < 1e-9
    assert r.liouville_error < 1e-9
    assert r.trace_integral == pytest.approx(T * (-0.3 + 0.2 - 0.2), abs=1e-12)
    assert r.zeta[r.least_stable()] == pytest.approx(0.2, abs=1e-10)
    assert r.min_distance_to_one == pytest.approx(abs(1 - math.exp(-0.3 * T)), rel=1e-9)  # the closest to 1

    principal = floquet(Phi, T)  # no hint: omega in (-pi/T, pi/T], congruent to the frequency modulo 2 pi/T
    w = TWO_PI / T
    lam_principal = lam.real + 1j * (lam.imag - w * np.round(lam.imag / w))  # 5 -> 5 - 3.696 = 1.304
    assert np.max(np.abs(matched(principal.exponents, lam_principal) - lam_principal)) < 1e-9
    assert np.all(np.abs(principal.omega) <= math.pi / T)


def test_eigenvectors_are_unit_and_solve_the_eigenproblem():
    A, _ = known_system()
    r = floquet(scipy.linalg.expm(A * 1.7), 1.7)
    V = r.eigenvectors
    assert np.allclose(np.linalg.norm(V, axis=0), 1.0, atol=1e-14)
    assert np.max(np.abs(r.Phi @ V - V * r.multipliers[None, :])) < 1e-12
    assert np.allclose(np.exp(r.exponents * 1.7), r.multipliers, rtol=1e-12, atol=0)


# ------------------------------------------------------------------------------------------------- Liouville

def test_liouville_undamped_mathieu_has_unit_determinant():
    r = floquet_of(mathieu(0.0, 0.3, 0.4), TWO_PI)
    assert abs(np.linalg.det(r.Phi) - 1.0) < 1e-9
    assert r.liouville_error < 1e-9


def test_liouville_damped_mathieu_product_of_multipliers():
    for c, delta, eps in ((0.05, 0.3, 0.4), (0.2, 1.3, 0.7), (0.1, 0.25, 0.3)):
        r = floquet_of(mathieu(c, delta, eps), TWO_PI)
        assert abs(np.prod(r.multipliers)) == pytest.approx(math.exp(-c * TWO_PI), rel=1e-9)
        assert r.liouville_error < 1e-9


def test_liouville_diagnostic_flags_a_wrong_trace_and_a_loose_integration():
    c = 0.05
    A = mathieu(c, 0.3, 0.4)
    Phi = monodromy(A, TWO_PI, rtol=1e-12, atol=1e-14)
    good = floquet(Phi, TWO_PI, trace_integral=-c * TWO_PI)
    assert good.liouville_error < 1e-10
    wrong = floquet(Phi, TWO_PI, trace_integral=-c * TWO_PI + 0.1)  # det / exp(trace) = exp(-0.1)
    assert wrong.liouville_error == pytest.approx(1 - math.exp(-0.1), rel=1e-8)
    loose = floquet_of(A, TWO_PI, method="RK23", rtol=1e-3, atol=1e-5)
    assert loose.liouville_error > 1e-5  # the diagnostic sees the inaccurate integration


# ------------------------------------------------------------------------------------------------- Mathieu

@pytest.mark.parametrize("eps", [0.1, 0.2])
@pytest.mark.parametrize("side", [+1, -1])
def test_undamped_mathieu_transition_curves(eps, side):
    """Either side of the published series through eps^3; margin eps^4/16, 24x the next term eps^4/384 and below
    the eps^3/32 and eps^2/8 terms, so a boundary wrong in any of those would fail."""
    d_b = 0.25 + side * eps / 2 - eps**2 / 8 - side * eps**3 / 32
    m = eps**4 / 16
    inside = floquet_of(mathieu(0.0, d_b - side * m, eps), TWO_PI)
    outside = floquet_of(mathieu(0.0, d_b + side * m, eps), TWO_PI)
    assert np.max(np.abs(inside.multipliers)) > 1 + 1e-3
    assert np.all(np.abs(inside.multipliers.imag) < 1e-9) and np.all(inside.multipliers.real < 0)  # period 4 pi
    assert np.max(np.abs(np.abs(outside.multipliers) - 1)) < 1e-8  # on the unit circle: bounded
    assert np.all(np.abs(outside.multipliers.imag) > 1e-3)


@pytest.mark.parametrize("eps,c", [(0.1, 0.05), (0.1, 0.02), (0.2, 0.1), (0.05, 0.02)])
@pytest.mark.parametrize("side", [+1, -1])
def test_damped_mathieu_transition_curves(eps, c, side):
    """First-order boundary delta = 1/4 +- sqrt(eps^2 - c^2)/2; margin eps^2, 8x the neglected -eps^2/8."""
    d_b = 0.25 + side * 0.5 * math.sqrt(eps**2 - c**2)
    m = eps**2
    inside = floquet_of(mathieu(c, d_b - side * m, eps), TWO_PI)
    outside = floquet_of(mathieu(c, d_b + side * m, eps), TWO_PI)
    assert np.max(np.abs(inside.multipliers)) > 1
    assert inside.zeta[inside.least_stable()] > 0
    assert np.max(np.abs(outside.multipliers)) < 1
    for r in (inside, outside):
        assert abs(np.prod(r.multipliers)) == pytest.approx(math.exp(-c * TWO_PI), rel=1e-9)


def test_damped_mathieu_needs_eps_above_c():
    """First order: the tongue exists only for eps > c (at its centre, here taken with the -eps^2/8 shift)."""
    c = 0.05
    for eps, unstable in ((0.06, True), (0.04, False)):
        r = floquet_of(mathieu(c, 0.25 - eps**2 / 8, eps), TWO_PI)
        assert (np.max(np.abs(r.multipliers)) > 1) == unstable


# ---------------------------------------------------------------------------------------- rigid flapping blade

def flap_hover(gamma, nu):
    return np.array([[0.0, 1.0], [-nu**2, -gamma / 8]])


def flap_forward(gamma, nu, mu):
    def A(psi):
        k = nu**2 + gamma / 8 * (4 / 3 * mu * math.cos(psi) + mu**2 * math.sin(2 * psi))
        return np.array([[0.0, 1.0], [-k, -gamma / 8 * (1 + 4 / 3 * mu * math.sin(psi))]])
    return A


@pytest.mark.parametrize("gamma,nu", [(3.0, 1.0), (6.0, 1.0), (12.0, 1.0), (6.0, 1.1), (8.0, 1.15)])
def test_hover_flap_exponents(gamma, nu):
    """-gamma/16 +- i sqrt(nu^2 - (gamma/16)^2): hint nu (per rev) and the flap group's displacement/rate pair
    (which gives the sign of omega, settling the branch although nu and the damped frequency straddle 1/rev)."""
    lam = -gamma / 16 + 1j * math.sqrt(nu**2 - (gamma / 16) ** 2) * np.array([1, -1])
    r = floquet_of(lambda psi: flap_hover(gamma, nu), TWO_PI, frequency_hint={"flap": nu},
                   groups={"flap": ([0], [1])})
    assert r.labels == ("flap", "flap")
    assert np.max(np.abs(r.exponents - lam)) < 1e-9  # ordered positive frequency first


def test_hover_flap_alias_without_the_sign():
    """Documented limit: from the multipliers alone omega and 2 (2 pi/T) - omega are the same pair; a hint above
    1/rev for a mode below it returns the alias 2 - sqrt(1 - (6/16)^2) per rev."""
    wd = math.sqrt(1 - (6 / 16) ** 2)
    alias = floquet_of(lambda psi: flap_hover(6.0, 1.0), TWO_PI, frequency_hint=1.05)
    assert np.sort(np.abs(alias.omega)) == pytest.approx([2 - wd, 2 - wd], abs=1e-9)
    signed = floquet_of(lambda psi: flap_hover(6.0, 1.0), TWO_PI, frequency_hint=1.05,
                        groups={"flap": ([0], [1])})
    assert signed.omega == pytest.approx([wd, -wd], abs=1e-9)


def test_overdamped_hover_flap_has_real_exponents():
    """gamma > 16 nu: -gamma/16 +- sqrt((gamma/16)^2 - nu^2), omega = 0 on the principal branch. The smaller
    multiplier is resolved to ~rtol |Lambda_max| absolutely, so zeta to ~rtol |Lambda_max| / (|Lambda_min| T)."""
    for gamma, tol in ((17.0, 1e-8), (20.0, 1e-6)):
        g, nu = gamma / 16, 1.0
        r = floquet_of(lambda psi, gamma=gamma, nu=nu: flap_hover(gamma, nu), TWO_PI)
        exact = [-g - math.sqrt(g * g - nu * nu), -g + math.sqrt(g * g - nu * nu)]
        assert np.sort(r.zeta) == pytest.approx(exact, abs=tol)
        assert np.all(r.omega == 0.0)


@pytest.mark.parametrize("gamma", [3.0, 6.0])
@pytest.mark.parametrize("mu", [0.1, 0.2, 0.3])
def test_forward_flight_flap_damping_is_gamma_over_16(gamma, mu):
    r = floquet_of(flap_forward(gamma, 1.0, mu), TWO_PI)
    assert r.trace_integral == pytest.approx(-gamma / 8 * TWO_PI, rel=1e-10)
    assert np.all(np.abs(r.multipliers.imag) > 1e-3)  # a complex pair (else zeta splits)
    assert r.zeta == pytest.approx([-gamma / 16, -gamma / 16], abs=1e-9)
    assert r.liouville_error < 1e-9


def test_forward_flight_flap_real_multipliers_keep_the_sum():
    """gamma = 12, mu = 0.3: the pair has split on the real axis (frequency locked to 1/2 rev); the individual
    zetas differ from -gamma/16 but their sum is -gamma/8 exactly (Liouville)."""
    r = floquet_of(flap_forward(12.0, 1.0, 0.3), TWO_PI, frequency_hint=0.5)
    assert np.all(r.multipliers.imag == 0) and np.all(r.multipliers.real < 0)
    assert abs(r.zeta[0] - r.zeta[1]) > 0.1
    assert np.sum(r.zeta) == pytest.approx(-12.0 / 8, abs=1e-9)
    assert np.abs(r.omega) == pytest.approx([0.5, 0.5], abs=1e-12)  # arg = pi: half a cycle per revolution


# ---------------------------------------------------------------------------------------- labels and hints

def two_oscillators():
    """States [x1, x2, x1', x2'] (interleaved on purpose); damped frequencies 1.3 and 4.4 exactly."""
    A = np.zeros((4, 4))
    for (i, j), (f, c) in zip(((0, 2), (1, 3)), ((1.3, 0.02), (4.4, 0.05))):
        o = oscillator(f, c)
        A[np.ix_([i, j], [i, j])] = o
    return A


def test_labels_and_frequency_hint_two_dof():
    A = two_oscillators()
    Phi = scipy.linalg.expm(A * TWO_PI)
    exact = {"a": (-0.01, 1.3), "b": (-0.025, 4.4)}
    for groups, hint in (({"a": [0, 2], "b": [1, 3]}, {"a": 1.3, "b": 4.4}),
                         ({"a": [0, 2], "b": [1, 3]}, [1.3, 4.4]),
                         ({"a": ([0], [2]), "b": ([1], [3])}, {"a": 1.2, "b": 4.3}),
                         ({"a": [0, 2], "b": [1, 3]}, lambda label, v: {"a": 1.35, "b": 4.45}[label])):
        r = floquet(Phi, TWO_PI, groups=groups, frequency_hint=hint)
        assert r.labels == ("a", "a", "b", "b")
        assert r.group_names == ("a", "b")
        for j, lab in enumerate(r.labels):
            z, f = exact[lab]
            assert r.zeta[j] == pytest.approx(z, abs=1e-12)
            assert abs(r.omega[j]) == pytest.approx(f, abs=1e-12)
        assert r.omega[0] > 0 > r.omega[1] and r.omega[2] > 0 > r.omega[3]
        assert np.all(r.participation[0, :2] > 1 - 1e-12) and np.all(r.participation[1, 2:] > 1 - 1e-12)
    plain = floquet(Phi, TWO_PI)  # principal branch: 1.3 -> 0.3, 4.4 -> 0.4
    assert np.sort(np.abs(plain.omega)) == pytest.approx([0.3, 0.3, 0.4, 0.4], abs=1e-12)
    assert plain.labels is None and plain.participation is None


def test_labels_do_not_depend_on_state_units():
    """The same system with x2 in mm (states 1 and 3 scaled by 1000): same labels and exponents."""
    A = two_oscillators()
    A[0, 1] = A[1, 0] = 0.02  # weak coupling, so that the eigenvectors are not exactly block structured
    D = np.diag([1.0, 1000.0, 1.0, 1000.0])
    groups = {"a": [0, 2], "b": [1, 3]}
    r1 = floquet(scipy.linalg.expm(A * TWO_PI), TWO_PI, groups=groups, frequency_hint={"a": 1.3, "b": 4.4})
    r2 = floquet(scipy.linalg.expm(D @ A @ np.linalg.inv(D) * TWO_PI), TWO_PI, groups=groups,
                 frequency_hint={"a": 1.3, "b": 4.4})
    assert r1.labels == r2.labels == ("a", "a", "b", "b")
    assert np.max(np.abs(r1.exponents - r2.exponents)) < 1e-9
    for r in (r1, r2):  # the dominant group's share stays near 1 in both unit systems
        assert np.all(r.participation[0, :2] > 0.99) and np.all(r.participation[1, 2:] > 0.99)
    v = D @ r1.eigenvectors[:, 0]  # an "a" eigenvector in the mm states
    assert np.sum(np.abs(v[[0, 2]]) ** 2) / np.sum(np.abs(v) ** 2) < 0.5  # raw |v|^2 there would say "b"


# ---------------------------------------------------------------------------------------------------- track

def test_track_keeps_omega_continuous_through_multiples_of_the_rotation_frequency():
    """Damped frequency swept 0.83 -> 1.67 per rev, through 1 (= 2 pi/T) and 1.5: each point alone, with the
    constant hint 0.83, returns the alias (the multipliers of f and 2 - f, or of f and 3 - f, coincide); the track
    must return exactly +-f, -c/2 at every point."""
    c = 0.1
    freqs = np.linspace(0.83, 1.67, 15)  # step 0.06: never exactly at 1 or 1.5 (where Phi is a multiple of I)
    pts = [floquet(scipy.linalg.expm(oscillator(f, c) * TWO_PI), TWO_PI, frequency_hint=0.83) for f in freqs]
    assert abs(abs(pts[7].omega[0]) - freqs[7]) > 0.1  # the single points alias
    tr = track(pts)
    assert tr.omega.shape == (15, 2)
    assert np.max(np.abs(tr.omega[:, 0] - freqs)) < 1e-9
    assert np.max(np.abs(tr.omega[:, 1] + freqs)) < 1e-9
    assert np.max(np.abs(tr.zeta + c / 2)) < 1e-12
    for k, r in enumerate(tr.results):
        assert isinstance(r, FloquetResult)
        assert np.allclose(np.exp(r.exponents * TWO_PI), r.multipliers, rtol=1e-12, atol=0)
        assert np.array_equal(r.multipliers, pts[k].multipliers[tr.order[k]])


def test_track_follows_two_modes_whose_frequencies_cross():
    """Two uncoupled oscillators, 1.2 fixed and 0.9 -> 1.5 swept through it: the branches keep their identity."""
    fs = np.linspace(0.9, 1.5, 13)
    pts = []
    for f in fs:
        A = scipy.linalg.block_diag(oscillator(1.2, 0.04), oscillator(f, 0.1))
        pts.append(floquet(scipy.linalg.expm(A * TWO_PI), TWO_PI, groups={"fixed": [0, 1], "swept": [2, 3]},
                           frequency_hint={"fixed": 1.2, "swept": 0.9}))
    tr = track(pts)
    assert tr.labels == ("fixed", "fixed", "swept", "swept")
    assert np.max(np.abs(tr.omega[:, 0] - 1.2)) < 1e-9 and np.max(np.abs(tr.omega[:, 1] + 1.2)) < 1e-9
    assert np.max(np.abs(tr.omega[:, 2] - fs)) < 1e-9 and np.max(np.abs(tr.omega[:, 3] + fs)) < 1e-9
    assert np.max(np.abs(tr.zeta[:, 2:] + 0.05)) < 1e-12


# ------------------------------------------------------------------------------------------------ bad input

@pytest.mark.parametrize("Phi", [np.zeros((2, 3)), np.zeros((2, 2, 2)), np.zeros((0, 0)), np.array([1.0]),
                                 np.array([[1.0, np.nan], [0.0, 1.0]]), np.array([[np.inf]]), [["a", "b"]]])
def test_bad_monodromy_matrix(Phi):
    with pytest.raises(InputError, match=r"^floquet: Phi: "):
        floquet(Phi, TWO_PI)


@pytest.mark.parametrize("T", [0.0, -1.0, math.nan, math.inf, True, "2pi"])
def test_bad_period(T):
    with pytest.raises(InputError, match=r"^floquet: T: "):
        floquet(np.eye(2), T)
    with pytest.raises(InputError, match=r"^floquet: T: "):
        monodromy(lambda t: -np.eye(2), T)


def test_bad_A():
    with pytest.raises(InputError, match=r"^floquet: A\(t0"):
        monodromy(lambda t: np.zeros((2, 3)), TWO_PI)
    with pytest.raises(InputError, match=r"^floquet: A\(t0"):
        monodromy(lambda t: -np.eye(2), TWO_PI, n=3)
    with pytest.raises(InputError, match=r"^floquet: A: .*shape"):
        monodromy(lambda t: -np.eye(2) if t < 1 else -np.eye(3), TWO_PI)
    with pytest.raises(InputError, match=r"^floquet: A: .*non-finite"):
        monodromy(lambda t: -np.eye(2) * (math.nan if t > 1 else 1.0), TWO_PI)
    with pytest.raises(InputError, match=r"^floquet: A: "):
        monodromy(np.eye(2), TWO_PI)
    with pytest.raises(InputError, match=r"^floquet: method: "):
        monodromy(lambda t: -np.eye(2), TWO_PI, method="Euler")


def test_bad_groups_and_hints():
    Phi = scipy.linalg.expm(two_oscillators() * TWO_PI)
    for groups in ({"a": [0, 4]}, {"a": [0, 2], "b": [2, 3]}, {"a": []}, {"": [0]}, [0, 1], {"a": ([0], [1, 2])}):
        with pytest.raises(InputError, match=r"^floquet: groups"):
            floquet(Phi, TWO_PI, groups=groups)
    with pytest.raises(InputError, match=r"^floquet: frequency_hint: .*needs groups"):
        floquet(Phi, TWO_PI, frequency_hint={"a": 1.3})
    with pytest.raises(InputError, match=r"^floquet: frequency_hint: .*one hint per group"):
        floquet(Phi, TWO_PI, groups={"a": [0, 2], "b": [1, 3]}, frequency_hint=[1.3, 4.4, 5.0])
    with pytest.raises(InputError, match=r"^floquet: frequency_hint: .*not a group label"):
        floquet(Phi, TWO_PI, groups={"a": [0, 2], "b": [1, 3]}, frequency_hint={"c": 1.0})
    with pytest.raises(InputError, match=r"^floquet: frequency_hint"):
        floquet(Phi, TWO_PI, frequency_hint=math.nan)
    with pytest.raises(InputError, match=r"^floquet: trace_integral: "):
        floquet(Phi, TWO_PI, trace_integral=math.inf)


def test_bad_track_input():
    r = floquet(np.eye(2) * 0.5, TWO_PI)
    with pytest.raises(InputError, match=r"^floquet: results_sequence: "):
        track([])
    with pytest.raises(InputError, match=r"^floquet: results_sequence\[1\]: "):
        track([r, floquet(np.eye(3) * 0.5, TWO_PI)])
    with pytest.raises(InputError, match=r"^floquet: results_sequence\[1\]: "):
        track([r, "x"])
