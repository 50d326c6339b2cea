"""The blade-sim MCAP recording, format 3 (specified in docs/recording.md): its topics, the fields of a ``/sample``
message (name, unit, meaning) and their ROS 1 message definition, and the metadata records that make a file
self-contained. One definition for the writer (``viewers.mcap_sink``) and the reader (``viewers.mcap_reader``)."""

from __future__ import annotations

import json

import numpy as np

from blade_sim.model.signals import INPUTS, OUTPUTS, STATE_DOFS
from blade_sim.sinks import RunInfo

__all__ = ["FORMAT_VERSION", "FORMAT", "SAMPLE_TOPIC", "SCENE_TOPIC", "SAMPLE_SCHEMA", "METADATA_NAMES",
           "sample_fields", "sample_schema", "schema_field_names", "info_metadata", "info_from_metadata"]

FORMAT_VERSION = "3"
FORMAT = f"blade-sim-mcap {FORMAT_VERSION}"  # the value of versions["format"]
SAMPLE_TOPIC = "/sample"
SCENE_TOPIC = "/blade_scene"
SAMPLE_SCHEMA = "blade_sim/Sample"
METADATA_NAMES = ("scenario", "blade", "versions", "run_info")
_DOF = {"g": ("1", "flap: tip flap deflection / l"), "h": ("1", "lag: tip lag deflection / l"),
        "f": ("rad", "torsion: tip elastic twist")}
_STR = ("scenario_name", "scenario_text", "blade_text")
_NAMES = ("output_names", "output_units", "state_names", "input_names", "input_units")
_FLOATS = ("length", "hub_offset", "precone", "hub_height", "Omega")
_ARRAYS = ("xbar", "flap", "lag", "torsion")
assert set(_DOF) == set(STATE_DOFS)


def sample_fields(info: RunInfo) -> tuple[tuple[str, str, str], ...]:
    """(name, unit, meaning) of the float64 fields of a ``/sample`` message, in order: t, psi, the outputs, the
    inputs, the modal state (6N: g, h, f coordinates of mode k, then their derivatives d/dpsi)."""
    desc = {s.name: s.description for s in OUTPUTS + INPUTS}
    fields = [("t", "s", "simulated time"), ("psi", "rad", "azimuth, unwrapped (0: blade pointing down)")]
    fields += [(n, u, desc.get(n, n)) for n, u in zip(info.output_names, info.output_units)]
    fields += [(n, u, desc.get(n, n)) for n, u in zip(info.input_names, info.input_units)]
    for name in info.state_names:
        base = name.removesuffix("_dot")
        unit, what = _DOF[base[0]]
        if name.endswith("_dot"):
            fields.append((name, f"{unit} per rad of azimuth", f"d({base})/dpsi"))
        else:
            fields.append((name, unit, f"modal coordinate of {what}, mode {base[1:]}"))
    return tuple(fields)


def sample_schema(fields) -> str:
    """The ROS 1 message definition (``ros1msg``) of ``/sample``: one ``float64`` per field, unit and meaning as
    its comment."""
    head = [f"# {SAMPLE_SCHEMA}: one output sample of a blade-sim run (recording format {FORMAT_VERSION}).",
            "# Every field is a float64 in SI units (angles in rad); the unit is in brackets."]
    return "\n".join(head + [f"float64 {n}  # [{u}] {m}" for n, u, m in fields]) + "\n"


def schema_field_names(text: str) -> list[str]:
    """The field names of a ``sample_schema`` text, in order (ValueError for a field that is not float64)."""
    names = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            typ, _, name = line.partition(" ")
            if typ != "float64" or not name.strip().isidentifier():
                raise ValueError(f"field {line!r} is not 'float64 NAME'")
            names.append(name.strip())
    return names


def info_metadata(info: RunInfo) -> dict:
    """The ``run_info`` metadata record: every RunInfo field as a string (floats as repr, the rest as JSON)."""
    d = {k: str(getattr(info, k)) for k in _STR}
    d["versions"] = json.dumps(dict(info.versions), default=str)
    d.update({k: json.dumps([str(x) for x in getattr(info, k)]) for k in _NAMES})
    d.update({k: repr(float(getattr(info, k))) for k in _FLOATS})
    d["n_modes"] = str(int(info.n_modes))
    d["extra"] = json.dumps(dict(info.extra), default=str)
    d.update({k: json.dumps(np.asarray(getattr(info, k), dtype=float).tolist()) for k in _ARRAYS})
    d["format_version"] = FORMAT_VERSION
    return d


def info_from_metadata(d: dict) -> RunInfo:
    """The RunInfo of a ``run_info`` record (KeyError, ValueError or TypeError when it is incomplete)."""
    N = int(d["n_modes"])
    arrays = {k: np.asarray(json.loads(d[k]), dtype=float) for k in _ARRAYS}
    for k in _ARRAYS[1:]:
        arrays[k] = arrays[k].reshape(N, -1)
    return RunInfo(**{k: d[k] for k in _STR}, versions=json.loads(d["versions"]),
                   **{k: tuple(json.loads(d[k])) for k in _NAMES}, **{k: float(d[k]) for k in _FLOATS},
                   n_modes=N, **arrays, extra=json.loads(d.get("extra", "{}")))
