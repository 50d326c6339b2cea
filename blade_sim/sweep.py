"""Stability sweeps over a scenario parameter, named and in the units of the scenario file, on any executor.

A sweep sets one scenario key at each value (the scenario file is re-validated with it, so a bad value gives the
usual one-line error), optionally trims theta_GS to constant power (``blade_sim.trim``), and computes the linear and
linearized Floquet exponents: of the isolated blade (``blade_sim.stability``), or of the rotor on its tower
(``blade_sim.rotor``) when the scenario has a ``[tower]`` table. Points run on a ``concurrent.futures`` executor:
a process pool over the machine's cores by default, or any other, e.g. a ``dask.distributed`` client's
``client.get_executor()`` for a cluster. Each point is a pure function of (scenario text, name, value), so the
results do not depend on where they ran.

Names (scenario units): V0_over_tip_speed, V0 (m/s), theta_GS_deg, inclination_deg, precone_deg, speed_rpm,
x_A_over_l, x_A (m), n_modes, shadow_amplitude (= tower_shadow.amplitude), shadow_half_width_deg, shear_exponent;
any other key as "table.key".
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import os
import sys
import time
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import InputError, NumericalError, read_toml
from .scenario import model_key

__all__ = ["SweepResult", "sweep", "parse_sweep", "scenario_with", "analyze_point", "analyze_points", "SWEEP_NAMES",
           "CROSSING_WARN"]

CROSSING_WARN = 0.05  # min |1 - Lambda| below which a point is flagged as near a per-rev crossing

# name -> (table, key, keys it replaces): the scenario key of that name, but for the tower shadow's
_KEYS = {"shadow_amplitude": "amplitude", "shadow_half_width_deg": "half_width_deg"}
_REPLACES = {"V0_over_tip_speed": ("V0",), "V0": ("V0_over_tip_speed",), "x_A_over_l": ("x_A",), "x_A": ("x_A_over_l",)}
SWEEP_NAMES = {name: (table, _KEYS.get(name, name), _REPLACES.get(name, ())) for table, names in (
    ("operating", ("V0_over_tip_speed", "V0", "theta_GS_deg", "inclination_deg")),
    ("rotor", ("precone_deg", "speed_rpm")),
    ("model", ("x_A_over_l", "x_A", "n_modes")),
    ("tower_shadow", ("shadow_amplitude", "shadow_half_width_deg")),
    ("wind", ("shear_exponent",))) for name in names}


def _locate(name: str):
    if name in SWEEP_NAMES:
        return SWEEP_NAMES[name]
    if name.count(".") == 1:
        t, k = name.split(".")
        return t, k, ()
    raise InputError("sweep", name, f"unknown parameter (one of {', '.join(SWEEP_NAMES)} or table.key)")


def scenario_with(text: str, source: str, name: str, value, data: dict | None = None):
    """The scenario of ``text`` with parameter ``name`` set to ``value`` (scenario units), validated. ``data``:
    the parsed ``text`` when the caller has it (copied, not changed)."""
    import copy

    from .scenario import scenario_from_dict

    data = tomllib.loads(text) if data is None else copy.deepcopy(data)
    table, key, drops = _locate(name)
    t = data.setdefault(table, {})
    if not isinstance(t, dict):
        raise InputError(source, table, "must be a table")
    for d in drops:
        t.pop(d, None)
    if key == "n_modes":
        value = int(round(value))
    t[key] = value
    return scenario_from_dict(data, source, text, Path(source).parent)


def _cache():
    """The models and rigid rotors of recent sweep points in this process (a few; forked workers inherit them)."""
    if len(_MODELS) > 16:
        _MODELS.clear()
    return _MODELS


_MODELS: dict = {}


def analyze_points(text: str, source: str, name: str, values, trimmed: bool = False, linearized: bool = True,
                   n_steps: int | None = None, _scenarios=None) -> list[dict]:
    """``analyze_point`` for several values in one task (one worker call): points that differ only in operating
    values share the model (its modes and modal matrices are built once). ``_scenarios``: the points' scenarios
    when the caller has validated them already (``sweep`` on its own process pool)."""
    models = _cache()
    scs = _scenarios if _scenarios is not None else [None] * len(values)
    return [analyze_point(text, source, name, v, trimmed, linearized, n_steps, _models=models, _scenario=sc)
            for v, sc in zip(values, scs)]


def analyze_point(text: str, source: str, name: str, value: float, trimmed: bool = False,
                  linearized: bool = True, n_steps: int | None = None, *, _models: dict | None = None,
                  _scenario=None) -> dict:
    """Stability of one sweep point as plain numbers (picklable; safe to run on any worker). n_steps: Magnus steps
    per revolution (``blade_sim.stability``; None: its default)."""
    from .model import build_model
    from .operating import operating_point, trim_scenario
    from .stability import stability

    sc = _scenario if _scenario is not None else scenario_with(text, source, name, float(value))
    row = {"value": float(value), "V0_over_tip_speed": sc.inputs.V0 / sc.turbine.tip_speed,
           "theta_GS_deg": math.degrees(sc.inputs.theta_GS), "speed_rpm": sc.turbine.Omega * 30.0 / math.pi,
           "system": "blade" if sc.tower is None else "rotor-tower", "trim": "untrimmed", "notes": []}
    key = model_key(sc) if _models is not None else None
    if trimmed:
        rotor = None
        if key is not None:  # the rigid rotor of the point's blade, precone and turbine
            rk = ("rigid", key)
            rotor = _models.get(rk)
            if rotor is None:
                from .rigid import RigidRotor

                rotor = _models[rk] = RigidRotor(sc.blade, sc.turbine)
        sc, tp = trim_scenario(sc, rotor)
        row["trim"] = tp.status
        row["max_power_kW"] = tp.max_power / 1e3
        if tp.status != "trimmed":
            row["notes"].append(f"untrimmable: at most {tp.max_power / 1e3:.1f} kW")
            return row
        row["theta_GS_deg"] = math.degrees(tp.theta_GS)
    model = _models.get(key) if key is not None else None
    if model is None:
        model = build_model(sc.blade, sc.options, sc.turbine)
        if key is not None:
            _models[key] = model
    inputs, pt = operating_point(sc, model)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            if sc.tower is None:
                st = stability(model, inputs, linearized=linearized, n_steps=n_steps)
            else:  # the rotor on its tower, its blades of the (cached) model
                from .rotor import rotor_of_scenario, rotor_stability

                st = rotor_stability(rotor_of_scenario(sc, model), linearized=linearized, n_steps=n_steps)
        except NumericalError as e:
            row["notes"].append(str(e))
            return row
    row["notes"] += [str(w.message) for w in caught]
    row["_floquet_linear"] = st.linear  # FloquetResults, for tracking branches along the sweep
    row["_floquet_linearized"] = st.linearized
    s = st.summary()
    row["zeta_linear"] = s["zeta_linear"]
    if linearized:
        row["zeta_linearized"] = s["zeta_linearized"]
    row["min_distance_to_one"] = s["min_distance_to_one"]
    if s["min_distance_to_one"] < CROSSING_WARN:
        row["notes"].append(f"near a per-rev crossing: min |1 - Lambda| = {s['min_distance_to_one']:.3g}")
    row["induction"] = pt.induction
    return row


@dataclass(frozen=True)
class SweepResult:
    """Rows (one dict per value, see analyze_point) of a sweep of ``name``; ``trimmed`` says how theta_GS was set."""

    name: str
    rows: tuple[dict, ...]
    trimmed: bool
    _tracks: dict = field(default_factory=dict, init=False, repr=False, compare=False)  # kind -> tracked(kind)

    def values(self) -> np.ndarray:
        return np.array([r["value"] for r in self.rows])

    def labels(self) -> list[str]:
        """The names of the tracked branches (``tracked``), in the groups' order."""
        _, tr = self.tracked("linear")
        if tr is None or tr.labels is None:
            return []
        present = set(tr.labels)
        names = tr.results[0].group_names or sorted(present)
        return [g for g in names if g in present]

    def tracked(self, kind: str = "linear"):
        """Branches followed by continuity (``blade_sim.floquet.track``) over the points that have results: (indices
        of those points, Track). The branches are named by their labels at the first of those points where every
        group labels as many branches (at the first point when there is none; where two modes couple strongly,
        e.g. a blade mode and the tower's, one label can name both at a point and the other none). A mode keeps its
        name through veerings, where point-by-point labels by participation can swap (strong flap-lag coupling at
        large pitch)."""
        if kind in self._tracks:
            return self._tracks[kind]
        from dataclasses import replace

        from .floquet import track

        idx = [i for i, r in enumerate(self.rows) if r.get("_floquet_" + kind) is not None]
        out = (idx, None)
        if idx:
            tr = track([self.rows[i]["_floquet_" + kind] for i in idx])
            for r in tr.results:
                if r.labels is not None and r.group_names:
                    counts = {g: r.labels.count(g) for g in r.group_names}
                    if min(counts.values()) > 0 and len(set(counts.values())) == 1:
                        tr = replace(tr, labels=r.labels)
                        break
            out = (idx, tr)
        self._tracks[kind] = out
        return out

    def zeta(self, label: str, kind: str = "linear", tracked: bool = True) -> np.ndarray:
        """zeta of mode ``label`` at every point (nan where none): the tracked branch by default."""
        out = np.full(len(self.rows), np.nan)
        if tracked:
            idx, tr = self.tracked(kind)
            if tr is not None and tr.labels is not None:
                cols = [j for j, lab in enumerate(tr.labels) if lab == label]
                if cols:
                    out[idx] = tr.zeta[:, cols].max(axis=1)
                    return out
        key = "zeta_" + kind
        return np.array([r.get(key, {}).get(label, np.nan) for r in self.rows])

    def public_rows(self) -> list[dict]:
        """Rows without the FloquetResult objects (for JSON), zeta values from the tracked branches."""
        labels = self.labels()
        tz = {(k, lab): self.zeta(lab, k) for k in ("linear", "linearized") for lab in labels}
        out = []
        for i, r in enumerate(self.rows):
            d = {k: v for k, v in r.items() if not k.startswith("_")}
            for k in ("linear", "linearized"):
                if "zeta_" + k in d:
                    d["zeta_" + k] = {lab: float(tz[(k, lab)][i]) for lab in labels}
            out.append(d)
        return out

    def save_csv(self, path) -> None:
        labels = self.labels()
        cols = ["value", "V0_over_tip_speed", "theta_GS_deg", "trim"] + [f"zeta_linear[{lab}]" for lab in labels] \
            + [f"zeta_linearized[{lab}]" for lab in labels] + ["min_distance_to_one", "notes"]
        zl = {lab: self.zeta(lab, "linear") for lab in labels}
        zn = {lab: self.zeta(lab, "linearized") for lab in labels}
        with open(path, "w") as f:
            f.write(",".join([self.name if c == "value" else c for c in cols]) + "\n")
            for i, r in enumerate(self.rows):
                vals = [r["value"], r["V0_over_tip_speed"], r["theta_GS_deg"], r["trim"]]
                vals += [float(zl[lab][i]) for lab in labels] + [float(zn[lab][i]) for lab in labels]
                vals += [r.get("min_distance_to_one", np.nan), '"' + "; ".join(r["notes"]).replace('"', "'") + '"']
                f.write(",".join(f"{v:.8g}" if isinstance(v, float) else str(v) for v in vals) + "\n")


MAX_POINTS = 10000  # points of one sweep: hours of Floquet analyses at most


def parse_sweep(spec: str, min_count: int = 1) -> tuple[str, np.ndarray]:
    """NAME=START:STOP:COUNT -> (name, values); COUNT at least ``min_count``."""
    try:
        name, rng = spec.split("=", 1)
        a, b, n = rng.split(":")
        start, stop, count = float(a), float(b), int(n)
    except ValueError:
        raise InputError("--sweep", spec, "must be NAME=START:STOP:COUNT, e.g. V0_over_tip_speed=0.05:0.4:8") from None
    if not (min_count <= count <= MAX_POINTS) or not (math.isfinite(start) and math.isfinite(stop)):
        raise InputError("--sweep", spec, f"COUNT must lie in [{min_count}, {MAX_POINTS}] and START, STOP be finite")
    try:
        _locate(name.strip())
    except InputError as e:
        raise InputError("--sweep", spec, e.rule) from None
    return name.strip(), np.linspace(start, stop, count)


def sweep(scenario_path, name: str, values, *, trimmed: bool = False, linearized: bool = True,
          executor: cf.Executor | None = None, progress: bool = True, n_steps: int | None = None,
          chunk: int | None = None, workers: int | None = None) -> SweepResult:
    """Stability at each value of ``name`` (scenario units) for the scenario file at ``scenario_path``: of the
    isolated blade, or of the rotor on its tower when the scenario has a ``[tower]`` table.

    executor: any ``concurrent.futures`` executor; the points go to it in chunks (``analyze_points``: a chunk
    shares its model), ``chunk`` points each (default: the points split evenly, four chunks per worker of a
    process pool, one point per task otherwise). None: the first points run here, timed (the second, or the first
    alone where workers are forked: its time, an upper bound, already says whether a pool pays); when the rest would
    take longer than twice a process pool's start-up (``POOL_STARTUP_FORK`` where workers are forked,
    ``POOL_STARTUP`` where they are spawned), they run on a process pool of ``workers`` processes (None: the
    machine's cores; 1: all here) in chunks of about 50 ms of work, otherwise here too. An exception (Ctrl-C's
    KeyboardInterrupt) cancels the points not started.
    n_steps: Magnus steps per revolution (``blade_sim.stability``, ``blade_sim.rotor``); progress: a bar on stderr
    when it is a terminal."""
    import multiprocessing

    parsed, text = read_toml(scenario_path)
    source = str(scenario_path)
    values = [float(v) for v in np.atleast_1d(values)]
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 1):
        raise InputError("sweep", "workers", f"must be an integer >= 1, got {workers!r}")
    # validate every point before starting workers: bad values fail at once, with their name
    scenarios = [scenario_with(text, source, name, v, parsed) for v in values]
    rows: list = [None] * len(values)
    show = progress and sys.stderr.isatty()
    state = {"done": 0}

    def tick(k):
        state["done"] += k
        if show:
            d = state["done"]
            sys.stderr.write(f"\rsweep {name}: {d}/{len(values)} [{'#' * (30 * d // len(values)):<30s}]")
            sys.stderr.flush()

    todo = list(range(len(values)))
    own = executor is None
    models = _cache()
    if own:  # the first points here; their time (with the first's model when shared) sets the plan
        cores = workers or os.cpu_count() or 1
        fork = multiprocessing.get_start_method() == "fork"
        startup = POOL_STARTUP_FORK if fork else POOL_STARTUP
        per_point, done = 0.0, 0
        for i in todo[:2]:
            t = time.perf_counter()
            rows[i] = analyze_point(text, source, name, values[i], trimmed, linearized, n_steps, _models=models,
                                    _scenario=scenarios[i])
            per_point = time.perf_counter() - t
            done += 1
            tick(1)
            rest = len(values) - done
            if fork and min(rest, cores) > 1 and per_point * rest > 2.0 * startup:
                break
        todo = todo[done:]
        n_workers = min(len(todo), cores)
        if n_workers > 1 and per_point * len(todo) > 2.0 * startup:
            executor = cf.ProcessPoolExecutor(max_workers=n_workers)
            # tasks of about 50 ms (the progress bar moves; a worker keeps its models from task to task), as many
            # for every worker, so that none is left with the last task alone
            tasks = n_workers * max(1, round(per_point * len(todo) / (0.05 * n_workers)))
            chunk = chunk or max(1, math.ceil(len(todo) / tasks))
        else:
            executor = SerialExecutor()
            chunk = 1
            for i in todo:  # here, sharing the first point's model
                rows[i] = analyze_point(text, source, name, values[i], trimmed, linearized, n_steps, _models=models,
                                        _scenario=scenarios[i])
                tick(1)
            todo = []
    finished = False
    try:
        if todo:
            if chunk is None:
                n = getattr(executor, "_max_workers", None)
                chunk = max(1, math.ceil(len(todo) / (4 * n))) if n else 1
            parts = [todo[k:k + chunk] for k in range(0, len(todo), chunk)]
            futs = {executor.submit(analyze_points, text, source, name, [values[i] for i in part], trimmed,
                                    linearized, n_steps, *(([scenarios[i] for i in part],) if own else ())): part
                    for part in parts}
            try:
                for f in cf.as_completed(futs):
                    for i, r in zip(futs[f], f.result()):
                        rows[i] = r
                    tick(len(futs[f]))
            except BaseException:
                for f in futs:
                    f.cancel()
                raise
        finished = True
    finally:
        if show:
            sys.stderr.write("\n")
        if own:
            executor.shutdown(wait=finished, cancel_futures=not finished)
    for r in rows:
        for n in r["notes"]:
            if n.startswith("near a per-rev crossing"):
                warnings.warn(f"{name} = {r['value']:g}: {n}", RuntimeWarning, stacklevel=2)
    return SweepResult(name=name, rows=tuple(rows), trimmed=trimmed)


POOL_STARTUP = 2.0  # s: start-up of a spawned process pool's workers (interpreter, numpy, scipy, numba cache), ~1-2 s
POOL_STARTUP_FORK = 0.05  # s: the same for forked workers (they inherit the loaded modules), measured 20-45 ms


class SerialExecutor(cf.Executor):
    """An executor that runs each call at once in this process."""

    def submit(self, fn, *args, **kwargs):
        f = cf.Future()
        try:
            f.set_result(fn(*args, **kwargs))
        except BaseException as e:  # noqa: BLE001 - handed to the caller through the future
            f.set_exception(e)
        return f
