"""The layered layout holds for every import of every module (docs/architecture.md), there is
no import cycle, and ``import dualkin`` is light.

Layers, bottom up, by the first part of the module's name below ``dualkin``: the shared private
modules at the package root (``_*``, ``errors``) ← ``algebra`` ← ``kinematics`` ← ``estimate`` ←
``biomech``; ``io`` may use the shared modules, ``algebra`` and ``kinematics`` only; ``plot``
anything below it and ``io``; ``study`` (and ``batch``, the module it grows from) anything but the
CLI; the top-level modules (``__init__``, ``dual``, ``demo``) anything but the CLI; ``cli`` and
``__main__`` anything.  Nothing but ``cli`` and ``__main__`` imports ``cli``.  Lazy imports
(inside functions) count; imports under ``if TYPE_CHECKING:`` count for the layers but not
for the cycles (they never run).  A module whose name fits no rule fails the test: decide its
layer in docs/architecture.md and in :data:`LAYER_OF` here.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "src" / "dualkin"

_BELOW_BIOMECH = {"shared", "algebra", "kinematics", "estimate", "biomech"}
_ALL_BUT_CLI = {*_BELOW_BIOMECH, "io", "plot", "study", "top"}
#: layer → the layers its modules may import
ALLOWED: dict[str, set[str]] = {
    "shared": {"shared"},
    "algebra": {"shared", "algebra"},
    "kinematics": {"shared", "algebra", "kinematics"},
    "estimate": {"shared", "algebra", "kinematics", "estimate"},
    "biomech": set(_BELOW_BIOMECH),
    "io": {"shared", "algebra", "kinematics", "io"},
    "plot": {*_BELOW_BIOMECH, "io", "plot"},
    "study": set(_ALL_BUT_CLI),
    "top": set(_ALL_BUT_CLI),
    "cli": {*_ALL_BUT_CLI, "cli"},
    "main": {*_ALL_BUT_CLI, "cli"},
}
#: the first part of a module's name below ``dualkin`` (a sub-package or a root module) → its
#: layer; root modules starting with "_" are "shared" (see :func:`_layer`)
LAYER_OF = {
    "algebra": "algebra", "kinematics": "kinematics", "estimate": "estimate",
    "biomech": "biomech", "io": "io", "plot": "plot", "study": "study", "batch": "study",
    "cli": "cli", "errors": "shared", "dual": "top", "demo": "top", "": "top",
    "__main__": "main",
}


def _layer(parts: tuple[str, ...]) -> str | None:
    """The layer of module ``dualkin.<parts>`` (None: no rule says)."""
    head = parts[0] if parts else ""
    if head in LAYER_OF:
        return LAYER_OF[head]
    if head.startswith("_") and not head.startswith("__"):
        return "shared"
    return None


def _modules() -> dict[tuple[str, ...], Path]:
    """Every module of the package, as parts below ``dualkin`` (a package is its __init__)."""
    out = {}
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG).with_suffix("")
        parts = tuple(p for p in rel.parts if p != "__init__")
        out[parts] = path
    return out


def _type_checking_lines(tree: ast.AST) -> set[int]:
    """Line numbers of the statements inside ``if TYPE_CHECKING:`` blocks."""
    lines: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and ast.unparse(node.test) in ("TYPE_CHECKING",
                                                                  "typing.TYPE_CHECKING"):
            for stmt in node.body:
                for sub in ast.walk(stmt):
                    if hasattr(sub, "lineno"):
                        lines.add(sub.lineno)
    return lines


def _imports(parts: tuple[str, ...], path: Path,
             runtime_only: bool = False) -> list[tuple[tuple[str, ...], int]]:
    """The dualkin modules imported by a file (as parts below ``dualkin``), with line numbers.

    ``from . import x`` names the module ``x`` if there is one (else the package); with
    ``runtime_only`` the imports under ``if TYPE_CHECKING:`` are left out."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = _type_checking_lines(tree) if runtime_only else set()
    is_pkg = path.name == "__init__.py"
    here = parts if is_pkg else parts[:-1]
    found = []
    for node in ast.walk(tree):
        if getattr(node, "lineno", None) in skip:
            continue
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - (node.level - 1)] if node.level > 1 else here
                target = base + tuple(node.module.split(".")) if node.module else base
            elif node.module and node.module.split(".")[0] == "dualkin":
                target = tuple(node.module.split(".")[1:])
            else:
                continue
            for alias in node.names:  # `from pkg import submodule` imports the submodule
                sub = (*target, alias.name)
                if (PKG.joinpath(*sub).with_suffix(".py").is_file()
                        or PKG.joinpath(*sub, "__init__.py").is_file()):
                    found.append((sub, node.lineno))
                else:
                    found.append((target, node.lineno))
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name.split(".")[0] == "dualkin":
                    found.append((tuple(alias.name.split(".")[1:]), node.lineno))
    return sorted(set(found), key=lambda t: (t[1], t[0]))


def test_every_module_has_a_layer() -> None:
    """Every module is covered: a new root module or sub-package needs a rule."""
    unknown = [".".join(("dualkin", *p)) for p in _modules() if _layer(p) is None]
    assert not unknown, (f"modules that fit no layer rule: {unknown} (add the rule to "
                         "docs/architecture.md and LAYER_OF in this test)")


def test_every_import_respects_the_layers() -> None:
    bad = []
    for parts, path in _modules().items():
        src = _layer(parts)
        assert src is not None
        for target, line in _imports(parts, path):
            dst = _layer(target)
            if dst not in ALLOWED[src]:
                bad.append(f"{path.relative_to(PKG)}:{line}: {src} imports {'.'.join(target)} "
                           f"({dst})")
    assert not bad, "\n".join(bad)


def _cycles(graph: dict[tuple[str, ...], set[tuple[str, ...]]]) -> list[list[tuple[str, ...]]]:
    """The strongly connected components with more than one module, or a self-import
    (Tarjan's algorithm, iterative)."""
    index: dict[tuple[str, ...], int] = {}
    low: dict[tuple[str, ...], int] = {}
    stack: list[tuple[str, ...]] = []
    on_stack: set[tuple[str, ...]] = set()
    out = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1 or v in graph.get(v, ()):
                        out.append(sorted(comp))
    return out


def _graph(modules: dict[tuple[str, ...], Path]) -> dict[tuple[str, ...], set[tuple[str, ...]]]:
    """Module → the modules it imports at run time (module level and inside functions)."""
    graph = {}
    for parts, path in modules.items():
        graph[parts] = {t for t, _ in _imports(parts, path, runtime_only=True)
                        if t in modules and t != parts}
    return graph


def test_no_import_cycle() -> None:
    """No module imports itself through others, lazily or not (a lazy cycle is still a
    tangle: neither module can be understood, tested or moved without the other)."""
    cycles = _cycles(_graph(_modules()))
    assert not cycles, "import cycles: " + "; ".join(
        " <-> ".join(".".join(("dualkin", *p)) for p in c) for c in cycles)


def test_the_rule_checker_sees_a_violation(tmp_path: Path) -> None:
    """The checker itself can fail: an upward import is found, also a lazy one."""
    f = tmp_path / "x.py"
    f.write_text("def f():\n    from ..biomech import segment_poses\n")
    found = _imports(("kinematics", "x"), f)
    assert found == [(("biomech",), 2)]
    assert _layer(found[0][0]) not in ALLOWED["kinematics"]
    assert _layer(("cli", "axes")) not in ALLOWED["study"]  # study never imports the CLI
    assert _layer(("study", "run")) == "study" and _layer(("_newcore", "x")) == "shared"
    assert _layer(("newthing",)) is None


def test_the_cycle_checker_sees_a_cycle(tmp_path: Path) -> None:
    """A lazy import back from a module's importee is a cycle; a TYPE_CHECKING one is not."""
    (tmp_path / "a.py").write_text("from .b import g\n")
    (tmp_path / "b.py").write_text("def g():\n    from .a import f\n")
    (tmp_path / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                                   "    from .a import f\n")
    mods = {("k", n): tmp_path / f"{n}.py" for n in "abc"}
    graph = {p: {t for t, _ in _imports(p, path, runtime_only=True)} for p, path in mods.items()}
    assert graph[("k", "c")] == set()
    assert _cycles(graph) == [[("k", "a"), ("k", "b")]]
    graph[("k", "b")] = set()
    assert _cycles(graph) == []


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


def test_no_source_file_is_over_900_lines() -> None:
    """Small modules with obvious names (issue 21): a file that grows past 900 lines is split."""
    src = Path(__file__).resolve().parents[1] / "src" / "dualkin"
    long = {str(p.relative_to(src)): n for p in src.rglob("*.py")
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > 900}
    assert not long, f"split these modules: {long}"
