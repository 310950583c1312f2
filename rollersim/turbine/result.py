"""The result of a coupled turbine run: its channels over time (`TurbineResult`), f0 as a load, a Dataset.

`TurbineResult` holds every output channel of a run (`rollersim.turbine.channels`: OpenFAST names and units
where OpenFAST has one, the generalised coordinates and the edgewise modal loads f0_1..3) on the simulation's
clock, with the run's description. `TurbineResult.del_` gives a channel's damage-equivalent load
(`rollersim.turbine.fatigue`), `TurbineResult.f0` gives a blade's f0 as a `rollersim.LoadRecord`, the
load the 2-DOF model takes (`channels.F0_DEFINITION`); `TurbineResult.to_xarray` gives an `xarray.Dataset`,
`TurbineResult.openfast_text` the run as an OpenFAST text output (``.out``) that NREL's readers load
(`openfast_io.FAST_output_reader`).
The run loop (`rollersim.turbine.run`) makes it; the load pipeline, the studies and the CLI read it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rollersim.core.validation import InputError
from rollersim.turbine import channels as ch
from rollersim.turbine import fatigue

#: The first words of the description line of a ``.out`` file that rollersim wrote (`TurbineResult.openfast_text`).
OPENFAST_SIGNATURE = "Description from rollersim:"


def openfast_unit(unit: str) -> str:
    """A channel's unit as OpenFAST writes it: in brackets, words joined by ``-`` (``kN m`` → ``(kN-m)``)."""
    return "(" + ("-".join(unit.split()) or "-") + ")"


@dataclass(frozen=True)
class TurbineResult:
    """Channels of a turbine run over time.

    Attributes
    ----------
    t : numpy.ndarray
        Time (s), the simulation's clock (starts at t_settle).
    channels : dict of str to numpy.ndarray
        Every channel by name (`channels`; OpenFAST names and units where OpenFAST has one).
    units, descriptions : dict of str to str
        Per channel.
    attrs : dict
        The run's description: model, backend, wind, operating point, dt, t_settle, …
    """

    t: np.ndarray
    channels: dict
    units: dict
    descriptions: dict
    attrs: dict

    def __getitem__(self, name: str) -> np.ndarray:
        return self.channels[name]

    def del_(self, name: str, m: float, f_eq: float = fatigue.F_EQ_DEFAULT) -> float:
        """Damage-equivalent load of channel `name` (its unit), `rollersim.turbine.fatigue.damage_equivalent_load`.

        Parameters
        ----------
        name : str
            A channel of the run, e.g. ``"RootMxc1"`` (kN m).
        m : float
            Wöhler exponent (-), > 0: 10 for the composite blades, 4 for the steel tower.
        f_eq : float
            Equivalent frequency (Hz); N_eq = f_eq · T with T = t[-1] − t[0], the record's duration.

        Raises
        ------
        InputError
            `name` is not a channel of the run, or m, f_eq are not positive.
        """
        if name not in self.channels:
            loads = [n for n in self.channels if n.startswith(("Root", "TwrBs"))]
            raise InputError(f"channel = {name!r} is not a channel of this run; loads: {', '.join(loads)}")
        return fatigue.damage_equivalent_load(self.channels[name], m, float(self.t[-1] - self.t[0]), f_eq)

    def f0(self, blade: int = 1):
        """Blade `blade`'s edgewise modal load (`channels.F0_DEFINITION`) as a `rollersim.LoadRecord`."""
        from rollersim.loads.record import LoadRecord  # noqa: PLC0415

        if blade not in (1, 2, 3):
            raise InputError(f"blade = {blade!r}; allowed: 1, 2, 3")
        meta = {k: v for k, v in self.attrs.items() if isinstance(v, str | int | float)}
        return LoadRecord(
            t=self.t,
            f0=self.channels[f"f0_{blade}"],
            label=f"turbine f0 of blade {blade} ({self.attrs['wind']})",
            synthetic=False,
            meta=meta,
        )

    def to_xarray(self):
        """An `xarray.Dataset`: the channels on coordinate ``t`` with units and descriptions, attrs of the run."""
        import xarray as xr  # noqa: PLC0415

        data = {
            n: ("t", v, {"units": self.units[n], "long_name": self.descriptions[n]}) for n, v in self.channels.items()
        }
        data["f0"][2]["long_name"] += ". " + ch.F0_DEFINITION.replace("\n", " ")
        attrs = {k: v for k, v in self.attrs.items() if isinstance(v, str | int | float)}
        attrs |= {"label": f"turbine f0 of blade 1 ({self.attrs['wind']})", "synthetic": 0}
        return xr.Dataset(
            data, coords={"t": ("t", self.t, {"units": "s", "long_name": "time (OpenFAST Time)"})}, attrs=attrs
        )

    def openfast_text(self) -> str:
        """The run as an OpenFAST text output file (``.out``): what OpenFAST's ``OutFileFmt = 1`` writes.

        Eight header lines (a blank line, the program, its model, a blank line, the description, a blank line,
        the channel names, their units in brackets, OpenFAST's: ``(kN-m)``, ``(deg)``, ``(rpm)``, ``(kW)``),
        then one tab-separated row per output time, ``Time`` (s) first. The layout `openfast_io`'s
        ``FAST_output_reader.load_ascii_output`` reads (OpenFAST, ``WrOutputLine``: names on line 7, units on
        line 8). Values in ``%.7e``, 8 significant digits (OpenFAST's default ``OutFmt = "ES10.3E2"`` keeps 4).
        Channels that OpenFAST lacks (the generalised coordinates,
        ``f0_1..3``) keep rollersim's names.
        """
        names = ["Time", *self.channels]
        units = ["(s)", *(openfast_unit(self.units[n]) for n in self.channels)]
        description = (
            f"{OPENFAST_SIGNATURE} {self.attrs.get('model', 'turbine')} in {self.attrs.get('wind', 'wind')}, "
            f"dt = {self.attrs.get('dt', float('nan')):g} s, after {self.attrs.get('t_settle', 0.0):g} s of start-up"
        )
        header = [
            "",
            "Predictions were generated by rollersim (OpenFAST's text output format, OutFileFmt = 1)",
            f"model: {self.attrs.get('model', '')}, backend {self.attrs.get('backend', '')}",
            "",
            " ".join(description.split()),
            "",
            "\t".join(names),
            "\t".join(units),
        ]
        table = np.column_stack([self.t, *self.channels.values()])
        rows = ["\t".join(f"{v:.7e}" for v in row) for row in table]
        return "\n".join(header + rows) + "\n"
