"""``dualkin demo --save`` writes the simulated recording; ``dualkin axes`` runs on it, with a
PNG or an interactive HTML ``--plot`` (the README's recording example, without ../shared)."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import numpy as np
import pytest

from dualkin.cli import main


def _call(argv: list[object]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("demo")
    code, out, err = _call(["demo", "--no-plot", "--bootstrap", "2", "--save", d / "arm.c3d",
                            d / "arm.trc"])
    assert code == 0, err
    assert f"recording: {d / 'arm.c3d'} (8 markers, 600 frames, mm)" in out
    assert f"recording: {d / 'arm.trc'} (8 markers, 600 frames, mm)" in out
    return d


def test_saved_recording_is_the_simulation(saved: Path) -> None:
    from dualkin.demo import simulate_joint
    from dualkin.io import read_markers

    truth = simulate_joint(seed=0).markers
    trc, c3d = read_markers(saved / "arm.trc"), read_markers(saved / "arm.c3d")
    assert trc.labels == c3d.labels == truth.labels
    assert np.array_equal(trc.points, truth.points, equal_nan=True)
    np.testing.assert_allclose(c3d.points, truth.points, atol=2e-4)


@pytest.mark.parametrize("name", ["arm.c3d", "arm.trc"])
def test_axes_runs_on_the_saved_recording(saved: Path, tmp_path: Path, name: str) -> None:
    pytest.importorskip("matplotlib")
    png = tmp_path / "arm.png"
    code, out, err = _call(["axes", saved / name, "--segment", "ForearmR*", "--reference",
                            "ArmR*", "--bootstrap", "0", "--plot", png])
    assert code == 0, err
    assert "511 of 600 frames valid" in out and f"wrote {png}" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_axes_html_plot(saved: Path, tmp_path: Path) -> None:
    pytest.importorskip("plotly")
    page = tmp_path / "axes.html"
    code, out, err = _call(["axes", saved / "arm.trc", "--segment", "ForearmR*",
                            "--reference", "ArmR*", "--bootstrap", "0", "--plot", page])
    assert code == 0, err
    assert f"wrote {page}" in out
    text = page.read_text(encoding="utf-8")
    assert "<script src=" not in text and "mean axis" in text
    assert not list(tmp_path.glob(".*.tmp"))


def test_save_refuses_to_overwrite_and_bad_names(saved: Path, tmp_path: Path) -> None:
    target = tmp_path / "arm.trc"
    target.write_text("old")
    code, out, err = _call(["demo", "--no-plot", "--bootstrap", "2", "--save", target])
    assert code == 2 and "exists; use --force" in err and out == ""
    assert target.read_text() == "old"
    code, out, err = _call(["demo", "--no-plot", "--bootstrap", "2", "--save", target,
                            "--force"])
    assert code == 0 and target.read_text().startswith("PathFileType")
    code, out, err = _call(["demo", "--no-plot", "--save", tmp_path / "arm.csv"])
    assert code == 2 and ".c3d or .trc or .npy" in err, err
    code, out, err = _call(["demo", "--no-plot", "--save", tmp_path / "a.trc",
                            tmp_path / "a.trc"])
    assert code == 2 and "same file" in err


def test_save_alone_writes_the_readme_inputs(tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    """``dualkin demo --save``: the inputs of the README's examples, in the current folder;
    ``dualkin screw poses.npy`` and ``dualkin handeye robot.csv camera.csv`` run on them."""
    import dualkin as dk
    from dualkin.demo import simulate_hand_eye
    from dualkin.io import read_poses

    monkeypatch.chdir(tmp_path)
    code, out, err = _call(["demo", "--no-plot", "--bootstrap", "2", "--save"])
    assert code == 0, err
    names = ["arm.c3d", "arm.trc", "poses.npy", "robot.csv", "camera.csv"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names)
    for name in names:
        assert name in out
    # poses.npy: the forearm relative to the arm, identity at the reference frame
    T = read_poses(tmp_path / "poses.npy")
    assert T.shape == (600, 4, 4)
    np.testing.assert_allclose(T[0], np.eye(4), atol=1e-9)
    # robot.csv / camera.csv: the simulated stations, which calibrate to the truth
    he = simulate_hand_eye(20, seed=0)
    np.testing.assert_allclose(read_poses(tmp_path / "robot.csv"), he.robot.as_matrix(),
                               rtol=0, atol=1e-15)
    res = dk.calibrate_hand_eye(dk.Displacement.from_matrix(read_poses(tmp_path / "robot.csv")),
                                dk.Displacement.from_matrix(read_poses(tmp_path / "camera.csv")))
    err_X = (he.X @ res.X.inv()).as_exp_coords()
    assert np.degrees(np.linalg.norm(err_X[:3])) < 2.0
    for argv in (["screw", "poses.npy", "-o", "s.csv"], ["handeye", "robot.csv", "camera.csv"]):
        code, out, err = _call(argv)
        assert code == 0, (argv, err)
    # a second --save refuses to overwrite, and writes nothing
    before = {p.name: p.stat().st_mtime_ns for p in tmp_path.iterdir()}
    code, out, err = _call(["demo", "--no-plot", "--bootstrap", "2", "--save"])
    assert code == 2 and "exists; use --force" in err
    assert {p.name: p.stat().st_mtime_ns for p in tmp_path.iterdir()} == before
