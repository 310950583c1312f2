"""What every study of the paper shares: its size, its loads, the 15 m/s optimum, and the form of its results.

A study is a function ``study(ctx: Context) -> StudyResult``. It reads its inputs through the `Context`
(the turbine loads, the Fig. 7 optimum, the blade presets), writes its figures into ``ctx.folder`` and
returns `Comparison` rows: for each number the paper states, the paper's value beside rollersim's, per
blade preset, with a note on the cause of a notable difference. `rollersim.studies.paper.run` calls the
studies in order and writes the report.

Loads. Every study runs on the edgewise modal load of blade 1 of the 13-DOF turbine
(`rollersim.turbine.loads`), in the paper's reading (`LOAD_PART`, `rollersim.turbine.channels.F0_DEFINITION`): the
aerodynamic modal load
``f0aero_1``, without the blade's gravity. See `LOAD_PART_WHY`.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import time
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rollersim.core.progress import Progress
from rollersim.core.validation import InputError

#: The two blade presets the studies run on (`rollersim.blade.params.PRESETS`).
PRESETS = ("paper", "nrel5mw")
#: Panel letters of a figure, (a) onwards across all its rows: a letter is never repeated within a figure.
PANEL_LETTERS = "abcdefghijklmnopqrstuvwxyz"
#: The damper position of Sections 4.1–4.3 (m from the hub centre).
X0 = 45.0
#: The mass ratios of Fig. 7.
MASS_RATIOS = (0.01, 0.02, 0.03, 0.04)
#: The mass ratio of Figs. 11–15, Tables 2–3.
MASS_RATIO = 0.02
#: The paper's design wind: V0 (m/s), I (-).
V0, I = 15.0, 0.1  # noqa: E741  (the paper's name of the intensity)
#: The turbulence seed of the headline cases (the paper's one realisation stands against ours).
SEED = 1
#: Which part of the turbine's f0 the studies use: ``"aero"`` (f0aero_1), the paper's reading of its f0, with the
#: paper's open-loop procedure (`rollersim.turbine.reduced`, ``"paper"``); `simulate`, `sweep` and `optimize`
#: default to the whole f0 on the consistent reduced model instead (`rollersim.turbine.loads.DEFAULT_PART`).
LOAD_PART = "aero"
LOAD_PART_WHY = (
    "The paper does not say which terms its f0 holds. Its figures do: σq,0 = 0.1684 m with a mean of "
    "0.225 m and a 'low peak' at Ω leaves room for a 1P amplitude of at most 0.24 m, but the blade's own gravity "
    "alone gives 0.44 m in the reconstructed turbine. The aerodynamic modal load (the virtual work of the BEM "
    "loads on the edgewise mode, f0aero_1) reproduces the paper's σq,0, maximum and mean to within 10 %; the "
    "total load (gravity and inertial coupling included, f0_1) gives twice the paper's σq,0, almost all of it at "
    "1P where the damper cannot act. The studies use the aerodynamic load; Fig. 11 also reports the total one."
)


#: Why the `nrel5mw` preset reduces less than the `paper` preset on the same load: measured facts, not a fit.
NREL5MW_NOTE = (
    "nrel5mw is rollersim's own modal analysis of the blade: k0 = 6.99e4 N/m and ω0 = 7.015 rad/s against "
    "Table 1's 5.8e4 N/m and 6.679 rad/s, the turbine's own edgewise mode, on a load whose resonant content "
    "peaks at the coupled edgewise frequency (6.88 rad/s); it responds less to the same load and the damper "
    "removes less of it"
)


@dataclass(frozen=True)
class Size:
    """How big the studies are: the full size reproduces the paper, `QUICK` is the same code, smaller.

    Attributes
    ----------
    name : str
        ``"full"`` or ``"quick"``.
    t : float
        Record length of every load and run (s), after the turbine's start-up.
    grid : int
        Points per axis of Fig. 7's (ωd/ω0, μ) grid.
    position_grid : int
        Points per axis of the (ωd/ω0, μ) grid searched at each (m, x0) of Figs. 9–10.
    n_x0 : int
        Damper positions of Figs. 9–10.
    seeds : tuple of int
        Turbulence seeds of the realisation scatter.
    coupled_grid : int
        Points per axis of the (ωd/ω0, μ) grid run on turbine16 for the coupled optimum of Section 4.3 (one seed,
        records of `t`).
    coupled_search : int
        Batches of the compass search on turbine16 after the grid (`rollersim.optimize.coupled.local_search`;
        0: the search's start, the consistent reduced model's optimum, alone).
    """

    name: str
    t: float
    grid: int
    position_grid: int
    n_x0: int
    seeds: tuple[int, ...]
    coupled_grid: int = 3
    coupled_search: int = 0


FULL = Size("full", t=600.0, grid=41, position_grid=15, n_x0=12, seeds=(1, 2, 3, 4, 5), coupled_grid=9,
            coupled_search=16)  # fmt: skip
QUICK = Size("quick", t=150.0, grid=11, position_grid=7, n_x0=4, seeds=(1, 2), coupled_grid=3, coupled_search=0)


@dataclass(frozen=True)
class Comparison:
    """One number of the paper beside rollersim's.

    Attributes
    ----------
    quantity : str
        What it is, in the paper's words (e.g. "η at the optimum, m = 0.02 m0").
    unit : str
        Unit of the values ("m", "rad", "rad/s", "%", "-"); percentages are stored in percent.
    paper : float or None
        The paper's value (None where the paper states none, e.g. a quantity it only plots).
    ours : dict of str to float
        rollersim's value per blade preset (or per model, e.g. ``{"turbine16": …}``).
    spread : dict of str to float
        Standard deviation over the seeds of the realisation scatter, where it was run.
    mean : dict of str to float
        Mean over the seeds of the realisation scatter, where it was run.
    source : str
        Where the paper states it ("Fig. 7 caption", "Table 2", "Section 4.2").
    note : str
        The cause of a notable difference, in one line.
    """

    quantity: str
    unit: str
    paper: float | None
    ours: dict[str, float]
    spread: dict[str, float] = field(default_factory=dict)
    source: str = ""
    note: str = ""
    mean: dict[str, float] = field(default_factory=dict)

    def difference(self, key: str) -> float | None:
        """The value of rollersim for `key` minus the paper's (None where either is missing)."""
        value = self.ours.get(key)
        if self.paper is None or value is None or not math.isfinite(value):
            return None
        return value - self.paper

    def as_dict(self) -> dict:
        """Plain values, for the report's JSON."""
        return {
            "quantity": self.quantity,
            "unit": self.unit,
            "paper": self.paper,
            "ours": dict(self.ours),
            "spread": dict(self.spread),
            "mean": dict(self.mean),
            "source": self.source,
            "note": self.note,
        }


@dataclass
class StudyResult:
    """What one study gives the report.

    Attributes
    ----------
    key : str
        Short name (``"fig7"``), also the stem of its figure files.
    title : str
        Section title in the report.
    comparisons : list of Comparison
        Its numbers beside the paper's.
    figures : list of str
        File names of its figures in the output folder.
    text : str
        Markdown of its own (extra tables, what a figure shows), placed after the comparison table.
    seconds : float
        Wall time of the study (s), filled in by the runner.
    """

    key: str
    title: str
    comparisons: list[Comparison] = field(default_factory=list)
    figures: list[str] = field(default_factory=list)
    text: str = ""
    seconds: float = 0.0


def percent(x: float) -> float:
    """A ratio as percent."""
    return 100.0 * float(x)


def over_seeds(values: dict[str, list[float]]) -> tuple[dict[str, float], dict[str, float]]:
    """Mean and standard deviation over the seeds, per key: the `Comparison.mean` and `.spread` fields."""
    return (
        {k: float(np.mean(v)) for k, v in values.items()},
        {k: float(np.std(v)) for k, v in values.items()},
    )


class Context:
    """The shared inputs of one `rollersim paper` run, computed once and reused by every study.

    Parameters
    ----------
    folder : path
        Where studies write their figures (the staging folder of the run's `OutputSet`).
    size : Size
        `FULL` or `QUICK`.
    presets : tuple of str
        Blade presets to run (default both).
    store_root : path, optional
        Where the sweep stores live; each sweep's store is named by the hash of what it computes, so a
        killed run resumes it and a changed input starts a new one. Default: ``cache_dir()/paper``.
    progress : bool
        Progress bars and stage lines on stderr.
    say : callable, optional
        Where stage lines go (default: stderr when `progress`).
    """

    def __init__(
        self,
        folder: str | Path,
        size: Size = FULL,
        *,
        presets: tuple[str, ...] = PRESETS,
        store_root: str | Path | None = None,
        progress: bool = False,
        say: Callable[[str], None] | None = None,
    ):
        from rollersim.blade.params import PRESETS as KNOWN  # noqa: PLC0415

        unknown = [p for p in presets if p not in KNOWN]
        if unknown or not presets:
            raise InputError(f"presets = {presets!r}; allowed: a non-empty subset of {', '.join(KNOWN)}")
        self.folder = Path(folder)
        self.size = size
        self.presets = tuple(presets)
        if store_root is None:
            from rollersim.core.artefacts import cache_dir  # noqa: PLC0415

            store_root = cache_dir() / "paper"
        self.store_root = Path(store_root)
        self.progress = progress
        self._say = say
        self._loads: dict[tuple, object] = {}
        self._sweeps: dict[str, object] = {}
        self._pairs: dict[tuple[str, str], tuple] = {}
        self.optima: dict[tuple[str, float], dict[str, float]] = {}

    def say(self, text: str) -> None:
        """One stage line (stderr, or the `say` callable), when progress is on."""
        if self._say is not None:
            self._say(text)
        elif self.progress:
            print(text, file=sys.stderr, flush=True)

    def figure(self, name: str) -> Path:
        """The path of a figure file `name` in the output folder."""
        return self.folder / name

    def load_spec(self, V0: float = V0, I: float = I, seed: int = SEED):  # noqa: E741
        """The `rollersim.turbine.loads.LoadSpec` of a study load (record length of the size), on the paper's field."""
        from rollersim.turbine.loads import LoadSpec  # noqa: PLC0415

        return LoadSpec(V0=V0, I=I, seed=seed, t=self.size.t, turbulence="paper")

    def load(self, V0: float = V0, I: float = I, seed: int = SEED, part: str = LOAD_PART):  # noqa: E741
        """Blade 1's edgewise modal load (a `LoadRecord`, N) of the turbine in turbulence, cached on disk."""
        key = (float(V0), float(I), int(seed), part)
        if key not in self._loads:
            from rollersim.turbine.loads import cache_path, turbine_load  # noqa: PLC0415

            spec = self.load_spec(V0, I, seed)
            if not cache_path(spec).exists():
                self.say(f"  turbine load V0 = {V0:g} m/s, I = {I:g}, seed {seed}, {self.size.t:g} s ...")
            with Progress("turbine load") if self.progress else nullcontext() as report:
                self._loads[key] = turbine_load(spec, part=part, progress=report)
        return self._loads[key]

    def turbine_run(self, V0: float = V0, I: float = I, seed: int = SEED):  # noqa: E741
        """The whole 13-DOF run behind `load` (an `xarray.Dataset` of every channel), from the same cache."""
        import xarray as xr  # noqa: PLC0415

        from rollersim.turbine.loads import cached_loads  # noqa: PLC0415

        with xr.open_dataset(cached_loads(self.load_spec(V0, I, seed)), engine="scipy") as ds:
            return ds.load()

    def problem(self, preset: str, load=None):
        """The `rollersim.optimize.Problem` of `preset` on `load` (default: the design load)."""
        from rollersim.optimize.problem import Problem  # noqa: PLC0415

        return Problem(preset, self.load() if load is None else load)

    def store(self, problem, grid) -> Path:
        """The resumable store of one sweep: named by the sha256 of the sweep's identity."""
        from rollersim.optimize.sweep import identity  # noqa: PLC0415

        text = json.dumps(identity(problem, grid), sort_keys=True, default=str)
        return self.store_root / hashlib.sha256(text.encode()).hexdigest()[:24]

    def sweep(self, problem, grid):
        """Run (or resume, or reuse from this run) the sweep of `grid` on `problem`: its dataset."""
        from rollersim.optimize.sweep import sweep  # noqa: PLC0415

        path = self.store(problem, grid)
        if path.name not in self._sweeps:
            self.store_root.mkdir(parents=True, exist_ok=True)
            t0 = time.perf_counter()
            res = sweep(problem, grid, path, progress=self.progress)
            self.say(f"  sweep of {grid.n_cases} cases: {time.perf_counter() - t0:.1f} s ({res.reused} tasks reused)")
            self._sweeps[path.name] = res.dataset
        return self._sweeps[path.name]

    def fig7_grid(self, mass_ratios=MASS_RATIOS, x0: float = X0):
        """Fig. 7's grid at this size: ωd/ω0 0.85–1.05 × μ 0–0.08."""
        from rollersim.optimize.sweep import Grid  # noqa: PLC0415

        n = self.size.grid
        return Grid(tuple(mass_ratios), (x0,), tuple(np.linspace(0.85, 1.05, n)), tuple(np.linspace(0.0, 0.08, n)))

    def optimum(self, preset: str, mass_ratio: float = MASS_RATIO) -> dict[str, float]:
        """The Fig. 7 grid optimum of `preset` at `mass_ratio` on the design load: freq_ratio, mu, eta, theta_max."""
        from rollersim.optimize.sweep import grid_optimum  # noqa: PLC0415

        key = (preset, float(mass_ratio))
        if key not in self.optima:
            ratios = MASS_RATIOS if mass_ratio in MASS_RATIOS else (mass_ratio,)
            ds = self.sweep(self.problem(preset), self.fig7_grid(ratios))
            for mr in ratios:
                self.optima[(preset, float(mr))] = grid_optimum(ds, mr)
        return self.optima[key]

    def blade(self, preset: str, x0: float = X0):
        """The preset's blade with the damper at x0 (m from the hub centre)."""
        from rollersim.blade.params import preset as make  # noqa: PLC0415

        return make(preset, x0=x0)

    def pair(self, preset: str, load) -> tuple:
        """The Fig. 11 pair on `load`: (uncontrolled, controlled) runs of `preset` with its optimum damper.

        m = `MASS_RATIO` m0 at `X0`, tuned by `damper`; each pair is run once per load (keyed by the load's
        samples), however many studies read it.
        """
        from rollersim.blade.simulate import simulate  # noqa: PLC0415
        from rollersim.optimize.problem import load_sha256  # noqa: PLC0415

        key = (preset, load_sha256(load))
        if key not in self._pairs:
            blade = self.blade(preset)
            self._pairs[key] = (simulate(blade, None, load), simulate(blade, self.damper(preset), load))
        return self._pairs[key]

    def damper(self, preset: str, mass_ratio: float = MASS_RATIO, x0: float = X0):
        """The optimum damper of `preset` (Fig. 7 grid) for `mass_ratio` at x0."""
        from rollersim.blade.params import RollerDamper  # noqa: PLC0415

        opt = self.optimum(preset, mass_ratio)
        return RollerDamper.from_tuning(self.blade(preset, x0), mass_ratio, opt["freq_ratio"], opt["mu"])
