"""Export a generated model as a self-contained C99 package for embedded targets (``rollersim export-c``).

An export holds, for any model of ``generated/`` (everything is read from its manifest):

* ``{model}_model.c/.h``: ``{model}_coeffs``, ``{model}_harmonics`` and ``{model}_rk4_step``, emitted
  by `rollersim.kernel.emit` from the SX instructions of ``{model}_coeffs``, ``{model}_harmonics`` and
  the RK4 step of ``{model}_xdot_harmonic`` (`rollersim.kernel.batched.step_functions`): the code the
  runtime's compiled kernel runs, here as plain C99 in ``double`` or truly single-precision ``float``
  (float literals, ``sinf``/``cosf``; the build has ``-Wdouble-promotion``).
* ``{model}.h/.c``: the project's API: a parameter struct with the manifest's names and units, the range
  checks of `rollersim.blade.params.PARAMETER_RULES` returning a status that names the field, and a fixed-step
  RK4 stepper and simulate loop that carry the harmonics by rotation as `rollersim.kernel.rk4` does.
* ``main.c`` (``{model}_sim PARAMS.csv LOAD.csv > TRAJ.csv``), a Makefile, a CMakeLists.txt, a README.
* ``export.json``: what the export was made from (the model manifest's hashes, precision, CasADi
  version, the exporter's own hash) and the sha256 of every file, for `check_export`.

``{model}_coeffs`` and ``{model}_harmonics`` run once at init and ``{model}_rk4_step`` at each step: the
step the Python runtime's compiled path integrates, so the exported double C agrees with it to
rounding, skips the parameter-only subexpressions at every stage, and calls no sin/cos for the
harmonics of the rotor angle (rotated exactly from stage to stage, evaluated afresh every `CHUNK` steps).

An export is written into a temporary folder beside its target and renamed into place: a reader sees
the old export or the new one, never a mixture.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import textwrap
from collections.abc import Callable
from pathlib import Path

import casadi as ca
import numpy as np

from rollersim.blade.params import PARAMETER_RULES
from rollersim.core import manifest
from rollersim.core.artefacts import Model, StaleArtefactError, generated_dir, load_model, verify
from rollersim.core.outputs import OutputSet, read_record
from rollersim.core.validation import InputError, UserError, as_written, check_range
from rollersim.kernel.emit import EmitError, emit_function
from rollersim.kernel.rk4 import CHUNK
from rollersim.kernel.templates import TEMPLATES, render_template

#: The build flags of the issue, used by the exported Makefile, the tests and the benchmark. No ``-Wno-*``.
#: -Wdouble-promotion: the float flavour must not compute in double anywhere (an FPU without double).
CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wdouble-promotion", "-O2")
EXPORT_MANIFEST = "export.json"
SCHEMA = 1
PRECISIONS = ("double", "float")
#: Significant digits that round-trip a value through text (the TRAJ.csv columns).
_DIGITS = {"double": 17, "float": 9}
#: The range of the time step, as everywhere on the Python side (`rollersim.loads.record`, `rollersim.blade.simulate`).
DT_RULE = (0.0, math.inf, True, False)

_C_KEYWORDS = frozenset({
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum",
    "extern", "float", "for", "goto", "if", "inline", "int", "long", "register", "restrict", "return",
    "short", "signed", "sizeof", "static", "struct", "switch", "typedef", "union", "unsigned", "void",
    "volatile", "while", "_Bool", "_Complex", "_Imaginary",
})  # fmt: skip
# Names whose status constant the API uses for itself (BAD_DT, BAD_STATE, ...).
_RESERVED = frozenset({"dt", "state", "time", "load", "coeffs"})
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


class ExportError(UserError, RuntimeError):
    """A model cannot be exported as it stands, or a folder is not a rollersim C export."""


def _exporter_sha256() -> str:
    """sha256 over this module and the templates: an export made by another exporter is stale."""
    h = hashlib.sha256(Path(__file__).read_bytes())
    for path in sorted(TEMPLATES.iterdir()):
        if path.suffix == ".in":
            h.update(path.name.encode() + b"\0" + path.read_bytes())
    return h.hexdigest()


def _text_sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _c_string(s: str) -> str:
    """Quote `s` as a C string literal; names, units and messages are plain ASCII by construction."""
    if not s.isascii() or not s.isprintable():
        raise ExportError(f"{s!r} is not printable ASCII and cannot become a C string")
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _comment(s: str) -> str:
    """Text safe inside a C block comment."""
    return s.replace("*/", "* /")


def _c_literal(v: float, precision: str = "double") -> str:
    """A C literal of the export's precision (``0.0f`` in float: no comparison is promoted to double)."""
    text = repr(float(v))  # shortest round-trip form, always with '.' or an exponent
    return text + "f" if precision == "float" else text


def _check_names(model: Model) -> None:
    """States, inputs and parameters become C identifiers and status constants: refuse clashes early."""
    params = model.param_names
    for name in [*model.state_names, *(q["name"] for q in model.manifest["inputs"]), *params]:
        if not _IDENTIFIER.fullmatch(name) or name in _C_KEYWORDS:
            raise ExportError(f"{model.name}: {name!r} is not usable as a C identifier")
    clash = sorted(n for n in params if n.lower() in _RESERVED)
    if clash:
        raise ExportError(
            f"{model.name}: parameter name(s) {', '.join(clash)} are reserved by the C API "
            f"({', '.join(sorted(_RESERVED))})"
        )
    upper = [n.upper() for n in params]
    if len(set(upper)) != len(upper):
        raise ExportError(f"{model.name}: parameter names differ only in case; their status constants clash")


def _rules(model: Model) -> dict[str, tuple | None]:
    """Look up every parameter in `PARAMETER_RULES` (None: no rule, finite is all that is checked)."""
    names = model.param_names
    rules = {}
    for name in names:
        rule = PARAMETER_RULES.get(name)
        for bound in rule[:2] if rule else ():
            if isinstance(bound, str) and not set(bound.split("*")) <= set(names):
                raise ExportError(
                    f"{model.name}: the range of {name} refers to {bound}, which is not a "
                    "parameter of this model (see rollersim.blade.params.PARAMETER_RULES)"
                )
        rules[name] = rule
    return rules


def _bound_text(bound: float | str) -> str:
    return bound if isinstance(bound, str) else f"{bound:g}"


def _range_text(rule: tuple | None) -> str:
    """``(0, inf)``, ``[m, inf)``, ... for a `PARAMETER_RULES` entry; ``finite`` when there is none."""
    if rule is None:
        return "finite"
    lo, hi, lo_open, hi_open = rule
    left = "(" if lo_open or lo == -math.inf else "["
    right = ")" if hi_open or hi == math.inf else "]"
    return f"{left}{_bound_text(lo)}, {_bound_text(hi)}{right}"


def _c_check(
    expr: str, rule: tuple | None, status: str, bound_expr: Callable[[str], str], precision: str = "double"
) -> str:
    """One range check as in `rollersim.core.validation.check_range`: non-finite first, then the bounds.

    Infinite bounds are left out: a finite value passes them under both open and closed comparisons.
    """
    tests = [f"!isfinite({expr})"]
    if rule is not None:
        lo, hi, lo_open, hi_open = rule
        if lo != -math.inf:
            b = bound_expr(lo) if isinstance(lo, str) else _c_literal(lo, precision)
            tests.append(f"{expr} {'<=' if lo_open else '<'} {b}")
        if hi != math.inf:
            b = bound_expr(hi) if isinstance(hi, str) else _c_literal(hi, precision)
            tests.append(f"{expr} {'>=' if hi_open else '>'} {b}")
    return f"    if ({' || '.join(tests)}) return {status};"


def _unit(unit: str) -> str:
    return "" if unit in ("", "-") else f" {unit}"


def _functions(model: Model, variant: str) -> tuple[ca.Function, ca.Function, ca.Function]:
    """``step``, ``coeffs``, ``harmonics``: the SX Functions of the runtime's kernel, sizes checked."""
    from rollersim.kernel.batched import step_functions  # noqa: PLC0415  (CasADi graphs built on demand)

    step, coeffs, harmonics = step_functions(model, variant)
    nx, nu, npar = len(model.state_names), len(model.manifest["inputs"]), len(model.param_names)
    nc, nh = coeffs.size1_out(0), harmonics.size1_out(0)
    want = [(nx, 1), (nu, 1), (nu, 1), (1, 1), (1, 1), (npar, 1), (nc, 1), (2 * nh, 1), (4 * nh, 1)]
    got = [step.size_in(i) for i in range(step.n_in())]
    if got != want or step.size_out(0) != (nx, 1) or coeffs.size_in(0) != (npar, 1):
        raise ExportError(f"{step.name()} takes {got}, expected (x, f_a, f_b, t, dt, p, c, h, rot) of sizes {want}")
    return step, coeffs, harmonics


def _model_sources(
    model: Model, fns: tuple[ca.Function, ca.Function, ca.Function], precision: str, variant: str
) -> dict[str, str]:
    """``{model}_model.c/.h``: the kernel's functions emitted as plain C99 in the export's precision."""
    step, coeffs, harmonics = fns
    name, upper = model.name, model.name.upper()
    ctype = f"{name}_real"
    try:
        code = "\n".join(
            emit_function(fn, f"{name}_{what}", real=precision, ctype=ctype, lanes="1", static=False, **kw)
            for fn, what, kw in (
                (coeffs, "coeffs", {}),
                (harmonics, "harmonics", {}),
                (step, "rk4_step", {"uniform": frozenset({1, 2, 3, 4})}),
            )
        )
    except EmitError as exc:
        raise ExportError(f"{name}: {exc}") from None
    suffix = "f" if precision == "float" else ""
    values = {
        "model": name,
        "upper": upper,
        "real": precision,
        "variant_label": variant or "base",
        "casadi_version": ca.__version__,
        "functions": ", ".join(f.name() for f in (coeffs, harmonics, model.function("xdot_harmonic", variant))),
        "nx": str(step.size1_out(0)),
        "nu": str(step.size1_in(1)),
        "np": str(step.size1_in(5)),
        "nc": str(coeffs.size1_out(0)),
        "nh": str(harmonics.size1_out(0)),
        "sin": f"sin{suffix}",
        "cos": f"cos{suffix}",
    }
    return {
        f"{name}_model.c": render_template("kernel_model.c.in", values | {"code": code}),
        f"{name}_model.h": render_template("kernel_model.h.in", values),
    }


def _package(model: Model, precision: str, variant: str) -> dict[str, str]:
    """Every file of an export but export.json, by name."""
    _check_names(model)
    rules = _rules(model)
    fns = _functions(model, variant)
    coeffs, harmonics = fns[1], fns[2]
    name, upper, m = model.name, model.name.upper(), model.manifest
    states, inputs, params = m["states"], m["inputs"], m["parameters"]
    pnames = model.param_names
    m_xdot = model.function("xdot_harmonic", variant).name()

    status = [("OK", "", "no error")]
    for q in params:
        rule = rules[q["name"]]
        what = "finite" if rule is None else f"finite and in {_range_text(rule)}{_unit(q['unit'])}"
        status.append((f"BAD_{q['name'].upper()}", q["name"], f"parameter {q['name']} must be {what}"))
    status += [
        ("BAD_DT", "dt", f"the time step dt must be finite and in {_range_text(DT_RULE)} s"),
        ("BAD_STATE", "x", "the state x must be finite"),
        ("BAD_TIME", "t", "the time t must be finite"),
        ("BAD_LOAD", "load", f"every load sample ({', '.join(q['name'] for q in inputs)}) must be finite"),
        ("BAD_COEFFS", "p", f"the parameters give non-finite coefficients {coeffs.name()}(p)"),
        ("DIVERGED", "x", "the state became non-finite: the simulation diverged; reduce dt"),
    ]
    enum_lines = []
    for i, (suffix, field, message) in enumerate(status[1:], start=1):
        init = " = 1" if i == 1 else ""
        enum_lines.append(f"    {upper}_{suffix}{init}, /**< {field or 'model'}: {_comment(message)} */")

    def field_doc(q: dict) -> str:
        rng = _range_text(rules[q["name"]])
        return f"    {name}_real {q['name']}; /**< {_comment(q['description'])} ({q['unit'] or '-'}); allowed: {rng} */"

    def listing(qs: list[dict]) -> str:
        return ", ".join(f"{q['name']} ({q['unit'] or '-'})" for q in qs)

    def table(qs: list[dict], with_range: bool = False) -> str:
        rows = []
        for q in qs:
            rng = f" {_range_text(rules[q['name']])} |" if with_range else ""
            rows.append(f"| {q['name']} | {q['unit'] or '-'} |{rng} {q['description']} |")
        return "\n".join(rows)

    param_check = [
        _c_check(
            f"params->{q['name']}",
            rules[q["name"]],
            f"{upper}_BAD_{q['name'].upper()}",
            lambda b: "*".join(f"params->{n}" for n in b.split("*")),
            precision,
        )
        for q in params
    ]
    param_check.append(_c_check("dt", DT_RULE, f"{upper}_BAD_DT", str, precision))
    time_q = m["time"]
    deriv = m["derivation"]
    files_doc = {
        f"{name}_model.c, {name}_model.h": f"{name}_coeffs, {name}_harmonics and {name}_rk4_step, emitted from "
        f"the CasADi Functions {coeffs.name()}, {harmonics.name()} and {m_xdot}",
        f"{name}.h, {name}.c": "the API: parameters, range checks, RK4 step, simulate",
        "main.c": f"the command-line simulator {name}_sim (CSV in, CSV out)",
        "Makefile, CMakeLists.txt": "builds",
        EXPORT_MANIFEST: "what this export was made from, and the sha256 of every file",
    }
    values = {
        "model": name,
        "upper": upper,
        "description": _comment(m["description"]),
        "derivation_sha": deriv["sha256"],
        "precision": precision,
        "real": precision,
        "casadi_version": ca.__version__,
        "digits": str(_DIGITS[precision]),
        "nx": str(len(states)),
        "nu": str(len(inputs)),
        "np": str(len(params)),
        "nc": str(coeffs.size1_out(0)),
        "chunk": str(CHUNK),
        "functions": f"{coeffs.name()}, {harmonics.name()}, {m_xdot}",
        "state_list": listing(states),
        "input_list": listing(inputs),
        "param_list": ", ".join(pnames),
        "state_csv": ",".join(model.state_names),
        "input_csv": ",".join(q["name"] for q in inputs),
        "param_fields": "\n".join(field_doc(q) for q in params),
        "status_enum": "\n".join(enum_lines),
        "param_names": ", ".join(_c_string(n) for n in pnames),
        "param_units": ", ".join(_c_string(q["unit"]) for q in params),
        "state_names": ", ".join(_c_string(n) for n in model.state_names),
        "input_names": ", ".join(_c_string(q["name"]) for q in inputs),
        "status_fields": ", ".join(_c_string(f) for _, f, _ in status),
        "status_messages": "\n    " + ",\n    ".join(_c_string(msg) for *_, msg in status) + ",\n",
        "params_from_vector": "\n".join(f"    params->{n} = p[{i}];" for i, n in enumerate(pnames)),
        "pack_params": "\n".join(f"    sim->p[{i}] = params->{n};" for i, n in enumerate(pnames)),
        "check_params": "\n".join(param_check),
        "cflags": " ".join(CFLAGS),
        "state_table": table(states),
        "input_table": table(inputs),
        "param_table": table(params, with_range=True),
        "time_name": time_q["name"],
        "time_unit": time_q["unit"],
        "time_description": time_q["description"],
        "sources": ", ".join(f"`{s['path']}`" for s in deriv["sources"]),
        "variant_label": variant or "base",
        "file_list": "\n".join(f"* `{k}`: {v}" for k, v in files_doc.items()),
    }
    files = _model_sources(model, fns, precision, variant)
    files |= {
        f"{name}.h": render_template("api.h.in", values),
        f"{name}.c": render_template("api.c.in", values),
        "main.c": render_template("main.c.in", values),
        "Makefile": render_template("Makefile.in", values),
        "CMakeLists.txt": render_template("CMakeLists.txt.in", values),
        "README.md": render_template("README.md.in", values | {"description": m["description"]}),
    }
    return files


def _exported_files(folder: Path) -> set[str] | None:
    """The files a previous export wrote in `folder`, or None: not a folder rollersim wrote.

    By its export.json and by its output record (`rollersim.core.outputs.read_record`), either of them valid:
    an export whose export.json was damaged (edited, truncated, not a JSON object) is still replaced, and the
    files neither names (a user's notes, a build folder) are carried into the new set.
    """
    recorded = read_record(folder)
    try:
        record = json.loads((folder / EXPORT_MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return recorded
    files = record.get("files") if isinstance(record, dict) else None
    if not isinstance(files, dict) or record.get("schema") != SCHEMA:
        return recorded
    if not all(isinstance(f, str) and "/" not in f and f not in ("", ".", "..") for f in files):
        return recorded
    return {*files, EXPORT_MANIFEST, *(recorded or ())}


def params_csv(model: str, values: dict[str, float], dt: float, source: str = "") -> str:
    """The text of the exported simulator's ``PARAMS.csv`` (``{model}_sim PARAMS.csv LOAD.csv``).

    Parameters
    ----------
    model : str
        A generated model (e.g. ``"blade_roller"``); its manifest gives the names, their order and units.
    values : dict of str to float
        Every parameter of the model by name (`rollersim.blade.params.parameter_values`), SI units; an ``eps``
        the values lack is the manifest's default (the sign-friction step does not read it).
    dt : float
        Time step (s).
    source : str
        What the values come from (a run, a design), written as a ``#`` line that the simulator skips.

    Returns
    -------
    str
        The header ``name,value``, ``#`` lines (the source, the unit of each parameter), one line per parameter
        in the manifest's order and ``dt``; values in Python's shortest round-trip form, so that they read back
        exactly.
    """
    m = load_model(model)
    names = m.param_names
    values = dict(values)
    if "eps" in names and "eps" not in values:
        values["eps"] = m.manifest["derivation"]["options"]["eps_default"]
    missing = [n for n in names if n not in values]
    if missing:
        raise InputError(f"PARAMS.csv of {model}: no value for {', '.join(missing)}")
    check_range("dt", dt, 0, lo_open=True, hi_open=True, unit="s")
    units = m.units()
    # One short '#' line each: the simulator reads lines of up to 255 characters.
    # The header first: the simulator takes it on line 1 only.
    lines = ["name,value", f"# PARAMS.csv of {model} for {model}_sim"]
    lines += [f"# {line}" for line in textwrap.wrap(" ".join(source.split()), 100)]
    lines += [f"# {n}: {units[n] or '-'}" for n in names] + ["# dt: s"]
    lines += [f"{n},{float(values[n])!r}" for n in names] + [f"dt,{float(dt)!r}"]
    return "\n".join(lines) + "\n"


def default_out(model: str, precision: str = "double") -> Path:
    """``out/export-c/{model}``, with ``-float`` for a single-precision export."""
    return Path("out") / "export-c" / (model + ("-float" if precision == "float" else ""))


def export(
    model: str,
    out: str | os.PathLike | None = None,
    *,
    precision: str = "double",
    variant: str = "",
    report: Callable[[str], None] | None = None,
) -> Path:
    """Export a generated model as a standalone C99 package.

    Parameters
    ----------
    model : str
        Name of a model in `rollersim.core.artefacts.generated_dir` (e.g. ``"blade_roller"``); it is
        verified against its manifest first.
    out : path, optional
        Target folder (default `default_out`). An existing export there (a valid export.json) is replaced
        as one transaction (`rollersim.core.outputs.OutputSet`): the files it lists are removed, anything else
        in the folder (a user's notes, a build folder) is kept; any other non-empty folder is refused.
    precision : {"double", "float"}
        ``casadi_real`` of the exported code.
    variant : str
        Function variant of the manifest (``""`` the base functions, e.g. ``"smooth"`` for tanh friction).

    report : callable, optional
        Called with a line naming the files of a previous export that the new one no longer has and
        which were removed.

    Returns
    -------
    pathlib.Path
        The export folder.
    """
    if precision not in PRECISIONS:
        raise InputError(f"precision = {precision!r}; allowed: {', '.join(PRECISIONS)}")
    directory = generated_dir()
    m = load_model(model, directory)
    if variant not in m.manifest["variants"]:
        allowed = ", ".join(repr(v) for v in m.manifest["variants"])
        raise InputError(f"variant = {variant!r}; {model} has {allowed}")
    target = Path(out) if out is not None else default_out(model, precision)
    with OutputSet(target, command="export-c", owned=_exported_files) as outset:
        _write_export(m, directory, precision, variant, outset)
    if outset.removed and report is not None:
        report(f"removed from the previous export: {', '.join(outset.removed)}")
    return target


def _write_export(m: Model, directory: Path, precision: str, variant: str, outset: OutputSet) -> None:
    model = m.name
    files = _package(m, precision, variant)
    record = {
        "schema": SCHEMA,
        "model": model,
        "precision": precision,
        "variant": variant,
        "functions": [m.function(what, variant).name() for what in ("coeffs", "harmonics", "xdot_harmonic")],
        "source": {
            "manifest_sha256": manifest.file_sha256(directory / f"{model}.json"),
            "derivation_sha256": m.manifest["derivation"]["sha256"],
            "artefacts": m.manifest["artefacts"],
        },
        "versions": {"casadi": ca.__version__, "exporter_sha256": _exporter_sha256()},
        "cflags": " ".join(CFLAGS),
        "files": {fname: _text_sha256(text) for fname, text in sorted(files.items())},
    }
    files[EXPORT_MANIFEST] = manifest.dumps(record)
    for fname, text in files.items():
        outset.path(fname).write_text(text, encoding="utf-8", newline="\n")


#: The fields of an export record that `check_export` reads, with their JSON types (`_write_export` writes them).
_RECORD_FIELDS = {
    "model": str,
    "files": dict,
    "source": {"manifest_sha256": str, "derivation_sha256": str, "artefacts": dict},
    "versions": {"exporter_sha256": str},
}


def _record_problem(record: dict, fields: dict = _RECORD_FIELDS, where: str = "") -> str | None:
    """What is missing or of the wrong type in an export record (edited by hand), or None."""
    for key, kind in fields.items():
        value = record.get(key)
        want = dict if isinstance(kind, dict) else kind
        if not isinstance(value, want):
            return f"{where}{key} is not a JSON {'object' if want is dict else 'string'}"
        problem = _record_problem(value, kind, f"{where}{key}.") if isinstance(kind, dict) else None
        if problem is not None:
            return problem
    if where:
        return None
    files = record["files"]
    if not all(isinstance(f, str) and "/" not in f and f not in ("", ".", "..") for f in files):
        return "files names something other than a file of the folder"
    if not all(isinstance(v, str) for v in [*files.values(), *record["source"]["artefacts"].values()]):
        return "a file hash is not a JSON string"
    return None


def check_export(directory: str | os.PathLike) -> list[str]:
    """Why an export is stale or damaged; an empty list means it matches the current ``generated/``.

    Compares the files with the hashes in ``export.json`` (edited or missing files) and the recorded model
    manifest with the current one in `rollersim.core.artefacts.generated_dir` (re-derived or regenerated
    model), and reports a stale ``generated/`` itself and an export made by another exporter version.
    """
    directory = Path(directory)
    path = directory / EXPORT_MANIFEST
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        return [f"{directory} is not a readable rollersim C export ({path.name}: {exc})"]
    if not isinstance(record, dict):
        kind = {list: "array", str: "string", bool: "boolean", type(None): "null"}.get(type(record), "number")
        return [f"{path}: not a rollersim export record (a JSON {kind}, not an object); re-export"]
    if record.get("schema") != SCHEMA:
        return [f"{path}: export schema {as_written(record.get('schema'))}, expected {SCHEMA}; re-export"]
    damaged = _record_problem(record)
    if damaged is not None:
        return [f"{path}: a damaged export record ({damaged}); re-export"]
    out = []
    for fname, digest in record["files"].items():
        p = directory / fname
        if not p.is_file():
            out.append(f"{fname} is missing")
        elif manifest.file_sha256(p) != digest:
            out.append(f"{fname} was edited since the export")
    name, src = record["model"], record["source"]
    current_path = generated_dir() / f"{name}.json"
    try:
        current = manifest.read(current_path)
    except ValueError as exc:
        return [*out, f"{name}: cannot read the current manifest ({exc})"]
    if current["derivation"]["sha256"] != src["derivation_sha256"]:
        out.append(
            f"{name} was re-derived since the export (derivation sha256 "
            f"{src['derivation_sha256'][:12]} -> {current['derivation']['sha256'][:12]})"
        )
    changed = sorted(set(current["artefacts"].items()) ^ set(src["artefacts"].items()))
    if changed:
        out.append(
            f"{name}: generated artefact(s) {', '.join(sorted({f for f, _ in changed}))} changed since the export"
        )
    if manifest.file_sha256(current_path) != src["manifest_sha256"] and not out:
        out.append(f"{current_path} changed since the export")
    try:
        verify(name)
    except StaleArtefactError as exc:
        out.append(f"generated/ itself is stale: {exc}")
    if record["versions"]["exporter_sha256"] != _exporter_sha256():
        out.append("exported by another version of rollersim's exporter (export_c.py or its templates)")
    return out


def max_relative_difference(X: np.ndarray, ref: np.ndarray) -> float:
    """Return max over states of max_k |X − ref| / max_k |ref|: each state's error to its own scale.

    Parameters
    ----------
    X, ref : ndarray, shape (nx, n)
        Trajectories, one state per row; a row of `ref` that is zero throughout counts absolutely.
    """
    X, ref = np.atleast_2d(X), np.atleast_2d(ref)
    scale = np.max(np.abs(ref), axis=1)
    err = np.max(np.abs(X - ref), axis=1)
    return float(np.max(err / np.where(scale > 0, scale, 1.0)))
