"""The documentation: every public name has a reference entry and an example, nothing cites a
file outside the repository, the gallery's guarded branches run, and the site builds with
warnings as errors (skipped when Sphinx and its extensions are not installed)."""

from __future__ import annotations

import importlib.util
import inspect
import re
import runpy
import shutil
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

import dualkin as dk
import dualkin.demo
import dualkin.io
import dualkin.plot

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
EXAMPLES = ROOT / "examples"

#: The modules whose ``__all__`` is the public API, with the prefix of their reference entries:
#: the top level and its namespaces (docs/api/index.rst lists each object once, under the
#: shortest of its public names).
PUBLIC = [(dk, "dualkin"), (dk.dual, "dualkin.dual"), (dk.kinematics, "dualkin.kinematics"),
          (dk.estimate, "dualkin.estimate"), (dk.biomech, "dualkin.biomech"),
          (dk.errors, "dualkin.errors"), (dualkin.io, "dualkin.io"), (dk.study, "dualkin.study"),
          (dualkin.plot, "dualkin.plot"), (dualkin.demo, "dualkin.demo")]


def _public_names() -> dict[str, list[str]]:
    """Each public object (by id) → its public names, e.g. ``dualkin.Displacement`` and
    ``dualkin.kinematics.Displacement`` (constants by name: equal floats are not one object)."""
    names: dict[str, list[str]] = {}
    for mod, prefix in PUBLIC:
        for name in mod.__all__:
            obj = getattr(mod, name)
            key = (f"id:{id(obj)}" if inspect.ismodule(obj) or callable(obj)
                   else f"name:{name}")
            names.setdefault(key, []).append(f"{prefix}.{name}")
    return names


def _reference_entries() -> set[str]:
    """Names listed in the autosummary tables of docs/api/*.rst."""
    entries: set[str] = set()
    for rst in sorted((DOCS / "api").glob("*.rst")):
        for line in rst.read_text(encoding="utf-8").splitlines():
            m = re.fullmatch(r"\s{3}(dualkin(?:\.\w+)+)\s*", line)
            if m:
                entries.add(m.group(1))
    return entries


def test_every_public_name_has_a_reference_entry() -> None:
    entries = _reference_entries()
    assert len(entries) > 50  # the parser found the tables
    missing = [names[0] for names in _public_names().values()
               if not any(n in entries for n in names)]
    assert not missing, ("public names without an entry in docs/api/index.rst (add each to the "
                         f"autosummary table of its section): {missing}")
    twice = [names for names in _public_names().values()
             if sum(n in entries for n in names) > 1]
    assert not twice, f"objects with more than one entry (keep the shortest name): {twice}"
    stale = [e for e in entries if not _resolves(e)]
    assert not stale, f"reference entries that name nothing: {stale}"


def _resolves(dotted: str) -> bool:
    parts = dotted.split(".")
    obj: object = dk
    for p in parts[1:]:
        if not hasattr(obj, p):
            return False
        obj = getattr(obj, p)
    return True


def _methods(cls: type) -> dict[str, object]:
    """Public methods (incl. class and static methods) defined by dualkin classes in the MRO."""
    out: dict[str, object] = {}
    for base in reversed(cls.__mro__):
        if not (base.__module__ or "").startswith("dualkin"):
            continue
        for name, value in vars(base).items():
            if name.startswith("_"):
                continue
            func = value.__func__ if isinstance(value, (classmethod, staticmethod)) else value
            if inspect.isfunction(func):
                out[name] = func
    return out


def _without_examples() -> list[str]:
    missing = []
    for mod, prefix in PUBLIC:
        for name in mod.__all__:
            obj = getattr(mod, name)
            if inspect.ismodule(obj) or not callable(obj):
                continue
            if inspect.isclass(obj):
                if issubclass(obj, BaseException):
                    continue
                for mname, func in _methods(obj).items():
                    if ">>>" not in (inspect.getdoc(func) or ""):
                        missing.append(f"{prefix}.{name}.{mname}")
            elif ">>>" not in (inspect.getdoc(obj) or ""):
                missing.append(f"{prefix}.{name}")
    return missing


#: Known gaps (none today; a name listed here must still lack its example).
_EXAMPLE_PENDING: set[str] = set()


def test_every_public_function_and_method_has_an_example() -> None:
    missing = [m for m in _without_examples() if m not in _EXAMPLE_PENDING]
    assert not missing, f"public functions/methods without a docstring example: {missing}"


def test_the_example_checker_can_fail(monkeypatch: pytest.MonkeyPatch) -> None:
    def undocumented(x: object) -> object:
        """No example here."""
        return x

    before = _without_examples()
    monkeypatch.setattr(dualkin.demo, "undocumented", undocumented, raising=False)
    monkeypatch.setattr(dualkin.demo, "__all__", [*dualkin.demo.__all__, "undocumented"])
    assert [m for m in _without_examples() if m not in before] == ["dualkin.demo.undocumented"]


def test_nothing_cites_files_outside_the_repository() -> None:
    bad = []
    files = [*(ROOT / "src").rglob("*.py"), *DOCS.glob("*.md"), *DOCS.glob("*.rst"),
             *EXAMPLES.glob("*.py"), ROOT / "README.md"]
    for path in files:
        text = path.read_text(encoding="utf-8")
        for word in ("MATH.md", "shared/seed", "STYLE.md"):
            if word in text:
                bad.append(f"{path.relative_to(ROOT)}: {word}")
    assert not bad, bad


def test_new_guides_join_the_site_by_themselves() -> None:
    """docs/index.rst globs the guides, so a new docs/*.md appears without editing it."""
    index = (DOCS / "index.rst").read_text(encoding="utf-8")
    assert ":glob:" in index and re.search(r"^\s+\*\s*$", index, re.M)
    assert len(list(EXAMPLES.glob("plot_*.py"))) >= 6


# ------------------------------------------------------------------ gallery
def _run_example(name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> dict:
    pytest.importorskip("matplotlib")
    monkeypatch.chdir(tmp_path)  # no ../shared/data from here: the real-data branch skips
    return runpy.run_path(str(EXAMPLES / name), run_name="__main__")


def test_hand_eye_example_with_a_stand_in_solver(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    """The guarded branch of the hand-eye example works against the API of issue 11."""
    calls = {}

    def calibrate_hand_eye(robot, camera, *, setup="eye-in-hand", **kw):
        calls["setup"] = setup
        n = len(robot)
        return types.SimpleNamespace(
            X=dk.Displacement.from_exp_coords([0.1, -0.2, 1.4, 30.0, -45.0, 80.0]),
            Z=dk.Displacement.identity(), X_covariance=np.eye(6) * 1e-4,
            Z_covariance=np.eye(6) * 1e-4, rotation_residuals=np.full(n, 1e-3),
            translation_residuals=np.full(n, 0.5), inliers=np.ones(n, bool),
            degenerate=False, unobservable=np.zeros((0, 6)))

    if not hasattr(dk, "calibrate_hand_eye"):
        monkeypatch.setattr(dk, "calibrate_hand_eye", calibrate_hand_eye, raising=False)
    ns = _run_example("plot_05_hand_eye.py", tmp_path, monkeypatch)
    assert "fig_x" in ns and "fig_r" in ns  # the calibration figures were drawn


def test_interpolation_example_with_a_stand_in_spline(tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """The guarded branch of the interpolation example works against the API of issue 12."""

    class ScrewInterpolator:
        def __init__(self, times, poses, kind="linear"):
            self.times, self.poses = np.asarray(times), poses

        def __call__(self, t):
            t = np.asarray(t, dtype=float)
            i = np.clip(np.searchsorted(self.times, t, side="right") - 1, 0,
                        len(self.times) - 2)
            s = (t - self.times[i]) / (self.times[i + 1] - self.times[i])
            return dk.kinematics.sclerp(self.poses[i], self.poses[i + 1], s)

    if not hasattr(dk, "ScrewInterpolator"):
        monkeypatch.setattr(dk, "ScrewInterpolator", ScrewInterpolator, raising=False)
    ns = _run_example("plot_06_screw_interpolation.py", tmp_path, monkeypatch)
    assert ns["smooth"] is not None


# ------------------------------------------------------------------ the site
_BUILD_DEPS = ("sphinx", "numpydoc", "sphinx_gallery", "pydata_sphinx_theme", "myst_parser",
               "matplotlib")


@pytest.mark.slow
@pytest.mark.skipif(any(importlib.util.find_spec(m) is None for m in _BUILD_DEPS),
                    reason="building the docs needs: pip install -e '.[docs]'")
def test_the_site_builds_without_warnings(tmp_path: Path) -> None:
    """``python -m sphinx -W --keep-going -b html docs docs/_build/html``, on a copy of docs/
    and examples/ (the build writes generated pages into its source tree)."""
    shutil.copytree(DOCS, tmp_path / "docs",
                    ignore=shutil.ignore_patterns("_build", "auto_examples", "generated",
                                                  "sg_execution_times.rst"))
    shutil.copytree(EXAMPLES, tmp_path / "examples")
    (tmp_path / "src").symlink_to(ROOT / "src")
    out = tmp_path / "html"
    r = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
                        str(tmp_path / "docs"), str(out)],
                       capture_output=True, text=True, timeout=600, check=False)
    assert r.returncode == 0, (r.stdout + r.stderr)[-4000:]
    # every public object has a page, and the gallery rendered its figures
    generated = {p.stem for p in (out / "api" / "generated").glob("*.html")}
    for names in _public_names().values():
        assert any(n in generated for n in names), f"{names[0]} has no page"
    images = list((out / "_images").glob("sphx_glr_plot_*_001.png"))
    assert len(images) >= 6, images
    for guide in ("getting-started", "helical-axes", "conventions", "theory"):
        assert (out / f"{guide}.html").is_file()
