"""The blade definition: spanwise structural and aerodynamic properties, and its TOML file (a ``[blade]`` table
and either ``[stations]`` arrays from root to tip or ``[uniform]`` scalars; SI units; the keys, their units and
meaning: docs/scenario.md, "Blade file"). Between stations every property is interpolated linearly.

``x_II`` (the tension-centre offset) must be zero everywhere, the paper's value: the equations of motion
(``blade_sim.model.kernel``) have no tension-centre terms (Eqs. 2, 3 and 5), so a nonzero value is refused (an
InputError naming the file and key, a ValueError for a Blade built in code).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError, read_toml

__all__ = ["Blade", "load_blade", "blade_from_dict", "uniform_blade", "BUILTIN_BLADES", "resolve_blade_path"]

_DATA = Path(__file__).parent / "data"
BUILTIN_BLADES = {"mod0": _DATA / "mod0.toml"}

_REQUIRED = ("mass", "EI_flap", "EI_lag", "GJ", "k_m", "chord", "twist_deg")
_OPTIONAL = ("k_m1", "x_A", "x_II")
# (rule, test) per station field; the rule text is what the error message says.
_POSITIVE = {"mass", "EI_flap", "EI_lag", "GJ", "k_m"}
_NONNEGATIVE = {"chord", "k_m1"}
_BLADE_KEYS = {"name", "hub_offset", "precone_deg", "description"}
X_II_RULE = ("must be 0: the equations of motion have no tension-centre offset terms (the paper's Eqs. 2, 3 and 5 "
             "with x_II = 0)")


def _nonzero_x_II(x_II) -> int | None:
    """The first station index where x_II is a nonzero number (NaN is left to the finiteness check), or None."""
    try:
        a = np.atleast_1d(np.asarray(x_II, dtype=float))
    except (TypeError, ValueError):
        return None  # not numbers: the array checks say so
    bad = np.abs(a) > 0.0
    return int(np.argmax(bad)) if bad.any() else None


@dataclass(frozen=True, eq=False)
class Blade:
    """A cantilevered blade, SI units (angles in rad).

    Attributes:
        name: label.
        r: stations along the undeformed elastic axis from the root, m, r[0] = 0, r[-1] = l.
        mass: mass per length, kg/m.
        EI_flap, EI_lag: bending stiffness out of and in the plane of rotation at zero pitch, N m^2
            (the paper's EI3 and EI2, principal axes of the section).
        GJ: torsional stiffness, N m^2.
        k_m: polar mass radius of gyration, m (k_m^2 = k_m1^2 + k_m2^2).
        k_m1: mass radius of gyration about the chord line, m (0 for the paper's thin plate).
        chord: m.  twist: built-in twist theta_G0, rad.
        x_A: aerodynamic centre ahead of the elastic axis, m.  x_II: tension centre ahead of it, m; must be 0
            (the equations of motion have no x_II terms; a nonzero value raises ValueError, see the module).
        hub_offset: e1, m.  precone: beta_p, rad.
        source: the file it came from, for messages.
    """

    name: str
    r: np.ndarray
    mass: np.ndarray
    EI_flap: np.ndarray
    EI_lag: np.ndarray
    GJ: np.ndarray
    k_m: np.ndarray
    k_m1: np.ndarray
    chord: np.ndarray
    twist: np.ndarray
    x_A: np.ndarray
    x_II: np.ndarray
    hub_offset: float = 0.0
    precone: float = 0.0
    source: str = "<blade>"

    FIELDS = ("mass", "EI_flap", "EI_lag", "GJ", "k_m", "k_m1", "chord", "twist", "x_A", "x_II")

    def __post_init__(self):
        k = _nonzero_x_II(self.x_II)
        if k is not None:
            raise ValueError(f"{self.source}: x_II[{k}] = {float(np.asarray(self.x_II)[k])!r}: {X_II_RULE}")

    @property
    def length(self) -> float:
        """Elastic length l, m."""
        return float(self.r[-1])

    @property
    def total_mass(self) -> float:
        """Mass of the elastic part, kg (exact for the linear interpolation)."""
        return float(np.trapezoid(self.mass, self.r))

    def at(self, x: np.ndarray) -> dict[str, np.ndarray]:
        """All properties interpolated linearly at positions x (m from the root)."""
        x = np.asarray(x, dtype=float)
        return {f: np.interp(x, self.r, getattr(self, f)) for f in self.FIELDS}

    def quadrature(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Composite Gauss-Legendre points and weights (m) over the station intervals, about n in all and at least
        2 per interval, so that the kinks of the linear interpolation fall on interval ends."""
        xs, ws = [], []
        for a, b in zip(self.r[:-1], self.r[1:]):
            k = max(2, int(round(n * (b - a) / self.length)))
            gx, gw = np.polynomial.legendre.leggauss(k)
            xs.append(a + 0.5 * (b - a) * (gx + 1))
            ws.append(0.5 * (b - a) * gw)
        return np.concatenate(xs), np.concatenate(ws)

    def with_(self, **changes) -> "Blade":
        """A copy with some attributes replaced (e.g. ``precone=np.radians(7)``), validated again."""
        from dataclasses import replace

        b = replace(self, **changes)
        if any(k in self.FIELDS or k == "r" for k in changes):
            _check_arrays(b)
        else:  # the station arrays are this (checked) blade's
            _check_scalars(b)
        return b

    def scaled(self, **factors: float) -> "Blade":
        """A copy with station fields multiplied by factors, e.g. ``scaled(EI_flap=1.1, chord=0.9)``."""
        changes = {}
        for k, f in factors.items():
            if k not in self.FIELDS:
                raise InputError(self.source, k, f"not a station field (one of {', '.join(self.FIELDS)})")
            changes[k] = getattr(self, k) * float(f)
        return self.with_(**changes)


def _check_arrays(b: Blade) -> None:
    src = b.source
    n = len(b.r)
    if n < 2:
        raise InputError(src, "stations.r", "needs at least 2 stations (root and tip)")
    if not np.all(np.isfinite(b.r)):
        k = int(np.argmax(~np.isfinite(b.r)))
        raise InputError(src, f"stations.r[{k}]", f"must be a finite number, got {float(b.r[k])!r}")
    if b.r[0] != 0.0:
        raise InputError(src, "stations.r[0]", f"must be 0 (the root), got {float(b.r[0])!r}")
    d = np.diff(b.r)
    if np.any(d <= 0):
        k = int(np.argmax(d <= 0)) + 1
        raise InputError(src, f"stations.r[{k}]",
                         f"stations must be strictly increasing, got {float(b.r[k - 1])!r} then {float(b.r[k])!r}")
    for f in Blade.FIELDS:
        a = getattr(b, f)
        if a.shape != (n,):
            raise InputError(src, f"stations.{f}", f"must have {n} values, one per station in r, got {a.size}")
        if not np.all(np.isfinite(a)):
            k = int(np.argmax(~np.isfinite(a)))
            raise InputError(src, f"stations.{f}[{k}]", "must be a finite number")
        if f in _POSITIVE and np.any(a <= 0):
            k = int(np.argmax(a <= 0))
            raise InputError(src, f"stations.{f}[{k}]", f"must be > 0, got {float(a[k])!r}")
        if f in _NONNEGATIVE and np.any(a < 0):
            k = int(np.argmax(a < 0))
            raise InputError(src, f"stations.{f}[{k}]", f"must be >= 0, got {float(a[k])!r}")
    if np.any(b.k_m1 >= b.k_m):
        k = int(np.argmax(b.k_m1 >= b.k_m))
        raise InputError(src, f"stations.k_m1[{k}]", f"must be < k_m ({float(b.k_m[k])!r}), got {float(b.k_m1[k])!r}")
    if np.any(np.abs(b.twist) > math.radians(90.0)):
        k = int(np.argmax(np.abs(b.twist) > math.radians(90.0)))
        raise InputError(src, f"stations.twist_deg[{k}]",
                         f"must lie in [-90, 90] deg, got {math.degrees(float(b.twist[k]))!r}")
    _check_scalars(b)


def _check_scalars(b: Blade) -> None:
    src = b.source
    if not (math.isfinite(b.hub_offset) and b.hub_offset >= 0.0):
        raise InputError(src, "blade.hub_offset", f"must be a finite number >= 0 m, got {b.hub_offset!r}")
    if not (math.isfinite(b.precone) and abs(b.precone) <= math.radians(30.0)):
        raise InputError(src, "blade.precone_deg", f"must lie in [-30, 30] deg, got {math.degrees(b.precone)!r}")


def _number(src: str, field: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(src, field, f"must be a number, got {type(v).__name__} {repr(v)[:80]}")
    return float(v)


def _numbers(src: str, field: str, v) -> np.ndarray:
    if not isinstance(v, list):
        raise InputError(src, field, f"must be a list of numbers, got {type(v).__name__} {repr(v)[:80]}")
    return np.array([_number(src, f"{field}[{i}]", x) for i, x in enumerate(v)], dtype=float)


def _check_keys(src: str, table: str, got: dict, allowed: set[str]) -> None:
    unknown = sorted(set(got) - allowed)
    if unknown:
        raise InputError(src, f"{table}.{unknown[0]}" if table else unknown[0],
                         f"unknown key (allowed: {', '.join(sorted(allowed))})")


def blade_from_dict(data: dict, source: str = "<blade>") -> Blade:
    """Build and validate a Blade from the parsed TOML of a blade file (see the module docstring)."""
    src = source
    _check_keys(src, "", data, {"blade", "stations", "uniform"})
    head = data.get("blade")
    if not isinstance(head, dict):
        raise InputError(src, "blade", "missing table [blade]")
    _check_keys(src, "blade", head, _BLADE_KEYS)
    name = head.get("name", Path(src).stem)
    if not isinstance(name, str):
        raise InputError(src, "blade.name", f"must be a string, got {type(name).__name__}")
    hub_offset = _number(src, "blade.hub_offset", head.get("hub_offset", 0.0))
    precone = math.radians(_number(src, "blade.precone_deg", head.get("precone_deg", 0.0)))

    if ("stations" in data) == ("uniform" in data):
        raise InputError(src, "stations", "give exactly one of the tables [stations] or [uniform]")
    if "stations" in data:
        st = _table(src, data, "stations", "r")
        r = _numbers(src, "stations.r", st["r"])
        vals = {k: _numbers(src, f"stations.{k}", st[k]) for k in _REQUIRED}
        for k in _OPTIONAL:
            vals[k] = _numbers(src, f"stations.{k}", st[k]) if k in st else np.zeros_like(r)
    else:
        un = _table(src, data, "uniform", "length")
        length = _number(src, "uniform.length", un["length"])
        if not (math.isfinite(length) and length > 0):
            raise InputError(src, "uniform.length", f"must be > 0 m, got {length!r}")
        r = np.array([0.0, length])
        vals = {}
        for k in (*_REQUIRED, *_OPTIONAL):
            v = _number(src, f"uniform.{k}", un.get(k, 0.0))
            vals[k] = np.full(2, v)
        # messages for the short form name its own table
        try:
            b = _assemble(name, r, vals, hub_offset, precone, src)
        except InputError as e:
            raise InputError(src, e.field.replace("stations.", "uniform.").split("[")[0], e.rule) from None
        _check_ranges(b, "uniform")
        return b
    if len(r) > MAX_STATIONS:
        raise InputError(src, "stations.r", f"has {len(r)} stations, more than the {MAX_STATIONS} allowed")
    b = _assemble(name, r, vals, hub_offset, precone, src)
    _check_ranges(b, "stations")
    return b


def _table(src, data: dict, name: str, first: str) -> dict:
    """The section table ``name`` of a blade file ([stations] or [uniform]), its keys checked: ``first`` (r or
    length) and the required properties present, nothing unknown."""
    t = data[name]
    if not isinstance(t, dict):
        raise InputError(src, name, "must be a table")
    _check_keys(src, name, t, {first, *_REQUIRED, *_OPTIONAL})
    for k in (first, *_REQUIRED):
        if k not in t:
            raise InputError(src, f"{name}.{k}", "missing required field")
    return t


# the ranges a blade file's values must lie in (SI): far beyond any real blade (Mod-0: 17.8 m, 26-77 kg/m, EI_flap
# 2e6-6e7 N m^2; a 120 m blade: about 1e3 kg/m, 1e11 N m^2 at its root), so that a typing error is caught and every
# value stays where the model's numbers are meaningful and finite
MAX_STATIONS = 500
RANGES = {"length": (0.1, 300.0, "m"), "hub_offset": (0.0, 100.0, "m"), "mass": (1e-3, 1e5, "kg/m"),
          "EI_flap": (1e-3, 1e13, "N m^2"), "EI_lag": (1e-3, 1e13, "N m^2"), "GJ": (1e-3, 1e13, "N m^2"),
          "k_m": (1e-6, 50.0, "m"), "k_m1": (0.0, 50.0, "m"), "chord": (0.0, 50.0, "m"), "x_A": (-50.0, 50.0, "m")}


def _check_ranges(b: Blade, table: str) -> None:
    src = b.source
    if len(b.r) > MAX_STATIONS:
        raise InputError(src, f"{table}.r", f"has {len(b.r)} stations, more than the {MAX_STATIONS} allowed")
    for key, v in (("length", b.length), ("hub_offset", b.hub_offset)):
        lo, hi, unit = RANGES[key]
        if not lo <= v <= hi:
            field = "blade.hub_offset" if key == "hub_offset" else f"{table}." + ("length" if table == "uniform"
                                                                                    else f"r[{len(b.r) - 1}]")
            raise InputError(src, field, f"{key} must lie in [{lo:g}, {hi:g}] {unit}, got {float(v)!r}")
    for key, (lo, hi, unit) in RANGES.items():
        if key in ("length", "hub_offset"):
            continue
        a = np.asarray(getattr(b, key), dtype=float)
        bad = np.flatnonzero((a < lo) | (a > hi))
        if len(bad):
            k = int(bad[0])
            field = f"uniform.{key}" if table == "uniform" else f"stations.{key}[{k}]"
            raise InputError(src, field, f"must lie in [{lo:g}, {hi:g}] {unit}, got {float(a[k])!r}")


def _assemble(name, r, vals, hub_offset, precone, src) -> Blade:
    k = _nonzero_x_II(vals["x_II"])
    if k is not None:  # a file's error names it (the Blade itself would raise a plain ValueError)
        raise InputError(src, f"stations.x_II[{k}]", f"{X_II_RULE}, got {float(vals['x_II'][k])!r}")
    twist = np.radians(vals.pop("twist_deg"))
    b = Blade(name=name, r=r, twist=twist, hub_offset=hub_offset, precone=precone, source=src, **vals)
    _check_arrays(b)
    return b


def resolve_blade_path(ref: str, relative_to: Path | None = None) -> Path:
    """A blade reference: ``builtin:NAME`` (see BUILTIN_BLADES) or a path, relative to ``relative_to``."""
    if ref.startswith("builtin:"):
        key = ref.split(":", 1)[1]
        if key not in BUILTIN_BLADES:
            raise InputError(ref, "blade", f"unknown built-in blade (known: {', '.join(BUILTIN_BLADES)})")
        return BUILTIN_BLADES[key]
    p = Path(ref)
    if not p.is_absolute() and relative_to is not None:
        p = relative_to / p
    return p


def load_blade(path: str | Path) -> Blade:
    """Read and validate a blade file (TOML). Raises InputError naming the file, field and rule.

    A file read before and unchanged since (same size and modification time) gives the same (immutable) Blade
    again without parsing: sweeps read one blade file for every point."""
    key = None
    try:
        st = Path(path).stat()
        key = (str(path), st.st_size, st.st_mtime_ns)
    except OSError:
        pass  # read_toml reports it
    if key is not None and key in _BLADES:
        return _BLADES[key]
    data, _ = read_toml(path)
    blade = blade_from_dict(data, str(path))
    if key is not None:
        if len(_BLADES) > 32:
            _BLADES.clear()
        _BLADES[key] = blade
    return blade


_BLADES: dict = {}  # (path as given, size, mtime) -> Blade, see load_blade


def uniform_blade(length: float, mass: float, EI_flap: float, EI_lag: float | None = None, GJ: float = 1.0,
                  k_m: float = 0.01, chord: float = 0.0, twist: float = 0.0, hub_offset: float = 0.0,
                  precone: float = 0.0, k_m1: float = 0.0, x_A: float = 0.0, x_II: float = 0.0,
                  name: str = "uniform") -> Blade:
    """A uniform blade in SI units (angles in rad), the short form in code."""
    f2 = lambda v: np.full(2, float(v))  # noqa: E731
    b = Blade(name=name, r=np.array([0.0, float(length)]), mass=f2(mass), EI_flap=f2(EI_flap),
              EI_lag=f2(EI_flap if EI_lag is None else EI_lag), GJ=f2(GJ), k_m=f2(k_m), k_m1=f2(k_m1),
              chord=f2(chord), twist=f2(twist), x_A=f2(x_A), x_II=f2(x_II), hub_offset=float(hub_offset),
              precone=float(precone), source=name)
    _check_arrays(b)
    return b
