"""FMI Cross-Check reference files for BladeSim.fmu: BladeSim_in.csv, BladeSim_ref.csv, BladeSim_ref.opt.

The documented case: the FMU's default parameters (``fmu/defaults.toml``: the built-in Mod-0 blade, precone 7 deg,
tower shadow A = 0.3, x_A/l = 0.001, induced velocity fixed at the start operating point, Eq. 29 start), 3 s (two
revolutions) with 10 ms communication steps; inputs: wind speed ramping 7.5 -> 9 m/s, collective pitch stepping to
-1 deg at 1.5 s, a 2 Hz fore-aft hub acceleration of 0.3 m/s^2. The reference comes from blade_sim's Simulator
directly (not from the FMU), inputs held over each communication step, as fmpy applies the _in.csv rows at the
communication points. An importing tool re-simulates with the _in.csv inputs and compares its outputs with _ref.csv
within the .opt's RelTol.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .defaults import DEFAULTS

__all__ = ["CASE", "write_crosscheck", "INPUT_NAMES", "REF_OUTPUTS"]

CASE = dict(start=0.0, stop=3.0, step=0.01, rel_tol=1e-4)
INPUT_NAMES = tuple(DEFAULTS.inputs)  # the FMU's inputs, in order: the model's but the induced velocity
REF_OUTPUTS = ("tip_flap", "tip_lag", "tip_torsion", "root_M_out", "root_M_in", "hub_FZ", "aero_power")


def case_inputs(t: np.ndarray) -> dict[str, np.ndarray]:
    zero = np.zeros_like(t)
    return {"V0": 7.5 + 0.5 * t, "shear_exponent": zero + 0.15, "inclination": zero,
            "theta_GS": np.where(t >= 1.5, math.radians(-1.0), 0.0), "hub_acc_fa": 0.3 * np.sin(2 * math.pi * 2.0 * t),
            "hub_acc_ss": zero, "hub_vel_fa": zero, "hub_vel_ss": zero}


def reference() -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Times, inputs and reference outputs of the documented case, from the Simulator that the FMU runs with its
    default parameters (``fmu.defaults.default_simulator``)."""
    from blade_sim.model import Inputs
    from blade_sim.model.signals import OUTPUT_NAMES

    from .defaults import default_simulator

    n = int(round((CASE["stop"] - CASE["start"]) / CASE["step"]))
    t = CASE["start"] + CASE["step"] * np.arange(n + 1)
    u = case_inputs(t)
    inp = lambda k: Inputs(V0=float(u["V0"][k]), theta_GS=float(u["theta_GS"][k]),  # noqa: E731
                           hub_acc_fa=float(u["hub_acc_fa"][k]))
    sim = default_simulator(inp(0), t0=CASE["start"])
    idx = [OUTPUT_NAMES.index(k) for k in REF_OUTPUTS]
    rows = [sim.outputs_with(inp(0)).values[idx]]
    for k in range(n):
        rows.append(sim.step(CASE["step"], inp(k)).values[idx])
    rows = np.array(rows)
    return t, u, {k: rows[:, i] for i, k in enumerate(REF_OUTPUTS)}


def write_crosscheck(out_dir) -> list[Path]:
    """Write the three cross-check files into out_dir (beside BladeSim.fmu)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t, u, ref = reference()
    f_in, f_ref, f_opt = out / "BladeSim_in.csv", out / "BladeSim_ref.csv", out / "BladeSim_ref.opt"
    np.savetxt(f_in, np.column_stack([t] + [u[k] for k in INPUT_NAMES]), delimiter=",", comments="",
               header=",".join(['"time"'] + [f'"{k}"' for k in INPUT_NAMES]), fmt="%.17g")
    np.savetxt(f_ref, np.column_stack([t] + [ref[k] for k in REF_OUTPUTS]), delimiter=",", comments="",
               header=",".join(['"time"'] + [f'"{k}"' for k in REF_OUTPUTS]), fmt="%.17g")
    f_opt.write_text(f"StartTime,{CASE['start']}\nStopTime,{CASE['stop']}\nStepSize,{CASE['step']}\n"
                     f"RelTol,{CASE['rel_tol']}\n")
    return [f_in, f_ref, f_opt]
