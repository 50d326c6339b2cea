"""The compiled code against plain Python, checked once.

A fresh interpreter with numba hidden (as on a host without it: ``blade_sim.model.BACKEND == "python"``, every
kernel its plain function) computes from the same data what this process computes compiled (``cases``): the
right-hand side, its exact Jacobian (``rhs_jac``), the outputs, the periodic start and simulator steps of the
default scenario and the matrix exponential. The numbers agree to about 1e-12; the plain Jacobian and exponential
meet the references of the compiled ones (test_equations.py, test_stability.py) at the same tolerances.
"""

from __future__ import annotations

import math
import pickle
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
DEFAULT = ROOT / "scenarios" / "mod0_rated.toml"

# a fresh interpreter: numba hidden before anything imports it, then the cases of this module on the same data
CHILD = """
import pickle, sys
sys.modules["numba"] = None
sys.path.insert(0, {here!r})
import test_numba
import blade_sim.model
with open({data!r}, "rb") as f:
    res = test_numba.cases(pickle.load(f))
res["backend"] = blade_sim.model.BACKEND
with open({out!r}, "wb") as f:
    pickle.dump(res, f)
"""


def mod0(n_modes):
    """The Mod-0 blade at 7 deg precone, x_A = 0.001 l, tower shadow 0.6."""
    from blade_sim.blade import BUILTIN_BLADES, load_blade
    from blade_sim.model import ModelOptions, build_model

    b = load_blade(BUILTIN_BLADES["mod0"])
    return build_model(b, ModelOptions(n_modes=n_modes, precone=math.radians(7.0), x_A=0.001 * b.length,
                                       shadow_amplitude=0.6))


def rated(model, **kw):
    from blade_sim.constants import PAPER
    from blade_sim.model import Inputs

    V = 0.10 * PAPER.tip_speed
    return replace(Inputs(V0=V, nu=model.induced(V, 0.0)), **kw)


def cases(data: dict) -> dict:
    """Everything compared, from the data this process hands the plain interpreter: {case: values}."""
    from blade_sim.integrators import expm
    from blade_sim.model.kernel import rhs_jac
    from blade_sim.scenario import load_scenario
    from blade_sim.simulate import simulator_for

    res = {}
    m = mod0(2)
    inp = rated(m, theta_GS=0.03, inclination=0.2, hub_acc_fa=0.3, hub_vel_ss=0.2)
    res["rhs"] = [m.rhs(psi, q, inp) for psi, q in data["rhs"]]
    res["outputs"] = [np.array(list(m.outputs(psi, q, inp).values())) for psi, q in data["rhs"]]
    res["rhs_jac"] = []
    for n_modes, psi, q, nl in data["rhs_jac"]:
        mj = mod0(n_modes)
        u = rated(mj, theta_GS=-0.2, inclination=0.2, hub_acc_fa=0.3, hub_vel_ss=0.2).vector(psi / mj.Omega)
        J = np.full((len(q), len(q)), np.nan)
        res["rhs_jac"].append((rhs_jac(psi, q, u, nl, mj.data, J), J))
    sim = simulator_for(load_scenario(DEFAULT))  # the periodic start of Eq. 29
    start = np.concatenate([sim.get_state(), sim.outputs.values])
    sim.step(0.05)
    res["step"] = np.concatenate([start, sim.get_state(), sim.outputs.values])
    T = 2 * math.pi / sim.model.Omega
    b = sim.record(50 * T / 360, 5 * T / 360)  # 1 deg substeps, a sample every 5
    res["record"] = (b.outputs, b.states)
    res["expm"] = [expm(M) for M in data["expm"]]
    return res


def test_compiled_and_plain_python_agree(tmp_path):
    pytest.importorskip("numba")
    import scipy.linalg
    from test_stability import expm_test_matrices

    from blade_sim.model.kernel import rhs

    rng = np.random.default_rng(1)
    data = {"rhs": [(psi, 0.02 * rng.normal(size=12)) for psi in (0.05, 1.0, 4.0)], "rhs_jac": []}
    rng = np.random.default_rng(3)
    for n_modes in (1, 3):
        for psi in (0.05, 2.0):
            q = 0.02 * rng.normal(size=6 * n_modes)
            data["rhs_jac"] += [(n_modes, psi, q, nl) for nl in (0.0, 1.0)]
    data["expm"] = expm_test_matrices()
    with open(tmp_path / "data.pkl", "wb") as f:
        pickle.dump(data, f)
    code = CHILD.format(here=str(HERE), data=str(tmp_path / "data.pkl"), out=str(tmp_path / "py.pkl"))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "py.pkl", "rb") as f:
        py = pickle.load(f)
    assert py["backend"] == "python"
    jit = cases(data)

    for a, b in zip(jit["rhs"], py["rhs"], strict=True):  # q' (the compiled one, through BladeModel.rhs)
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * np.abs(a).max())
    for a, b in zip(jit["outputs"], py["outputs"], strict=True):  # every output, relative to its own size
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-12)
    for (n_modes, psi, q, nl), (qd, J) in zip(data["rhs_jac"], py["rhs_jac"], strict=True):
        # against the compiled q' and the central differences of whole compiled kernel calls (exact: F is quadratic)
        m = mod0(n_modes)
        inp = rated(m, theta_GS=-0.2, inclination=0.2, hub_acc_fa=0.3, hub_vel_ss=0.2)
        f_ref = rhs(psi, q, inp.vector(psi / m.Omega), nl, m.data)
        ref = m.jacobian(psi, q, inp, linear=(nl == 0.0))
        np.testing.assert_allclose(qd, f_ref, rtol=0, atol=1e-13 * np.abs(f_ref).max())
        np.testing.assert_allclose(J, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    np.testing.assert_allclose(py["step"], jit["step"], rtol=1e-12, atol=1e-12)
    (out_a, q_a), (out_b, q_b) = jit["record"], py["record"]
    np.testing.assert_allclose(q_b, q_a, rtol=0, atol=1e-12 * np.abs(q_a).max())
    np.testing.assert_allclose(out_b, out_a, rtol=1e-12, atol=1e-9)
    for M, E_py in zip(data["expm"], py["expm"], strict=True):
        E = scipy.linalg.expm(M)
        np.testing.assert_allclose(E_py, E, rtol=0, atol=2e-12 * np.abs(E).max())

