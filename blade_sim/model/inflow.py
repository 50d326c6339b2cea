"""The air velocity at a blade section: power-law shear (Eq. 13), inclination, harmonic gusts, tower shadow (Eq. 35),
the induced velocity and the hub motion, in the blade frame (``blade_sim.model.frames``).

Mean wind V_m = V0 B(psi) (h/H)^alpha at height h = H - r cos(psi), r = e1 + x cos(bp) the distance of the point
from the shaft (the paper writes e1 + x0, the same at zero precone); ``taylor`` uses the paper's three-term Taylor
series about h = H, 1 - alpha d/H + alpha (alpha - 1)/2 (d/H)^2 with d = r cos(psi) (its results are computed
with it), otherwise the power law itself. Direction: inclination gamma from Z toward +Y, V_m (sin(gamma) Y +
cos(gamma) Z). Tower shadow (downwind rotor, centred on psi = 0) multiplies the mean wind only:
B = 1 - (A/2)(1 + cos(pi psi / psi_w)) for |psi| < psi_w (psi wrapped to (-pi, pi]), 1 elsewhere: Eq. 35 for
psi_w = 15 deg. Gusts are uniform over the disc: amplitude cos(frequency t + phase) along a ground-frame direction.
The induced velocity adds -nu Z, the hub velocity (tower-top motion) -v_hub.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .frames import ground_to_blade
from .jit import kernel
from .signals import Input

__all__ = ["Gust", "shear", "shadow", "wind_at", "air_velocity"]


@dataclass(frozen=True)
class Gust:
    """A simple-harmonic gust: amplitude (m/s) cos(frequency (rad/s) t + phase (rad)) along ``direction``
    (ground frame X down, Y lateral, Z downwind; normalized on construction)."""

    amplitude: float
    frequency: float
    phase: float = 0.0
    direction: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def __post_init__(self):
        d = np.asarray(self.direction, dtype=float)
        n = float(np.linalg.norm(d))
        if d.shape != (3,) or not np.isfinite(n) or n == 0:
            raise InputError("gust", "direction", f"must be a nonzero 3-vector (X, Y, Z), got {self.direction!r}")
        object.__setattr__(self, "direction", tuple(float(v) for v in d / n))
        for name in ("amplitude", "frequency", "phase"):
            v = getattr(self, name)
            if not math.isfinite(v):
                raise InputError("gust", name, f"must be finite, got {v!r}")


@kernel
def shear(r, cp, alpha, H, taylor):
    """(h/H)^alpha at h = H - r cos(psi): the paper's 3-term Taylor form or the power law (Eq. 13)."""
    d = r * cp / H
    if taylor:
        return 1.0 - alpha * d + 0.5 * alpha * (alpha - 1.0) * d * d
    return (1.0 - d) ** alpha


@kernel
def shadow(psi, amplitude, half_width):
    """Blockage factor B(psi) of the tower wake (Eq. 35 generalized to a half-width psi_w)."""
    pw = math.atan2(math.sin(psi), math.cos(psi))  # psi wrapped to (-pi, pi]
    if abs(pw) < half_width:
        return 1.0 - 0.5 * amplitude * (1.0 + math.cos(math.pi * pw / half_width))
    return 1.0


@kernel
def wind_at(psi, u, precone, shadow_amplitude, shadow_half_width, gust):
    """The wind of one azimuth: the air velocity at distance r from the shaft is, in the blade frame,
    VmB shear(r) (dx, dy, dz) + (Ux, Uy, Uz): the mean wind V0 B(psi) along its inclined direction, plus the uniform
    gusts (``gust`` rows: amplitude, frequency, phase, direction X, Y, Z), the induced velocity and minus the hub
    velocity. Returns (VmB, dx, dy, dz, Ux, Uy, Uz)."""
    cb = math.cos(precone)
    sb = math.sin(precone)
    cp = math.cos(psi)
    sp = math.sin(psi)
    B = shadow(psi, shadow_amplitude, shadow_half_width)
    GX = 0.0
    GY = -u[Input.hub_vel_ss]
    GZ = -u[Input.nu] - u[Input.hub_vel_fa]
    t = u[Input.t]
    for ig in range(gust.shape[0]):
        amp = gust[ig, 0] * math.cos(gust[ig, 1] * t + gust[ig, 2])
        GX += amp * gust[ig, 3]
        GY += amp * gust[ig, 4]
        GZ += amp * gust[ig, 5]
    gam = u[Input.inclination]
    dx, dy, dz = ground_to_blade(0.0, math.sin(gam), math.cos(gam), cp, sp, cb, sb)
    Ux, Uy, Uz = ground_to_blade(GX, GY, GZ, cp, sp, cb, sb)
    return u[Input.V0] * B, dx, dy, dz, Ux, Uy, Uz


@kernel
def air_velocity(r, cp, alpha, wind, H, taylor, Om):
    """The air velocity at distance r from the shaft for the azimuth's ``wind`` (``wind_at``; shear exponent
    alpha, hub height H, ``taylor`` form, rotor speed Om): its component V_x along the blade and the rigid blade's
    U_T0 = V_y - Omega r, U_P0 = V_z (A1 of ``blade_sim.model.kernel``)."""
    VmB, dx, dy, dz, Ux, Uy, Uz = wind
    Vm = VmB * shear(r, cp, alpha, H, taylor)
    return Vm * dx + Ux, Vm * dy + Uy - Om * r, Vm * dz + Uz
