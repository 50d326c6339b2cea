"""Scenario files (TOML): the blade, the rotor, the model, the operating point, the wind and the run.

Every key is optional except ``blade``; units are SI, angles in degrees where the key says ``_deg``. Nothing in a
scenario is executed (TOML data only); unknown keys, wrong types and out-of-range values are errors naming the
file, the key and the allowed range (the ranges of the model's inputs are those of ``blade_sim.model.signals``). A
blade path is resolved relative to the scenario file. Every key, its unit, default and range: ``docs/scenario.md``;
the default scenario: ``scenarios/mod0_rated.toml``.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .blade import Blade, blade_from_dict, load_blade, resolve_blade_path
from .constants import PAPER, TurbineConstants
from .errors import InputError, read_toml
from .integrators import METHODS
from .model import Gust, Inputs, ModelOptions
from .model.signals import signal
from .tower import TOWER_KEYS, Tower, check_value

__all__ = ["Scenario", "load_scenario", "load_blade_or_scenario", "scenario_from_dict", "scenario_toml",
           "scenario_name", "plain_stem", "model_key"]

MAX_SAMPLES = 5_000_000  # output samples of a run: its table then takes at most 0.84 GB
MAX_SUBSTEPS = 2_000_000_000  # integrator steps of a run: hours at most

_SCHEMA = {
    "": {"blade", "name", "description", "rotor", "model", "operating", "wind", "tower_shadow", "gusts",
         "simulation", "tower"},
    "rotor": {"speed_rpm", "precone_deg", "blades"},
    "tower": set(TOWER_KEYS),
    "model": {"n_modes", "x_A_over_l", "x_A", "damping", "gravity", "aero", "linear", "n_aero", "pitch_rate_terms"},
    "operating": {"V0_over_tip_speed", "V0", "theta_GS_deg", "inclination_deg", "induced"},
    "wind": {"shear_exponent", "shear_form", "hub_height"},
    "tower_shadow": {"amplitude", "half_width_deg"},
    "gusts": {"amplitude", "frequency_hz", "frequency_per_rev", "phase_deg", "direction"},
    "simulation": {"revolutions", "duration_s", "output_per_rev", "output_dt", "max_substep_deg", "initial", "method"},
}


@dataclass(frozen=True, eq=False)
class Scenario:
    """A validated scenario, SI inside (rad, m/s, s)."""

    name: str
    source: str
    text: str
    blade: Blade
    turbine: TurbineConstants
    options: ModelOptions
    inputs: Inputs
    induced: str
    linear: bool
    duration: float
    output_dt: float
    max_substep: float
    initial: str
    method: str = "etd"
    tower: Tower | None = None  # the [tower] table: the rotor on its tower (``blade_sim.rotor``)

    @property
    def n_blades(self) -> int:
        return self.turbine.n_blades

    @property
    def rotor_speed(self) -> float:
        return self.turbine.Omega

    def with_(self, **changes) -> "Scenario":
        return replace(self, **changes)


class _Reader:
    def __init__(self, src: str, data: dict):
        self.src = src
        self.data = data

    def table(self, key: str) -> dict:
        t = self.data.get(key, {})
        if not isinstance(t, dict):
            raise InputError(self.src, key, "must be a table")
        self.keys(key, t)
        return t

    def keys(self, key: str, t: dict, allowed_key: str | None = None) -> None:
        allowed = _SCHEMA[allowed_key if allowed_key is not None else key]
        unknown = sorted(set(t) - allowed)
        if unknown:
            name = f"{key}.{unknown[0]}" if key else unknown[0]
            raise InputError(self.src, name, f"unknown key (allowed: {', '.join(sorted(allowed))})")

    def num(self, t: dict, table: str, key: str, default, lo: float, hi: float, unit: str,
            open_lo: bool = False) -> float:
        v = t.get(key, default)
        field = f"{table}.{key}" if table else key
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise InputError(self.src, field, f"must be a finite number ({unit}), got {v!r}")
        if not ((lo < v if open_lo else lo <= v) and v <= hi):
            br = "(" if open_lo else "["
            raise InputError(self.src, field, f"must lie in {br}{lo:g}, {hi:g}] {unit}, got {v!r}")
        return float(v)

    def signal(self, t: dict, table: str, key: str, name: str, default, deg: bool = False) -> float:
        """A value of the model input ``name`` (SI; the key in degrees when ``deg``) within its range (``INPUTS``)."""
        s = signal(name)
        f = math.degrees if deg else float
        v = self.num(t, table, key, default, f(s.low), f(s.high), "deg" if deg else s.unit)
        return math.radians(v) if deg else v

    def flag(self, t: dict, table: str, key: str, default: bool) -> bool:
        v = t.get(key, default)
        if not isinstance(v, bool):
            raise InputError(self.src, f"{table}.{key}", f"must be true or false, got {v!r}")
        return v

    def choice(self, t: dict, table: str, key: str, default: str, allowed: tuple[str, ...]) -> str:
        v = t.get(key, default)
        if v not in allowed:
            raise InputError(self.src, f"{table}.{key}", f"must be one of {', '.join(map(repr, allowed))}, got {v!r}")
        return v

    def integer(self, t: dict, table: str, key: str, default: int, lo: int, hi: int) -> int:
        v = t.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or not (lo <= v <= hi):
            raise InputError(self.src, f"{table}.{key}", f"must be an integer in [{lo}, {hi}], got {v!r}")
        return v

    def one_of(self, t: dict, table: str, a: str, b: str) -> str | None:
        if a in t and b in t:
            raise InputError(self.src, f"{table}.{b}", f"give either {a} or {b}, not both")
        return a if a in t else (b if b in t else None)


def scenario_from_dict(data: dict, source: str = "<scenario>", text: str = "", base: Path | None = None) -> Scenario:
    """Validate the parsed TOML of a scenario (see the module docstring)."""
    rd = _Reader(source, data)
    rd.keys("", data)
    ref = data.get("blade")
    if not isinstance(ref, str):
        raise InputError(source, "blade", "missing or not a string: a blade file path or builtin:mod0")
    blade = load_blade(resolve_blade_path(ref, base))
    name = scenario_name(data, source)

    rotor = rd.table("rotor")
    rpm = rd.num(rotor, "rotor", "speed_rpm", PAPER.Omega * 30 / math.pi, 1.0, 200.0, "rpm")
    if "precone_deg" in rotor:
        blade = blade.with_(precone=math.radians(rd.num(rotor, "rotor", "precone_deg", 0.0, -30.0, 30.0, "deg")))
    blades = rd.integer(rotor, "rotor", "blades", PAPER.n_blades, 1, 100)
    turbine = replace(PAPER, Omega=rpm * math.pi / 30, n_blades=blades)

    model = rd.table("model")
    n_modes = rd.integer(model, "model", "n_modes", 1, 1, 10)
    xa_key = rd.one_of(model, "model", "x_A_over_l", "x_A")
    x_A = None
    if xa_key == "x_A_over_l":
        x_A = rd.num(model, "model", "x_A_over_l", 0.0, -0.1, 0.1, "(fraction of l)") * blade.length
    elif xa_key == "x_A":
        x_A = rd.num(model, "model", "x_A", 0.0, -0.1 * blade.length, 0.1 * blade.length, "m")
    damping = model.get("damping", [0.0, 0.0, 0.0])
    if not (isinstance(damping, list) and len(damping) == 3):
        raise InputError(source, "model.damping", f"must be a list of 3 damping ratios (flap, lag, torsion), "
                         f"got {damping!r}")
    damping = tuple(rd.num({f"damping[{i}]": d}, "model", f"damping[{i}]", 0.0, 0.0, 1.0, "damping ratio")
                    for i, d in enumerate(damping))
    gravity = rd.flag(model, "model", "gravity", True)
    aero = rd.flag(model, "model", "aero", True)
    linear = rd.flag(model, "model", "linear", False)
    n_aero = rd.integer(model, "model", "n_aero", 20, 4, 400)
    pitch_rate_terms = rd.flag(model, "model", "pitch_rate_terms", False)

    op = rd.table("operating")
    v_key = rd.one_of(op, "operating", "V0_over_tip_speed", "V0")
    if v_key == "V0":
        V0 = rd.signal(op, "operating", "V0", "V0", 0.0)
    else:
        V0 = rd.num(op, "operating", "V0_over_tip_speed", 0.10, 0.0, signal("V0").high / turbine.tip_speed,
                    "(V0 / (Omega R))") * turbine.tip_speed
    theta = rd.signal(op, "operating", "theta_GS_deg", "theta_GS", 0.0, deg=True)
    incl = rd.signal(op, "operating", "inclination_deg", "inclination", 0.0, deg=True)
    induced = rd.choice(op, "operating", "induced", "momentum", ("momentum", "none"))

    wind = rd.table("wind")
    alpha = rd.signal(wind, "wind", "shear_exponent", "shear_exponent", PAPER.shear_exponent)
    shear_form = rd.choice(wind, "wind", "shear_form", "taylor", ("taylor", "exact"))
    H_default = blade.length / PAPER.l_over_H
    H = rd.num(wind, "wind", "hub_height", H_default, 1.05 * (blade.hub_offset + blade.length), 500.0, "m")

    ts = rd.table("tower_shadow")
    A = rd.num(ts, "tower_shadow", "amplitude", 0.0, 0.0, 1.0, "")
    psi_w = math.radians(rd.num(ts, "tower_shadow", "half_width_deg", 15.0, 0.5, 90.0, "deg"))

    gusts_raw = data.get("gusts", [])
    if not isinstance(gusts_raw, list):
        raise InputError(source, "gusts", "must be an array of tables [[gusts]]")
    gusts = []
    for i, g in enumerate(gusts_raw):
        tbl = f"gusts[{i}]"
        if not isinstance(g, dict):
            raise InputError(source, tbl, "must be a table")
        rd.keys(tbl, g, "gusts")
        amp = rd.num(g, tbl, "amplitude", None, -30.0, 30.0, "m/s")
        f_key = rd.one_of(g, tbl, "frequency_hz", "frequency_per_rev")
        if f_key is None:
            raise InputError(source, f"{tbl}.frequency_hz", "missing: give frequency_hz or frequency_per_rev")
        if f_key == "frequency_hz":
            om = 2 * math.pi * rd.num(g, tbl, "frequency_hz", 0.0, 0.0, 50.0, "Hz")
        else:
            om = turbine.Omega * rd.num(g, tbl, "frequency_per_rev", 0.0, 0.0, 100.0, "per rev")
        ph = math.radians(rd.num(g, tbl, "phase_deg", 0.0, -360.0, 360.0, "deg"))
        d = g.get("direction", [0.0, 0.0, 1.0])
        if not (isinstance(d, list) and len(d) == 3 and all(isinstance(c, (int, float)) and not isinstance(c, bool)
                                                             for c in d)) or not any(d):
            raise InputError(source, f"{tbl}.direction", f"must be a nonzero list of 3 numbers (X, Y, Z), got {d!r}")
        gusts.append(Gust(amplitude=amp, frequency=om, phase=ph, direction=tuple(float(c) for c in d)))

    sim = rd.table("simulation")
    T = 2 * math.pi / turbine.Omega
    d_key = rd.one_of(sim, "simulation", "revolutions", "duration_s")
    if d_key == "duration_s":
        duration = rd.num(sim, "simulation", "duration_s", 0.0, 0.0, 1e5, "s", open_lo=True)
    else:
        duration = T * rd.num(sim, "simulation", "revolutions", 10.0, 0.0, 1e5, "rev", open_lo=True)
    o_key = rd.one_of(sim, "simulation", "output_per_rev", "output_dt")
    if o_key == "output_dt":
        output_dt = rd.num(sim, "simulation", "output_dt", 0.0, 0.0, duration, "s", open_lo=True)
    else:
        output_dt = T / rd.integer(sim, "simulation", "output_per_rev", 360, 1, 36000)
    if duration / output_dt > MAX_SAMPLES + 0.5:
        raise InputError(source, f"simulation.{o_key}", f"gives {duration / output_dt:.3g} output samples over the "
                         f"run, more than the {MAX_SAMPLES:g} allowed (a table of {MAX_SAMPLES * 21 * 8 / 1e9:.1f} GB)")
    max_sub = math.radians(rd.num(sim, "simulation", "max_substep_deg", 1.0, 1e-3, 10.0, "deg"))
    if duration * turbine.Omega / max_sub > MAX_SUBSTEPS:
        raise InputError(source, "simulation.max_substep_deg", f"gives {duration * turbine.Omega / max_sub:.3g} "
                         f"substeps over the run, more than the {MAX_SUBSTEPS:g} allowed")
    initial = rd.choice(sim, "simulation", "initial", "periodic", ("periodic", "rest"))
    method = rd.choice(sim, "simulation", "method", "etd", METHODS)

    tower = None
    if "tower" in data:
        tw = rd.table("tower")
        for key in TOWER_KEYS:
            if key not in tw:
                raise InputError(source, f"tower.{key}", "missing: a [tower] table gives all of "
                                 f"{', '.join(TOWER_KEYS)} (the Tower FMU's parameters)")
        tower = Tower(**{key: check_value(source, f"tower.{key}", tw[key]) for key in TOWER_KEYS})

    options = ModelOptions(n_modes=n_modes, precone=blade.precone, x_A=x_A, hub_height=H, shear_form=shear_form,
                           shadow_amplitude=A, shadow_half_width=psi_w, gusts=tuple(gusts), damping=damping,
                           gravity=gravity, aero=aero, n_aero=n_aero, pitch_rate_terms=pitch_rate_terms)
    inputs = Inputs(V0=V0, shear_exponent=alpha, inclination=incl, theta_GS=theta)
    return Scenario(name=name, source=source, text=text, blade=blade, turbine=turbine, options=options,
                    inputs=inputs, induced=induced, linear=linear, duration=duration, output_dt=output_dt,
                    max_substep=max_sub, initial=initial, method=method, tower=tower)


_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}")


def plain_stem(text: str) -> str:
    """``text`` as a plain file stem: other characters as ``_``, at most 100, no leading ``.`` or ``-``."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", text)[:100].lstrip(".-") or "scenario"


def scenario_name(data: dict, source: str) -> str:
    """The scenario's ``name``: the stem of its output files, so a plain one (letters, digits, ``_-.``, not starting
    with ``.`` or ``-``, at most 100 characters); without the key, the file's stem with other characters as ``_``."""
    if "name" not in data:
        return plain_stem(Path(source).stem)
    name = data["name"]
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise InputError(source, "name", "must be a plain file stem: 1 to 100 letters, digits, '_', '-' or '.', not "
                         f"starting with '.' or '-' (it names the output files), got {str(name)[:120]!r}")
    return name


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file; its blade path is resolved relative to the scenario file."""
    p = Path(path)
    data, text = read_toml(p)
    return scenario_from_dict(data, str(path), text, p.parent)


def load_blade_or_scenario(path: str | Path) -> Scenario:
    """A scenario from a scenario file, or the default scenario around a blade file (40 rpm, its precone)."""
    p = Path(path)
    data, text = read_toml(p)
    if isinstance(data.get("blade"), dict):
        blade = blade_from_dict(data, str(path))
        return Scenario(name=plain_stem(blade.name), source=str(path), text=text, blade=blade, turbine=PAPER,
                        options=ModelOptions(precone=blade.precone), inputs=Inputs(), induced="momentum",
                        linear=False, duration=2 * math.pi / PAPER.Omega, output_dt=2 * math.pi / PAPER.Omega / 360,
                        max_substep=math.radians(1.0), initial="rest")
    return scenario_from_dict(data, str(path), text, p.parent)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v) if isinstance(v, int) else repr(float(v))
    if isinstance(v, str):  # a TOML basic string: JSON's escapes are TOML's, and DEL must be escaped too
        return json.dumps(v, ensure_ascii=False).replace("\x7f", "\\u007f")
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def scenario_toml(data: dict) -> str:
    """The TOML text of scenario data (as parsed from a scenario file): top-level values, tables, arrays of tables.
    Floats are written with repr, so the text reads back to the same numbers."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, (dict, list)) or
             (isinstance(v, list) and not (v and isinstance(v[0], dict)))]
    for k, v in data.items():
        if isinstance(v, dict):
            lines += ["", f"[{k}]"] + [f"{kk} = {_toml_value(vv)}" for kk, vv in v.items()]
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                lines += ["", f"[[{k}]]"] + [f"{kk} = {_toml_value(vv)}" for kk, vv in item.items()]
    return "\n".join(lines) + "\n"


def model_key(sc) -> str:
    """What the equations of a scenario depend on besides its operating values, as a digest: the blade's station
    data and scalars, the model options and the turbine constants (a V0, pitch or inclination sweep shares one
    model)."""
    import hashlib

    b = sc.blade
    h = hashlib.blake2b(digest_size=16)
    for f in ("r",) + tuple(b.FIELDS):
        h.update(np.ascontiguousarray(getattr(b, f), dtype=float).tobytes())
    h.update(repr((b.hub_offset, b.precone, sc.options, sc.turbine)).encode())
    return h.hexdigest()
