"""What the library does with a recorded run (a ``blade_sim.sinks.RunInfo`` and its ``SampleBatch``): rebuild the
scenario and model from the recorded scenario and blade text, and the Floquet analysis along the last recorded
revolution (``blade_sim.stability.stability_along``)."""

from __future__ import annotations

import math
import tempfile
import tomllib
from pathlib import Path

import numpy as np

from .errors import InputError

__all__ = ["model_of_recording", "floquet_of_recording"]


def model_of_recording(info):
    """(scenario, model) rebuilt from a RunInfo's scenario and blade text."""
    from .model import build_model
    from .scenario import scenario_from_dict

    data = tomllib.loads(info.scenario_text)
    with tempfile.TemporaryDirectory(prefix="rec_") as tmp:
        if info.blade_text and not str(data.get("blade", "")).startswith("builtin:"):
            bp = Path(tmp) / "blade.toml"
            bp.write_text(info.blade_text)
            data["blade"] = str(bp)
        sc = scenario_from_dict(data, f"{info.scenario_name} (from the recording)", info.scenario_text, Path(tmp))
        model = build_model(sc.blade, sc.options, sc.turbine)
    return sc, model


def floquet_of_recording(info, batch, n_steps: int = 1440):
    """(StabilityResult, scenario): the model of the recording linearized along its last full revolution of
    recorded states, at the last recorded inputs."""
    from .model import Inputs
    from .stability import stability_along

    sc, model = model_of_recording(info)
    psi = batch.psi
    start = psi[-1] - 2 * math.pi if len(psi) else 0.0
    i0 = int(np.searchsorted(psi, start - 1e-9))
    if i0 >= len(psi) - 8 or abs(psi[i0] - start) > 1e-6:
        raise InputError(str(sc.source), "recording", "needs at least one full revolution of samples on the output "
                         "grid to linearize along")
    inputs = Inputs(*[float(x) for x in batch.inputs[-1][:9]])
    return stability_along(model, inputs, psi[i0:], batch.states[i0:], n_steps=n_steps), sc
