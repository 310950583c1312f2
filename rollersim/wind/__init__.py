"""Turbulent wind: the frozen AR(1) field on a rotor-plane grid, rotational sampling, TurbSim .bts files."""

from rollersim.wind.sampling import (
    FieldStream,
    blade_positions,
    casadi_rotor_wind,
    casadi_wind,
    rotor_wind,
)
from rollersim.wind.turbulence import L_DEFAULT, Grid, Turbulence, lateral_correlation

__all__ = [
    "L_DEFAULT",
    "FieldStream",
    "Grid",
    "Turbulence",
    "blade_positions",
    "casadi_rotor_wind",
    "casadi_wind",
    "lateral_correlation",
    "rotor_wind",
]
