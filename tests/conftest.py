"""Session fixtures: BladeSim.fmu, the C FMUs of fmu/external and the rotor SSP, each built once per test session
(in pytest's temporary folder), for every test that needs them."""

from __future__ import annotations

import os

# One BLAS thread: the model's matrices are small (at most a few hundred rows), and OpenBLAS's threads on a loaded
# 2-core machine (test processes, FMU hosts and process pools side by side) make a dense eigh up to 40x slower.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import importlib.util  # noqa: E402
import json  # noqa: E402
import shutil  # noqa: E402
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def external_build_module():
    """fmu/external/build.py (the builder of the C FMUs), loaded from its file."""
    spec = importlib.util.spec_from_file_location("fmu_external_build", ROOT / "fmu" / "external" / "build.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="session")
def bladesim_fmu(tmp_path_factory) -> Path:
    """BladeSim.fmu (``fmu.build.build_fmu``)."""
    pytest.importorskip("fmpy")
    pytest.importorskip("pythonfmu")
    from fmu.build import build_fmu

    return build_fmu(tmp_path_factory.mktemp("bladesim_fmu") / "BladeSim.fmu")


@pytest.fixture(scope="session")
def external_fmus(tmp_path_factory) -> dict[str, Path]:
    """Tower.fmu and PitchController.fmu, compiled from their C sources: {model name: path}."""
    pytest.importorskip("fmpy")
    if shutil.which("gcc") is None:
        pytest.skip("needs gcc to build the C FMUs")
    build = external_build_module()
    out = tmp_path_factory.mktemp("external_fmus")
    return {name: build.build_external(name, out) for name in build.NAMES}


@pytest.fixture(scope="session")
def rotor_ssp(tmp_path_factory, bladesim_fmu, external_fmus) -> Path:
    """Mod0Rotor.ssp of these FMUs, as ``fmu.cosim.build_ssp`` makes it (its default parameters and stop time)."""
    from fmu.cosim import write_ssp

    fmus = {"BladeSim": bladesim_fmu, "Tower": external_fmus["Tower"],
            "PitchController": external_fmus["PitchController"]}
    return write_ssp(tmp_path_factory.mktemp("ssp") / "Mod0Rotor.ssp", fmus)


@pytest.fixture(scope="session")
def cosim_scenario_run(tmp_path_factory, rotor_ssp) -> Path:
    """``blade-sim run scenarios/mod0_rotor_cosim.toml --revs 1`` (1.5 s) in this process, on the session's SSP (the
    scenario copied with ``ssp`` naming it instead of "build"): the folder of its outputs, the two blade FMUs'
    recordings among them."""
    pytest.importorskip("mcap")
    pytest.importorskip("rerun")
    from blade_sim.cli import main

    d = tmp_path_factory.mktemp("cosim_run")
    text = (ROOT / "scenarios" / "mod0_rotor_cosim.toml").read_text()
    assert text.count('ssp = "build"') == 1
    scenario = d / "mod0_rotor_cosim.toml"
    scenario.write_text(text.replace('ssp = "build"', f"ssp = {json.dumps(str(rotor_ssp))}"))
    assert main(["run", str(scenario), "--out-dir", str(d / "out"), "--revs", "1"]) == 0
    return d / "out"


@pytest.fixture
def cli(capsys):
    """blade-sim's command line in this process (``blade_sim.cli.main``): ``cli(*args)`` -> (exit code, stdout,
    stderr), the streams as the command wrote them."""
    from blade_sim.cli import main

    def run(*args):
        capsys.readouterr()  # what came before the command
        rc = main([str(a) for a in args])
        out, err = capsys.readouterr()
        return rc, out, err

    return run


@pytest.fixture(scope="module")
def axisymmetric():
    """The rated blade (scenarios/mod0_rated.toml, N = 1) in axisymmetric inflow: no shear, shadow, inclination or
    gravity; (model, operating-point inputs)."""
    from dataclasses import replace

    from blade_sim.model import build_model
    from blade_sim.operating import operating_point
    from blade_sim.scenario import load_scenario

    sc = load_scenario(ROOT / "scenarios" / "mod0_rated.toml")
    sc = replace(sc, inputs=replace(sc.inputs, shear_exponent=0.0, inclination=0.0))
    model = build_model(sc.blade, replace(sc.options, gravity=False, shadow_amplitude=0.0), sc.turbine)
    return model, operating_point(sc, model)[0]
