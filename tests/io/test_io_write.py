"""Writers of marker files (dualkin.io.write_c3d, write_trc): round trips through dualkin's
readers, ezc3d and the ``c3d`` package; atomic, no overwrite without force."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from dualkin.demo import simulate_joint
from dualkin.io import MarkerData, OutputExistsError, read_markers, write_c3d, write_trc


def _markers(units: str = "mm", first_frame: int = 0, n_frames: int = 60) -> MarkerData:
    md = simulate_joint(n_frames=n_frames, seed=3).markers  # a gap in ForearmR3
    pts = np.asarray(md.points) * (1e-3 if units == "m" else 1.0)
    return MarkerData(md.labels, pts, rate=md.rate, units=units, first_frame=first_frame)


def _same_nan(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(np.isnan(a), np.isnan(b)))


# ------------------------------------------------------------------------ TRC
@pytest.mark.parametrize("units", ["mm", "m"])
def test_trc_round_trip_is_exact(tmp_path: Path, units: str) -> None:
    md = _markers(units, first_frame=7)
    assert np.isnan(md.points).any()  # the gap is there to be written
    out = tmp_path / "t.trc"
    write_trc(out, md)
    back = read_markers(out)
    assert back.labels == md.labels
    assert back.units == units and back.rate == md.rate and back.first_frame == 7
    assert np.array_equal(back.points, md.points, equal_nan=True)
    np.testing.assert_array_equal(back.times, md.times)
    head = out.read_text().splitlines()
    assert head[0].startswith("PathFileType\t4\t(X/Y/Z)")
    assert head[2].split("\t")[:5] == ["100", "100", "60", "8", units]
    assert head[5] == "" and head[6].startswith("8\t")  # Frame# counts from 1


def test_trc_refuses_bad_labels(tmp_path: Path) -> None:
    md = MarkerData(["a\tb"], np.zeros((2, 1, 3)), rate=10, units="m")
    with pytest.raises(ValueError, match="tab"):
        write_trc(tmp_path / "x.trc", md)
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------------------ C3D
@pytest.mark.parametrize("units", ["mm", "m"])
def test_c3d_round_trip_through_dualkin(tmp_path: Path, units: str) -> None:
    md = _markers(units, first_frame=4)
    out = tmp_path / "t.c3d"
    write_c3d(out, md)
    back = read_markers(out)
    assert back.labels == md.labels and back.units == units
    assert back.rate == md.rate and back.first_frame == 4 and back.n_frames == md.n_frames
    assert _same_nan(back.points, md.points)
    # float32 storage: relative 2^-24 of the largest coordinate
    scale = float(np.nanmax(np.abs(md.points)))
    np.testing.assert_allclose(back.points, md.points, atol=scale * 2.0**-23, rtol=0)
    assert not np.array_equal(back.points, np.zeros_like(back.points))


def test_c3d_parameters_seen_by_ezc3d(tmp_path: Path) -> None:
    ezc3d = pytest.importorskip("ezc3d")
    md = _markers()
    out = tmp_path / "t.c3d"
    write_c3d(out, md)
    c = ezc3d.c3d(str(out))
    point = c["parameters"]["POINT"]
    assert list(point["SCALE"]["value"]) == [-1.0]
    assert list(point["RATE"]["value"]) == [100.0]
    assert list(point["UNITS"]["value"]) == ["mm"]
    assert int(point["USED"]["value"][0]) == 8
    assert int(point["DATA_START"]["value"][0]) == c["header"]["points"].get(
        "data_start", int(point["DATA_START"]["value"][0]))
    assert [s.strip() for s in point["LABELS"]["value"]] == list(md.labels)
    assert c["header"]["points"]["size"] == 8
    raw = np.asarray(c["data"]["points"])  # (4, n, T)
    assert raw.shape == (4, 8, 60)
    res = np.asarray(c["data"]["meta_points"]["residuals"])[0]  # (n, T)
    missing = np.isnan(md.points).any(axis=2).T
    assert missing.any() and (res[missing] < 0).all() and (res[~missing] >= 0).all()


def test_c3d_read_by_the_c3d_package(tmp_path: Path) -> None:
    c3d = pytest.importorskip("c3d")
    md = _markers()
    out = tmp_path / "t.c3d"
    write_c3d(out, md)
    with out.open("rb") as fh, warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # "No analog data found in file."
        r = c3d.Reader(fh)
        assert [s.strip() for s in r.point_labels] == list(md.labels)
        assert r.point_rate == 100.0 and r.point_used == 8
        assert (r.first_frame, r.last_frame) == (1, 60)
        frames = [(i, pts.copy()) for i, pts, _ in r.read_frames()]
    assert len(frames) == 60
    pts = np.stack([p for _, p in frames])  # (T, n, 5): x y z residual cameras
    missing = np.isnan(md.points).any(axis=2)
    assert (pts[missing, 3] == -1).all() and (pts[~missing, 3] >= 0).all()
    np.testing.assert_allclose(pts[~missing, :3], md.points[~missing], atol=1e-3)


def test_c3d_more_than_255_markers(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    labels = [f"M{i}" for i in range(300)]
    md = MarkerData(labels, rng.normal(size=(3, 300, 3)), rate=50.0, units="m")
    out = tmp_path / "many.c3d"
    write_c3d(out, md)
    back = read_markers(out)
    assert back.labels == md.labels
    np.testing.assert_allclose(back.points, md.points, atol=1e-6)


def test_c3d_limits(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="ASCII"):
        write_c3d(tmp_path / "x.c3d", MarkerData(["Ä"], np.zeros((1, 1, 3)), 10, "m"))
    with pytest.raises(ValueError, match="65535"):
        write_c3d(tmp_path / "x.c3d", MarkerData(["a"], np.zeros((65536, 1, 3)), 10, "m"))
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------------ common
@pytest.mark.parametrize("writer,suffix", [(write_c3d, ".c3d"), (write_trc, ".trc")])
def test_writers_are_atomic_and_refuse_to_overwrite(tmp_path: Path, writer, suffix) -> None:
    md = _markers(n_frames=5)
    out = tmp_path / f"a{suffix}"
    out.write_bytes(b"old")
    with pytest.raises(OutputExistsError, match="exists; use --force"):
        writer(out, md)
    assert out.read_bytes() == b"old"
    writer(out, md, force=True)
    assert out.read_bytes() != b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]  # no temporary left
    with pytest.raises(TypeError, match="MarkerData"):
        writer(tmp_path / f"b{suffix}", md.points)
    with pytest.raises(ValueError, match="no frames"):
        writer(tmp_path / f"b{suffix}", MarkerData(["a"], np.zeros((0, 1, 3)), 10, "m"))
    assert not (tmp_path / f"b{suffix}").exists()
