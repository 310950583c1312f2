"""rollersim: design passive roller dampers for wind-turbine blades.

After Zhang, Li, Nielsen, Basu, "Mitigation of edgewise vibrations in wind turbine blades by means of
roller dampers", J. Sound Vib. 333 (2014) 5283–5298. SI units throughout; angles in rad.

>>> import rollersim
>>> blade = rollersim.paper()                                  # Table 1, x0 = 45 m from the hub centre
>>> damper = rollersim.RollerDamper.from_tuning(blade, mass_ratio=0.02, freq_ratio=0.952, mu=0.031)
>>> load = rollersim.synthetic_load(600, 0.01, omega0=blade.omega0, Omega=blade.Omega, seed=0)
>>> eta = rollersim.reduction_ratio(rollersim.simulate(blade, damper, load),
...                                 rollersim.simulate(blade, None, load))
"""

from rollersim import optimize, turbine
from rollersim.blade.analysis import fourier_amplitude, reduction_ratio, response_stats
from rollersim.blade.params import BladeModal, LinearTMD, RollerDamper, nrel5mw, paper, preset
from rollersim.blade.simulate import SimulationResult, simulate
from rollersim.core.artefacts import StaleArtefactError, load_model
from rollersim.core.validation import InputError
from rollersim.loads.format import read_load, write_load
from rollersim.loads.record import LoadRecord
from rollersim.loads.synthetic import synthetic_load

__all__ = [
    "BladeModal",
    "InputError",
    "LinearTMD",
    "LoadRecord",
    "RollerDamper",
    "SimulationResult",
    "StaleArtefactError",
    "fourier_amplitude",
    "load_model",
    "nrel5mw",
    "optimize",
    "paper",
    "preset",
    "read_load",
    "reduction_ratio",
    "response_stats",
    "simulate",
    "synthetic_load",
    "turbine",
    "write_load",
]
