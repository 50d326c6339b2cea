"""The tower top's first fore-aft and side-side bending modes: the parameters of the Tower FMU
(``fmu/external/Tower/sources/Tower.c``), one definition for the FMU and for the rotor-tower model
(``blade_sim.rotor``).

Per direction, a damped oscillator of the tower-top displacement x (m) driven by the sum F (N) of the blades' hub
forces along it,

    m x'' + 2 zeta m w x' + m w^2 x = F,   w = 2 pi f,

fore-aft along the ground frame's Z (downwind, F = sum of the blades' ``hub_FZ``), side-side along Y
(F = sum of ``hub_FY``); the tower-top acceleration and velocity are the blades' inputs ``hub_acc_fa``/``_ss``,
``hub_vel_fa``/``_ss`` (the co-simulation's connections, ``fmu.cosim.CONNECTIONS``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError

__all__ = ["Tower", "TOWER_KEYS", "TOWER_RANGES"]

# The Tower FMU's parameters, in its order: modal mass (kg), frequency (Hz), damping ratio, fore-aft then side-side.
TOWER_KEYS = ("m_fa", "f_fa", "zeta_fa", "m_ss", "f_ss", "zeta_ss")
# (low, high, open low, unit, rule) of each key: the FMU's rules (mass and frequency > 0, damping ratio >= 0) with
# bounds that keep the numbers physical.
TOWER_RANGES = {
    "m": (0.0, 1e12, True, "kg", "modal mass"),
    "f": (0.0, 1e4, True, "Hz", "natural frequency"),
    "zeta": (0.0, 10.0, False, "", "damping ratio"),
}


@dataclass(frozen=True)
class Tower:
    """The tower top's two modes (SI): modal masses m_fa, m_ss (kg), natural frequencies f_fa, f_ss (Hz) and
    damping ratios zeta_fa, zeta_ss, the Tower FMU's parameters. Defaults: the FMU's start values (an illustrative
    Mod-0-like 30 m truss tower)."""

    m_fa: float = 9000.0
    f_fa: float = 2.0
    zeta_fa: float = 0.01
    m_ss: float = 9000.0
    f_ss: float = 2.0
    zeta_ss: float = 0.01

    def __post_init__(self):
        for key in TOWER_KEYS:
            check_value("tower", key, getattr(self, key))

    @property
    def mass(self) -> np.ndarray:
        """Modal masses (fore-aft, side-side), kg."""
        return np.array([self.m_fa, self.m_ss])

    @property
    def omega(self) -> np.ndarray:
        """Natural frequencies w = 2 pi f (fore-aft, side-side), rad/s."""
        return 2.0 * math.pi * np.array([self.f_fa, self.f_ss])

    @property
    def stiffness(self) -> np.ndarray:
        """k = m w^2 (fore-aft, side-side), N/m."""
        return self.mass * self.omega ** 2

    @property
    def damping(self) -> np.ndarray:
        """c = 2 zeta m w (fore-aft, side-side), N s/m."""
        return 2.0 * np.array([self.zeta_fa, self.zeta_ss]) * self.mass * self.omega

    def to_dict(self) -> dict:
        return {k: float(getattr(self, k)) for k in TOWER_KEYS}

    def fmu_parameters(self, component: str = "tower") -> dict:
        """The Tower FMU's parameters of this tower, as ``component.variable`` (the co-simulation's form)."""
        return {f"{component}.{k}": float(getattr(self, k)) for k in TOWER_KEYS}


def check_value(source: str, key: str, v) -> float:
    """One tower parameter checked against its rule (``TOWER_RANGES``); InputError naming source and key."""
    lo, hi, open_lo, unit, what = TOWER_RANGES[key.rsplit(".", 1)[-1].split("_")[0]]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise InputError(source, key, f"must be a finite number ({what}, {unit or 'ratio'}), got {v!r}")
    if not ((lo < v if open_lo else lo <= v) and v <= hi):
        rule = f"> {lo:g}" if open_lo else f">= {lo:g}"
        raise InputError(source, key, f"must be {rule} and <= {hi:g} {unit} ({what}), got {v!r}".replace("  ", " "))
    return float(v)
