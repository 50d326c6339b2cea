"""The one interface through which a run streams its samples to recorders (rerun, MCAP: ``viewers/``).

The library imports no recorder. A sink gets, once, a ``RunInfo`` (everything needed to make a recording
self-contained and to draw the blade), then batches of samples (``SampleBatch``: many rows at once, so that a sink
can write columns instead of one call per sample), and ``close()`` at the end, also when a run is interrupted.

Units: SI; time t in s; psi in rad; the modal state q in the nondimensional coordinates of
``blade_sim.model`` (g, h = tip deflection / l, f = tip twist in rad, then their d/dpsi).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from .errors import InputError, read_text
from .model.frames import position
from .model.jit import plain
from .model.signals import INPUT_NAMES, INPUT_UNITS, OUTPUT_NAMES, OUTPUT_UNITS, state_names

__all__ = ["AxisDrawing", "RunInfo", "SampleBatch", "Sink", "MemorySink", "run_info"]

_position = plain(position)  # the model's frame transform, on numpy arrays



@dataclass(frozen=True, eq=False)
class RunInfo:
    """What a recording needs besides the samples.

    scenario_name, scenario_text (the scenario file's text), blade_text (the blade file's text), versions
    (package -> version); output_names/units (``blade_sim.model.signals``), state_names (6N), input_names/units;
    geometry for drawing: length l (m), hub_offset e1 (m), precone (rad), hub_height H (m), Omega (rad/s),
    xbar (K stations x/l) and the mode shapes there, flap/lag/torsion (N, K) (tip value 1): the deflections are
    w = l sum g_i eta_i, v = -l sum h_i gamma_i (along the rotation), phi = sum f_i phi_i.
    """

    scenario_name: str
    scenario_text: str
    blade_text: str
    versions: dict
    output_names: tuple
    output_units: tuple
    state_names: tuple
    input_names: tuple
    input_units: tuple
    length: float
    hub_offset: float
    precone: float
    hub_height: float
    Omega: float
    n_modes: int
    xbar: np.ndarray
    flap: np.ndarray
    lag: np.ndarray
    torsion: np.ndarray
    extra: dict = field(default_factory=dict)

    def axis(self, points: int = 11, scale: float = 1.0) -> AxisDrawing:
        """The deflected elastic axis as the recorders draw it, at ``points`` of the xbar stations spread evenly
        from root to tip (both ends included), the deflections times ``scale``."""
        K0, N = len(self.xbar), int(self.n_modes)
        sel = np.arange(K0) if points >= K0 else np.unique(np.rint(np.linspace(0.0, K0 - 1, points)).astype(int))
        l = float(self.length)
        return AxisDrawing(x0=np.asarray(self.xbar, dtype=float)[sel] * l, n_modes=N,
                           w_of_g=scale * l * np.asarray(self.flap, dtype=float).reshape(N, -1)[:, sel],
                           v_of_h=-scale * l * np.asarray(self.lag, dtype=float).reshape(N, -1)[:, sel],
                           cb=math.cos(self.precone), sb=math.sin(self.precone), e1=float(self.hub_offset))


@dataclass(frozen=True, eq=False)
class AxisDrawing:
    """The elastic axis drawn at K stations x0 (m): w = g @ w_of_g (flap), v = h @ v_of_h (lag, along the rotation:
    RunInfo's sign), placed by ``blade_sim.model.frames.position`` (precone cos/sin cb, sb, hub offset e1)."""

    x0: np.ndarray
    n_modes: int
    w_of_g: np.ndarray
    v_of_h: np.ndarray
    cb: float
    sb: float
    e1: float

    def points(self, psi, q) -> np.ndarray:
        """(n, K, 3) ground-frame points (X down, Y lateral, Z downwind, hub centre at 0) at azimuths psi (n,) and
        states q (n, 6N)."""
        N = self.n_modes
        q = np.atleast_2d(np.asarray(q, dtype=float))
        psi = np.atleast_1d(np.asarray(psi, dtype=float))[:, None]
        out = np.empty((len(psi), len(self.x0), 3))
        v, w = q[:, N:2 * N] @ self.v_of_h, q[:, :N] @ self.w_of_g
        out[:, :, 0], out[:, :, 1], out[:, :, 2] = _position(self.x0, v, w, np.cos(psi), np.sin(psi), self.cb, self.sb,
                                                             self.e1)
        return out


@dataclass(frozen=True, eq=False)
class SampleBatch:
    """Rows of samples: t (n,), psi (n,) azimuth in rad (unwrapped), outputs (n, len(output_names)),
    states (n, 6N), inputs (n, len(input_names))."""

    t: np.ndarray
    psi: np.ndarray
    outputs: np.ndarray
    states: np.ndarray
    inputs: np.ndarray

    def __len__(self) -> int:
        return len(self.t)


class Sink(Protocol):
    def open(self, info: RunInfo) -> None: ...

    def write(self, batch: SampleBatch) -> None: ...

    def close(self) -> None: ...


class MemorySink:
    """A sink that keeps what a run sends: ``info`` (the RunInfo), ``batches`` (the SampleBatches as written),
    ``closed``; ``n`` samples, ``joined()`` one SampleBatch of them all, ``cat(name)`` one field of them all.
    For analysis in the same process, tests and benchmarks."""

    def __init__(self):
        self.info, self.batches, self.closed = None, [], False

    def open(self, info: RunInfo) -> None:
        self.info, self.batches, self.closed = info, [], False

    def write(self, batch: SampleBatch) -> None:
        self.batches.append(batch)

    def close(self) -> None:
        self.closed = True

    @property
    def n(self) -> int:
        return sum(len(b) for b in self.batches)

    def cat(self, name: str) -> np.ndarray:
        return np.concatenate([getattr(b, name) for b in self.batches])

    def joined(self) -> SampleBatch:
        return SampleBatch(**{f: self.cat(f) for f in ("t", "psi", "outputs", "states", "inputs")})


@functools.lru_cache(maxsize=None)
def _versions() -> tuple:
    """(package, version) of blade-sim and the packages it computes with, looked up once per process
    (``importlib.metadata.version`` parses a package's metadata file: about 1-3 ms each, per run otherwise)."""
    from importlib.metadata import PackageNotFoundError, version

    from . import __version__

    out = [("blade-sim", __version__)]
    for pkg in ("numpy", "scipy", "numba"):
        try:
            out.append((pkg, version(pkg)))
        except PackageNotFoundError:
            pass
    return tuple(out)


def run_info(scenario, model, n_stations: int = 41) -> RunInfo:
    """The RunInfo of a scenario's run with its model."""
    versions = dict(_versions())
    blade_text = ""
    src = getattr(scenario.blade, "source", "")
    try:
        blade_text = read_text(src) if src else ""
    except InputError:
        pass  # a blade not from a file
    N = model.n_modes
    states = state_names(N)
    xb = np.linspace(0.0, 1.0, n_stations)
    fl, lg, tr = model.shapes_at(xb)
    return RunInfo(scenario_name=scenario.name, scenario_text=scenario.text, blade_text=blade_text, versions=versions,
                   output_names=OUTPUT_NAMES, output_units=OUTPUT_UNITS, state_names=states, input_names=INPUT_NAMES,
                   input_units=INPUT_UNITS, length=model.blade.length, hub_offset=model.blade.hub_offset,
                   precone=model.precone, hub_height=model.hub_height, Omega=model.Omega, n_modes=N, xbar=xb,
                   flap=fl, lag=lg, torsion=tr)
