"""``python -m derive [--check] [--out DIR]``: regenerate every model's artefacts, or list the stale ones.

``--check`` hashes sources and artefacts only (no SymPy import), so it is cheap enough for hooks and CI.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Model modules, each with a ``models()`` returning `derive.spec.ModelSpec` objects.
MODEL_MODULES = ("derive.blade_roller", "derive.turbine")

#: The models those modules define, by artefact name (kept in step by a test).
MODEL_NAMES = ("blade_roller", "blade", "blade_tmd", "turbine13", "turbine16", "turbine16_tmd")


def check(generated_dir: Path, root: Path = ROOT) -> list[str]:
    """Problems of the artefacts in `generated_dir`; empty when every model is current."""
    import casadi  # noqa: PLC0415  (keeps `--help` instant)

    from rollersim.core import manifest  # noqa: PLC0415

    out = []
    for name in MODEL_NAMES:
        path = Path(generated_dir) / f"{name}.json"
        if not path.exists():
            out.append(f"{name}: {path.name} is missing")
            continue
        try:
            data = manifest.read(path)
        except ValueError as exc:
            out.append(str(exc))
            continue
        out.extend(manifest.problems(data, generated_dir, root, casadi.__version__))
    return out


def regenerate(out_dir: Path, root: Path = ROOT, log=print) -> list[dict]:
    """Derive every model and write its artefacts; returns the manifests."""
    from derive.emit import emit  # noqa: PLC0415  (SymPy only when deriving)

    manifests = []
    for modname in MODEL_MODULES:
        start = time.perf_counter()
        specs = importlib.import_module(modname).models()  # the energies
        log(f"energies of {modname}: {time.perf_counter() - start:.1f} s")
        for spec in specs:
            start = time.perf_counter()
            data = emit(spec, root, out_dir)
            ops = ", ".join(f"{k} {v['n_instructions']}" for k, v in data["functions"].items())
            log(f"derived {spec.name} in {time.perf_counter() - start:.1f} s: {ops} instructions")
            manifests.append(data)
    return manifests


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit status."""
    ap = argparse.ArgumentParser(prog="rollersim derive", description=__doc__)
    ap.add_argument("--check", action="store_true", help="list stale artefacts; exit 1 if any")
    ap.add_argument("--out", type=Path, default=ROOT / "generated", help="artefact folder (default: generated/)")
    args = ap.parse_args(argv)
    if args.check:
        issues = check(args.out)
        for line in issues:
            print(line)
        if issues:
            print("artefacts are stale: run `rollersim derive` and commit generated/", file=sys.stderr)
            return 1
        print(f"artefacts in {args.out} are current")
        return 0
    from rollersim.core.outputs import OutputSet  # noqa: PLC0415
    from rollersim.core.validation import UserError  # noqa: PLC0415

    try:
        # All models as one set: a reader of generated/ sees the old artefacts or the new ones, never a mix,
        # and a killed derivation leaves generated/ as it was.
        with OutputSet(args.out, command="derive", owned=artefact_files) as out:
            regenerate(out.folder)
    except UserError as exc:
        print(f"rollersim derive: error: {exc}", file=sys.stderr)
        return 2
    return 0


def artefact_files(folder: Path) -> set[str]:
    """The files of `folder` that derive writes: every model's artefacts, by name and by its manifest."""
    import json  # noqa: PLC0415

    from rollersim.core.outputs import RECORD  # noqa: PLC0415

    names = {RECORD, *(f"{m}.{ext}" for m in MODEL_NAMES for ext in ("casadi", "c", "h", "json"))}
    for path in Path(folder).glob("*.json"):
        try:
            listed = json.loads(path.read_text()).get("artefacts", {})
        except (OSError, ValueError, AttributeError):
            continue
        names |= {n for n in listed if isinstance(n, str) and "/" not in n}
    return names


if __name__ == "__main__":
    sys.exit(main())
