"""The minimal C FMI 2.0 host of fmu/host (fmi2_host.c).

Compiled with gcc into pytest's tmp dir and run on the Tower FMU of fmu/external (built here with
fmu/external/build.py) and on a tiny numpy-importing pythonfmu FMU built here; see
fmu/host/README.md for how a host has to load a pythonfmu FMU.
"""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, simulate_fmu  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
HOST_SRC = ROOT / "fmu" / "host" / "fmi2_host.c"

pytestmark = [
    pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc"),
    pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the host uses dlopen and linux64 binaries"),
]

# Tower value references: inputs 6..9, outputs 10..15 (see its modelDescription.xml)
TOWER_OUT = {10: "x_fa", 11: "v_fa", 12: "a_fa", 13: "x_ss", 14: "v_ss", 15: "a_ss"}


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    out = tmp_path_factory.mktemp("host") / "fmi2_host"
    inc = Path(fmpy.__file__).resolve().parent / "c-code"
    cmd = ["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-I", str(inc),
           str(HOST_SRC), "-ldl", "-o", str(out)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    return out


@pytest.fixture(scope="module")
def tower(tmp_path_factory, external_fmus):
    fmu = external_fmus["Tower"]
    return fmu, Path(extract(str(fmu), unzipdir=str(tmp_path_factory.mktemp("tower") / "unzipped")))


def run_host(host, unzipdir, model_id, n, h, args=(), env=None, every=None):
    cmd = [str(host)] + (["-e", str(every)] if every else []) + [str(unzipdir), model_id, str(n), repr(h)]
    cmd += [str(a) for a in args]
    return subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)


def parse_csv(text):
    lines = text.strip().splitlines()
    header = lines[0].split(",")
    data = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    return header, data


def test_host_runs_tower_like_fmpy_defaults(host, tower):
    fmu, unzipdir = tower
    p = run_host(host, unzipdir, "Tower", 1000, 0.01, list(TOWER_OUT))
    assert p.returncode == 0, p.stderr
    header, data = parse_csv(p.stdout)
    assert header == ["time"] + [str(vr) for vr in TOWER_OUT]
    assert data[-1, 0] == 10.0  # t = 1000 * 0.01
    r = simulate_fmu(str(fmu), stop_time=10.0, output_interval=0.01, output=list(TOWER_OUT.values()))
    assert np.array_equal(data[-1, 1:], [r[name][-1] for name in TOWER_OUT.values()])  # all zero at rest


def test_host_matches_fmpy_with_inputs(host, tower):
    fmu, unzipdir = tower
    sets = {6: 1500.0, 8: 2500.0, 7: -700.0, 9: 200.0, 2: 0.05, 4: 2.7}  # forces, zeta_fa, f_ss
    names = {6: "F_fa_1", 8: "F_fa_2", 7: "F_ss_1", 9: "F_ss_2", 2: "zeta_fa", 4: "f_ss"}
    p = run_host(host, unzipdir, "Tower", 1000, 0.01,
                 [f"{vr}={v!r}" for vr, v in sets.items()] + list(TOWER_OUT), every=1)
    assert p.returncode == 0, p.stderr
    header, data = parse_csv(p.stdout)
    assert data.shape == (1001, 7)
    r = simulate_fmu(str(fmu), stop_time=10.0, output_interval=0.01,
                     start_values={names[vr]: v for vr, v in sets.items()}, output=list(TOWER_OUT.values()))
    assert np.array_equal(data[:, 0], r["time"])
    for j, name in enumerate(TOWER_OUT.values(), start=1):
        ref = r[name]
        assert np.max(np.abs(ref)) > 0
        # same model, same step: equal up to the round-off of fmpy's step size (t_k+1 - t_k)
        np.testing.assert_allclose(data[:, j], ref, rtol=1e-12, atol=1e-13 * np.max(np.abs(ref)))


def test_host_reports_fmu_errors(host, tower):
    _, unzipdir = tower
    p = run_host(host, unzipdir, "Tower", 10, 0.01, ["0=-5", "10"])  # m_fa = -5
    assert p.returncode == 1
    assert "m_fa" in p.stderr and "fmi2ExitInitializationMode returned fmi2Error" in p.stderr
    p = run_host(host, unzipdir, "Tower", 10, 0.01, ["6=nan", "10"])
    assert p.returncode == 1 and "F_fa_1" in p.stderr
    p = run_host(host, unzipdir, "Tower", 10, -0.01, ["10"])
    assert p.returncode == 2  # the host rejects the step size itself
    p = run_host(host, unzipdir, "NoSuchModel", 10, 0.01, ["10"])
    assert p.returncode == 2 and "dlopen" in p.stderr


# ---------------------------------------------------------------------------------------------
# a numpy-importing pythonfmu FMU through the C host

NUMPY_SLAVE = textwrap.dedent('''
    import numpy as np
    from pythonfmu import Fmi2Causality, Fmi2Slave, Real


    class NumpySlave(Fmi2Slave):
        author = "blade_sim tests"
        description = "tiny numpy-importing pythonfmu test slave"

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.y = 0.0
            self.register_variable(Real("y", causality=Fmi2Causality.output))

        def do_step(self, current_time, step_size):
            self.y = float(np.sin(current_time + step_size))
            return True
''')


def _libpython():
    libdir, name = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME")
    if not sysconfig.get_config_var("Py_ENABLE_SHARED") or not libdir or not name:
        return None
    path = Path(libdir) / name
    return path if path.is_file() else None


@pytest.fixture(scope="module")
def numpy_slave(tmp_path_factory):
    pytest.importorskip("pythonfmu")
    if _libpython() is None:
        pytest.skip("this Python has no shared libpython to load into the C host")
    tmp = tmp_path_factory.mktemp("pythonfmu")
    script = tmp / "NumpySlave.py"
    script.write_text(NUMPY_SLAVE)
    subprocess.run([sys.executable, "-m", "pythonfmu", "build", "-f", str(script), "-d", str(tmp)],
                   check=True, capture_output=True, text=True, cwd=tmp)
    return Path(extract(str(tmp / "NumpySlave.fmu"), unzipdir=str(tmp / "unzipped")))


def _python_env(**extra):
    """Environment in which pythonfmu's embedded interpreter finds this environment's numpy.

    pythonfmu calls Py_Initialize() without configuration: the interpreter locates its prefix by
    searching PATH for "python3" (and a pyvenv.cfg next to it), so this venv's bin directory goes
    first on PATH; PYTHONPATH adds numpy's site directory in any case.
    """
    import numpy

    env = dict(os.environ)
    env["PATH"] = str(Path(sys.executable).parent) + os.pathsep + env.get("PATH", "")
    env["PYTHONPATH"] = str(Path(numpy.__file__).resolve().parents[1])
    env.pop("PYTHONHOME", None)
    env.update(extra)
    return env


@pytest.mark.parametrize("how", ["FMI2_HOST_LIBPYTHON", "LD_PRELOAD"])
def test_host_runs_numpy_pythonfmu_fmu(host, numpy_slave, how):
    env = _python_env(**{how: str(_libpython())})
    p = run_host(host, numpy_slave, "NumpySlave", 30, 0.01, ["0"], env=env, every=10)
    assert p.returncode == 0, p.stderr
    assert "corrupted" not in p.stderr and "Fatal" not in p.stderr
    header, data = parse_csv(p.stdout)
    assert header == ["time", "0"]
    np.testing.assert_allclose(data[:, 0], [0.0, 0.1, 0.2, 0.3], rtol=1e-15)
    np.testing.assert_allclose(data[1:, 1], [math.sin(t) for t in data[1:, 0]], rtol=1e-12)


def test_host_without_libpython_fails_cleanly(host, numpy_slave):
    env = _python_env()
    env.pop("LD_PRELOAD", None)
    env.pop("FMI2_HOST_LIBPYTHON", None)
    p = run_host(host, numpy_slave, "NumpySlave", 3, 0.1, ["0"], env=env)
    assert p.returncode == 2
    assert "undefined symbol" in p.stderr  # the Python C-API symbols pythonfmu leaves unresolved


@pytest.mark.slow
def test_host_runs_bladesim_1000_steps_and_exits_cleanly(host, bladesim_fmu, tmp_path):
    """BladeSim.fmu through the C host: 1000 steps of 10 ms, exit status 0, outputs equal to fmpy's."""
    if _libpython() is None:
        pytest.skip("this Python has no shared libpython to load into the C host")
    from fmpy import read_model_description, simulate_fmu

    from fmu.build import warm_cache

    fmu = bladesim_fmu
    warm_cache(fmu)  # numba's first compilation on a machine, outside the host's timeout
    unz = Path(extract(str(fmu), unzipdir=str(tmp_path / "unzipped")))
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = ["tip_flap", "hub_FZ", "azimuth"]
    env = _python_env(FMI2_HOST_LIBPYTHON=str(_libpython()))
    p = run_host(host, unz, "BladeSim", 1000, 0.01, [vr[o] for o in outs], env=env, every=250)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "corrupted" not in p.stderr and "Fatal" not in p.stderr
    header, data = parse_csv(p.stdout)
    np.testing.assert_allclose(data[-1, 0], 10.0, rtol=1e-12)
    # fmpy's co-simulation takes output_interval as its communication step: the same 10 ms as the host
    ref = simulate_fmu(str(fmu), stop_time=10.0, output_interval=0.01, output=outs)[::250]
    for i, o in enumerate(outs):
        np.testing.assert_allclose(data[:, 1 + i], ref[o], rtol=1e-12, atol=1e-12 * np.abs(ref[o]).max())
