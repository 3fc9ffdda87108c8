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


#: Known gaps: methods of the namespaces' classes that have no example yet (the check covers
#: the namespaces since issue 21; before, only the top level).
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


def _toctree_entries(rst: Path) -> list[str]:
    """The entries of the toctrees of ``rst`` ("Title <doc>" gives doc), in order."""
    entries, inside = [], False
    for line in rst.read_text(encoding="utf-8").splitlines():
        if line.startswith(".. toctree::"):
            inside = True
        elif inside and line.strip() and not line.startswith(" "):
            inside = False
        elif inside and line.startswith("   ") and not line.strip().startswith(":"):
            m = re.search(r"<([^>]+)>\s*$", line)
            entries.append(m.group(1) if m else line.strip())
    return entries


def test_the_top_bar_and_every_guide_is_in_the_site() -> None:
    """The bar holds Getting started, User guide, Gallery, API, CLI reference; every other
    guide sits under the user guide (the -W build fails on a page in no toctree)."""
    assert _toctree_entries(DOCS / "index.rst") == [
        "getting-started", "user-guide", "auto_examples/index", "api/index", "cli"]
    guides = set(_toctree_entries(DOCS / "user-guide.rst"))
    assert {"architecture", "performance", "theory", "helical-axes"} <= guides
    for md in DOCS.glob("*.md"):
        assert md.stem in guides | {"getting-started"}, f"{md.name} is in no table of contents"
    assert len(list(EXAMPLES.glob("plot_*.py"))) >= 6


def test_every_example_is_executed_and_needs_no_file() -> None:
    """sphinx-gallery runs only plot_*.py: any other script would be a card that is not
    executed; and no example looks for data beside the repository."""
    scripts = sorted(p.name for p in EXAMPLES.glob("*.py"))
    assert scripts and all(name.startswith("plot_") for name in scripts), scripts
    for path in EXAMPLES.glob("*.py"):
        text = path.read_text(encoding="utf-8")
        assert "shared" not in text and "not found" not in text, path.name


def test_guides_never_point_outside_the_repository() -> None:
    for path in [*DOCS.glob("*.md"), *DOCS.glob("*.rst"), ROOT / "README.md"]:
        text = path.read_text(encoding="utf-8")
        assert "../shared" not in text and "shared/data" not in text, path.name


def test_the_cli_reference_lists_every_option() -> None:
    """The generated CLI page holds every subcommand and every option of the parser."""
    pytest.importorskip("sphinx")
    import argparse

    from dualkin.cli import build_parser

    spec = importlib.util.spec_from_file_location("_dualkin_sphinx", DOCS / "_dualkin_sphinx.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    text = "\n".join(mod.cli_reference_rst())
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert len(sub.choices) >= 6
    for name, parser in sub.choices.items():
        assert f"dualkin {name}\n" in text, name
        for action in parser._actions:
            for opt in action.option_strings:
                if opt not in ("-h", "--help"):
                    assert f"``{opt}``" in text, (name, opt)
    # API names in the guides become links; other code stays code
    assert mod._public_target("dk.segment_poses(segment, reference)") == "dualkin.segment_poses"
    assert (mod._public_target("MarkerData.rows_of_frames")
            == "dualkin.MarkerData.rows_of_frames")  # documented at the top level
    assert mod._public_target("dualkin.io.read_markers") == "dualkin.read_markers"
    assert mod._public_target("dualkin.io.read_c3d") == "dualkin.io.read_c3d"
    assert (mod._public_target("dk.kinematics.left_jacobian(psi)")
            == "dualkin.kinematics.left_jacobian")
    assert mod._public_target("dk.kinematics.Displacement") == "dualkin.Displacement"
    for text in ("--min-angle", "valid", "dk.no_such_name", "mode=\"reference\"", "np.eye"):
        assert mod._public_target(text) is None, text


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
    for guide in ("getting-started", "helical-axes", "conventions", "theory", "cli"):
        assert (out / f"{guide}.html").is_file()
    _check_the_site(out)


def _check_the_site(out: Path) -> None:
    """What the reader sees: the bar, the sidebar, math, links, the CLI page, the gallery."""
    index = (out / "index.html").read_text(encoding="utf-8")
    bar = index[index.index("bd-navbar-elements"):]
    bar = bar[:bar.index("</ul>")]
    assert re.findall(r'<a class="nav-link[^"]*" href="([^"#]+)"', bar) == [
        "getting-started.html", "user-guide.html", "auto_examples/index.html", "api/index.html",
        "cli.html"], bar
    assert "architecture.html" not in bar and "More" not in bar
    guide = (out / "helical-axes.html").read_text(encoding="utf-8")
    nav = guide[guide.index("bd-docs-nav"):]
    nav = nav[:nav.index("</nav>")]
    assert "theory.html" in nav and "hand-eye.html" in nav  # the left sidebar is not empty
    # API names in the guides are links to their pages
    assert 'href="api/generated/dualkin.segment_poses.html' in guide
    assert 'href="api/generated/dualkin.finite_helical_axes.html' in guide
    theory = (out / "theory.html").read_text(encoding="utf-8")
    assert theory.count('class="math') >= 15 and "mathjax" in theory.lower()
    cli = (out / "cli.html").read_text(encoding="utf-8")
    for words in ("dualkin axes", "dualkin handeye", "--reference-frame", "--plot"):
        assert words in cli, words
    for page in (out / "auto_examples").glob("plot_*.html"):
        text = page.read_text(encoding="utf-8")
        outputs = re.findall(r'sphx-glr-script-out.*?</pre>', text, re.S)
        assert not any("not found" in o or "skipped" in o for o in outputs), page.name
    cards = re.findall(r'href="(plot_[^"#]+)\.html"', (out / "auto_examples" / "index.html")
                       .read_text(encoding="utf-8"))
    assert cards and (out / "auto_examples" / f"{cards[0]}.html").read_text(
        encoding="utf-8").count("sphx-glr-script-out") + len(
        list((out / "_images").glob(f"sphx_glr_{cards[0]}_*.png"))) > 0  # the first card ran
