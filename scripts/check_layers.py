"""Lists every import in edmps_drake that runs back up the package tree (a lower layer importing a higher one).

The layers, lowest first (a module may import its own layer and any below it):

    0  _validation, _atomic, _memory, _npz   generic helpers
    1  math
    2  trajectory, reference                 pose data and reference motions
    3  dmp, mocap, datasets                  the numerical core, motion capture, shared-data paths
    4  learning, baselines, metrics          built on the EDMP
    5  systems                               Drake systems
    6  pickup
    7  experiments, cli, demo                applications

Every ``import`` and ``from ... import`` is read with ``ast`` (lazy ones inside
functions too). Prints one line per upward import and exits 1 if there is any.
Usage: ``python scripts/check_layers.py [PACKAGE_DIR]``.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

LAYERS = {
    0: ("_validation", "_atomic", "_memory", "_npz"),
    1: ("math",),
    2: ("trajectory", "reference"),
    3: ("dmp", "mocap", "datasets"),
    4: ("learning", "baselines", "metrics"),
    5: ("systems",),
    6: ("pickup",),
    7: ("experiments", "cli", "demo", "__main__"),
}
LAYER_OF = {name: level for level, names in LAYERS.items() for name in names}


def part_of(module: str) -> str | None:
    """The first component after ``edmps_drake`` of a dotted module name (None for the package itself)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[0] == "edmps_drake" else None


def imported_modules(path: Path, package_root: Path) -> list[tuple[int, str]]:
    """(line, absolute module) of every import in the file at ``path``."""
    here = ["edmps_drake", *path.relative_to(package_root).with_suffix("").parts]
    here = here[:-1]  # the package: __init__'s own, or the one the module is in
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            # "from . import x" imports the submodule x.
            names = [f"{module}.{alias.name}" for alias in node.names] if not node.module else [module]
            found += [(node.lineno, name) for name in names]
    return found


def upward_imports(package_root: Path) -> list[str]:
    """``file:line: part (layer a) imports part (layer b)`` for every import into a higher layer."""
    problems = []
    for path in sorted(package_root.rglob("*.py")):
        source_part = part_of(".".join(["edmps_drake", *path.relative_to(package_root).with_suffix("").parts]))
        if source_part is None or source_part not in LAYER_OF:
            if source_part not in (None, "__init__"):
                problems.append(f"{path}: module {source_part!r} has no layer; add it to LAYERS")
            continue
        for line, module in imported_modules(path, package_root):
            target = part_of(module)
            if target is None or target not in LAYER_OF or target == source_part:
                continue
            if LAYER_OF[target] > LAYER_OF[source_part]:
                problems.append(
                    f"{path.relative_to(package_root.parent)}:{line}: {source_part} (layer "
                    f"{LAYER_OF[source_part]}) imports {module} (layer {LAYER_OF[target]})"
                )
    return problems


def main(argv: list[str]) -> int:
    root = Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parents[1] / "edmps_drake"
    problems = upward_imports(root)
    for line in problems:
        print(line)
    print(f"{len(problems)} upward import(s) in {root}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
