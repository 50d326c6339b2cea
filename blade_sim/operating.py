"""The operating point of a scenario: its collective pitch as given or trimmed to the design power (the paper's
rigid-blade trim, ``blade_sim.trim``), and its inputs with the induced velocity of momentum theory. The one route
from a scenario to the inputs of an analysis, used by the command line, the sweeps and the paper."""

from __future__ import annotations

from dataclasses import replace

from .trim import TrimPoint, trim

__all__ = ["trim_scenario", "operating_point"]


def trim_scenario(scenario, rotor=None) -> tuple[object, TrimPoint]:
    """The scenario with theta_GS trimmed to the turbine's design shaft power at its V0, and the trim point; the
    scenario unchanged when the point is untrimmable (``TrimPoint.status``). ``rotor``: a prepared
    ``blade_sim.rigid.RigidRotor`` of the scenario's blade, to reuse."""
    tp = trim(scenario.blade, scenario.inputs.V0, turbine=scenario.turbine, rotor=rotor)
    if tp.status != "trimmed":
        return scenario, tp
    return replace(scenario, inputs=replace(scenario.inputs, theta_GS=tp.theta_GS)), tp


def operating_point(scenario, model):
    """The scenario's inputs with the induced velocity nu of uniform momentum theory for its operating point, and
    the rigid rotor there (``BladeModel.operating_point``; nu = 0 when the scenario's ``induced`` is "none")."""
    inp = scenario.inputs
    pt = model.operating_point(inp.V0, inp.theta_GS, inp.inclination, scenario.induced == "momentum")
    return replace(inp, nu=pt.nu), pt
