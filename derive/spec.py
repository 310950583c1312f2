"""What a model module hands the emitter: the systems, and the names and units of every argument."""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from derive.lagrange import LagrangianSystem


@dataclass(frozen=True)
class Quantity:
    """A named argument of the generated functions: its SymPy symbol, SI unit and meaning."""

    symbol: sp.Symbol
    unit: str
    description: str

    @property
    def name(self) -> str:
        """The symbol's name, as used in generated code and manifests."""
        return self.symbol.name


@dataclass(frozen=True)
class ExtraFunction:
    """A further generated function ``{model}_{what}`` of model quantities other than M and f.

    Attributes
    ----------
    what : str
        Name suffix of the function.
    args : tuple of str
        Argument names in order: ``"x"``, ``"u"``, ``"t"``, ``"p"`` are the model's; others are declared in
        `extra_args`.
    extra_args : dict of str to tuple of Quantity
        The further arguments' entries, in order (listed in the manifest under ``extra_arguments``).
    outputs : tuple of (str, sympy.Matrix)
        Output names and their expressions in the arguments' symbols.
    description : str
        One line: what the outputs are, with units.
    """

    what: str
    args: tuple[str, ...]
    extra_args: dict[str, tuple[Quantity, ...]]
    outputs: tuple[tuple[str, sp.Matrix], ...]
    description: str


@dataclass(frozen=True)
class ModelSpec:
    """A model ready for emission.

    Attributes
    ----------
    name : str
        Model name; generated functions are ``{name}_{what}``.
    description : str
        One line, with the paper's equation numbers.
    source : str
        Path of the model module relative to the repository root (hashed into the manifest).
    variants : dict of str to LagrangianSystem
        The system per variant; ``""`` is the default, other keys suffix the function names
        (e.g. ``"smooth"`` → ``{name}_xdot_smooth``). All variants share T and U, hence M.
    states : tuple of Quantity
        Coordinates then rates, in the order of the state vector x.
    inputs : tuple of Quantity
        Exogenous inputs, in the order of the input vector.
    time : Quantity
        The time argument.
    params : tuple of Quantity
        The generated parameter vector, in order. System parameters left out of it must not appear
        in M or f (checked); they are set to zero in the energy outputs.
    options : dict
        Derivation options that change the artefacts (hashed into the manifest).
    extra : tuple of ExtraFunction
        Further functions of the same symbols (e.g. kinematics for the aerodynamics).
    """

    name: str
    description: str
    source: str
    variants: dict[str, LagrangianSystem]
    states: tuple[Quantity, ...]
    inputs: tuple[Quantity, ...]
    time: Quantity
    params: tuple[Quantity, ...]
    options: dict = field(default_factory=dict)
    extra: tuple[ExtraFunction, ...] = ()

    @property
    def default(self) -> LagrangianSystem:
        """The default variant's system."""
        return self.variants[""]
