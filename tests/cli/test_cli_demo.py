"""The ``dualkin demo`` command: the simulated elbow against the truth.

Shared helpers and fixtures: ``tests/cli_helpers.py`` and ``tests/conftest.py``.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from cli_helpers import (
    _assert_one_line_error,
    _assert_png_readable,
    _call,
    _no_temp_files,
    _run,
    _vec,
)


def _parse_demo(out: str) -> dict[str, object]:
    true = re.search(r"true axis\s+direction \(([^)]*)\)", out)
    rec = re.search(r"recovered axis\s+direction \(([^)]*)\)", out)
    err = re.search(r"^\s*error\s+direction ([0-9.]+) deg, position ([0-9.]+) mm", out, re.M)
    stated = re.search(r"stated error\s+direction ([0-9.]+) deg, position ([0-9.]+) mm", out)
    verdict = re.search(r"verdict\s+(.*)$", out, re.M)
    assert true and rec and err and stated and verdict, out
    return {
        "true": _vec(true.group(1)), "recovered": _vec(rec.group(1)),
        "dir_err": float(err.group(1)), "pos_err": float(err.group(2)),
        "stated_dir": float(stated.group(1)), "stated_pos": float(stated.group(2)),
        "verdict": verdict.group(1),
    }


def test_demo_with_plot(capsys, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from dualkin.demo import simulate_joint

    png = tmp_path / "demo.png"
    r = _run(capsys, ["demo", "--plot", png])
    assert r.code == 0, r.err
    assert r.err == ""
    d = _parse_demo(r.out)
    assert "within the stated error" in d["verdict"] and "OUTSIDE" not in d["verdict"]
    # the printed truth is the simulation's
    true_dir, _ = simulate_joint(seed=0).axis_in_lab(0)
    np.testing.assert_allclose(d["true"], true_dir, atol=6e-5)
    # the printed direction error is the angle between the printed directions
    ang = math.degrees(math.acos(min(1.0, abs(float(d["true"] @ d["recovered"]))
                                     / np.linalg.norm(d["true"])
                                     / np.linalg.norm(d["recovered"]))))
    assert abs(ang - d["dir_err"]) < 0.02
    assert f"{png}" in r.out
    _assert_png_readable(png)
    assert [p.name for p in tmp_path.iterdir()] == ["demo.png"]


def _demo_errors(seed: int) -> dict[str, object]:
    r = _call(["demo", "--no-plot", "--seed", str(seed)])
    assert r.code == 0, r.err
    return _parse_demo(r.out)


def _within(d: dict[str, object]) -> bool:
    return d["dir_err"] <= d["stated_dir"] and d["pos_err"] <= d["stated_pos"]


@pytest.mark.parametrize(
    "seed", [0, 1, 2, 3, 4])
def test_demo_within_stated_error(seed: int) -> None:
    d = _demo_errors(seed)
    assert _within(d), d
    assert "within the stated error" in d["verdict"]


def test_demo_within_stated_error_for_many_seeds() -> None:
    # The stated error is a 95 % bound (direction and position each), so over many noise
    # realisations about 5-10 % may fall outside; far more would mean a wrong bound.
    results = {s: _demo_errors(s) for s in range(30)}
    outside = {s: (d["dir_err"], d["stated_dir"], d["pos_err"], d["stated_pos"])
               for s, d in results.items() if not _within(d)}
    assert len(outside) <= 3, outside
    # and the verdict line agrees with the numbers
    for d in results.values():
        assert ("OUTSIDE" in d["verdict"]) != _within(d)


def test_demo_verdict_matches_numbers() -> None:
    for seed in (0, 4):
        d = _demo_errors(seed)
        assert ("OUTSIDE" in d["verdict"]) == (not _within(d)), d


def test_demo_default_plot_names(capsys, tmp_path: Path, monkeypatch) -> None:
    pytest.importorskip("matplotlib")
    monkeypatch.chdir(tmp_path)
    r1 = _run(capsys, ["demo"])
    assert r1.code == 0, r1.err
    first = tmp_path / "dualkin-demo.png"
    assert first.is_file() and "dualkin-demo.png" in r1.out
    before = first.read_bytes()
    r2 = _run(capsys, ["demo", "--seed", "1"])
    assert r2.code == 0, r2.err
    second = tmp_path / "dualkin-demo-2.png"
    assert second.is_file() and "dualkin-demo-2.png" in r2.out
    assert first.read_bytes() == before  # never overwritten
    _assert_png_readable(second)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dualkin-demo-2.png",
                                                          "dualkin-demo.png"]


def test_demo_no_plot_writes_nothing(capsys, tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    r = _run(capsys, ["demo", "--no-plot"])
    assert r.code == 0, r.err
    assert list(tmp_path.iterdir()) == []


def test_demo_plot_exists(capsys, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    png = tmp_path / "x.png"
    png.write_bytes(b"keep me")
    r = _run(capsys, ["demo", "--plot", png])
    _assert_one_line_error(r, "exists", "--force")
    assert png.read_bytes() == b"keep me"
    r2 = _run(capsys, ["demo", "--plot", png, "--force"])
    assert r2.code == 0, r2.err
    _assert_png_readable(png)
    _no_temp_files(tmp_path)


def test_demo_bad_seed_names_option(capsys) -> None:
    _assert_one_line_error(_run(capsys, ["demo", "--no-plot", "--seed", "-1"]), "seed")


def test_demo_bad_seed_is_one_line(capsys) -> None:
    _assert_one_line_error(_run(capsys, ["demo", "--no-plot", "--seed", "-1"]))


@pytest.mark.parametrize("n", ["0", "1"])
def test_demo_bootstrap_needs_two_replicates(capsys, n) -> None:
    r = _run(capsys, ["demo", "--no-plot", "--bootstrap", n])
    assert r.code == 2
    assert re.match(r"^dualkin: error: demo: argument --bootstrap: expected a whole number >= 2",
                    r.err)


def test_demo_figure_draws_the_true_axis(capsys, tmp_path: Path, monkeypatch) -> None:
    """The demo's figure shows the simulation's axis beside the estimate."""
    pytest.importorskip("matplotlib")
    import dualkin.plot.axes
    from dualkin.demo import simulate_joint

    drawn = {}
    original = dualkin.plot.axes.helical_axes_figure

    def spy(**kw):
        drawn.update(kw)
        return original(**kw)

    monkeypatch.setattr(dualkin.plot.axes, "helical_axes_figure", spy)
    r = _run(capsys, ["demo", "--plot", tmp_path / "d.png", "--bootstrap", "2"])
    assert r.code == 0, r.err
    true_dir, true_pt = simulate_joint(seed=0).axis_in_lab(0)
    np.testing.assert_allclose(drawn["true_direction"], true_dir)
    np.testing.assert_allclose(drawn["true_point"], true_pt)
    assert drawn["first_frame_number"] == 1  # the recording's frames count from 1
