"""BladeSim.fmu against a co-simulation host's misuse (issue 15), through fmpy: every refused call returns fmi2Error
(or fmi2Discard / fmi2Warning where FMI says so) with a message naming the variable or file, never fmi2Fatal, never
a crash or a hang, and the instance works afterwards; no output is ever NaN or infinite. Cases that could take the
process down (corrupted states, freed instances, a full disk) run in a fresh interpreter.

The instances run the plain-Python kernels (use_numba = false) from rest, so that no case waits for numba."""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

fmpy = pytest.importorskip("fmpy")
pytest.importorskip("pythonfmu")

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import (  # noqa: E402
    FMU2Slave,
    defaultCallbacks,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2String,
    fmi2ValueReference,
)

from blade_sim.model.signals import OUTPUT_NAMES  # noqa: E402

OK, WARNING, DISCARD, ERROR, FATAL = range(5)
MAGIC = b"BladeSim FMU state\n"
REST = 'blade = "builtin:mod0"\n\n[simulation]\ninitial = "rest"\n'


class Host:
    """One BladeSim instance in fmpy with its log: ``call(name, *args)`` -> (status, result); the messages of the
    last call in ``last``."""

    def __init__(self, fmu, name="b", unzipdir=None):
        self.msgs = []

        def logger(env, inst, status, category, message):
            self.msgs.append((status, message.decode("utf-8", "replace")))

        cb = fmi2CallbackFunctions()
        cb.logger = fmi2CallbackLoggerTYPE(logger)
        cb.allocateMemory = defaultCallbacks.allocateMemory
        cb.freeMemory = defaultCallbacks.freeMemory
        self._cb = cb
        self.unz = unzipdir or extract(str(fmu))
        md = read_model_description(self.unz)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.s = FMU2Slave(guid=md.guid, unzipDirectory=self.unz, modelIdentifier="BladeSim", instanceName=name)
        self.s.instantiate(callbacks=cb, loggingOn=True)
        self.t = 0.0
        self.last = []

    def call(self, name, *args):
        self.msgs.clear()
        try:
            result, status = getattr(self.s, name)(*args), OK
        except FMICallException as e:
            result, status = None, e.status
        self.last = list(self.msgs)
        if status == OK and any(st == WARNING for st, _ in self.last):
            status = WARNING  # fmpy raises from Discard on; a warning shows in the log
        return status, result

    def text(self):
        return " | ".join(m for _, m in self.last)

    def init(self, use_numba=False, scenario=None, **params):
        s, vr = self.s, self.vr
        s.setBoolean([vr["use_numba"]], [use_numba])
        if scenario is not None:
            s.setString([vr["scenario"]], [str(scenario)])
        for k, v in params.items():
            {bool: s.setBoolean, int: s.setInteger, str: s.setString}.get(type(v), s.setReal)([vr[k]], [v])
        s.setupExperiment(startTime=0.0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        self.t = 0.0
        return self

    def step(self, n=1, h=0.01):
        for _ in range(n):
            self.s.doStep(self.t, h)
            self.t += h

    def outputs(self):
        return self.s.getReal([self.vr[n] for n in OUTPUT_NAMES])

    def assert_finite(self):
        out = self.outputs()
        assert all(math.isfinite(v) for v in out), out

    def close(self):
        try:
            self.s.terminate()
        except FMICallException:
            pass
        self.s.freeInstance()
        shutil.rmtree(self.unz, ignore_errors=True)


@pytest.fixture(scope="module")
def unzipped(bladesim_fmu, tmp_path_factory):
    """One extraction for the in-process instances (each instance may also extract its own)."""
    return extract(str(bladesim_fmu), unzipdir=str(tmp_path_factory.mktemp("bladesim_unzipped")))


@pytest.fixture(scope="module")
def rest(tmp_path_factory):
    p = tmp_path_factory.mktemp("scenarios") / "rest.toml"
    p.write_text(REST)
    return p


@pytest.fixture
def host(bladesim_fmu, unzipped):
    hosts = []

    def make(name="b"):
        h = Host(bladesim_fmu, name, unzipdir=unzipped)
        hosts.append(h)
        return h

    yield make
    for h in hosts:
        try:
            h.s.terminate()
        except FMICallException:
            pass
        h.s.freeInstance()


def _usable(h, rest):
    """The instance initializes (if it is not yet) and steps with finite outputs."""
    h.assert_finite()
    st, _ = h.call("doStep", h.t, 0.01)
    if st == ERROR and "initialized" in h.text():
        h.init(scenario=rest)
        st, _ = h.call("doStep", h.t, 0.01)
    assert st == OK, h.text()
    h.t += 0.01
    h.assert_finite()


# ---------------------------------------------------------------------------------------------------------------
# setters and getters

@pytest.mark.parametrize("call,name,value", [
    ("setInteger", "precone_deg", [3]), ("setReal", "n_modes", [2.0]), ("setReal", "scenario", [1.0]),
    ("setReal", "tip_flap", [1.0]), ("setString", "V0", ["8"]), ("setBoolean", "V0", [True]),
    ("getInteger", "V0", None), ("getString", "n_modes", None), ("getBoolean", "tip_flap", None),
    ("getReal", "recording", None)])
def test_a_variable_of_another_type_is_an_error_naming_it(host, rest, call, name, value):
    h = host()
    args = ([h.vr[name]],) + ((value,) if value is not None else ())
    st, _ = h.call(call, *args)
    assert st == ERROR, h.text()
    assert name in h.text() and f"valueReference {h.vr[name]}" in h.text()
    _usable(h, rest)


@pytest.mark.parametrize("call", ["setReal", "setInteger", "setBoolean", "setString", "getReal", "getInteger",
                                  "getBoolean", "getString"])
def test_an_unknown_value_reference_is_an_error(host, rest, call):
    h = host()
    value = {"setReal": [1.0], "setInteger": [1], "setBoolean": [True], "setString": ["x"]}.get(call)
    st, _ = h.call(call, [4000000000], *([value] if value else []))
    assert st == ERROR and "valueReference 4000000000" in h.text(), h.text()
    _usable(h, rest)


def test_a_string_that_is_not_utf8_or_null_is_an_error(host, rest):
    h = host()
    for raw in (b"\xff\xfe/scenario.toml", None):
        h.msgs.clear()
        with pytest.raises(FMICallException) as ei:
            h.s.fmi2SetString(h.s.component, (fmi2ValueReference * 1)(h.vr["scenario"]), 1, (fmi2String * 1)(raw))
        assert ei.value.status == ERROR
        assert any("scenario" in m and ("UTF-8" in m or "NULL" in m) for _, m in h.msgs), h.msgs
    assert h.s.getString([h.vr["scenario"]]) in ([""], [b""])  # unchanged
    _usable(h, rest)


@pytest.mark.parametrize("name,value", [("induced", "sometimes"), ("scenario", "x" * 5000)])
def test_a_bad_string_parameter_is_refused_when_set(host, rest, name, value):
    h = host()
    st, _ = h.call("setString", [h.vr[name]], [value])
    assert st == ERROR and name in h.text()
    _usable(h, rest)


@pytest.mark.parametrize("name,value", [("precone_deg", math.nan), ("x_A_over_l", math.inf),
                                        ("azimuth_offset_deg", 1e20), ("azimuth_offset_deg", 1e300),
                                        ("azimuth_offset_deg", -361.0)])
def test_a_non_finite_or_unbounded_parameter_is_refused_when_set(host, rest, name, value):
    h = host()
    st, _ = h.call("setReal", [h.vr[name]], [value])
    assert st == ERROR and name in h.text() and f"valueReference {h.vr[name]}" in h.text()
    _usable(h, rest)


@pytest.mark.parametrize("name,value", [("x_A_over_l", -0.5), ("x_A_over_l", 0.5), ("x_A_over_l", 1e300),
                                        ("max_substep_deg", 1e-9), ("max_substep_deg", 1e-300),
                                        ("max_substep_deg", 20.0), ("precone_deg", 45.0),
                                        ("shadow_amplitude", 2.0), ("n_modes", 0), ("n_modes", 11)])
def test_a_parameter_out_of_range_fails_initialization_and_can_be_fixed(host, rest, name, value):
    """The ranges are the scenario keys' (blade_sim/scenario.py): exitInitializationMode fails with Error naming the
    parameter, within a second; the instance stays in initialization mode and initializes once it is fixed."""
    h = host()
    s, vr = h.s, h.vr
    s.setBoolean([vr["use_numba"]], [False])
    s.setString([vr["scenario"]], [str(rest)])
    (s.setInteger if isinstance(value, int) else s.setReal)([vr[name]], [value])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    t0 = time.perf_counter()
    st, _ = h.call("exitInitializationMode")
    assert time.perf_counter() - t0 < 5
    assert st == ERROR and f"parameter {name} (valueReference {vr[name]}" in h.text(), h.text()
    st, _ = h.call("doStep", 0.0, 0.01)
    assert st == ERROR and "initializ" in h.text()  # Error, not a Discard a host would retry
    default = {"x_A_over_l": 0.001, "max_substep_deg": 1.0, "precone_deg": 7.0, "shadow_amplitude": 0.3,
               "n_modes": 1}[name]
    (s.setInteger if isinstance(value, int) else s.setReal)([vr[name]], [default])
    assert h.call("exitInitializationMode")[0] == OK, h.text()
    _usable(h, rest)


def test_the_azimuth_offset_is_an_angle(host, rest):
    a = host("a").init(scenario=rest, azimuth_offset_deg=-60.0)
    b = host("b").init(scenario=rest, azimuth_offset_deg=300.0)
    assert a.outputs() == pytest.approx(b.outputs(), rel=1e-12, abs=1e-9)


def test_inputs_out_of_range_warn_when_set_and_discard_the_step(host, rest):
    h = host().init(scenario=rest)
    h.step(2)
    before = h.outputs()
    for name, value in (("V0", math.nan), ("V0", math.inf), ("V0", -1.0), ("V0", 1e300), ("hub_acc_fa", -1e6),
                        ("theta_GS", 2.0), ("shear_exponent", -math.inf)):
        st, _ = h.call("setReal", [h.vr[name]], [value])
        assert st == WARNING and name in h.text(), (name, h.text())
        h.assert_finite()  # the outputs at the last valid inputs
        st, _ = h.call("doStep", h.t, 0.01)
        assert st == DISCARD and name in h.text(), (name, h.text())
        h.assert_finite()
        h.s.setReal([h.vr[name]], [{"V0": 7.958701389094142, "hub_acc_fa": 0.0, "theta_GS": 0.0,
                                    "shear_exponent": 0.15}[name]])
    assert h.outputs() == before  # nothing stepped
    _usable(h, rest)


# ---------------------------------------------------------------------------------------------------------------
# steps and the life cycle

@pytest.mark.parametrize("size,status", [(0.0, ERROR), (-0.01, ERROR), (math.nan, ERROR), (math.inf, ERROR),
                                         (1e6, ERROR), (1000.0, DISCARD)])
def test_odd_step_sizes(host, rest, size, status):
    h = host().init(scenario=rest)
    h.step(1)
    t0 = time.perf_counter()
    st, _ = h.call("doStep", h.t, size)
    assert time.perf_counter() - t0 < 5
    assert st == status and "step" in h.text().lower(), h.text()
    if status == DISCARD:
        assert "substeps" in h.text() and "max_substep_deg" in h.text()
    _usable(h, rest)


def test_the_communication_point_must_be_the_instance_time(host, rest):
    h = host().init(scenario=rest)
    h.step(3)
    st, _ = h.call("doStep", 0.0, 0.01)
    assert st == ERROR and "currentCommunicationPoint" in h.text()
    h.s.doStep(0.03 + 1e-15, 0.01)  # round-off is not a mismatch
    h.t = 0.04
    _usable(h, rest)


def test_life_cycle_misuse_is_an_error_and_the_instance_goes_on(host, rest):
    h = host()
    s, vr = h.s, h.vr
    assert h.call("doStep", 0.0, 0.01)[0] == ERROR and "instantiated" in h.text()
    assert h.call("exitInitializationMode")[0] == ERROR
    assert h.call("terminate")[0] == ERROR
    h.init(scenario=rest)
    assert h.call("enterInitializationMode")[0] == ERROR
    assert h.call("setupExperiment", None, 0.0)[0] == ERROR
    for call, name, value in (("setReal", "precone_deg", 2.0), ("setInteger", "n_modes", 2),
                              ("setString", "scenario", ""), ("setBoolean", "use_numba", True)):
        st, _ = h.call(call, [vr[name]], [value])
        assert st == ERROR and name in h.text() and "fixed" in h.text(), h.text()
    assert s.getReal([vr["precone_deg"]]) == [7.0]
    h.step(2)
    assert h.call("terminate")[0] == OK
    for args in (("doStep", h.t, 0.01), ("terminate",), ("setReal", [vr["V0"]], [8.0])):
        assert h.call(*args)[0] == ERROR and "terminated" in h.text(), args
    h.assert_finite()  # outputs can still be read
    assert h.call("reset")[0] == OK  # reset and reuse
    assert s.getReal([vr["precone_deg"]]) == [7.0]
    h.init(scenario=rest, precone_deg=3.0)
    h.step(3)
    h.assert_finite()


def test_reset_reuse_gives_the_same_run(host, rest):
    h = host().init(scenario=rest)
    h.s.setReal([h.vr["hub_acc_fa"]], [0.5])
    h.step(20)
    first = h.outputs()
    h.s.reset()
    h.init(scenario=rest)
    h.s.setReal([h.vr["hub_acc_fa"]], [0.5])
    h.step(20)
    assert h.outputs() == first


def test_two_instances_interleaved_equal_one_alone(host, rest):
    a, b, c = host("a").init(scenario=rest), host("b").init(scenario=rest, x_A_over_l=0.0), host("c")
    for k in range(15):
        a.s.setReal([a.vr["hub_acc_fa"]], [0.1 * k])
        b.s.setReal([b.vr["hub_acc_fa"]], [-0.1 * k])
        a.step()
        b.step()
    c.init(scenario=rest)
    for k in range(15):
        c.s.setReal([c.vr["hub_acc_fa"]], [0.1 * k])
        c.step()
    assert a.outputs() == c.outputs()
    assert b.outputs() != c.outputs()


# ---------------------------------------------------------------------------------------------------------------
# scenario and blade files

def _fifo(tmp_path):
    p = tmp_path / "fifo.toml"
    os.mkfifo(p)
    return p


@pytest.mark.parametrize("kind", ["datetime", "deep", "dev_zero", "fifo", "directory", "missing", "large",
                                  "blade_fifo", "name"])
def test_a_bad_scenario_file_fails_initialization_naming_it(host, rest, tmp_path, kind):
    if kind == "datetime":
        path = tmp_path / "d.toml"
        path.write_text('blade = "builtin:mod0"\nwhen = 1979-05-27T07:32:00Z\n')
    elif kind == "deep":
        path = tmp_path / "deep.toml"
        path.write_text('blade = "builtin:mod0"\nx = ' + "[" * 200 + "]" * 200 + "\n")
    elif kind == "dev_zero":
        path = Path("/dev/zero")
    elif kind == "fifo":
        path = _fifo(tmp_path)
    elif kind == "directory":
        path = tmp_path
    elif kind == "missing":
        path = tmp_path / "missing.toml"
    elif kind == "large":
        path = tmp_path / "large.toml"
        path.write_text('blade = "builtin:mod0"\n' + "# padding\n" * 600_000)
    elif kind == "blade_fifo":
        fifo = _fifo(tmp_path)
        path = tmp_path / "b.toml"
        path.write_text(f"blade = {json.dumps(str(fifo))}\n")
    else:
        path = tmp_path / "n.toml"
        path.write_text('name = "../escape"\nblade = "builtin:mod0"\n')
    h = host()
    s, vr = h.s, h.vr
    s.setBoolean([vr["use_numba"]], [False])
    s.setString([vr["scenario"]], [str(path)])
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    t0 = time.perf_counter()
    st, _ = h.call("exitInitializationMode")
    assert time.perf_counter() - t0 < 5  # never blocks on a FIFO or a device
    assert st == ERROR, h.text()
    assert "scenario" in h.text() and (str(path) in h.text() or "fifo.toml" in h.text()), h.text()
    s.setString([vr["scenario"]], [str(rest)])
    assert h.call("exitInitializationMode")[0] == OK, h.text()
    _usable(h, rest)


# ---------------------------------------------------------------------------------------------------------------
# FMU states

def _seal(payload: bytes) -> bytes:
    return MAGIC + hashlib.sha256(payload).digest() + payload


def _payload(b: bytes) -> dict:
    return json.loads(b[len(MAGIC) + 32:])


def test_states_round_trip_bit_identically_through_bytes(host, rest):
    h = host().init(scenario=rest)
    h.step(5)
    state = h.s.getFMUstate()
    data = h.s.serializeFMUstate(state)
    assert data.startswith(MAGIC) and _payload(data)["format"] == 1
    h.step(5)
    after = h.outputs()
    h.s.setFMUstate(h.s.deSerializeFMUstate(data))
    h.t = 0.05
    h.step(5)
    assert h.outputs() == after
    h.s.freeFMUstate(state)


def _corruptions(good: bytes) -> dict:
    p = _payload(good)

    def changed(**kw):
        return _seal(json.dumps({**p, **kw}).encode())

    inputs = dict(p["inputs"])
    inputs["V1"] = inputs.pop("V0")
    return {
        "random": os.urandom(len(good)), "empty": b"", "json null": b"null", "json list": b"[1, 2]",
        "sealed null": _seal(b"null"), "sealed list": _seal(b"[1, 2]"), "truncated": good[:-7],
        "flipped": good[:-3] + bytes([good[-3] ^ 1]) + good[-2:], "unknown input": changed(inputs=inputs),
        "short state": changed(sim=p["sim"][:-1]), "nan in state": _seal(
            json.dumps({**p, "sim": [math.nan] + p["sim"][1:]}).encode()),
        "deep": _seal(b"[" * 100_000 + b"]" * 100_000), "format 2": changed(format=2),
        "other identity": changed(identity="0" * 64), "state as text": changed(sim=["1"] * len(p["sim"])),
        "huge": _seal(b" " * (2 << 20)),
    }


def test_corrupted_states_are_errors_and_the_instance_keeps_its_state(host, rest):
    h = host().init(scenario=rest)
    h.step(3)
    good = h.s.serializeFMUstate(h.s.getFMUstate())
    h.step(2)
    now = h.outputs()
    for what, data in _corruptions(good).items():
        st, _ = h.call("deSerializeFMUstate", data)
        assert st == ERROR and "fmi2DeSerializeFMUstate" in h.text(), (what, h.text())
        assert h.outputs() == now, what
    _usable(h, rest)


def test_the_state_of_another_model_is_refused(host, rest):
    two = host("two").init(scenario=rest, n_modes=2)
    two.step(2)
    data = two.s.serializeFMUstate(two.s.getFMUstate())
    one = host("one").init(scenario=rest)
    st, _ = one.call("deSerializeFMUstate", data)
    assert st == ERROR and "another model" in one.text()
    other = two.s.getFMUstate()  # a pointer of another instance
    st, _ = one.call("setFMUstate", other)
    assert st == ERROR and "not an FMU state of this instance" in one.text()
    _usable(one, rest)
    assert one.call("freeFMUstate", other)[0] == ERROR
    two.s.freeFMUstate(other)


# ---------------------------------------------------------------------------------------------------------------
# recordings

def test_two_instances_cannot_record_to_one_file(host, rest, tmp_path):
    from viewers.mcap_reader import read_recording

    rec = tmp_path / "one.mcap"
    a = host("a").init(scenario=rest, recording=str(rec))
    b = host("b")
    st, _ = b.call("setString", [b.vr["recording"]], [str(rec)])
    assert st == ERROR and "recording" in b.text() and str(rec) in b.text() and "'a'" in b.text()
    c, d = host("c"), host("d")
    rec2 = tmp_path / "two.mcap"
    for x in (c, d):  # both set before either opens it: the second initialization fails
        x.s.setString([x.vr["recording"]], [str(rec2)])
    c.init(scenario=rest)
    with pytest.raises(FMICallException) as ei:
        d.init(scenario=rest)
    assert ei.value.status == ERROR
    assert any("recording" in m and str(rec2) in m for _, m in d.msgs)
    a.step(60)
    a.s.terminate()
    r = read_recording(rec)
    assert r.complete and len(r.batch) == 61


def test_a_recording_that_cannot_be_opened_names_the_parameter(host, rest, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    h = host()
    with pytest.raises(FMICallException) as ei:
        h.init(scenario=rest, recording=str(blocker / "sub" / "x.mcap"))
    assert ei.value.status == ERROR
    assert any("recording" in m and "valueReference" in m and str(blocker) in m for _, m in h.msgs), h.msgs
    h.s.setString([h.vr["recording"]], [""])
    assert h.call("exitInitializationMode")[0] == OK
    _usable(h, rest)


# ---------------------------------------------------------------------------------------------------------------
# in a fresh interpreter: what could take the process down

_PRELUDE = textwrap.dedent("""
    import math, sys
    sys.path.insert(0, {tests!r})
    from test_fmu_robustness import Host, OK, WARNING, DISCARD, ERROR
    from blade_sim.model.signals import OUTPUT_NAMES
    h = Host({fmu!r})
    h.init(scenario={rest!r})
""")


def _fresh(bladesim_fmu, rest, tmp_path, body, timeout=300):
    code = _PRELUDE.format(tests=str(Path(__file__).parent), fmu=str(bladesim_fmu), rest=str(rest))
    code += textwrap.dedent(body) + "\nprint('SURVIVED', flush=True)\n"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=timeout)
    assert r.returncode == 0 and "SURVIVED" in r.stdout, (r.returncode, r.stdout[-3000:], r.stderr[-3000:])
    return r.stdout


def test_corrupted_states_then_steps_do_not_crash_the_host(bladesim_fmu, rest, tmp_path):
    """pythonfmu's wrapper released the instance on the first bad state: the second and a doStep used freed
    objects (SIGSEGV)."""
    out = _fresh(bladesim_fmu, rest, tmp_path, """
        h.step(2)
        for bad in (b"garbage", b"", b"\\x00" * 64):
            assert h.call("deSerializeFMUstate", bad)[0] == ERROR, h.text()
        h.step(3)
        assert all(math.isfinite(v) for v in h.outputs())
        print("T", h.s.getReal([h.vr["azimuth"]])[0])
    """)
    assert "T " in out


def test_freed_and_terminated_instances_do_not_crash_the_host(bladesim_fmu, rest, tmp_path):
    _fresh(bladesim_fmu, rest, tmp_path, f"""
        from ctypes import c_double
        from fmpy.fmi2 import fmi2ValueReference
        h.step(2)
        s = h.s
        raw = lambda name, *args: s._functions[name](*args)  # the FMI function itself: its status, no exception
        comp = s.component
        assert raw("fmi2Terminate", comp) == OK
        assert raw("fmi2Terminate", comp) == ERROR
        assert raw("fmi2DoStep", comp, 0.02, 0.01, 1) == ERROR
        out = (c_double * 1)()
        vr = (fmi2ValueReference * 1)(h.vr["tip_flap"])
        assert raw("fmi2GetReal", comp, vr, 1, out) == OK and math.isfinite(out[0])
        raw("fmi2FreeInstance", comp)
        raw("fmi2FreeInstance", comp)  # a second free: ignored
        assert raw("fmi2GetReal", comp, vr, 1, out) == ERROR
        assert raw("fmi2DoStep", comp, 0.0, 0.01, 1) == ERROR
        assert raw("fmi2DoStep", None, 0.0, 0.01, 1) == ERROR
        h2 = Host({str(bladesim_fmu)!r}, "again")
        h2.init(scenario={str(rest)!r})
        h2.step(2)
        h2.close()
    """)


def test_a_recording_that_fills_the_disk_stops_with_one_warning(bladesim_fmu, rest, tmp_path):
    """Writes beyond 64 KiB fail (RLIMIT_FSIZE): the doStep that hits it returns Warning naming the recording and
    the file, the simulation goes on, terminate is OK, and the file reads back up to what was written."""
    rec = tmp_path / "full.mcap"
    out = _fresh(bladesim_fmu, rest, tmp_path, f"""
        import resource, signal
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write beyond the limit fails (EFBIG), as on a full disk
        resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, 64 * 1024))
        h.s.reset()
        h.init(scenario={str(rest)!r}, recording={str(rec)!r})
        warnings = []
        for k in range(1500):
            st, _ = h.call("doStep", h.t, 0.01)
            assert st in (OK, WARNING), (k, st, h.text())
            h.t += 0.01
            if st == WARNING:
                warnings.append(h.text())
            assert all(math.isfinite(v) for v in h.outputs())
        assert len(warnings) == 1, warnings
        assert "recording (valueReference" in warnings[0] and {str(rec)!r} in warnings[0], warnings
        assert h.call("terminate")[0] == OK, h.text()
        h.s.freeInstance()
        print("WARNING", warnings[0])
    """)
    assert "recording stopped" in out, out
    from viewers.mcap_reader import read_recording

    r = read_recording(rec)
    assert 0 < len(r.batch) < 1500
    assert rec.stat().st_size <= 64 * 1024


def test_a_recording_on_dev_full_stops_with_a_warning_or_fails_initialization(bladesim_fmu, rest, tmp_path):
    out = _fresh(bladesim_fmu, rest, tmp_path, f"""
        h.s.reset()
        h.s.setBoolean([h.vr["use_numba"]], [False])
        h.s.setString([h.vr["scenario"]], [{str(rest)!r}])
        h.s.setString([h.vr["recording"]], ["/dev/full"])
        h.s.setupExperiment(startTime=0.0)
        h.s.enterInitializationMode()
        st, _ = h.call("exitInitializationMode")
        print("INIT", st, h.text())
        if st == ERROR:
            assert "recording" in h.text() and "/dev/full" in h.text()
            h.s.setString([h.vr["recording"]], [""])
            assert h.call("exitInitializationMode")[0] == OK
        statuses = set()
        for k in range(120):
            statuses.add(h.call("doStep", h.t, 0.01)[0])
            h.t += 0.01
        assert statuses <= {{OK, WARNING}}, statuses
        assert h.call("terminate")[0] in (OK, WARNING)
    """)
    assert "INIT" in out
