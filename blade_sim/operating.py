"""The operating point of a scenario: its collective pitch as given or trimmed to the design power (the paper's
rigid-blade trim, ``blade_sim.trim``), and its inputs with the induced velocity of momentum theory. The one route
from a scenario to the inputs of an analysis, used by the command line, the sweeps and the paper. ``lift_range``:
how far the rigid blade's angle of attack there leaves the linear-lift range (the model has no stall)."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .trim import TrimPoint, trim

__all__ = ["trim_scenario", "operating_point", "lift_range", "LiftRange"]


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


@dataclass(frozen=True)
class LiftRange:
    """The rigid blade's angle of attack over one revolution (``lift_range``). alpha_max_deg: the largest
    |alpha_e|, deg, at span position x_over_l and azimuth psi_deg; span_fraction_beyond_linear: the fraction of the
    blade length (root to tip) where |alpha_e| exceeds limit_deg (``blade_sim.model.aero.ALPHA_LINEAR``) at some
    azimuth."""

    alpha_max_deg: float
    x_over_l: float
    psi_deg: float
    span_fraction_beyond_linear: float
    limit_deg: float

    @property
    def beyond(self) -> bool:
        """Whether the angle of attack leaves the linear-lift range anywhere."""
        return self.alpha_max_deg > self.limit_deg

    def summary(self) -> dict:
        """The plain numbers (the keys of ``blade-sim stability --json``)."""
        return {"alpha_max_deg": self.alpha_max_deg, "span_fraction_beyond_linear": self.span_fraction_beyond_linear,
                "alpha_max_x_over_l": self.x_over_l, "alpha_max_psi_deg": self.psi_deg,
                "alpha_linear_limit_deg": self.limit_deg}

    def sentence(self) -> str:
        """One line for a summary."""
        s = (f"angle of attack of the rigid blade over the revolution: max |alpha| {self.alpha_max_deg:.2f} deg "
             f"(x/l = {self.x_over_l:.2f}, psi = {self.psi_deg:.0f} deg); "
             f"{100 * self.span_fraction_beyond_linear:.1f} % of the span beyond +-{self.limit_deg:.0f} deg")
        return s + (" (beyond the linear-lift range: the model has no stall)" if self.beyond else "")


def lift_range(model, inputs, n_psi: int = 72, n_span: int = 400) -> LiftRange:
    """The angle of attack alpha_e (Eq. 19, ``blade_sim.model.aero.angle_of_attack``) of the undeformed blade of
    ``model`` at ``inputs`` (their nu set, as ``operating_point`` gives them): the air velocity of the model's own
    inflow (``blade_sim.model.inflow``: shear, tower shadow, inclination, gusts at t = psi / Omega, the induced and
    hub velocities) at n_psi azimuths, at the midpoints of n_span equal parts of the blade (the span fraction) and
    at its stations (the twist's kinks), and the total pitch theta_GS + theta_G0(x). In axial uniform wind it is the
    rigid rotor's angle (``RigidRotorPoint.alpha_min/max``, there on its span quadrature)."""
    from .model.aero import ALPHA_LINEAR, angle_of_attack
    from .model.inflow import air_velocity, wind_at
    from .model.jit import plain

    kd, blade = model.data, model.blade
    mid = (np.arange(n_span) + 0.5) * (blade.length / n_span)  # equal parts: the span fraction
    x = np.concatenate([mid, blade.r])  # and the stations, where the twist has its kinks: the largest angle
    r = blade.hub_offset + x * math.cos(model.precone)
    theta = inputs.theta_GS + blade.at(x)["twist"]
    psis = 2 * math.pi * np.arange(n_psi) / n_psi
    wind_fn, air_fn = plain(wind_at), plain(air_velocity)
    alpha = np.empty((n_psi, len(x)))
    for i, psi in enumerate(psis):
        u = model.input_vector(inputs, float(psi))
        wind = wind_fn(float(psi), u, kd.precone, kd.shadow_amplitude, kd.shadow_half_width, kd.gust)
        _, UT0, UP0 = air_fn(r, math.cos(psi), u[_shear_index()], wind, kd.hub_height, kd.taylor, kd.Omega)
        alpha[i] = angle_of_attack(UT0, UP0, theta)
    a = np.abs(alpha)
    i, j = np.unravel_index(int(np.argmax(a)), a.shape)
    return LiftRange(alpha_max_deg=float(np.degrees(a[i, j])), x_over_l=float(x[j] / blade.length),
                     psi_deg=float(np.degrees(psis[i])),
                     span_fraction_beyond_linear=float(np.mean(a[:, :n_span].max(axis=0) > ALPHA_LINEAR)),
                     limit_deg=float(np.degrees(ALPHA_LINEAR)))


def _shear_index() -> int:
    from .model.signals import Input

    return int(Input.shear_exponent)
