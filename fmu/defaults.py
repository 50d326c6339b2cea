"""BladeSim.fmu's defaults, ``fmu/defaults.toml``: the start values of its parameters and inputs and its default
experiment, and what follows from them: the scenario and rotor speed the FMU runs with by default, and the direct
simulator equal to the FMU with its default parameters (the cross-check reference).

The slave (``fmu/blade_sim_fmu.py``) reads the same file from its resources folder, where ``fmu/build.py`` puts it.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

__all__ = ["DEFAULTS_FILE", "FmuDefaults", "read_defaults", "DEFAULTS", "default_scenario", "rotor_speed",
           "default_simulator"]

DEFAULTS_FILE = Path(__file__).with_name("defaults.toml")


@dataclass(frozen=True)
class FmuDefaults:
    """parameters: name -> start value (str, float, int or bool); inputs: name -> start value (SI, angles in rad);
    experiment: the default experiment's ``start``, ``stop`` and ``step``, s."""

    parameters: dict
    inputs: dict
    experiment: dict


def read_defaults(path: str | Path = DEFAULTS_FILE) -> FmuDefaults:
    """Read a defaults file (the layout of ``fmu/defaults.toml``)."""
    data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    return FmuDefaults(parameters=dict(data["parameters"]),
                       inputs={k: float(v) for k, v in data["inputs"].items()},
                       experiment={k: float(v) for k, v in data["experiment"].items()})


DEFAULTS = read_defaults()


def default_scenario():
    """The blade_sim scenario of BladeSim.fmu with its default ``scenario`` parameter (empty: the built-in Mod-0
    blade with blade-sim's defaults), before its other parameters are applied."""
    from blade_sim.scenario import load_scenario, scenario_from_dict

    ref = DEFAULTS.parameters["scenario"]
    return load_scenario(Path(ref)) if ref else scenario_from_dict({"blade": "builtin:mod0"},
                                                                   "BladeSim (built-in Mod-0)")


def rotor_speed() -> float:
    """The rotor speed of BladeSim.fmu with its default parameters, rad/s (it is not a parameter of the FMU)."""
    return default_scenario().turbine.Omega


def default_simulator(inputs=None, *, t0: float = 0.0):
    """The ``blade_sim.simulate.Simulator`` that BladeSim.fmu runs with its default parameters: ``inputs``
    (``blade_sim.model.Inputs``; default: the FMU's start inputs) at the start, built as the FMU's initialization
    builds it (``fmu.blade_sim_fmu.fmu_scenario`` and ``blade_sim.simulate.simulator_for``)."""
    from blade_sim.model import Inputs
    from blade_sim.simulate import simulator_for

    from .blade_sim_fmu import fmu_scenario

    p = DEFAULTS.parameters
    start = Inputs(**DEFAULTS.inputs) if inputs is None else inputs
    sc = fmu_scenario(p, {n: getattr(start, n) for n in ("V0", "shear_exponent", "inclination", "theta_GS")})
    return simulator_for(sc, psi0=math.radians(p["azimuth_offset_deg"]), t0=t0, induced=p["induced"], inputs=start)
