"""Turbulent wind: the IEC 61400-1 field and the paper's AR(1) field on a rotor-plane grid, sampling, .bts files."""

from rollersim.wind.iec import IECTurbulence
from rollersim.wind.sampling import (
    FieldStream,
    blade_positions,
    casadi_plane_wind,
    casadi_rotor_wind,
    casadi_wind,
    rotor_wind,
)
from rollersim.wind.turbulence import L_DEFAULT, Grid, Turbulence, lateral_correlation

__all__ = [
    "L_DEFAULT",
    "FieldStream",
    "Grid",
    "IECTurbulence",
    "Turbulence",
    "blade_positions",
    "casadi_plane_wind",
    "casadi_rotor_wind",
    "casadi_wind",
    "lateral_correlation",
    "rotor_wind",
]
