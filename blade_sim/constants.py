"""The turbine and operating constants of the paper's Results section, as data.

Source of every printed value: Kottapalli, Friedmann & Rosen, "Aeroelastic Stability and Response of
Horizontal Axis Wind Turbine Blades", Results section, first paragraph (the list "The following were also kept
constant in the computations ...") and the paragraph on the 133 kW design power.

Some printed constants are not independent. We take as primary:

- R, l/R, e1/l, l/H, M_b, Omega, a, Cd0, alpha, k_m/l, x_II: as printed.
- gamma_a = rho a R^3 / M_b = 58.7 (the paper's own aerodynamic parameter): the air density follows from it,
  rho = gamma_a M_b / (a R^3) = 1.2354 kg/m^3 (0.85 % above the ISA 1.225 kg/m^3).
- g = 9.80665 m/s^2 (standard gravity): g/(Omega^2 l) then is 0.03144, 0.4 % above the printed 0.0313, which would
  need g = 9.767 m/s^2 with the printed R, l/R and Omega. The printed value is kept as
  ``g_over_omega2_l_printed`` for reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

__all__ = ["TurbineConstants", "PAPER"]

STANDARD_GRAVITY = 9.80665  # m/s^2, CGPM 1901 standard value


@dataclass(frozen=True)
class TurbineConstants:
    """Constants of the rotor and the site, SI units.

    Attributes (all from the paper's Results section unless stated):
        R: blade (rotor) radius, m.
        l_over_R: elastic length over radius, l/R.
        e1_over_l: hub offset of the blade root over elastic length, e1/l.
        l_over_H: elastic length over hub height, l/H.
        km_over_l: cross-section mass radius of gyration over elastic length, k_m/l.
        Cd0: profile drag coefficient.
        lift_slope: two-dimensional lift-curve slope a, 1/rad.
        shear_exponent: power-law exponent alpha of Eq. 13.
        x_II: offset between elastic axis and tension centre, m.
        gamma_a: rho a R^3 / M_b, nondimensional.
        M_b: total blade mass, kg (the mass of the elastic part, as we read it).
        Omega: rotor speed, rad/s (40 rpm).
        g: gravity, m/s^2 (standard gravity; see module docstring).
        n_blades: number of blades of the Mod-0 rotor.
        design_shaft_power: shaft power of the two blades, W (133 kW; 100 kW electrical).
        g_over_omega2_l_printed: the printed g/(Omega^2 l) = 0.0313, for reference only.
    """

    R: float = 19.0  # m, Results section
    l_over_R: float = 0.936  # Results section
    e1_over_l: float = 0.068  # Results section
    l_over_H: float = 0.585  # Results section
    km_over_l: float = 0.020  # Results section
    Cd0: float = 0.01  # Results section
    lift_slope: float = 2.0 * math.pi  # a = 2 pi, Results section
    shear_exponent: float = 0.15  # alpha, Results section
    x_II: float = 0.0  # m, Results section
    gamma_a: float = 58.7  # Results section
    M_b: float = 907.0  # kg, Results section
    Omega: float = 4.0 * math.pi / 3.0  # rad/s (40 rpm), Results section
    g: float = STANDARD_GRAVITY  # m/s^2, see module docstring
    n_blades: int = 2  # Mod-0 is two-bladed, Results section ("The two blades of the Mod-O")
    design_shaft_power: float = 133.0e3  # W, Results section
    g_over_omega2_l_printed: float = field(default=0.0313, repr=False)  # printed, not used

    @property
    def l(self) -> float:  # noqa: E743 - the paper's symbol for the elastic length
        """Elastic length of the blade, m."""
        return self.l_over_R * self.R

    @property
    def e1(self) -> float:
        """Hub offset of the blade root from the shaft axis, m."""
        return self.e1_over_l * self.l

    @property
    def H(self) -> float:
        """Hub height, m."""
        return self.l / self.l_over_H

    @property
    def k_m(self) -> float:
        """Cross-section mass radius of gyration, m."""
        return self.km_over_l * self.l

    @property
    def rho(self) -> float:
        """Air density implied by gamma_a, kg/m^3."""
        return self.gamma_a * self.M_b / (self.lift_slope * self.R**3)

    @property
    def g_over_omega2_l(self) -> float:
        """g/(Omega^2 l) with the primary constants (0.03144; printed 0.0313)."""
        return self.g / (self.Omega**2 * self.l)

    @property
    def tip_speed(self) -> float:
        """Omega R, m/s: the velocity scale of V0/(Omega R)."""
        return self.Omega * self.R


PAPER = TurbineConstants()
