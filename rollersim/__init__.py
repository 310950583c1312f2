"""rollersim: design passive roller dampers for wind-turbine blades.

After Zhang, Li, Nielsen, Basu, "Mitigation of edgewise vibrations in wind turbine blades by means of
roller dampers", J. Sound Vib. 333 (2014) 5283–5298. SI units throughout; angles in rad.

>>> import rollersim
>>> blade = rollersim.paper()                                  # Table 1, x0 = 45 m from the hub centre
>>> damper = rollersim.RollerDamper.from_tuning(blade, mass_ratio=0.02, freq_ratio=0.952, mu=0.031)
>>> load = rollersim.synthetic_load(600, 0.01, omega0=blade.omega0, Omega=blade.Omega, seed=0)
>>> eta = rollersim.reduction_ratio(rollersim.simulate(blade, damper, load),
...                                 rollersim.simulate(blade, None, load))

The names are imported on first use (PEP 562), so that ``import rollersim`` and the command line's
``rollersim --help`` load neither NumPy's nor SciPy's heavy modules nor CasADi.
"""

from __future__ import annotations

import importlib

#: Public name → the module that defines it (a subpackage: the name is the module itself).
_NAMES = {
    "BladeModal": "rollersim.blade.params",
    "InputError": "rollersim.core.validation",
    "LinearTMD": "rollersim.blade.params",
    "LoadRecord": "rollersim.loads.record",
    "RollerDamper": "rollersim.blade.params",
    "SimulationResult": "rollersim.blade.simulate",
    "StaleArtefactError": "rollersim.core.artefacts",
    "fourier_amplitude": "rollersim.blade.analysis",
    "load_model": "rollersim.core.artefacts",
    "nrel5mw": "rollersim.blade.params",
    "optimize": None,
    "paper": "rollersim.blade.params",
    "preset": "rollersim.blade.params",
    "read_load": "rollersim.loads.format",
    "reduction_ratio": "rollersim.blade.analysis",
    "response_stats": "rollersim.blade.analysis",
    "simulate": "rollersim.blade.simulate",
    "synthetic_load": "rollersim.loads.synthetic",
    "turbine": None,
    "write_load": "rollersim.loads.format",
}

__all__ = [  # the keys of _NAMES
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


def __getattr__(name: str):
    """The public name `name`, imported from its module on first use and kept in the package."""
    if name not in _NAMES:
        raise AttributeError(f"module 'rollersim' has no attribute {name!r}")
    module = _NAMES[name]
    value = importlib.import_module(f"rollersim.{name}") if module is None else getattr(
        importlib.import_module(module), name
    )
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_NAMES})
