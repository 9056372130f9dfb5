"""The package's import structure: layers import strictly one way, lazy imports included.

Every ``import`` statement of every module is read with :mod:`ast`, wherever it
stands (module level or inside a function), and mapped to the unit it lives
in: a subpackage (``wrapsim.mesh``), a top-level module (``wrapsim.result``),
or the package root.  A unit may import only units of a lower layer.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

#: Layer of each unit, lowest first (README.md, "Where things are").
LAYERS: dict[str, int] = {
    "errors": 0, "defaults": 0, "version": 0,
    "checks": 1, "compiled": 1,
    "geometry": 2,
    "mesh": 3,
    "result": 4,
    "analytic": 5,
    "wrap": 6,
    "api": 7,
    "batch": 8,  # wrap_many calls api.wrap, so it sits above api (beside logs; neither imports the other)
    "logs": 8,
    "envs": 9,
    "analysis": 10,
    "cli": 12,
    "": 13,  # the package root, wrapsim/__init__.py: the public API
}


def _modules() -> dict[str, Path]:
    """Dotted module name -> file, for wrapsim/ and the top-level envs/ (installed as wrapsim.envs)."""
    found = {}
    for base, package in ((ROOT / "wrapsim", "wrapsim"), (ROOT / "envs", "wrapsim.envs")):
        for path in base.rglob("*.py"):
            parts = list(path.relative_to(base).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            found[".".join([package, *parts])] = path
    return found


def _unit(module: str) -> str | None:
    """The unit a dotted name belongs to (None outside wrapsim)."""
    parts = module.split(".")
    if parts[0] != "wrapsim":
        return None
    return parts[1] if len(parts) > 1 else ""


def _imports(module: str, path: Path, modules: dict[str, Path]) -> list[tuple[str, int]]:
    """Every wrapsim module that ``module`` imports, with the line, lazy imports included.

    ``from pkg import name`` imports the module ``pkg.name`` when there is one,
    else the module ``pkg`` (parent packages, imported by Python in any case,
    do not count).
    """
    tree = ast.parse(path.read_text(), filename=str(path))
    is_package = path.name == "__init__.py"
    here = module.split(".") if is_package else module.split(".")[:-1]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                out.append((sub if sub in modules else target, node.lineno))
    return [(t, line) for t, line in out if t in modules]


def _edges():
    modules = _modules()
    edges = []
    for module, path in modules.items():
        source = _unit(module)
        for target, line in _imports(module, path, modules):
            unit = _unit(target)
            if unit != source:
                edges.append((source, unit, f"{path.relative_to(ROOT)}:{line} imports {target}"))
    return edges


def test_every_unit_has_a_layer():
    units = {_unit(m) for m in _modules()}
    assert units <= set(LAYERS), f"units without a layer: {sorted(units - set(LAYERS))}"


def test_units_import_only_lower_layers():
    bad = [where for source, target, where in _edges() if LAYERS[target] >= LAYERS[source]]
    assert not bad, "imports against the layer order:\n" + "\n".join(bad)


def test_the_checker_sees_lazy_and_relative_imports(tmp_path):
    # The reader itself: a function-level relative import two levels up is found and resolved.
    f = tmp_path / "walk.py"
    f.write_text("def g():\n    from ..analytic.shapes import Shape\n    import wrapsim.logs\n")
    modules = {"wrapsim.wrap.walk": f, "wrapsim.analytic.shapes": f, "wrapsim.logs": f}
    found = dict(_imports("wrapsim.wrap.walk", f, modules))
    assert found["wrapsim.analytic.shapes"] == 2 and found["wrapsim.logs"] == 3


@pytest.mark.parametrize("name", ["wrapsim.envs.wrap_env"])
def test_env_module_does_not_import_the_package_root(name):
    modules = _modules()
    assert all(t != "wrapsim" for t, _ in _imports(name, modules[name], modules))


def test_every_lazy_import_says_why():
    # A run of imports inside a function needs a comment (on its first line or just above it):
    # lazy imports stay only where they buy start-up time or spare an optional dependency.
    silent = []
    for module, path in _modules().items():
        lines = path.read_text().split("\n")
        inside = set()
        for fn in ast.walk(ast.parse("\n".join(lines))):
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                inside |= {n.lineno for n in ast.walk(fn) if isinstance(n, (ast.Import, ast.ImportFrom))}
        for line in sorted(inside):
            if line - 1 in inside:
                continue  # the run's first line speaks for it
            if "#" not in lines[line - 1] and not lines[line - 2].strip().startswith("#"):
                silent.append(f"{path.relative_to(ROOT)}:{line}: {lines[line - 1].strip()}")
    assert not silent, "lazy imports without a reason:\n" + "\n".join(silent)
