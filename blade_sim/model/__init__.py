"""The blade model and nothing else: signals, frames, inflow, section kinematics, strip aerodynamics, the assembly
of the modal matrices, the compiled kernel (right-hand side, Jacobian, outputs) and ``BladeModel``."""

from .blade_model import BladeModel, Inputs, ModelOptions, build_model
from .inflow import Gust
from .jit import BACKEND
from .signals import INPUT_NAMES, INPUTS, OUTPUT_NAMES, OUTPUT_UNITS, OUTPUTS, Signal, state_names

__all__ = ["BladeModel", "Inputs", "ModelOptions", "build_model", "Gust", "BACKEND", "INPUT_NAMES", "INPUTS",
           "OUTPUT_NAMES", "OUTPUT_UNITS", "OUTPUTS", "Signal", "state_names"]
