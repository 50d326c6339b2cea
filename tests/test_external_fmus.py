"""The hand-written C source FMUs of fmu/external (Tower, PitchController).

Both are built once per test session (tests/conftest.py, with fmu/external/build.py: fmpy's CMake build
support with gcc, or gcc directly) into pytest's tmp dir, validated with fmpy (source and binary FMU), simulated
with fmpy.simulate_fmu and driven step by step through fmpy's FMU2Slave.
"""

from __future__ import annotations

import importlib.util
import math
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import (  # noqa: E402
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.validation import validate_fmu  # noqa: E402

EXTERNAL = Path(__file__).resolve().parents[1] / "fmu" / "external"

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc to build the C FMUs")


def _load_build_module():
    spec = importlib.util.spec_from_file_location("fmu_external_build", EXTERNAL / "build.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


build = _load_build_module()

# value references (see the modelDescription.xml files)
TW = dict(m_fa=0, f_fa=1, zeta_fa=2, m_ss=3, f_ss=4, zeta_ss=5, F_fa_1=6, F_ss_1=7, F_fa_2=8, F_ss_2=9,
          x_fa=10, v_fa=11, a_fa=12, x_ss=13, v_ss=14, a_ss=15)
PC = dict(P_set=0, Kp=1, Ki=2, theta_min=3, theta_max=4, theta0=5, T_filt=6, P_1=7, P_2=8, theta_GS=9,
          P_filt=10, int_err=11)


@pytest.fixture(scope="module")
def fmus(external_fmus):
    """The session's Tower.fmu and PitchController.fmu (tests/conftest.py)."""
    return external_fmus


@pytest.fixture(scope="module")
def unzipped(fmus, tmp_path_factory):
    out = tmp_path_factory.mktemp("unzipped")
    return {name: extract(str(path), unzipdir=str(out / name)) for name, path in fmus.items()}


class Slave:
    """An FMU2Slave with a logger that records the messages."""

    def __init__(self, unzipdir: str, name: str):
        self.md = read_model_description(unzipdir)
        self.messages: list[tuple[int, str, str]] = []

        def logger(env, instance, status, category, message):
            self.messages.append((status, category.decode(), message.decode()))

        self._cb = fmi2CallbackFunctions()
        self._cb.logger = fmi2CallbackLoggerTYPE(logger)
        self._cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
        self._cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._cb)
        self.t = 0.0

    def init(self, **values):
        f = self.fmu
        f.setupExperiment(startTime=0.0)
        self.set(**values)
        f.enterInitializationMode()
        f.exitInitializationMode()
        self.t = 0.0

    def set(self, **values):
        vrs = VR[self.md.coSimulation.modelIdentifier]
        if values:
            self.fmu.setReal([vrs[k] for k in values], list(values.values()))

    def get(self, *names):
        vrs = VR[self.md.coSimulation.modelIdentifier]
        return self.fmu.getReal([vrs[k] for k in names])

    def step(self, h):
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t += h

    def close(self):
        self.fmu.freeInstance()


VR = {"Tower": TW, "PitchController": PC}


@pytest.fixture
def slave(unzipped):
    made = []

    def make(name):
        s = Slave(unzipped[name], name)
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()


# ---------------------------------------------------------------------------------------------
# build and validation


@pytest.mark.parametrize("name", ["Tower", "PitchController"])
def test_validate_source_and_binary(fmus, name, tmp_path):
    assert validate_fmu(str(EXTERNAL / name)) == []  # the source directory
    src = build.make_source_fmu(name, tmp_path)
    with zipfile.ZipFile(src) as z:
        names = z.namelist()
    assert f"sources/{name}.c" in names and not any(n.startswith("binaries/") for n in names)
    assert validate_fmu(str(src)) == []  # the source-only FMU
    with zipfile.ZipFile(fmus[name]) as z:
        names = z.namelist()
    assert f"binaries/{fmpy.platform}/{name}{fmpy.sharedLibraryExtension}" in names
    assert f"sources/{name}.c" in names
    assert validate_fmu(str(fmus[name])) == []  # the binary FMU
    md = read_model_description(str(fmus[name]))
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.buildConfigurations[0].sourceFileSets[0].sourceFiles == [f"{name}.c"]
    assert set(fmpy.supported_platforms(str(fmus[name]))) == {"c-code", fmpy.platform}


def test_gcc_fallback_build(tmp_path):
    """The direct-gcc path of build_external (no CMake) gives a valid, working FMU too."""
    path = build.build_external("Tower", tmp_path, use_cmake=False)
    assert validate_fmu(str(path)) == []
    r = simulate_fmu(str(path), stop_time=0.1, output_interval=0.01, start_values={"F_fa_1": 1e3})
    assert r["a_fa"][0] == pytest.approx(1e3 / 9000.0, rel=1e-15)


# ---------------------------------------------------------------------------------------------
# Tower


def _k(m, f):
    return m * (2 * math.pi * f) ** 2


def test_tower_defaults_and_static_deflection(fmus):
    md = read_model_description(str(fmus["Tower"]))
    start = {v.name: float(v.start) for v in md.modelVariables if v.start is not None}
    assert start["f_fa"] == start["f_ss"] == 2.0
    assert start["m_fa"] == start["m_ss"] == 9000.0
    assert start["zeta_fa"] == start["zeta_ss"] == 0.01
    assert "illustrative" in md.description.lower()
    # constant forces of both blades, summed inside; enough damping for a short transient
    sv = {"F_fa_1": 6000.0, "F_fa_2": 4000.0, "F_ss_1": -3000.0, "F_ss_2": 1000.0,
          "zeta_fa": 0.3, "zeta_ss": 0.25, "f_ss": 1.7, "m_ss": 7000.0}
    r = simulate_fmu(str(fmus["Tower"]), stop_time=20.0, output_interval=0.01, start_values=sv)
    xs_fa = 1e4 / _k(9000.0, 2.0)
    xs_ss = -2000.0 / _k(7000.0, 1.7)
    assert r["x_fa"][-1] == pytest.approx(xs_fa, rel=1e-6)
    assert r["x_ss"][-1] == pytest.approx(xs_ss, rel=1e-6)
    assert abs(r["v_fa"][-1]) < 1e-9 and abs(r["a_fa"][-1]) < 1e-6
    # the transient overshoots (under-damped) and starts from rest with a = F/m
    assert r["x_fa"].max() > 1.2 * xs_fa
    assert r["x_fa"][0] == 0.0 and r["a_fa"][0] == pytest.approx(1e4 / 9000.0, rel=1e-15)


@pytest.mark.parametrize("zeta", [0.0, 0.01, 0.5, 1.0, 2.5])
def test_tower_step_response_is_exact(slave, zeta):
    """The exact discretization reproduces the analytical step response for all damping regimes."""
    s = slave("Tower")
    F, m, f = 2.5e4, 9000.0, 2.0
    s.init(F_fa_1=F, zeta_fa=zeta)
    w = 2 * math.pi * f
    xs = F / _k(m, f)
    h = 0.013  # not a divisor of the period
    t = np.arange(1, 401) * h
    x = []
    for _ in t:
        s.step(h)
        x.append(s.get("x_fa")[0])
    x = np.array(x)
    if zeta < 1:
        wd = w * math.sqrt(1 - zeta**2)
        ref = xs * (1 - np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta * w / wd * np.sin(wd * t)))
    elif zeta == 1:
        ref = xs * (1 - (1 + w * t) * np.exp(-w * t))
    else:
        q = w * math.sqrt(zeta**2 - 1)
        l1, l2 = -zeta * w + q, -zeta * w - q
        ref = xs * (1 + (l2 * np.exp(l1 * t) - l1 * np.exp(l2 * t)) / (l1 - l2))
    assert np.max(np.abs(x - ref)) < 1e-10 * xs


def test_tower_free_response_frequency(slave):
    s = slave("Tower")
    s.init(F_fa_1=5e4, F_ss_2=-3e4, f_ss=3.3, zeta_ss=0.02)
    h = 1e-3
    for _ in range(100):  # push for 0.1 s, then release
        s.step(h)
    s.set(F_fa_1=0.0, F_ss_2=0.0)
    xs = []
    for _ in range(8000):
        s.step(h)
        xs.append(s.get("x_fa", "x_ss"))
    xs = np.array(xs)
    tt = s.t - h * np.arange(len(xs))[::-1]
    for col, f, zeta in [(0, 2.0, 0.01), (1, 3.3, 0.02)]:
        y = xs[:, col]
        i = np.nonzero(np.sign(y[:-1]) != np.sign(y[1:]))[0]
        tz = tt[i] - y[i] * (tt[i + 1] - tt[i]) / (y[i + 1] - y[i])  # linear interpolation
        assert len(tz) > 20
        half_period = np.polyfit(np.arange(len(tz)), tz, 1)[0]
        fd = 1.0 / (2 * half_period)
        assert fd == pytest.approx(f * math.sqrt(1 - zeta**2), rel=1e-5)


def test_tower_acceleration_is_direct_feedthrough(slave):
    s = slave("Tower")
    s.init(m_ss=5000.0, f_ss=1.5, zeta_ss=0.05)
    rng = np.random.default_rng(1)
    h = 0.02
    for _ in range(300):
        F = rng.normal(0.0, 2e4, 4)
        s.set(F_fa_1=F[0], F_ss_1=F[1], F_fa_2=F[2], F_ss_2=F[3])
        # the acceleration follows the new forces before any step
        x, v, a, xss, vss, ass = s.get("x_fa", "v_fa", "a_fa", "x_ss", "v_ss", "a_ss")
        for (xx, vv, aa, FF, m, f, zeta) in [(x, v, a, F[0] + F[2], 9000.0, 2.0, 0.01),
                                              (xss, vss, ass, F[1] + F[3], 5000.0, 1.5, 0.05)]:
            k, c = _k(m, f), 2 * zeta * m * 2 * math.pi * f
            assert aa == pytest.approx((FF - c * vv - k * xx) / m, rel=1e-12, abs=1e-12 * abs(FF) / m)
        s.step(h)


def test_tower_very_stiff_is_stable(slave):
    s = slave("Tower")
    s.init(F_fa_1=1e5, f_fa=2000.0, f_ss=5000.0, F_ss_1=1e5)
    xs = 1e5 / _k(9000.0, 2000.0)
    for _ in range(500):  # step 0.05 s >> period 0.5 ms
        s.step(0.05)
        x, = s.get("x_fa")
        assert abs(x) <= 2 * xs * (1 + 1e-9)
    # the tower top barely moves
    assert abs(s.get("x_ss")[0]) < 1e-7


# ---------------------------------------------------------------------------------------------
# PitchController


def test_controller_defaults(fmus):
    md = read_model_description(str(fmus["PitchController"]))
    start = {v.name: float(v.start) for v in md.modelVariables if v.start is not None}
    assert start["P_set"] == 133e3 and start["T_filt"] == 0.5
    assert (start["theta_min"], start["theta_max"], start["theta0"]) == (-0.6, 0.3, 0.0)
    assert start["Kp"] == 2e-7 and start["Ki"] == 1e-7
    assert "illustrative" in md.description.lower()
    # at the default inputs (P_1 = P_2 = P_set / 2) the controller holds theta0
    r = simulate_fmu(str(fmus["PitchController"]), stop_time=5.0, output_interval=0.1)
    assert np.all(r["theta_GS"] == 0.0)


def test_controller_power_above_set_point_decreases_pitch(fmus):
    r = simulate_fmu(str(fmus["PitchController"]), stop_time=10.0, output_interval=0.05,
                     start_values={"P_1": 80e3, "P_2": 75e3}, output=["theta_GS"])
    th = r["theta_GS"]
    assert th[0] == pytest.approx(2e-7 * (133e3 - 155e3), rel=1e-12)  # the proportional part
    assert np.all(np.diff(th) < 0)
    assert th[-1] == pytest.approx(2e-7 * -22e3 + 1e-7 * -22e3 * 10.0, rel=1e-9)
    r = simulate_fmu(str(fmus["PitchController"]), stop_time=10.0, output_interval=0.05,
                     start_values={"P_1": 50e3, "P_2": 60e3}, output=["theta_GS"])
    assert np.all(np.diff(r["theta_GS"]) > 0)


def test_controller_filter_is_exact_first_order(slave):
    s = slave("PitchController")
    s.init(P_1=60e3, P_2=40e3, T_filt=0.8)
    assert s.get("P_filt")[0] == 100e3
    s.set(P_1=90e3, P_2=70e3)  # a step of the measured power
    assert s.get("theta_GS")[0] == pytest.approx(2e-7 * 33e3, rel=1e-12)  # no direct feedthrough
    h = 0.05
    for n in range(1, 101):
        s.step(h)
        pf, integral = s.get("P_filt", "int_err")
        t = n * h
        assert pf == pytest.approx(160e3 - 60e3 * math.exp(-t / 0.8), rel=1e-12)
        ref = (133e3 - 160e3) * t + 60e3 * 0.8 * (1 - math.exp(-t / 0.8))
        assert integral == pytest.approx(ref, rel=1e-9, abs=1e-6)


def test_controller_integral_removes_constant_error(slave):
    """Closed loop with a static plant P = P0 + G theta plus a 1/rev ripple: P_filt -> P_set."""
    s = slave("PitchController")
    G, P0 = 1.0e6, 50e3  # per blade: W/rad, W
    s.init(P_1=P0, P_2=P0)
    h = 0.02
    p_sum, p_filt = [], []
    for _ in range(10000):  # 200 s
        th, = s.get("theta_GS")
        ripple = 8e3 * math.sin(2 * math.pi * 0.7 * s.t)  # zero-mean 1/rev ripple of a blade
        P = (P0 + G * th + ripple, P0 + G * th - 0.5 * ripple)
        s.set(P_1=P[0], P_2=P[1])
        p_sum.append(sum(P))
        s.step(h)
        p_filt.append(s.get("P_filt")[0])
    # mean power over the last 20 s (14 ripple periods) at the set point: the integral action
    # removed the initial error of 33 kW; the filtered ripple that is left is small
    last = slice(-1000, None)
    assert np.mean(p_sum[last]) == pytest.approx(133e3, abs=1.0)
    assert np.mean(p_filt[last]) == pytest.approx(133e3, abs=1.0)
    assert np.ptp(p_filt[last]) < 0.5 * np.ptp(p_sum[last])
    # (proportional action alone would leave 33 kW / (1 + 2 G Kp) = 23.6 kW)
    assert abs(p_sum[0] - 133e3) > 15e3


def test_controller_limits_hold_and_anti_windup(slave):
    s = slave("PitchController")
    s.init(P_1=0.0, P_2=0.0, Kp=1e-6, Ki=2e-6)
    h = 0.1
    ths = []
    for _ in range(1000):  # 100 s far below the set point
        s.step(h)
        ths.append(s.get("theta_GS", "int_err"))
    ths = np.array(ths)
    assert np.all(ths[:, 0] <= 0.3)
    reached = np.argmax(ths[:, 0] >= 0.3 - 1e-12)
    assert 0 < reached < 20 and np.all(ths[reached:, 0] >= 0.3 - 1e-12)
    # no wind-up: the integral stops at the value that just saturates the output
    # (without anti-windup it would be 133e3 W * 100 s)
    i_lim = (0.3 - 1e-6 * 133e3) / 2e-6
    assert np.all(ths[reached:, 1] == ths[-1, 1])
    assert ths[-1, 1] == pytest.approx(i_lim, rel=1e-9)
    # power far above the set point: the pitch leaves the upper limit at once
    s.set(P_1=150e3, P_2=150e3)
    s.step(h)
    th, = s.get("theta_GS")
    assert th < 0.3
    lows = []
    for _ in range(1000):
        s.step(h)
        lows.append(s.get("theta_GS")[0])
    lows = np.array(lows)
    assert np.all(lows >= -0.6) and lows[-1] == pytest.approx(-0.6, abs=1e-12)
    assert np.all(np.diff(lows) <= 1e-15)


# ---------------------------------------------------------------------------------------------
# FMU state and error handling (both FMUs)


def _drive(s, name, n, h, seed):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        if name == "Tower":
            F = rng.normal(0, 1e4, 4)
            s.set(F_fa_1=F[0], F_ss_1=F[1], F_fa_2=F[2], F_ss_2=F[3])
            out.append(s.get("x_fa", "v_fa", "a_fa", "x_ss", "v_ss", "a_ss"))
        else:
            P = rng.normal(66.5e3, 1e4, 2)
            s.set(P_1=P[0], P_2=P[1])
            out.append(s.get("theta_GS", "P_filt", "int_err"))
        s.step(h)
    return np.array(out)


@pytest.mark.parametrize("name", ["Tower", "PitchController"])
def test_fmu_state_replays_bit_identically(slave, name):
    s = slave(name)
    s.init()
    _drive(s, name, 50, 0.01, seed=0)
    t0 = s.t
    state = s.fmu.getFMUstate()
    serialized = s.fmu.serializeFMUstate(state)
    first = _drive(s, name, 200, 0.01, seed=1)
    s.fmu.setFMUstate(state)
    s.t = t0
    second = _drive(s, name, 200, 0.01, seed=1)
    assert np.array_equal(first, second)
    # the serialized copy restores the same state (in the same instance)
    state2 = s.fmu.deSerializeFMUstate(serialized)
    s.fmu.setFMUstate(state2)
    s.t = t0
    third = _drive(s, name, 200, 0.01, seed=1)
    assert np.array_equal(first, third)
    s.fmu.freeFMUstate(state)
    s.fmu.freeFMUstate(state2)
    assert not state and not state2


@pytest.mark.parametrize("name", ["Tower", "PitchController"])
@pytest.mark.parametrize("h", [-0.01, float("nan"), 0.0, float("inf")])
def test_bad_step_size_is_an_error(slave, name, h):
    s = slave(name)
    s.init()
    with pytest.raises(FMICallException) as e:
        s.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=h)
    assert e.value.status == 3  # fmi2Error
    assert any(st == 3 and "step size" in msg for st, _, msg in s.messages)
    # the instance is still usable: a valid step works
    s.step(0.01)


@pytest.mark.parametrize("name, var, bad", [
    ("Tower", "F_fa_2", float("nan")),
    ("Tower", "F_ss_1", float("inf")),
    ("Tower", "m_fa", 0.0),
    ("Tower", "f_ss", -2.0),
    ("Tower", "zeta_fa", -0.1),
    ("PitchController", "P_1", float("nan")),
    ("PitchController", "Kp", float("nan")),
    ("PitchController", "T_filt", -0.5),
    ("PitchController", "theta_min", 0.4),  # above theta_max
])
def test_invalid_values_fail_the_next_step(slave, name, var, bad):
    s = slave(name)
    s.init()
    s.step(0.01)
    s.set(**{var: bad})  # a warning, not an exception: setters never fail hard
    assert any(st == 1 and var in msg for st, _, msg in s.messages)
    with pytest.raises(FMICallException) as e:
        s.step(0.01)
    assert e.value.status == 3
    assert any(st == 3 and "fmi2DoStep" in msg and var in msg for st, _, msg in s.messages)
    # a valid value makes the model usable again; reset works too
    good = read_model_description(s.fmu.unzipDirectory).modelVariables
    start = {v.name: float(v.start) for v in good if v.start is not None}
    s.set(**{var: start[var]})
    s.step(0.01)
    s.fmu.reset()
    s.init()
    s.step(0.01)


@pytest.mark.parametrize("name", ["Tower", "PitchController"])
def test_invalid_value_at_initialization_is_an_error(slave, name):
    s = slave(name)
    s.fmu.setupExperiment(startTime=0.0)
    var = "m_ss" if name == "Tower" else "T_filt"
    s.set(**{var: -1.0})
    s.fmu.enterInitializationMode()
    with pytest.raises(FMICallException):
        s.fmu.exitInitializationMode()
    assert any(st == 3 and var in msg for st, _, msg in s.messages)


@pytest.mark.parametrize("name", ["Tower", "PitchController"])
def test_illegal_calls_are_errors(slave, name):
    s = slave(name)
    with pytest.raises(FMICallException):  # doStep before initialization
        s.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.01)
    s.init()
    with pytest.raises(FMICallException):  # wrong communication point
        s.fmu.doStep(currentCommunicationPoint=5.0, communicationStepSize=0.01)
    out = "x_fa" if name == "Tower" else "theta_GS"
    with pytest.raises(FMICallException):  # outputs cannot be set
        s.set(**{out: 1.0})
    with pytest.raises(FMICallException):  # unknown value reference
        s.fmu.getReal([999])
    assert sum(st == 3 for st, _, _ in s.messages) >= 4
    s.step(0.01)
    s.fmu.terminate()
