"""Sphinx configuration of rollersim's documentation site (``python -m sphinx -W -b html docs docs/_build``).

The API reference is written at build time from the package itself (`_write_api_pages`), one page per room of
`rollersim` in the order of its layers (``tests/test_layers.py``), so that a new module appears without an edit
here; the thin forwarders of moved module paths (`rollersim._moved.MOVED`) are left out.
"""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import rollersim  # noqa: E402
from rollersim._moved import MOVED  # noqa: E402

project = "rollersim"
author = "rollersim contributors"
copyright = "rollersim contributors, MIT licence"
release = version = "0.2.0"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "myst_parser",  # the README's Reliability section, included as it stands (Markdown)
]
source_suffix = {".rst": "restructuredtext"}
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
# A class's "Attributes" section as fields of the class: its dataclass fields are documented as members already.
napoleon_use_ivar = True
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
# Type hints stay in the signatures: the docstrings' Parameters sections say the units.
autodoc_typehints = "signature"
# Docstrings name code in single backticks (numpydoc's convention): rendered as literal text, not as links.
default_role = "code"
exclude_patterns = ["_build"]
html_theme = "alabaster"
html_theme_options = {"description": "roller dampers for wind-turbine blades", "page_width": "1100px"}
# A name documented in two rooms (a re-export) is not an error of the docs; the README's links to its own sections
# outside the included Reliability section have no target here.
suppress_warnings = ["ref.python", "myst.xref_missing"]

#: The rooms of the runtime package, lowest layer first (tests/test_layers.py LAYERS), with one line each.
ROOMS = {
    "core": "artefacts, manifests, the output transaction, input checks, progress, interrupts",
    "kernel": "the RK4 kernels, compiled and batched",
    "loads": "load records, the load file format, the synthetic load",
    "blade": "the blade presets, modal analysis, the 2-DOF simulation, plausibility, plots",
    "wind": "turbulence fields: the paper's AR(1), IEC 61400-1 Kaimal, TurbSim files",
    "turbine": "the coupled NREL 5 MW: structure, BEM, control, runs, loads, linearisation",
    "optimize": "sweeps, IPOPT optimisation, stores",
    "export": "the standalone C99 package",
    "studies": "the paper's studies (Sections 4.1-4.3) and their report",
    "bench": "benchmarks",
    "cli": "the command line",
}


def _modules(room: str) -> list[str]:
    """The modules of `room`, in file-name order, without moved forwarders."""
    names = [f"rollersim.{room}"]
    for p in sorted((ROOT / "rollersim" / room).glob("*.py")):
        name = f"rollersim.{room}.{p.stem}"
        if p.stem != "__init__" and name not in MOVED:
            names.append(name)
    return names


def _write_api_pages() -> None:
    """Write ``api/<room>.rst`` (automodule of each module) and ``api/index.rst``; unchanged files stay untouched."""
    folder = Path(__file__).parent / "api"
    folder.mkdir(exist_ok=True)
    pages = {}
    for room, what in ROOMS.items():
        title = f"rollersim.{room}: {what}"
        lines = [title, "=" * len(title), ""]
        for name in _modules(room):
            lines += [name, "-" * len(name), "", f".. automodule:: {name}", ""]
        pages[f"{room}.rst"] = "\n".join(lines)
    top = "rollersim: the package's top level"
    pages["top.rst"] = "\n".join(
        [top, "=" * len(top), "", ".. automodule:: rollersim", "   :no-members:", "", "It exports:", ""]
        + [f"* ``rollersim.{n}``" for n in rollersim.__all__]
        + ["", "each documented in its room below.", ""]
    )
    index = ["API reference", "=============", "", ".. toctree::", "   :maxdepth: 1", ""]
    index += ["   top"] + [f"   {room}" for room in ROOMS]
    pages["index.rst"] = "\n".join(index) + "\n"
    for name, text in pages.items():
        path = folder / name
        if not path.is_file() or path.read_text() != text:
            path.write_text(text)


def _plain_bars(app, what, name, obj, options, lines) -> None:
    """Escape ``|`` in the docstrings' prose: ``|x|`` and ``|λ| dt`` are absolute values, not substitutions.

    A table's line (starting and ending with ``|``, or starting with ``+``) keeps its bars.
    """
    for i, line in enumerate(lines):
        row = line.strip()
        if "|" in line and not (row.startswith("+") or (row.startswith("|") and row.endswith("|"))):
            lines[i] = line.replace("|", "\\|")


def setup(app) -> None:
    """Register `_plain_bars`."""
    app.connect("autodoc-process-docstring", _plain_bars)


_write_api_pages()
