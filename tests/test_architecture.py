"""The layered layout holds for every import (docs/architecture.md); ``import dualkin`` is light.

Layers, bottom up: the shared private modules at the package root (``_*.py``, ``errors.py``) ←
``algebra`` ← ``kinematics`` ← ``estimate`` ← ``biomech``; ``io`` may use the shared modules,
``algebra`` and ``kinematics`` only; ``plot`` anything but the CLI and ``study``; ``study``
anything but the CLI; the CLI and the top-level aliases (``__init__``, ``dual``, ``demo``, the
deprecated ``batch``) anything.  Lazy imports count.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "src" / "dualkin"

RANK = {"shared": 0, "algebra": 1, "kinematics": 2, "estimate": 3, "biomech": 4}
ALLOWED = {
    "shared": {"shared"},
    "algebra": {"shared", "algebra"},
    "kinematics": {"shared", "algebra", "kinematics"},
    "estimate": {"shared", "algebra", "kinematics", "estimate"},
    "biomech": {"shared", "algebra", "kinematics", "estimate", "biomech"},
    "io": {"shared", "algebra", "kinematics", "io"},
    "plot": {"shared", "algebra", "kinematics", "estimate", "biomech", "io", "plot"},
    "study": {"shared", "algebra", "kinematics", "estimate", "biomech", "io", "plot", "study"},
}


def _layer(parts: tuple[str, ...]) -> str:
    """The layer of module ``dualkin.<parts>``."""
    head = parts[0] if parts else "__init__"
    if head in ("algebra", "kinematics", "estimate", "biomech", "io", "cli", "plot", "study"):
        return head
    if (head.startswith("_") and head not in ("__init__", "__main__")) or head == "errors":
        return "shared"
    return "top"  # __init__, __main__, dual, demo, batch …


def _modules() -> list[tuple[tuple[str, ...], Path]]:
    out = []
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG).with_suffix("")
        parts = tuple(p for p in rel.parts if p != "__init__")
        out.append((parts, path))
    return out


def _imports(parts: tuple[str, ...], path: Path) -> list[tuple[tuple[str, ...], int]]:
    """The dualkin modules imported by a file (as parts below ``dualkin``), with line numbers."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_pkg = path.name == "__init__.py"
    here = parts if is_pkg else parts[:-1]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - (node.level - 1)] if node.level > 1 else here
                target = base + tuple(node.module.split(".")) if node.module else base
            elif node.module and node.module.split(".")[0] == "dualkin":
                target = tuple(node.module.split(".")[1:])
            else:
                continue
            if node.module is None or not target:  # `from . import x, y`
                for alias in node.names:
                    found.append(((*target, alias.name), node.lineno))
            else:
                found.append((target, node.lineno))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "dualkin":
                    found.append((tuple(alias.name.split(".")[1:]), node.lineno))
    return found


def test_every_import_respects_the_layers() -> None:
    bad = []
    for parts, path in _modules():
        src = _layer(parts)
        if src in ("cli", "top"):
            continue
        for target, line in _imports(parts, path):
            dst = _layer(target)
            if dst not in ALLOWED[src]:
                bad.append(f"{path.relative_to(PKG)}:{line}: {src} imports {'.'.join(target)} "
                           f"({dst})")
    assert not bad, "\n".join(bad)


def test_the_rule_checker_sees_a_violation(tmp_path: Path) -> None:
    """The checker itself can fail: an upward import is found."""
    f = tmp_path / "x.py"
    f.write_text("def f():\n    from ..biomech import mean_axis\n")
    found = _imports(("kinematics", "x"), f)
    assert found == [(("biomech",), 2)]
    assert _layer(found[0][0]) not in ALLOWED["kinematics"]


@pytest.mark.parametrize("heavy", ["scipy", "matplotlib", "ezc3d", "numba", "pandas", "dask",
                                   "plotly", "cv2", "c3d"])
def test_import_dualkin_loads_no_heavy_dependency(heavy: str) -> None:
    code = f"import sys, dualkin, dualkin.io, dualkin.cli; assert {heavy!r} not in sys.modules"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_import_and_help_never_load_numba(backend: str) -> None:
    """Not even with DUALKIN_BACKEND=numba: the kernels are imported on first use only."""
    import os

    code = ("import sys, runpy\nimport dualkin, dualkin.io, dualkin.cli\n"
            "assert 'numba' not in sys.modules, 'import dualkin loaded numba'\n"
            "sys.argv = ['dualkin', '--help']\n"
            "try:\n    runpy.run_module('dualkin', run_name='__main__')\n"
            "except SystemExit:\n    pass\n"
            "assert 'numba' not in sys.modules, 'dualkin --help loaded numba'\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       env={**os.environ, "DUALKIN_BACKEND": backend})
    assert r.returncode == 0, r.stderr
