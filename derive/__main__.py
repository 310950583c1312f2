"""``python -m derive [--check] [--out DIR]``: regenerate every model's artefacts, or list the stale ones.

``--check`` hashes sources and artefacts only (no SymPy import), so it is cheap enough for hooks and CI.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Model modules, each with a ``models()`` returning `derive.spec.ModelSpec` objects.
MODEL_MODULES = ("derive.blade_roller",)

#: The models those modules define, by artefact name (kept in step by a test).
MODEL_NAMES = ("blade_roller", "blade")


def check(generated_dir: Path, root: Path = ROOT) -> list[str]:
    """Problems of the artefacts in `generated_dir`; empty when every model is current."""
    import casadi  # noqa: PLC0415  (keeps `--help` instant)

    from rollersim import manifest  # noqa: PLC0415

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
        for spec in importlib.import_module(modname).models():
            data = emit(spec, root, out_dir)
            ops = ", ".join(f"{k} {v['n_instructions']}" for k, v in data["functions"].items())
            log(f"derived {spec.name}: {ops} instructions")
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
    regenerate(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
