"""The ``dualkin screw`` command: screw parameters of pose files.

Shared helpers and fixtures: ``tests/cli_helpers.py`` and ``tests/conftest.py``.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from cli_helpers import (
    SCREW_COLUMNS,
    _assert_one_line_error,
    _no_temp_files,
    _read_csv_table,
    _read_json_table,
    _run,
)


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@pytest.fixture
def poses() -> np.ndarray:
    """Identity, a pure translation, a screw about z through (0.5, 2, *), a rotation about x."""
    T = np.tile(np.eye(4), (4, 1, 1))
    T[1, :3, 3] = [1.0, 2.0, 3.0]
    R = _rz(0.5)
    p = np.array([0.5, 2.0, 0.0])
    T[2, :3, :3] = R
    T[2, :3, 3] = (np.eye(3) - R) @ p + [0.0, 0.0, 0.3]
    c, s = math.cos(0.5), math.sin(0.5)
    T[3, :3, :3] = [[1, 0, 0], [0, c, -s], [0, s, c]]
    return T


def _check_screw_table(cols: dict[str, np.ndarray], json: bool = False) -> None:
    np.testing.assert_array_equal(cols["index"], np.arange(4))
    np.testing.assert_array_equal(cols["is_identity"], [True, False, False, False])
    np.testing.assert_array_equal(cols["is_translation"], [False, True, False, False])
    # identity: no angle, no translation, no axis
    assert cols["angle_deg"][0] == 0 and cols["slide"][0] == 0
    assert all(math.isnan(cols[k][0]) for k in ("dir_x", "dir_y", "dir_z"))
    # pure translation: along (1, 2, 3)/|.|, infinite pitch
    d1 = np.array([cols["dir_x"][1], cols["dir_y"][1], cols["dir_z"][1]])
    np.testing.assert_allclose(d1, np.array([1, 2, 3]) / math.sqrt(14), atol=1e-12)
    assert cols["angle_deg"][1] == 0
    np.testing.assert_allclose(cols["slide"][1], math.sqrt(14), rtol=1e-12)
    # infinite pitch: inf in CSV; null in JSON (strict JSON has no infinity: the package's one
    # rule for non-finite numbers), where is_translation says why
    assert math.isnan(cols["pitch"][1]) if json else math.isinf(cols["pitch"][1])
    # the screw: 0.5 rad about +z through (0.5, 2, 0), slide 0.3, pitch 0.6
    np.testing.assert_allclose(cols["angle_deg"][2], math.degrees(0.5), rtol=1e-12)
    np.testing.assert_allclose(cols["slide"][2], 0.3, rtol=1e-9)
    np.testing.assert_allclose(cols["pitch"][2], 0.6, rtol=1e-9)
    np.testing.assert_allclose([cols["dir_x"][2], cols["dir_y"][2], cols["dir_z"][2]],
                               [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose([cols["point_x"][2], cols["point_y"][2], cols["point_z"][2]],
                               [0.5, 2.0, 0.0], atol=1e-9)
    # a rotation about x through the origin
    np.testing.assert_allclose(cols["pitch"][3], 0.0, atol=1e-12)
    np.testing.assert_allclose([cols["dir_x"][3], cols["dir_y"][3], cols["dir_z"][3]],
                               [1, 0, 0], atol=1e-12)


@pytest.mark.parametrize("fmt", ["npy", "csv"])
def test_screw_prints_csv(capsys, tmp_path: Path, poses: np.ndarray, fmt: str) -> None:
    from dualkin.io import write_poses

    src = tmp_path / f"poses.{fmt}"
    write_poses(src, poses)
    r = _run(capsys, ["screw", src])
    assert r.code == 0, r.err
    assert r.err == ""
    printed = tmp_path / "printed.csv"
    printed.write_text(r.out)
    header, cols = _read_csv_table(printed)
    assert header == SCREW_COLUMNS
    _check_screw_table(cols)


@pytest.mark.parametrize("ext", [".csv", ".json"])
def test_screw_writes_table(capsys, tmp_path: Path, poses: np.ndarray, ext: str) -> None:
    src = tmp_path / "poses.npy"
    np.save(src, poses)
    out = tmp_path / f"screws{ext}"
    r = _run(capsys, ["screw", src, "-o", out])
    assert r.code == 0, r.err
    assert f"wrote 4 screws to {out}" in r.out
    if ext == ".csv":
        header, cols = _read_csv_table(out)
    else:
        meta, header, cols = _read_json_table(out)
        assert meta == {"source": str(src), "poses": 4, "missing": 0}
    assert header == SCREW_COLUMNS
    _check_screw_table(cols, json=ext == ".json")
    # a second run refuses to overwrite, --force replaces
    before = out.read_bytes()
    r2 = _run(capsys, ["screw", src, "-o", out])
    _assert_one_line_error(r2, "exists", "--force")
    assert out.read_bytes() == before
    out.write_text("old")
    r3 = _run(capsys, ["screw", src, "-o", out, "--force"])
    assert r3.code == 0, r3.err
    assert out.read_bytes() == before
    _no_temp_files(tmp_path)


def test_screw_twelve_numbers_a_row(capsys, tmp_path: Path, poses: np.ndarray) -> None:
    src = tmp_path / "poses.txt"
    src.write_text("# top three rows\n" + "\n".join(
        " ".join(repr(float(v)) for v in T[:3].ravel()) for T in poses) + "\n")
    r = _run(capsys, ["screw", src])
    assert r.code == 0, r.err
    (tmp_path / "p.csv").write_text(r.out)
    _check_screw_table(_read_csv_table(tmp_path / "p.csv")[1])


def test_screw_not_orthogonal(capsys, tmp_path: Path, poses: np.ndarray) -> None:
    bad = poses.copy()
    bad[2, 0, 0] = 1.5
    src = tmp_path / "bad.npy"
    np.save(src, bad)
    out = tmp_path / "out.csv"
    r = _run(capsys, ["screw", src, "-o", out])
    _assert_one_line_error(r, "not a rotation", "(2,)")
    assert not out.exists()
    # a large enough tolerance accepts it (projected onto SO(3))
    r2 = _run(capsys, ["screw", src, "--tol", "2"])
    assert r2.code == 0, r2.err


@pytest.mark.parametrize("tol", ["nan", "-1"])
def test_screw_rejects_bad_tolerance(capsys, tmp_path: Path, poses: np.ndarray, tol) -> None:
    bad = poses.copy()
    bad[2, 0, 0] = 1.5
    src = tmp_path / "bad.npy"
    np.save(src, bad)
    r = _run(capsys, ["screw", src, "--tol", tol])
    _assert_one_line_error(r, "--tol")


@pytest.mark.parametrize(
    ("content", "name", "needle"),
    [
        (None, "missing.npy", "no such file"),
        ("1,2,3\n", "short.csv", "line 1 has 3 numbers"),
        ("", "empty.csv", "empty"),
        ("hello", "poses.xyz", "unknown pose file type"),
        (b"\x00\x01garbage", "junk.npy", ".npy"),
    ],
)
def test_screw_bad_files(capsys, tmp_path: Path, content, name: str, needle: str) -> None:
    src = tmp_path / name
    if isinstance(content, bytes):
        src.write_bytes(content)
    elif content is not None:
        src.write_text(content)
    r = _run(capsys, ["screw", src])
    _assert_one_line_error(r, needle)


def test_screw_refuses_output_over_input(capsys, tmp_path: Path, poses: np.ndarray) -> None:
    from dualkin.io import write_poses

    src = tmp_path / "poses.csv"
    write_poses(src, poses)
    before = src.read_bytes()
    for extra in ([], ["--force"]):
        r = _run(capsys, ["screw", src, "-o", src, *extra])
        _assert_one_line_error(r, "input")
        assert src.read_bytes() == before


# ------------------------------------------ streaming, terminal, hostile poses (issue 9)
@pytest.mark.parametrize("ext", [".csv", ".json"])
def test_screw_table_is_the_same_in_chunks(capsys, tmp_path: Path, monkeypatch,
                                           ext: str) -> None:
    """The table is written in chunks (bounded memory): chunk boundaries change nothing."""
    import dualkin as dk
    import dualkin.io.tables as tables

    rng = np.random.default_rng(4)
    T = dk.Displacement.random(rng, (20,)).as_matrix()
    T[7] = np.eye(4)
    np.save(tmp_path / "p.npy", T)
    r1 = _run(capsys, ["screw", tmp_path / "p.npy", "-o", tmp_path / f"a{ext}"])
    monkeypatch.setattr(tables, "CHUNK_ROWS", 3)
    r2 = _run(capsys, ["screw", tmp_path / "p.npy", "-o", tmp_path / f"b{ext}"])
    assert r1.code == r2.code == 0, (r1.err, r2.err)
    assert (tmp_path / f"a{ext}").read_bytes() == (tmp_path / f"b{ext}").read_bytes()
    r3 = _run(capsys, ["screw", tmp_path / "p.npy"])
    (tmp_path / "printed.csv").write_text(r3.out)
    assert _read_csv_table(tmp_path / "printed.csv")[1]["index"].tolist() == list(range(20))
    if ext == ".csv":
        assert r3.out == (tmp_path / "a.csv").read_text()


def test_screw_prints_an_aligned_table_on_a_terminal(capsys, tmp_path: Path, poses: np.ndarray,
                                                     monkeypatch) -> None:
    np.save(tmp_path / "p.npy", poses)
    monkeypatch.setattr(sys.stdout, "isatty", lambda: True, raising=False)
    r = _run(capsys, ["screw", tmp_path / "p.npy"])
    assert r.code == 0, r.err
    lines = r.out.splitlines()
    assert lines[0].split() == SCREW_COLUMNS
    assert len({len(ln) for ln in lines}) == 1, "columns not aligned"
    assert lines[1].split()[-2:] == ["yes", "no"] and lines[2].split()[-2:] == ["no", "yes"]
    assert "," not in r.out


def test_screw_infinite_entry(capsys, tmp_path: Path, poses: np.ndarray) -> None:
    bad = poses.copy()
    bad[2, 1, 1] = np.inf
    np.save(tmp_path / "p.npy", bad)
    r = _run(capsys, ["screw", tmp_path / "p.npy", "-o", tmp_path / "out.csv"])
    _assert_one_line_error(r, "inf")
    assert "proper" not in r.err and "Warning" not in r.err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.npy"]


def test_screw_nan_poses_are_counted(capsys, tmp_path: Path, poses: np.ndarray) -> None:
    bad = poses.copy()
    bad[1, 0, 3] = np.nan
    np.save(tmp_path / "p.npy", bad)
    r = _run(capsys, ["screw", tmp_path / "p.npy", "-o", tmp_path / "out.json"])
    assert r.code == 0, r.err
    assert r.err == "dualkin: note: 1 of 4 poses have NaN entries (missing); their rows are NaN\n"
    meta, _, cols = _read_json_table(tmp_path / "out.json")
    assert meta["missing"] == 1
    assert np.isnan(cols["slide"][1]) and not cols["is_translation"][1]


def test_screw_no_poses(capsys, tmp_path: Path, monkeypatch) -> None:
    import dualkin.io

    (tmp_path / "p.npy").write_bytes(b"")
    monkeypatch.setattr(dualkin.io, "read_poses", lambda path: np.zeros((0, 4, 4)))
    _assert_one_line_error(_run(capsys, ["screw", tmp_path / "p.npy"]), "holds no poses")
    (tmp_path / "p.txt").write_text("# a header and nothing else\n")
    monkeypatch.undo()
    _assert_one_line_error(_run(capsys, ["screw", tmp_path / "p.txt"]), "no poses")
