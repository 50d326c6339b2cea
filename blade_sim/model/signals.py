"""The signals of the blade model, named once: inputs, outputs and states with unit, range, default and meaning.

Every user takes names, order, units and ranges from here: the kernel's input vector (``Input``), the
simulator's checks, the scenario validation, the FMU's variables, the recorders and the CSV header. Values are SI
with angles in rad; ranges are closed intervals [low, high].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

__all__ = ["Signal", "INPUTS", "OUTPUTS", "INPUT_NAMES", "INPUT_UNITS", "OUTPUT_NAMES", "OUTPUT_UNITS", "Input",
           "Output", "STATE_DOFS", "state_names", "signal"]


@dataclass(frozen=True)
class Signal:
    """One signal: name, SI unit, allowed range [low, high], default and a one-line description."""

    name: str
    unit: str
    low: float
    high: float
    default: float
    description: str

    def contains(self, value: float) -> bool:
        return self.low <= value <= self.high


_INF = math.inf
_DEG = math.pi / 180.0

# The inputs, in the order of the kernel's input vector (the simulation time t in s follows them there).
INPUTS: tuple[Signal, ...] = (
    Signal("V0", "m/s", 0.0, 80.0, 0.0, "wind speed at hub height"),
    Signal("shear_exponent", "1", 0.0, 1.0, 0.15, "power-law shear exponent alpha (Eq. 13)"),
    Signal("inclination", "rad", -89.0 * _DEG, 89.0 * _DEG, 0.0,
           "wind inclination from the shaft, toward +Y (yaw misalignment)"),
    Signal("theta_GS", "rad", -45.0 * _DEG, 45.0 * _DEG, 0.0, "collective pitch; positive raises the angle of attack"),
    Signal("nu", "m/s", -40.0, 40.0, 0.0, "induced velocity along -Z (momentum theory of the operating point)"),
    Signal("hub_acc_fa", "m/s^2", -200.0, 200.0, 0.0, "hub (tower-top) acceleration fore-aft, along Z (downwind)"),
    Signal("hub_acc_ss", "m/s^2", -200.0, 200.0, 0.0, "hub (tower-top) acceleration side-side, along Y"),
    Signal("hub_vel_fa", "m/s", -50.0, 50.0, 0.0, "hub velocity fore-aft"),
    Signal("hub_vel_ss", "m/s", -50.0, 50.0, 0.0, "hub velocity side-side"),
)

# The outputs of a blade state (``blade_sim.model.outputs``). Root forces and moments in the blade frame, hub loads
# in the ground frame X down, Y side-side, Z fore-aft (downwind); tip_lag positive against the rotation.
OUTPUTS: tuple[Signal, ...] = (
    Signal("tip_flap", "m", -_INF, _INF, 0.0, "tip flap deflection, downwind positive"),
    Signal("tip_lag", "m", -_INF, _INF, 0.0, "tip lag deflection, positive against the rotation"),
    Signal("tip_torsion", "rad", -_INF, _INF, 0.0, "tip elastic twist, nose up (raising the angle of attack) positive"),
    Signal("root_Fx", "N", -_INF, _INF, 0.0, "root force along the blade axis (blade on hub), blade frame"),
    Signal("root_Fy", "N", -_INF, _INF, 0.0, "root force in the plane of rotation, along the rotation, blade frame"),
    Signal("root_Fz", "N", -_INF, _INF, 0.0, "root force out of plane, blade frame"),
    Signal("root_Mx", "N m", -_INF, _INF, 0.0, "root torsion moment, force summation"),
    Signal("root_M_out", "N m", -_INF, _INF, 0.0, "out-of-plane root bending moment, force summation"),
    Signal("root_M_in", "N m", -_INF, _INF, 0.0, "in-plane root bending moment, force summation"),
    Signal("mc_M_out", "N m", -_INF, _INF, 0.0, "out-of-plane root bending moment, moment-curvature"),
    Signal("mc_M_in", "N m", -_INF, _INF, 0.0, "in-plane root bending moment, moment-curvature"),
    Signal("mc_Mx", "N m", -_INF, _INF, 0.0, "root torsion moment, moment-curvature"),
    Signal("hub_FX", "N", -_INF, _INF, 0.0, "force of the blade on the hub, ground frame X (down)"),
    Signal("hub_FY", "N", -_INF, _INF, 0.0, "force of the blade on the hub, ground frame Y (side-side)"),
    Signal("hub_FZ", "N", -_INF, _INF, 0.0, "force of the blade on the hub, ground frame Z (fore-aft, downwind)"),
    Signal("hub_MX", "N m", -_INF, _INF, 0.0, "moment of the blade about the hub centre, ground frame X"),
    Signal("hub_MY", "N m", -_INF, _INF, 0.0, "moment of the blade about the hub centre, ground frame Y"),
    Signal("hub_MZ", "N m", -_INF, _INF, 0.0, "moment of the blade about the hub centre, ground frame Z"),
    Signal("azimuth", "rad", 0.0, 2.0 * math.pi, 0.0, "blade azimuth, 0 = pointing down, in [0, 2 pi)"),
    Signal("aero_power", "W", -_INF, _INF, 0.0, "aerodynamic power of this blade"),
)

INPUT_NAMES = tuple(s.name for s in INPUTS)
INPUT_UNITS = tuple(s.unit for s in INPUTS)
OUTPUT_NAMES = tuple(s.name for s in OUTPUTS)
OUTPUT_UNITS = tuple(s.unit for s in OUTPUTS)
# Positions in the kernel's input vector (the time t last) and output vector, by name: u[Input.V0], out[Output.azimuth].
Input = IntEnum("Input", [(n, i) for i, n in enumerate(INPUT_NAMES)] + [("t", len(INPUT_NAMES))], module=__name__)
Output = IntEnum("Output", [(n, i) for i, n in enumerate(OUTPUT_NAMES)], module=__name__)
_BY_NAME = {s.name: s for s in INPUTS + OUTPUTS}

# The state (Eq. 22): q = [g_1..g_N, h_1..h_N, f_1..f_N, and their d/dpsi], g tip flap / l, h tip lag / l (against
# the rotation), f tip elastic twist (rad), N modes per DOF.
STATE_DOFS = ("g", "h", "f")


def state_names(n_modes: int) -> tuple[str, ...]:
    """Names of the 6N states: g1..gN, h1..hN, f1..fN, then the same with "_dot" (d/dpsi)."""
    x = [f"{d}{k + 1}" for d in STATE_DOFS for k in range(n_modes)]
    return tuple(x + [f"{n}_dot" for n in x])


def signal(name: str) -> Signal:
    """The input or output signal of that name."""
    return _BY_NAME[name]
