"""Co-simulation of the two-bladed Mod-0 rotor: two BladeSim FMUs 180 deg apart, a tower FMU and a pitch
controller FMU, described as an SSP (``SystemStructure.ssd``, what ``fmpy.ssp`` reads).

Ports are designed for fmpy's SSP runner, which copies each connection one to one and ignores
LinearTransformation and ParameterBindings: each blade's hub force goes to its own tower input (the tower sums
them), the tower's hub motion fans out to both blades, each blade's power to its own controller input. Parameters
live in ``resources/parameters.ssv`` (bound in the SSD for tools that honour bindings) and are applied explicitly by
``blade-sim cosim`` and by our master.

``run_cosim_scenario`` runs a co-simulation scenario (a TOML file with a ``[cosimulation]`` table, e.g.
``scenarios/mod0_rotor_cosim.toml``) or an SSP as it is: what ``blade-sim cosim`` and ``blade-sim run`` call.

Our master (``cosimulate``) steps the FMUs on fmpy's ``FMU2Slave`` with a fixed communication step, Jacobi
(all FMUs from the outputs at t, as fmpy's runner) or Gauss-Seidel (tower first, then the blades with the new hub
motion, then the controller). Optionally it iterates the algebraic added-mass loop (the blades' root forces depend
directly on the hub acceleration, the tower's acceleration directly on the force) at each communication point,
which both FMUs allow because their outputs respond to inputs without a step.
"""

from __future__ import annotations

import math
import sys
import tempfile
import time
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from blade_sim.stop import stop_on_signals

from .defaults import DEFAULTS

__all__ = ["CONNECTIONS", "write_ssp", "build_ssp", "cosimulate", "CosimResult", "read_parameters",
           "run_cosim_scenario", "CosimRun", "COSIM_DEFAULTS"]

COMPONENTS = {"b1": "BladeSim", "b2": "BladeSim", "tower": "Tower", "controller": "PitchController"}
# (start element, start connector, end element, end connector), one to one
CONNECTIONS = [
    ("b1", "hub_FZ", "tower", "F_fa_1"), ("b1", "hub_FY", "tower", "F_ss_1"),
    ("b2", "hub_FZ", "tower", "F_fa_2"), ("b2", "hub_FY", "tower", "F_ss_2"),
    ("tower", "a_fa", "b1", "hub_acc_fa"), ("tower", "a_ss", "b1", "hub_acc_ss"),
    ("tower", "v_fa", "b1", "hub_vel_fa"), ("tower", "v_ss", "b1", "hub_vel_ss"),
    ("tower", "a_fa", "b2", "hub_acc_fa"), ("tower", "a_ss", "b2", "hub_acc_ss"),
    ("tower", "v_fa", "b2", "hub_vel_fa"), ("tower", "v_ss", "b2", "hub_vel_ss"),
    ("b1", "aero_power", "controller", "P_1"), ("b2", "aero_power", "controller", "P_2"),
    ("controller", "theta_GS", "b1", "theta_GS"), ("controller", "theta_GS", "b2", "theta_GS"),
]
EXTRA_OUTPUTS = {"b1": ["tip_flap", "tip_lag", "tip_torsion", "azimuth", "root_M_out", "root_M_in"],
                 "b2": ["tip_flap", "tip_lag", "azimuth"], "tower": ["x_fa", "x_ss"], "controller": []}
DEFAULT_PARAMETERS = {"b2.azimuth_offset_deg": 180.0}


def _connectors():
    """Connectors of each component: (name, kind) from the connections and the extra outputs."""
    con = {c: {} for c in COMPONENTS}
    for a, pa, b, pb in CONNECTIONS:
        con[a][pa] = "output"
        con[b][pb] = "input"
    for c, names in EXTRA_OUTPUTS.items():
        for n in names:
            con[c].setdefault(n, "output")
    return con


def _ssv(parameters: dict) -> str:
    rows = "\n".join(f'    <ssv:Parameter name={quoteattr(k)}><ssv:Real value="{float(v)!r}"/></ssv:Parameter>'
                     for k, v in parameters.items())
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="rotor">
  <ssv:Parameters>
{rows}
  </ssv:Parameters>
</ssv:ParameterSet>
"""


def _ssd(stop_time: float) -> str:
    con = _connectors()
    elems = []
    for c, model in COMPONENTS.items():
        cs = "\n".join(f'          <ssd:Connector name="{n}" kind="{k}"><ssc:Real/></ssd:Connector>'
                       for n, k in con[c].items())
        tag = f'<ssd:Component name="{c}" type="application/x-fmu-sharedlibrary" source="resources/{model}.fmu">'
        elems.append(f"""      {tag}
        <ssd:Connectors>
{cs}
        </ssd:Connectors>
        <ssd:ParameterBindings>
          <ssd:ParameterBinding source="resources/parameters.ssv"/>
        </ssd:ParameterBindings>
      </ssd:Component>""")
    conns = "\n".join(f'      <ssd:Connection startElement="{a}" startConnector="{pa}" endElement="{b}" '
                      f'endConnector="{pb}"/>' for a, pa, b, pb in CONNECTIONS)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" name="Mod0Rotor">
  <ssd:System name="rotor">
    <ssd:Elements>
{chr(10).join(elems)}
    </ssd:Elements>
    <ssd:Connections>
{conns}
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.0" stopTime="{stop_time!r}"/>
</ssd:SystemStructureDescription>
"""


def write_ssp(path, fmus: dict[str, Path], parameters: dict | None = None,
              stop_time: float = DEFAULTS.experiment["stop"]) -> Path:
    """Zip SystemStructure.ssd, the FMUs (model name -> .fmu) and parameters.ssv into an .ssp archive."""
    params = dict(DEFAULT_PARAMETERS, **(parameters or {}))
    path = Path(path)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SystemStructure.ssd", _ssd(stop_time))
        z.writestr("resources/parameters.ssv", _ssv(params))
        for model, fmu in fmus.items():
            z.write(fmu, f"resources/{model}.fmu")
    return path


def build_ssp(out: str | Path = "Mod0Rotor.ssp", parameters: dict | None = None,
              stop_time: float = DEFAULTS.experiment["stop"]) -> Path:
    """Build BladeSim.fmu, Tower.fmu and PitchController.fmu and the SSP of the rotor."""
    from .build import build_fmu
    from .external import build as ext

    with tempfile.TemporaryDirectory(prefix="ssp_") as tmp:
        tmp = Path(tmp)
        fmus = {"BladeSim": build_fmu(tmp / "BladeSim.fmu"), "Tower": ext.build_external("Tower", tmp),
                "PitchController": ext.build_external("PitchController", tmp)}
        return write_ssp(out, fmus, parameters, stop_time)


def read_parameters(ssp) -> dict:
    """The parameters.ssv of an SSP as {component.variable: value}."""
    from fmpy.ssp.ssd import read_ssv

    with tempfile.TemporaryDirectory() as tmp:
        with zipfile.ZipFile(ssp) as z:
            z.extract("resources/parameters.ssv", tmp)
        ps = read_ssv(str(Path(tmp) / "resources" / "parameters.ssv"))
    return {p.name: float(p.value) for p in ps.parameters}


@dataclass(frozen=True)
class CosimResult:
    """Signals ("component.port") sampled at every communication point; ``t`` in s."""

    t: np.ndarray
    signals: dict[str, np.ndarray]
    message: str = "finished"  # or "interrupted by SIGINT" / "SIGTERM": the signals up to the stop

    def __getitem__(self, key: str) -> np.ndarray:
        return self.signals[key]

    def save_csv(self, path) -> None:
        names = list(self.signals)
        np.savetxt(path, np.column_stack([self.t] + [self.signals[n] for n in names]), delimiter=",",
                   header=",".join(["time"] + names), comments="", fmt="%.10g")


class _Unit:
    def __init__(self, name, fmu_file, tmp, start_time, parameters):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.name = name
        self.dir = extract(str(fmu_file), unzipdir=str(Path(tmp) / name))
        md = read_model_description(self.dir)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.dir, modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=start_time)
        for k, v in parameters.items():
            comp, var = k.split(".", 1)
            if comp == name:
                if self.types[var] == "Real":
                    self.fmu.setReal([self.vr[var]], [float(v)])
                elif self.types[var] == "Integer":
                    self.fmu.setInteger([self.vr[var]], [int(v)])
                elif self.types[var] == "Boolean":
                    self.fmu.setBoolean([self.vr[var]], [bool(v)])
                elif self.types[var] == "String":
                    self.fmu.setString([self.vr[var]], [str(v)])
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def get(self, names):
        return self.fmu.getReal([self.vr[n] for n in names])

    def set(self, names, values):
        self.fmu.setReal([self.vr[n] for n in names], list(values))


def cosimulate(ssp, stop_time: float, step: float, *, scheme: str = "jacobi", loop_iterations: int = 0,
               parameters: dict | None = None, start_time: float = 0.0, progress: bool = True) -> CosimResult:
    """Our own master on fmpy's FMU2Slave for the rotor SSP (see the module docstring).

    scheme: "jacobi" or "gauss-seidel"; loop_iterations: fixed-point iterations of the algebraic coupling at each
    communication point (0: explicit coupling); parameters: override/extend the SSP's parameters.ssv.
    """
    if scheme not in ("jacobi", "gauss-seidel"):
        raise ValueError(f"scheme must be 'jacobi' or 'gauss-seidel', got {scheme!r}")
    if not (math.isfinite(step) and step > 0 and stop_time > start_time):
        raise ValueError("need step > 0 and stop_time > start_time")
    params = read_parameters(ssp)
    params.update(parameters or {})
    con = _connectors()
    outs = {c: [n for n, k in con[c].items() if k == "output"] for c in COMPONENTS}
    ins = {c: [(a, pa, pb) for a, pa, b, pb in CONNECTIONS if b == c] for c in COMPONENTS}
    with tempfile.TemporaryDirectory(prefix="cosim_") as tmp, stop_on_signals() as stop:
        with zipfile.ZipFile(ssp) as z:
            z.extractall(tmp)
        units = {c: _Unit(c, Path(tmp) / "resources" / f"{m}.fmu", tmp, start_time, params)
                 for c, m in COMPONENTS.items()}
        try:
            val = {c: dict(zip(outs[c], units[c].get(outs[c]))) for c in COMPONENTS}

            def push(c):
                names = [pb for _, _, pb in ins[c]]
                units[c].set(names, [val[a][pa] for a, pa, _ in ins[c]])

            def pull(c):
                val[c] = dict(zip(outs[c], units[c].get(outs[c])))

            def settle():
                for _ in range(loop_iterations):  # algebraic loop at the communication point
                    for c in ("tower", "b1", "b2"):
                        push(c)
                        pull(c)

            n = int(round((stop_time - start_time) / step))
            t = start_time
            rec_names = [f"{c}.{o}" for c in COMPONENTS for o in outs[c]]
            rec = np.empty((n + 1, len(rec_names)))
            settle()
            rec[0] = [val[c][o] for c in COMPONENTS for o in outs[c]]
            show = progress and sys.stderr.isatty()
            t_wall = time.perf_counter()
            done, message = n, "finished"
            for k in range(n):
                if stop:  # SIGINT or SIGTERM (blade_sim.stop): end at this communication point, the FMUs closed
                    done, message = k, f"interrupted by {stop.signal}"
                    break
                if show and (k % 50 == 0) and time.perf_counter() - t_wall > 1.0:
                    sys.stderr.write(f"\rco-simulation [{'#' * (30 * k // n):<30s}] {100 * k / n:5.1f} %")
                    sys.stderr.flush()
                if scheme == "jacobi":
                    for c in COMPONENTS:
                        push(c)
                    for c in COMPONENTS:
                        units[c].fmu.doStep(t, step)
                    for c in COMPONENTS:
                        pull(c)
                else:
                    for c in ("tower", "b1", "b2", "controller"):
                        push(c)
                        units[c].fmu.doStep(t, step)
                        pull(c)
                t = start_time + (k + 1) * step
                settle()
                rec[k + 1] = [val[c][o] for c in COMPONENTS for o in outs[c]]
            if show:
                sys.stderr.write("\n")
        finally:
            for u in units.values():  # terminate may fail (after a failed step); free the instance all the same
                for call in (u.fmu.terminate, u.fmu.freeInstance):
                    try:
                        call()
                    except Exception:  # noqa: BLE001 - an FMU that failed already logged why
                        pass
    return CosimResult(t=start_time + step * np.arange(done + 1),
                       signals={k: rec[:done + 1, i] for i, k in enumerate(rec_names)}, message=message)


# --- co-simulation scenarios ---
COSIM_DEFAULTS = {"step": DEFAULTS.experiment["step"], "stop": DEFAULTS.experiment["stop"], "runner": "master",
                  "scheme": "jacobi", "loop_iterations": 0}  # of a run, where neither the caller nor a scenario says
_SCENARIO_KEYS = {"ssp", "step", "stop", "runner", "scheme", "parameters", "loop_iterations"}
REPORTED = ("b1.tip_flap", "b2.tip_flap", "tower.x_fa", "tower.x_ss", "controller.theta_GS", "b1.aero_power",
            "b2.aero_power")  # the signals a run's summary shows at its stop time


@dataclass(frozen=True)
class CosimRun:
    """What ``run_cosim_scenario`` ran and what came out.

    name: the scenario's ``name`` (the file's stem without one); ssp: the SSP that ran (a built one was temporary
    and is gone); runner, scheme, step, stop (s), loop_iterations: as run; result: every signal ("component.port"
    as our master names them, fmpy's runner's names for it) at every communication point; table: the CSV of every
    signal, if one was asked for; recordings: blade instance -> its MCAP recording.
    """

    name: str
    ssp: Path
    runner: str
    scheme: str
    step: float
    stop: float
    loop_iterations: int
    result: CosimResult
    table: Path | None = None
    recordings: dict[str, Path] = field(default_factory=dict)

    def last(self) -> dict[str, float]:
        """Each signal and ``time`` at the stop time."""
        out = {k: float(v[-1]) for k, v in self.result.signals.items()}
        out["time"] = float(self.result.t[-1])
        return out

    def summary(self) -> list[str]:
        """The lines ``blade-sim cosim`` prints: the run, the reported signals at the stop time, the table."""
        last = self.last()
        lines = [f"{self.ssp.name}: {self.runner} runner, step {self.step} s, {self.stop} s; components "
                 f"{', '.join(COMPONENTS)}"]
        for k in REPORTED:
            key = k if k in last else "rotor." + k  # fmpy's runner prefixes the system's name
            if key in last:
                lines.append(f"  {k:22s} {last[key]: .6g}")
        if self.table is not None:
            lines.append(f"wrote {self.table}")
        return lines


def _revs_to_stop(revs: float, step: float) -> float:
    """The communication point nearest to ``revs`` revolutions of the blade FMUs' rotor speed, s."""
    from .defaults import rotor_speed

    return round(revs * 2 * math.pi / rotor_speed() / step) * step


def _scenario_settings(path: Path, given: dict, revs: float | None) -> tuple[str, dict, dict, str | Path]:
    """A co-simulation scenario (TOML with a [cosimulation] table) with the caller's values (and the stop time
    in revolutions) on top: (name, settings, parameters, the SSP: "build" or a path)."""
    from blade_sim.errors import InputError, read_toml

    data, _ = read_toml(path)
    unknown = sorted(set(data) - {"name", "description", "cosimulation"})
    if unknown:
        raise InputError(str(path), unknown[0], "unknown key (allowed: name, description, cosimulation)")
    cs = data.get("cosimulation")
    if not isinstance(cs, dict):
        raise InputError(str(path), "cosimulation", "missing table [cosimulation]")
    bad = sorted(set(cs) - _SCENARIO_KEYS)
    if bad:
        raise InputError(str(path), f"cosimulation.{bad[0]}",
                         f"unknown key (allowed: {', '.join(sorted(_SCENARIO_KEYS))})")
    out = {}
    for k in ("step", "stop"):  # the caller wins over the scenario, the scenario over the defaults
        v = given[k] if given[k] is not None else cs.get(k, COSIM_DEFAULTS[k])
        if k == "stop" and revs is not None:
            v = _revs_to_stop(revs, out["step"])
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not v > 0:
            raise InputError(str(path), f"cosimulation.{k}", f"must be a number > 0 (s), got {v!r}")
        out[k] = float(v)
    for k, allowed in (("runner", ("master", "fmpy")), ("scheme", ("jacobi", "gauss-seidel"))):
        v = given[k] if given[k] is not None else cs.get(k, COSIM_DEFAULTS[k])
        if v not in allowed:
            raise InputError(str(path), f"cosimulation.{k}", f"must be one of {', '.join(allowed)}, got {v!r}")
        out[k] = v
    v = given["loop_iterations"] if given["loop_iterations"] is not None else cs.get("loop_iterations", 0)
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise InputError(str(path), "cosimulation.loop_iterations", f"must be an integer >= 0, got {v!r}")
    out["loop_iterations"] = v
    params = cs.get("parameters", {})
    if not isinstance(params, dict) or not all(isinstance(v, (int, float)) for v in params.values()):
        raise InputError(str(path), "cosimulation.parameters", "must be a table of component.variable = number")
    ref = cs.get("ssp", "build")
    if ref != "build":
        ref = Path(ref) if Path(ref).is_absolute() else path.parent / ref
    return str(data.get("name", path.stem)), out, {k: float(v) for k, v in params.items()}, ref


def run_cosim_scenario(path: str | Path, *, out: str | Path | None = None, step: float | None = None,
                       stop: float | None = None, revs: float | None = None, runner: str | None = None,
                       scheme: str | None = None, loop_iterations: int | None = None,
                       recordings: dict[str, str | Path] | None = None, progress: bool = True) -> CosimRun:
    """Run a co-simulation scenario (``.toml``: the rotor SSP built or named by its ``[cosimulation]`` table, its
    settings and parameters) or an SSP as it is (``.ssp``, with its parameters.ssv and ``COSIM_DEFAULTS``).

    step, stop (s), runner ("master" or "fmpy"), scheme ("jacobi" or "gauss-seidel"), loop_iterations: override
    the scenario's; revs: the stop time in revolutions of the blade FMUs' rotor speed instead of stop (at the
    nearest communication point). out: write every signal to this CSV. recordings: blade instance ("b1", "b2") ->
    the MCAP file it records to (its ``recording`` parameter; our master only: fmpy's runner sets no String
    parameters). Bad files and values raise ``blade_sim.errors.InputError``.
    """
    from blade_sim.errors import InputError

    if stop is not None and revs is not None:
        raise ValueError("give stop or revs, not both")
    blades = [c for c, m in COMPONENTS.items() if m == "BladeSim"]
    recordings = {b: Path(f) for b, f in (recordings or {}).items()}
    if set(recordings) - set(blades):
        raise ValueError(f"recordings: blade instances are {', '.join(blades)}, got {sorted(recordings)}")
    path = Path(path)
    given = dict(step=step, stop=stop, runner=runner, scheme=scheme, loop_iterations=loop_iterations)
    if path.suffix == ".toml":
        name, s, parameters, ref = _scenario_settings(path, given, revs)
    else:
        name, ref, parameters = path.stem, path, {}
        s = {k: v if v is not None else COSIM_DEFAULTS[k] for k, v in given.items()}
        if revs is not None and s["step"] > 0:
            s["stop"] = _revs_to_stop(revs, s["step"])
    if recordings and s["runner"] != "master":
        raise ValueError("recordings need our master (runner 'master'): fmpy's runner sets no String parameters")
    if ref != "build" and not Path(ref).is_file():
        raise InputError(str(ref), "file", "no such file")
    if not (s["step"] > 0 and s["stop"] > s["step"]):
        raise InputError(str(path), "step and stop", f"need 0 < step < stop, got {s['step']}, {s['stop']}")
    with tempfile.TemporaryDirectory(prefix="cosim_ssp_") as tmp:
        ssp = build_ssp(Path(tmp) / "Mod0Rotor.ssp") if ref == "build" else Path(ref)
        if s["runner"] == "fmpy":
            result = _run_fmpy(ssp, s["stop"], s["step"], parameters)
        else:
            parameters = dict(parameters, **{f"{b}.recording": str(f) for b, f in recordings.items()})
            result = cosimulate(ssp, s["stop"], s["step"], scheme=s["scheme"], loop_iterations=s["loop_iterations"],
                                parameters=parameters, progress=progress)
    if out is not None:
        out = Path(out)
        result.save_csv(out)
    return CosimRun(name=name, ssp=ssp, runner=s["runner"], scheme=s["scheme"], step=s["step"], stop=s["stop"],
                    loop_iterations=s["loop_iterations"], result=result, table=out, recordings=recordings)


def _run_fmpy(ssp: Path, stop: float, step: float, parameters: dict) -> CosimResult:
    """fmpy's SSP runner, with the SSP's parameters.ssv and ``parameters`` applied (it ignores the bindings)."""
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet

    ps = ParameterSet(name="rotor")
    ps.parameters = [Parameter(name=k, type="Real", value=v)
                     for k, v in dict(read_parameters(ssp), **parameters).items()]
    res = simulate_ssp(str(ssp), stop_time=stop, step_size=step, parameter_set=ps)
    return CosimResult(t=np.asarray(res["time"], dtype=float),
                       signals={n: np.asarray(res[n], dtype=float) for n in res.dtype.names if n != "time"})
