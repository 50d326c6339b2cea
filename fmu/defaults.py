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
    (``blade_sim.equations.Inputs``; default: the FMU's start inputs) at the start, started on the periodic
    solution of Eq. 29 when the scenario says so, as the FMU's initialization does."""
    from dataclasses import replace

    from blade_sim.model import Inputs, build_model
    from blade_sim.periodic import periodic_solution
    from blade_sim.simulate import Simulator

    p = DEFAULTS.parameters
    if inputs is None:
        inputs = Inputs(**DEFAULTS.inputs)
    sc = default_scenario()
    beta = math.radians(p["precone_deg"])
    blade = sc.blade.with_(precone=beta)
    opts = replace(sc.options, n_modes=int(p["n_modes"]), precone=beta, shadow_amplitude=float(p["shadow_amplitude"]),
                   x_A=float(p["x_A_over_l"]) * blade.length)
    model = build_model(blade, opts, sc.turbine)
    psi0 = math.radians(p["azimuth_offset_deg"])
    sim = Simulator(model, inputs, psi0=psi0, t0=t0, linear=sc.linear, induced=p["induced"],
                    max_substep=math.radians(p["max_substep_deg"]))
    if sc.initial == "periodic":
        ps = periodic_solution(model, sim.inputs, psi0=psi0, n_steps=max(360, round(360 / p["max_substep_deg"])))
        state = sim.get_state()
        state[2:] = ps.q0
        sim.set_state(state)
    return sim
