"""The rotor on its tower as one periodic system (blade_sim.rotor): the implicit coupling, and the limits theory
gives: a rigid tower (the isolated blade), rigid blades (the tower with the rotor's mass), the symmetric /
antisymmetric split of two blades, Liouville, the azimuth origin; and the scenario's [tower] table."""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import scipy.optimize

from blade_sim.errors import InputError
from blade_sim.model import build_model
from blade_sim.operating import operating_point
from blade_sim.periodic import floquet_pair
from blade_sim.rotor import RotorTower, rotor_of_scenario, rotor_stability
from blade_sim.scenario import load_scenario, scenario_from_dict
from blade_sim.stability import stability
from blade_sim.tower import Tower

ROOT = Path(__file__).resolve().parents[1]
RATED = ROOT / "scenarios" / "mod0_rated.toml"
ROTOR = ROOT / "scenarios" / "mod0_rotor_tower.toml"
RIGID = dict(m=1e9, f=100.0)  # a tower 1e5 times heavier than the rotor, at 150/rev


def _model(**options):
    sc = load_scenario(RATED)
    model = build_model(sc.blade, replace(sc.options, **options), sc.turbine)
    return sc, model, operating_point(sc, model)[0]


@pytest.fixture(scope="module")
def rated():
    return _model()


def _quiet(f, *a, **k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the Fig. 8 torsion is (just) unstable: a warning
        return f(*a, **k)


def _match(a, b):
    """max |a_i - b_p(i)| over the best one-to-one matching of two sets of complex numbers."""
    cost = np.abs(np.asarray(a)[:, None] - np.asarray(b)[None, :])
    r, c = scipy.optimize.linear_sum_assignment(cost)
    return float(np.max(cost[r, c]))


def test_the_loop_is_affine_in_the_hub_acceleration_and_solved_exactly(rated):
    """At fixed states the blade's rates and hub forces are affine in the hub acceleration; the solved a satisfies
    the tower's m a = sum F(a) - k x - c v with the forces evaluated at that a."""
    _, model, inputs = rated
    system = RotorTower(model, inputs, Tower(), 2)
    rng = np.random.default_rng(1)
    z = np.concatenate([rng.normal(size=2 * system.nb) * 0.02, [0.01, -0.02, 0.05, 0.03]])
    psi = 0.7

    def loads(b, a, linear=False):
        """Blade b's rates and hub forces (hub_FZ, hub_FY) at the hub acceleration a, from the blade model alone."""
        u = replace(system.inputs, hub_vel_fa=z[-2], hub_vel_ss=z[-1], hub_acc_fa=a[0], hub_acc_ss=a[1])
        p, q = system.azimuth(psi, b), z[system.blade(b)]
        o = model.outputs(p, q, u, psi / model.Omega, linear=linear)
        return np.concatenate([model.rhs(p, q, u, psi / model.Omega, linear=linear), [o["hub_FZ"], o["hub_FY"]]])

    for linear in (True, False):
        f0, f1, f2 = loads(0, (0.0, 0.0), linear), loads(0, (1.0, 0.0), linear), loads(0, (0.0, 1.0), linear)
        got = loads(0, (3.7, -2.2), linear)
        assert np.max(np.abs(got - (f0 + 3.7 * (f1 - f0) - 2.2 * (f2 - f0)))) <= 1e-13 * np.max(np.abs(got))
    a = system.hub_acceleration(psi, z)
    F = sum(loads(b, a)[-2:] for b in (0, 1))
    x, v = z[-4:-2], z[-2:]
    resid = system.tower.mass * a - (F - system.tower.stiffness * x - system.tower.damping * v)
    assert np.max(np.abs(resid)) <= 1e-10 * np.max(np.abs(F))
    # the blades' inertia is added to the tower's: dF/da on the diagonal lies between -B M_b (rigid blades) and 0
    # (the blade's modes take their share of the mass instantaneously)
    D = np.array([sum(loads(b, e)[-2 + d] - loads(b, (0.0, 0.0))[-2 + d] for b in (0, 1))
                  for d, e in ((0, (1.0, 0.0)), (1, (0.0, 1.0)))])
    assert np.all((-system.rotor_mass < D) & (D < 0)), D


def test_jacobian_agrees_with_differences_of_the_rhs(rated):
    _, model, inputs = rated
    system = RotorTower(model, inputs, Tower(), 2)
    rng = np.random.default_rng(2)
    z = np.concatenate([rng.normal(size=2 * system.nb) * 0.02, [0.01, -0.02, 0.05, 0.03]])
    for linear in (False, True):
        out, J = system.jacobian(1.3, z, linear=linear)
        np.testing.assert_allclose(out, system.rhs(1.3, z, linear=linear), rtol=1e-13, atol=1e-15)
        Jn = np.empty_like(J)
        for j in range(len(z)):
            h = 1e-5 * max(1.0, abs(z[j]))
            e = np.zeros(len(z))
            e[j] = h
            # fourth-order central difference
            Jn[:, j] = (8 * (system.rhs(1.3, z + e, linear) - system.rhs(1.3, z - e, linear))
                        - (system.rhs(1.3, z + 2 * e, linear) - system.rhs(1.3, z - 2 * e, linear))) / (12 * h)
        assert np.max(np.abs(J - Jn)) <= 1e-7 * np.max(np.abs(J))


def test_a_rigid_tower_gives_the_isolated_blade(rated):
    """A very stiff and heavy tower: each blade's exponents are the isolated blade's (1e-6 relative, linear and
    linearized), and the periodic solution's blade parts are the isolated blade's at their azimuths (to the step
    error of the forced response: 1e-5 of it at 96 steps, falling 16 times a halving of the steps)."""
    _, model, inputs = rated
    system = RotorTower(model, inputs, Tower(RIGID["m"], RIGID["f"], 0.01, RIGID["m"], RIGID["f"], 0.01), 2)
    st = _quiet(rotor_stability, system, n_steps=96)
    iso = _quiet(stability, model, inputs, n_steps=96)
    for kind in ("linear", "linearized"):
        r, ri = getattr(st, kind), getattr(iso, kind)
        for lab in set(ri.labels):
            ref = [complex(z, w) for z, w, lb in zip(ri.zeta, ri.omega, ri.labels) if lb == lab]
            got = [complex(z, w) for z, w, lb in zip(r.zeta, r.omega, r.labels) if lb.endswith(" " + lab)
                   and not lb.startswith("tower")]
            assert len(got) == 2 * len(ref), (kind, lab)
            for g in got:
                j = int(np.argmin([abs(g - x) for x in ref]))
                assert abs(g - ref[j]) <= 1e-6 * abs(ref[j]), (kind, lab, g, ref[j])
                assert abs(g.real - ref[j].real) <= 1e-6 * abs(ref[j].real), (kind, lab, g, ref[j])
    # Eq. 29's orbit: blade 1 starts where the isolated blade's periodic solution is at psi = 0, blade 2 at pi
    q_pi = floquet_pair(model, inputs, linearized=False, psi0=math.pi, n_steps=96).q0
    np.testing.assert_allclose(st.z0[system.blade(0)], iso.q0, rtol=0, atol=3e-5 * np.max(np.abs(iso.q0)))
    np.testing.assert_allclose(st.z0[system.blade(1)], q_pi, rtol=0, atol=3e-5 * np.max(np.abs(q_pi)))
    assert np.max(np.abs(st.z0[-4:-2])) < 1e-9  # m: the tower top does not move


def _rigid_blades_error(stiffness: float, n_steps: int, n_blades: int):
    """Rigid blades without aerodynamics: the tower exponents against the hand formula of the tower with the
    rotor's mass added, m_e = m + B M_b (the hub forces' inertial reaction of a rigid blade to the hub
    acceleration is -M_b a in both directions, M_b = int m dx; the tower's damping c = 2 zeta m w is its own):
    lambda = -c / (2 m_e) + i sqrt(k / m_e - (c / (2 m_e))^2), per rev. Returns the relative errors
    (fore-aft, side-side)."""
    sc = load_scenario(RATED)
    blade = sc.blade.scaled(EI_flap=stiffness, EI_lag=stiffness, GJ=stiffness)
    model = build_model(blade, replace(sc.options, aero=False, gravity=False, shadow_amplitude=0.0), sc.turbine)
    inputs = operating_point(sc, model)[0]
    tower = Tower(9000.0, 2.0, 0.01, 7000.0, 1.5, 0.02)
    system = RotorTower(model, inputs, tower, n_blades)
    st = rotor_stability(system, linearized=False, n_steps=n_steps)
    assert system.rotor_mass == pytest.approx(n_blades * blade.total_mass, rel=1e-9)
    errs, lams = [], []
    for d, lab in ((0, "tower fa"), (1, "tower ss")):
        me = tower.mass[d] + system.rotor_mass
        c = tower.damping[d]
        lam = complex(-c / (2 * me), math.sqrt(tower.stiffness[d] / me - (c / (2 * me)) ** 2)) / system.Omega
        got = [complex(z, w) for z, w, lb in zip(st.linear.zeta, st.linear.omega, st.linear.labels)
               if lb == lab and w > 0]
        assert len(got) == 1
        errs.append(abs(got[0] - lam) / abs(lam))
        lams.append((got[0], lam))
    return np.array(errs), lams


@pytest.mark.parametrize("n_blades", [1, 2, 3])
def test_rigid_blades_give_the_tower_with_the_rotor_mass(n_blades):
    """Blades 100 times stiffer: the tower frequencies and dampings of the hand formula within 5e-4 (the blades'
    remaining flexibility, which falls as 1 / stiffness: ``test_rigid_blades_limit``)."""
    errs, _ = _rigid_blades_error(100.0, 96, n_blades)
    assert np.all(errs < 5e-4), errs


@pytest.mark.slow
def test_rigid_blades_limit():
    """The error of the hand formula falls as 1 / stiffness (10, 100, 1000): the limit is the formula itself."""
    e1, _ = _rigid_blades_error(10.0, 96, 2)
    e2, _ = _rigid_blades_error(100.0, 192, 2)
    e3, _ = _rigid_blades_error(1000.0, 384, 2)
    assert np.all(e3 < 5e-5), e3
    np.testing.assert_allclose(e1 / e2, 10.0, rtol=0.15)
    np.testing.assert_allclose(e2 / e3, 10.0, rtol=0.15)


def test_two_blades_split_into_symmetric_and_antisymmetric(axisymmetric):
    """Two identical blades on a tower in axisymmetric inflow: the symmetric motion couples with fore-aft only, the
    antisymmetric with side-side only. The participations show it (linear and linearized); the symmetric half is one
    blade on the fore-aft tower with half its modal mass (side-side rigid): their multipliers agree to 1e-7; and
    about the periodic orbit (linearized), where the tower top stands still, the multipliers of each half do not
    change with the other direction's tower. (The linear system's tower top accelerates at a0 = F0 / (m - D) at
    z = 0, the same for both blades: the symmetric split holds, but its axial load on the blades depends on the
    fore-aft tower. The antisymmetric half is not one blade on half the side-side tower: a lone blade's 1P
    centrifugal imbalance shakes its tower, which two blades cancel.)"""
    model, inputs = axisymmetric
    tower = Tower(9000.0, 2.0, 0.01, 7000.0, 1.6, 0.02)

    def run(t, B=2):
        return rotor_stability(RotorTower(model, inputs, t, B), n_steps=48)

    two = run(tower)
    rig = dict(m_fa=1e12, f_fa=RIGID["f"], m_ss=1e12, f_ss=RIGID["f"])  # heavy: the lone blade's 1P imbalance
    one_fa = run(Tower(**{**rig, "m_fa": tower.m_fa / 2, "f_fa": tower.f_fa, "zeta_fa": tower.zeta_fa}), 1)
    other_fa = run(replace(tower, m_fa=12000.0, f_fa=2.5))
    other_ss = run(replace(tower, m_ss=12000.0, f_ss=2.5))

    def pick(r, half):
        tw = "tower fa" if half == "sym" else "tower ss"
        return [m for m, lb in zip(r.multipliers, r.labels) if lb.startswith(half + " ") or lb == tw]

    for kind in ("linear", "linearized"):
        r2, r1 = getattr(two, kind), getattr(one_fa, kind)
        assert len(pick(r2, "sym")) == len(pick(r2, "antisym")) == two.system.nb + 2
        err_sym = _match(pick(r2, "sym"), [m for m, lb in zip(r1.multipliers, r1.labels) if lb != "tower ss"])
        assert err_sym < 1e-7, (kind, err_sym)
        # the structure: no symmetric mode moves the tower side-side, no antisymmetric one fore-aft
        P, names = r2.participation, list(r2.group_names)
        i_fa, i_ss = names.index("tower fa"), names.index("tower ss")
        sym = [i for i, nm in enumerate(names) if nm.startswith("sym ")]
        anti = [i for i, nm in enumerate(names) if nm.startswith("antisym ")]
        for j, lab in enumerate(r2.labels):
            if lab.startswith("sym ") or lab == "tower fa":
                assert P[i_ss, j] + P[anti, j].sum() < 1e-12, (kind, lab)
            else:
                assert P[i_fa, j] + P[sym, j].sum() < 1e-12, (kind, lab)
    nl = "linearized"
    assert _match(pick(getattr(two, nl), "antisym"), pick(getattr(other_fa, nl), "antisym")) < 1e-7  # step error
    assert _match(pick(getattr(two, nl), "sym"), pick(getattr(other_ss, nl), "sym")) < 1e-7
    assert _match(pick(getattr(two, nl), "sym"), pick(getattr(other_fa, nl), "sym")) > 1e-3  # (they do couple)
    assert _match(pick(getattr(two, nl), "antisym"), pick(getattr(other_ss, nl), "antisym")) > 1e-3


def test_liouville_and_the_azimuth_origin(rated):
    """Liouville's identity to 1e-8 (Magnus: det exp = exp tr), and exponents that do not depend on where the
    revolution starts (psi0 = 0 and 1.234 rad: to the step error)."""
    _, model, inputs = rated
    system = RotorTower(model, inputs, Tower(), 2)
    a = _quiet(rotor_stability, system, n_steps=48)
    b = _quiet(rotor_stability, system, n_steps=48, psi0=1.234)
    for kind in ("linear", "linearized"):
        ra, rb = getattr(a, kind), getattr(b, kind)
        assert ra.liouville_error < 1e-8 and rb.liouville_error < 1e-8
        assert ra.labels == rb.labels
        np.testing.assert_allclose(rb.zeta, ra.zeta, rtol=0, atol=1e-6)
        np.testing.assert_allclose(rb.omega, ra.omega, rtol=0, atol=1e-6)
        assert _match(ra.multipliers, rb.multipliers) < 1e-5  # 2 pi (29.6/rev torsion) x its omega error


@pytest.mark.slow
def test_rk4_reference_agrees_with_magnus(rated):
    """The classical RK4 fundamental matrices (1440 steps), the independent reference: the same exponents and
    periodic solution as the Magnus steps to RK4's step error, which Liouville's identity measures for RK4 (1e-3,
    as the isolated blade's test: RK4's error on the 29.6/rev torsion; Magnus satisfies it to rounding)."""
    _, model, inputs = rated
    system = RotorTower(model, inputs, Tower(), 2)
    rk = _quiet(rotor_stability, system, method="rk4", n_steps=1440)
    mg = _quiet(rotor_stability, system, n_steps=96)
    for kind in ("linear", "linearized"):
        r, m = getattr(rk, kind), getattr(mg, kind)
        print(kind, "rk4 liouville", r.liouville_error, "magnus", m.liouville_error,
              "multipliers", _match(r.multipliers, m.multipliers), "zeta", np.max(np.abs(r.zeta - m.zeta)))
        assert r.liouville_error < 1e-3 and m.liouville_error < 1e-8, kind
        assert r.labels == m.labels
        assert _match(r.multipliers, m.multipliers) < 1e-3
        np.testing.assert_allclose(r.zeta, m.zeta, rtol=0, atol=1e-4)
    print("z0", np.max(np.abs(rk.z0 - mg.z0)) / np.max(np.abs(mg.z0)))
    np.testing.assert_allclose(rk.z0, mg.z0, rtol=0, atol=1e-3 * np.max(np.abs(mg.z0)))


def test_plain_python_agrees_with_the_compiled_kernels(rated):
    """The coupled system's kernels (blade_sim.rotor_kernel) in plain Python (a model with jit False: every kernel
    its plain function) against the compiled ones: the rates and Jacobian (nonlinear and linear blades) and the
    exponents and periodic solution of a coarse revolution (both Magnus loops), to rounding."""
    sc, model, inputs = rated
    tower = Tower(8000.0, 1.7, 0.02, 7000.0, 1.9, 0.01)
    fast = RotorTower(model, inputs, tower, 2)
    slow = RotorTower(build_model(sc.blade, sc.options, sc.turbine, jit=False), inputs, tower, 2)
    rng = np.random.default_rng(5)
    z = np.concatenate([rng.normal(size=2 * fast.nb) * 0.02, [0.01, -0.02, 0.05, 0.03]])
    for linear in (False, True):
        (o1, J1), (o2, J2) = fast.jacobian(0.4, z, linear), slow.jacobian(0.4, z, linear)
        np.testing.assert_allclose(o2, o1, rtol=0, atol=1e-13 * np.max(np.abs(o1)))
        np.testing.assert_allclose(J2, J1, rtol=0, atol=1e-13 * np.max(np.abs(J1)))
    a, b = _quiet(rotor_stability, fast, n_steps=4), _quiet(rotor_stability, slow, n_steps=4)
    np.testing.assert_allclose(b.z0, a.z0, rtol=0, atol=1e-12 * np.max(np.abs(a.z0)))
    for kind in ("linear", "linearized"):
        ra, rb = getattr(a, kind), getattr(b, kind)
        assert ra.labels == rb.labels
        assert _match(ra.multipliers, rb.multipliers) < 1e-11


def test_scenarios_share_the_blade_model_only_when_its_equations_are_the_same():
    """rotor_of_scenario builds the blade model once for scenarios that differ only in the tower or the operating
    point (a Campbell diagram); another model option gives another model, the one build_model makes."""
    sc = load_scenario(ROTOR)
    base = rotor_of_scenario(sc)
    tower = rotor_of_scenario(replace(sc, tower=replace(sc.tower, f_fa=2.5)))
    wind = rotor_of_scenario(replace(sc, inputs=replace(sc.inputs, V0=1.2 * sc.inputs.V0)))
    assert tower.model is base.model and wind.model is base.model
    assert tower.tower.f_fa == 2.5 and wind.inputs.V0 == pytest.approx(1.2 * sc.inputs.V0)
    options = replace(sc.options, x_A=0.02 * sc.blade.length)
    other = rotor_of_scenario(replace(sc, options=options))
    assert other.model is not base.model
    fresh = RotorTower(build_model(sc.blade, options, sc.turbine), other.inputs, other.tower, other.n_blades)
    z = np.concatenate([np.full(2 * base.nb, 0.01), [0.01, -0.02, 0.05, 0.03]])
    np.testing.assert_array_equal(other.jacobian(0.9, z)[1], fresh.jacobian(0.9, z)[1])
    assert np.max(np.abs(other.jacobian(0.9, z)[1] - base.jacobian(0.9, z)[1])) > 1e-3


def test_cli_stability_json_of_the_rotor_on_its_tower(cli):
    rc, out, err = cli("stability", ROTOR, "--json")
    assert rc == 0, err
    d = json.loads(out)
    labels = ["sym flap 1", "sym lag 1", "sym torsion 1", "antisym flap 1", "antisym lag 1", "antisym torsion 1",
              "tower fa", "tower ss"]
    assert d["labels"] == labels and d["n_blades"] == 2
    for key in ("zeta_linear", "zeta_linearized", "frequency_linear_per_rev", "frequency_linear_hz"):
        assert list(d[key]) == labels, key
    assert d["liouville_error_linear"] < 1e-8 and d["step_error"] < 1e-5
    assert d["tower"] == Tower().to_dict()
    # the tower modes near the tower's 2 Hz with the blades' mass added (1.66 Hz), moved by their coupling
    assert 1.5 < d["frequency_linear_hz"]["tower fa"] < 1.9 and 1.5 < d["frequency_linear_hz"]["tower ss"] < 1.9


def test_scenario_with_a_tower():
    sc = load_scenario(ROTOR)
    assert sc.tower == Tower(9000.0, 2.0, 0.01, 9000.0, 2.0, 0.01) and sc.n_blades == 2
    system = rotor_of_scenario(sc)
    assert system.n_states == 2 * 6 + 4 and system.n_blades == 2
    assert load_scenario(RATED).tower is None


_TOWER = {"m_fa": 9000.0, "f_fa": 2.0, "zeta_fa": 0.01, "m_ss": 9000.0, "f_ss": 2.0, "zeta_ss": 0.01}


@pytest.mark.parametrize("change, field, rule", [
    ({"tower": {k: v for k, v in _TOWER.items() if k != "f_ss"}}, "tower.f_ss", "missing"),
    ({"tower": {**_TOWER, "m_fa": 0.0}}, "tower.m_fa", "> 0"),
    ({"tower": {**_TOWER, "f_fa": -2.0}}, "tower.f_fa", "> 0"),
    ({"tower": {**_TOWER, "zeta_ss": -0.01}}, "tower.zeta_ss", ">= 0"),
    ({"tower": {**_TOWER, "m_ss": "heavy"}}, "tower.m_ss", "finite number"),
    ({"tower": {**_TOWER, "k_fa": 1.0}}, "tower.k_fa", "unknown key"),
    ({"rotor": {"blades": 0}}, "rotor.blades", "integer in [1, 100]"),
    ({"rotor": {"blades": 2.5}}, "rotor.blades", "integer in [1, 100]"),
])
def test_bad_tower_and_blade_count(change, field, rule):
    with pytest.raises(InputError) as e:
        scenario_from_dict({"blade": "builtin:mod0", **change}, "bad.toml")
    msg = str(e.value)
    assert msg.startswith(f"bad.toml: {field}: ") and rule in msg and "\n" not in msg, msg


def test_cli_bad_tower(cli, tmp_path):
    p = tmp_path / "t.toml"
    p.write_text(ROTOR.read_text().replace("m_fa = 9000.0", "m_fa = -1.0"))
    rc, _, err = cli("stability", p, "--json")
    assert rc == 2 and f"{p}: tower.m_fa: must be > 0" in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_the_tower_parameters_are_the_tower_fmus():
    """blade_sim.tower and the Tower FMU's model description: the same parameter names, in order, and start values."""
    import xml.etree.ElementTree as ET
    from dataclasses import asdict

    from blade_sim.tower import TOWER_KEYS, Tower

    root = ET.parse(Path(__file__).resolve().parents[1] / "fmu" / "external" / "Tower" / "modelDescription.xml")
    params = [(v.get("name"), float(v.find("Real").get("start"))) for v in root.iter("ScalarVariable")
              if v.get("causality") == "parameter"]
    assert tuple(n for n, _ in params) == TOWER_KEYS
    assert dict(params) == asdict(Tower())
