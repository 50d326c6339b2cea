"""BladeSim.fmu: validity, equality with the direct simulator, FMU state, and error handling through FMI."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE  # noqa: E402

from blade_sim.model import Inputs  # noqa: E402
from blade_sim.model.signals import OUTPUT_NAMES  # noqa: E402


def _instance(fmu, name, msgs):
    def logger(env, inst, status, category, message):
        msgs.append((status, message.decode()))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = defaultCallbacks.allocateMemory
    cb.freeMemory = defaultCallbacks.freeMemory
    unz = extract(str(fmu))
    md = read_model_description(unz)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier="BladeSim", instanceName=name)
    s.instantiate(callbacks=cb, loggingOn=True)
    s._cb = cb  # keep the callbacks alive
    return s, vr, unz


def test_valid_and_model_structure(bladesim_fmu):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(bladesim_fmu)) == []
    md = read_model_description(str(bladesim_fmu))
    assert md.coSimulation.canGetAndSetFMUstate
    assert md.version == "0.1.0"
    names = {v.name: v for v in md.modelVariables}
    assert names["hub_FZ"].unit == "N" and names["V0"].unit == "m/s" and names["azimuth"].unit == "rad"
    deps = {o.variable.name: {d.name for d in o.dependencies} for o in md.outputs}
    assert {"hub_acc_fa", "hub_acc_ss"} <= deps["hub_FZ"]  # direct feedthrough of the hub acceleration
    assert deps["tip_flap"] == set() and deps["azimuth"] == set()
    assert {u.variable.name for u in md.initialUnknowns} == set(OUTPUT_NAMES)


def direct_simulator():
    """The FMU's simulator at its default parameters, built directly (fmu.defaults: the FMU's one route)."""
    from fmu.defaults import default_simulator

    return default_simulator()


@pytest.mark.parametrize("use_numba", [True, False])
def test_outputs_equal_the_direct_simulator(bladesim_fmu, use_numba):
    sim = direct_simulator()
    rng = np.random.default_rng(2)
    inputs = [Inputs(V0=8.0 + rng.normal(), theta_GS=0.01 * rng.normal(), hub_acc_fa=0.2 * rng.normal(),
                     hub_acc_ss=0.2 * rng.normal(), hub_vel_fa=0.05 * rng.normal()) for _ in range(60)]
    ref, ref_before = [], []
    for u in inputs:  # the outputs with the new inputs before the step (direct feedthrough), then after it
        ref_before.append(sim.outputs_with(u).values.copy())
        ref.append(sim.step(0.01, u).values.copy())
    s, vr, unz = _instance(bladesim_fmu, "b1", [])
    s.setBoolean([vr["use_numba"]], [use_numba])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    out_vrs = [vr[n] for n in OUTPUT_NAMES]
    got, got_before = [], []
    t = 0.0
    for u in inputs:
        s.setReal([vr[k] for k in ("V0", "theta_GS", "hub_acc_fa", "hub_acc_ss", "hub_vel_fa")],
                  [u.V0, u.theta_GS, u.hub_acc_fa, u.hub_acc_ss, u.hub_vel_fa])
        got_before.append(s.getReal(out_vrs))
        s.doStep(t, 0.01)
        t += 0.01
        got.append(s.getReal(out_vrs))
    s.terminate()
    s.freeInstance()
    shutil.rmtree(unz, ignore_errors=True)
    for r, g in ((ref, got), (ref_before, got_before)):
        r, g = np.array(r), np.array(g)
        scale = np.maximum(np.abs(r).max(axis=0), 1e-30)
        assert np.max(np.abs(g - r) / scale) < 1e-12


def test_fmu_state_replays_bit_identically(bladesim_fmu):
    s, vr, unz = _instance(bladesim_fmu, "b", [])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    outs = [vr[n] for n in OUTPUT_NAMES]
    t = 0.0
    for _ in range(30):
        s.doStep(t, 0.01)
        t += 0.01
    state = s.getFMUstate()
    t_saved = t

    def run(t):
        vals = []
        for k in range(25):
            s.setReal([vr["hub_acc_fa"]], [0.3 * math.sin(k)])
            s.doStep(t, 0.01)
            t += 0.01
            vals.append(s.getReal(outs))
        return vals

    a = run(t)
    s.setFMUstate(state)
    b = run(t_saved)
    s.freeFMUstate(state)
    s.terminate()
    s.freeInstance()
    shutil.rmtree(unz, ignore_errors=True)
    assert a == b  # bit-identical


def test_bad_input_is_logged_and_discarded_without_crashing(bladesim_fmu):
    msgs = []
    s, vr, unz = _instance(bladesim_fmu, "bad", msgs)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    s.doStep(0.0, 0.01)
    s.setReal([vr["V0"]], [float("nan")])  # a setter that must not raise
    with pytest.raises(FMICallException) as ei:
        s.doStep(0.01, 0.01)
    assert ei.value.status in (2, 3)  # discard or error
    assert any("V0" in m for _, m in msgs)
    s.setReal([vr["V0"]], [8.0])  # recover
    s.setReal([vr["hub_acc_ss"]], [1e6])  # out of range
    with pytest.raises(FMICallException):
        s.doStep(0.01, 0.01)
    assert any("hub_acc_ss" in m for _, m in msgs)
    with pytest.raises(FMICallException):
        s.doStep(0.01, -0.01)  # negative step
    s.terminate()
    s.freeInstance()
    shutil.rmtree(unz, ignore_errors=True)


def _fresh_process(code, cwd, env=None, timeout=900):
    import os

    e = dict(os.environ)
    e.update(env or {})
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=cwd, timeout=timeout, env=e)
    assert r.returncode == 0, r.stderr
    return r.stdout


# a fresh interpreter that runs the FMU with a logger and prints its messages, the package it ran and two outputs
_RUN_FMU = """
import shutil, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, defaultCallbacks
fmu, start = sys.argv[1], eval(sys.argv[2])
def logger(env, inst, status, category, message):
    print('LOG', status, message.decode())
cb = fmi2CallbackFunctions()
cb.logger = fmi2CallbackLoggerTYPE(logger)
cb.allocateMemory = defaultCallbacks.allocateMemory
cb.freeMemory = defaultCallbacks.freeMemory
unz = extract(fmu)
md = read_model_description(unz)
vr = {v.name: v.valueReference for v in md.modelVariables}
s = FMU2Slave(guid=md.guid, unzipDirectory=unz, modelIdentifier="BladeSim", instanceName="fresh")
s.instantiate(callbacks=cb, loggingOn=True)
for k, v in start.items():
    (s.setBoolean if isinstance(v, bool) else s.setString)([vr[k]], [v])
s.setupExperiment(startTime=0.0)
s.enterInitializationMode()
s.exitInitializationMode()
t = 0.0
for _ in range(50):
    s.doStep(t, 0.01)
    t += 0.01
import blade_sim
from blade_sim.simulate import Simulator
print('PACKAGE', blade_sim.__file__)
print('VALUES', *s.getReal([vr['azimuth'], vr['hub_FZ']]))
s.terminate()
s.freeInstance()
shutil.rmtree(unz, ignore_errors=True)
"""


def _run_fmu(fmu, tmp_path, start=None, env=None, prelude=""):
    script = tmp_path / "run_fmu.py"
    script.write_text(prelude + _RUN_FMU)
    code = f"import sys; sys.argv = ['x', {str(fmu)!r}, {repr(start or {})!r}]; " \
           f"exec(open({str(script)!r}).read())"
    out = _fresh_process(code, tmp_path, env)
    logs = [line for line in out.splitlines() if line.startswith("LOG")]
    package = next(line.split(" ", 1)[1] for line in out.splitlines() if line.startswith("PACKAGE"))
    az, fz = map(float, next(line for line in out.splitlines() if line.startswith("VALUES")).split()[1:])
    assert az == pytest.approx(0.5 * 4 * math.pi / 3)  # 0.5 s at 40 rpm
    assert 5e3 < fz < 2e4  # the rated thrust share of one blade, about 11 kN
    return out, logs, package


def test_simulate_fmu_in_a_fresh_process_uses_the_bundled_package(bladesim_fmu, tmp_path):
    """Outside the repository, in a new interpreter, the FMU's own copy of blade_sim runs it: the copy of its
    resources in the user's cache (XDG_CACHE_HOME/blade-sim/<version>-<hash>)."""
    code = f"""
import sys
from fmpy import simulate_fmu
res = simulate_fmu({str(bladesim_fmu)!r}, stop_time=0.5, step_size=0.01, output=['tip_flap', 'hub_FZ', 'azimuth'],
                   start_values={{'use_numba': False}})
import blade_sim
print(blade_sim.__file__)
print(res['azimuth'][-1], res['hub_FZ'][-1])
"""
    out = _fresh_process(code, tmp_path, {"XDG_CACHE_HOME": str(tmp_path / "cache")})
    path, vals = out.strip().splitlines()[-2:]
    assert Path(path).is_relative_to(tmp_path / "cache" / "blade-sim")  # the FMU's copy, not the installed package
    assert (Path(path).parents[1] / "COMPLETE").exists()
    az, fz = map(float, vals.split())
    assert az == pytest.approx(0.5 * 4 * math.pi / 3)  # 0.5 s at 40 rpm
    assert 5e3 < fz < 2e4  # the rated thrust share of one blade, about 11 kN


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("valgrind") is None, reason="needs valgrind")
def test_python_hosts_exit_without_pythonfmus_double_release(bladesim_fmu, tmp_path):
    """pythonfmu 0.7.0 releases its interpreter state twice at process exit (its issue #228, fmu/host/README.md),
    which aborts a Python host at random ("corrupted double-linked list"). The slave resets that state from an
    atexit handler; under valgrind the invalid access in finalizePythonInterpreter is gone. The control run drops
    the handler (atexit._clear) and must show the access, so that this test can see the bug."""
    code = f"""
import atexit, sys
from fmpy import simulate_fmu
simulate_fmu({str(bladesim_fmu)!r}, stop_time=0.02, step_size=0.01, output=['azimuth'],
             start_values={{'use_numba': False}})
if sys.argv[1] == "control":
    atexit._clear()
print("SIMULATED", flush=True)
"""
    import os

    env = dict(os.environ, XDG_CACHE_HOME=str(tmp_path / "cache"), PYTHONMALLOC="malloc")
    runs = {mode: subprocess.Popen(["valgrind", "--error-exitcode=0", sys.executable, "-c", code, mode], cwd=tmp_path,
                                   env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            for mode in ("guarded", "control")}
    outs = {mode: p.communicate(timeout=900) for mode, p in runs.items()}

    def bad(err):  # valgrind's reports whose stack passes through the binary's finalizePythonInterpreter
        reports = re.split(r"^==\d+== *$", err, flags=re.M)  # valgrind separates its reports by empty lines
        return [r for r in reports if "Invalid" in r and "finalizePythonInterpreter" in r]

    for mode, (out, err) in outs.items():
        assert "SIMULATED" in out, (mode, err[-2000:])
    assert bad(outs["control"][1]), "the control run shows no invalid access: the test cannot see the bug"
    assert not bad(outs["guarded"][1]), bad(outs["guarded"][1])[0]
    assert runs["guarded"].returncode == 0


@pytest.mark.slow
def test_numba_kernels_compile_once_and_load_from_the_cache_later(bladesim_fmu, tmp_path):
    """The default (use_numba = true): the first instantiation compiles into the cache, a later one, from another
    extraction of the FMU, loads everything from it (numba's cache log: loaded, nothing saved). A scenario starting
    at rest keeps the compilation to the step and outputs kernels."""
    pytest.importorskip("numba")
    scen = tmp_path / "rest.toml"
    scen.write_text('blade = "builtin:mod0"\n\n[simulation]\ninitial = "rest"\n')
    env = {"XDG_CACHE_HOME": str(tmp_path / "cache"), "NUMBA_DEBUG_CACHE": "1"}
    first, logs1, pkg1 = _run_fmu(bladesim_fmu, tmp_path, {"scenario": str(scen)}, env)
    assert "data saved" in first
    second, logs2, pkg2 = _run_fmu(bladesim_fmu, tmp_path, {"scenario": str(scen)}, env)
    assert pkg1 == pkg2 and Path(pkg1).is_relative_to(tmp_path / "cache" / "blade-sim")
    assert "data loaded" in second and "data saved" not in second
    assert not [m for m in logs1 + logs2 if "plain-Python kernels" in m]


def test_an_unwritable_cache_falls_back_to_the_plain_kernels(bladesim_fmu, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    _, logs, package = _run_fmu(bladesim_fmu, tmp_path, env={"BLADE_SIM_CACHE_DIR": str(blocker / "cache")})
    assert "resources" in package
    assert any("cannot write the kernel cache" in m and "plain-Python kernels" in m for m in logs)


def test_a_host_without_numba_runs_the_plain_kernels(bladesim_fmu, tmp_path):
    _, logs, package = _run_fmu(bladesim_fmu, tmp_path, env={"XDG_CACHE_HOME": str(tmp_path / "cache")},
                                prelude="import sys\nsys.modules['numba'] = None\n")
    assert Path(package).is_relative_to(tmp_path / "cache")
    assert any("numba is not installed" in m for m in logs)


def test_unknown_scenario_file_fails_initialization_with_the_reason(bladesim_fmu):
    msgs = []
    s, vr, unz = _instance(bladesim_fmu, "nofile", msgs)
    s.setString([vr["scenario"]], ["/no/such/scenario.toml"])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    with pytest.raises(FMICallException) as ei:
        s.exitInitializationMode()
    assert ei.value.status == 3  # fmi2Error (tests/test_fmu_robustness.py: the other misuse cases)
    assert any("/no/such/scenario.toml" in m and "no such file" in m for _, m in msgs)
    s.freeInstance()
    shutil.rmtree(unz, ignore_errors=True)


def test_a_diverging_step_is_discarded_with_the_reason(bladesim_fmu):
    """The aerodynamic centre far ahead of the elastic axis makes the torsion mode diverge (no pitch damping)."""
    msgs = []
    s, vr, unz = _instance(bladesim_fmu, "diverge", msgs)
    s.setReal([vr["x_A_over_l"]], [0.05])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    t = 0.0
    with pytest.raises(FMICallException) as ei:
        for _ in range(6000):
            s.doStep(t, 0.01)
            t += 0.01
    assert ei.value.status == 2
    assert any("diverged" in m and "torsion" in m for _, m in msgs)
    s.freeInstance()
    shutil.rmtree(unz, ignore_errors=True)


def test_the_fmu_records_itself_through_the_sink_interface(bladesim_fmu, tmp_path):
    """With the recording parameter the FMU streams its samples to an MCAP log (blade_sim.sinks, viewers)."""
    from fmpy import simulate_fmu

    from viewers.mcap_reader import read_recording

    rec_path = tmp_path / "blade.mcap"
    res = simulate_fmu(str(bladesim_fmu), stop_time=1.0, output_interval=0.01,
                       start_values={"recording": str(rec_path)}, output=list(OUTPUT_NAMES))
    rec = read_recording(rec_path)
    assert rec.complete and len(rec.batch) == 101
    np.testing.assert_allclose(rec.batch.t, res["time"], atol=1e-12)
    for i, n in enumerate(OUTPUT_NAMES):
        np.testing.assert_array_equal(rec.batch.outputs[:, i], res[n])


@pytest.mark.slow
def test_cli_fmu_build_writes_a_valid_fmu_and_its_crosscheck_files(tmp_path):
    """The ``fmu build`` command in a fresh process (it builds the FMU there, validates it and writes the FMI
    Cross-Check files beside it)."""
    out = tmp_path / "out" / "BladeSim.fmu"
    out.parent.mkdir()  # the command writes into an existing folder
    r = subprocess.run([sys.executable, "-m", "blade_sim", "fmu", "build", "-o", str(out)], capture_output=True,
                       text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    assert "fmpy validation: no messages" in r.stdout
    assert read_model_description(str(out)).coSimulation.modelIdentifier == "BladeSim"
    for name in ("BladeSim_in.csv", "BladeSim_ref.csv", "BladeSim_ref.opt"):
        assert (out.parent / name).stat().st_size > 0, name
