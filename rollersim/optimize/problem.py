"""The design problem shared by sweeps and the optimiser: blade preset, load, design variables → parameters.

The design variables are those of the paper's Section 4 (Fig. 7): the mass ratio m/m0, the frequency
ratio ωd/ω0 of eq. (24), the friction coefficient μ, and the damper position x0 (m, from the hub
centre). A design becomes model parameters through `rollersim.blade.params.RollerDamper.from_tuning` (a
solid steel ball, as `rollersim simulate`), so that a sweep's cell, an optimum and ``rollersim
simulate`` with the same numbers run the same model.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from rollersim.blade import params
from rollersim.blade.simulate import check_load
from rollersim.core.artefacts import Model, load_model
from rollersim.core.validation import InputError, check_range
from rollersim.loads.record import LoadRecord, load_sha256

#: Design variables in their fixed order (the sensitivity directions of `rollersim.optimize.ipopt`).
DESIGN = ("freq_ratio", "mu", "x0", "mass_ratio")
DESIGN_UNITS = {"freq_ratio": "", "mu": "", "x0": "m", "mass_ratio": ""}
FRICTIONS = ("sign", "smooth")


def check_mass_ratio(value: float) -> float:
    """m/m0 must lie in (0, 1] (as `RollerDamper.from_tuning` checks it), before any computation."""
    return check_range("mass_ratio", value, 0, 1, lo_open=True)


@dataclass(frozen=True, eq=False)
class Problem:
    """A blade preset on one load record, with the friction law of the runs.

    Attributes
    ----------
    preset : str
        ``"paper"`` or ``"nrel5mw"`` (`rollersim.blade.params.preset`).
    load : LoadRecord
        The shared load f0(t) (N).
    friction : {"sign", "smooth"}
        sign(θ̇) (eq. 18) or tanh(θ̇/ε).
    eps : float
        ε of tanh(θ̇/ε) (rad/s); ignored by the sign variant (the model still takes it as a parameter).
    x0_origin : {"hub", "root"}
        Origin of x0.
    reduced : rollersim.turbine.reduced.ReducedInputs, optional
        The reduced model of a turbine load: its ``blade(x0, x0_origin)`` replaces the preset's (the consistent
        model's blade is the turbine's at its coupled edgewise mode, tuned against its rotating-frame frequency).
    """

    preset: str
    load: LoadRecord
    friction: str = "sign"
    eps: float = 1e-3
    x0_origin: params.Origin = "hub"
    reduced: object | None = None
    _blades: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        if self.preset not in params.PRESETS:
            raise InputError(f"preset = {self.preset!r}; allowed: {', '.join(params.PRESETS)}")
        if self.friction not in FRICTIONS:
            raise InputError(f"friction = {self.friction!r}; allowed: {', '.join(FRICTIONS)}")
        check_range("eps", self.eps, 0, lo_open=True, unit="rad/s")
        if self.load.t.size < 3:
            raise InputError(f"load has {self.load.t.size} samples; a sweep needs at least 3")
        # The load check of `rollersim simulate`, so that no sweep or optimum is computed on a load it refuses; it
        # needs the blade alone (k0, m0, Ω, L), which does not depend on x0 (as `sigma0`).
        check_load(self.blade(45.0), self.load)

    @property
    def model(self) -> Model:
        """The blade–roller model."""
        return load_model("blade_roller")

    @property
    def variant(self) -> str:
        """Function variant of the friction law."""
        return "smooth" if self.friction == "smooth" else ""

    @property
    def t0(self) -> float:
        """Start time of the record (s)."""
        return float(self.load.t[0])

    @property
    def dt(self) -> float:
        """Time step (s): the load's."""
        return self.load.dt

    def initial(self, damper: bool = True) -> np.ndarray:
        """The runs' initial state: [q, θ, q̇, θ̇] with the damper, [q, q̇] without (the model's state order).

        Where the turbine's blade 1 is for a turbine load's reduced model
        (`rollersim.turbine.reduced.ReducedInputs.initial_state`, as `rollersim simulate` starts), else at rest.
        """
        if self.reduced is not None:
            return np.asarray(self.reduced.initial_state(damper), dtype=float)
        return np.zeros(4 if damper else 2)

    def initial_states(self, n_states: int, n_cases: int) -> np.ndarray:
        """`initial` for `n_cases` runs of a kernel with `n_states` states (n_states × n_cases).

        The sensitivity states of `rollersim.optimize.ipopt`'s kernel start at zero: the start does not depend
        on the design.
        """
        X = np.zeros((n_states, n_cases))
        x = self.initial(True)
        X[: x.size] = x[:, None]
        return X

    def blade(self, x0: float) -> params.BladeModal:
        """The preset's (or the reduced model's) blade with the damper at x0 (m), cached."""
        if x0 not in self._blades:
            if self.reduced is not None:
                self._blades[x0] = self.reduced.blade(x0, self.x0_origin)
            else:
                self._blades[x0] = params.preset(self.preset, x0=x0, x0_origin=self.x0_origin)
        return self._blades[x0]

    def values(self, freq_ratio: float, mu: float, x0: float, mass_ratio: float, eps: float | None = None) -> dict:
        """Every model parameter of one design, by name (validated)."""
        check_mass_ratio(mass_ratio)
        blade = self.blade(float(x0))
        damper = params.RollerDamper.from_tuning(blade, mass_ratio, freq_ratio, mu)
        return params.parameter_values(blade, damper, self.eps if eps is None else eps)

    def vector(
        self, freq_ratio: float, mu: float, x0: float, mass_ratio: float, eps: float | None = None
    ) -> np.ndarray:
        """The model's parameter vector (manifest order) of one design."""
        v = self.values(freq_ratio, mu, x0, mass_ratio, eps)
        return np.array([v[n] for n in self.model.param_names])

    def omega_d(self, freq_ratio: float, x0: float) -> float:
        """ωd = (ωd/ω) ω (rad/s, eq. 24), ω the blade's `tuning_frequency` (ω0 of the paper's blades)."""
        return freq_ratio * self.blade(float(x0)).tuning_frequency

    def describe_model(self) -> dict:
        """The reduced model, the f0 part and the frequency ωd/ω refers to, as NetCDF attributes and for summaries."""
        out = {"freq_ratio_reference": self.blade(45.0).tuning_reference}
        if self.reduced is not None:
            out |= self.reduced.attrs()
        return out

    def Re(self, freq_ratio: float, x0: float) -> float:  # noqa: N802  (the paper's symbol)
        """Equivalent pendulum length x0 Ω²/ωd² (m, eq. 24)."""
        blade = self.blade(float(x0))
        return blade.x0_hub * blade.Omega**2 / self.omega_d(freq_ratio, x0) ** 2

    @functools.cached_property
    def sigma0(self) -> float:
        """σ_q of the blade without damper on this load (m): the reference of η, eq. (25)."""
        from rollersim.kernel.run import run_rk4  # noqa: PLC0415  (imports the kernel module lazily)

        blade_model = load_model("blade")
        # The blade alone (m0, k0, c0, Ω) does not depend on where the damper would sit.
        vals = params.parameter_values(self.blade(45.0), None, None)
        p = np.array([vals[n] for n in blade_model.param_names])
        X, _ = run_rk4(blade_model, "", self.initial(False), self.load.f0, self.t0, self.dt, p)
        sigma = float(X[0].std())
        if not sigma > 0 or not math.isfinite(sigma):
            raise InputError("the uncontrolled blade's σ_q on this load is 0: η of eq. (25) is undefined")
        return sigma

    def describe_load(self) -> dict:
        """The load's description and hash, with the reduced model and the tuning reference (`describe_model`)."""
        out = {"label": self.load.label, "sha256": load_sha256(self.load), "synthetic": bool(self.load.synthetic)}
        return out | self.describe_model()
