"""Honest text readers and safe file access (issue 9, items 2-4, 9, 13, 16, 19, 21).

Each test builds the file that misled or hung dualkin before.
"""

from __future__ import annotations

import os
import stat
import time
import tracemalloc
import warnings
from pathlib import Path

import numpy as np
import pytest

import dualkin as dk
from dualkin.errors import DataFileError, DataWarning
from dualkin.io import read_markers, read_poses, read_trc, read_vicon_csv

LABELS = ["RASI", "LASI", "RPSI"]


def _trc(path: Path, pts: np.ndarray, *, rate: float = 100.0, times=None,
         num_frames: int | None = None, value_line: str | None = None,
         cell=lambda v: f"{v:.5f}") -> Path:
    T, n, _ = pts.shape
    times = np.arange(T) / rate if times is None else times
    head = [
        f"PathFileType\t4\t(X/Y/Z)\t{path.name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\t"
        "OrigDataStartFrame\tOrigNumFrames",
        value_line or f"{rate:g}\t{rate:g}\t{num_frames or T}\t{n}\tmm\t{rate:g}\t1\t{T}",
        "Frame#\tTime\t" + "\t\t\t".join(LABELS[:n]) + "\t\t",
        "\t\t" + "\t".join(f"X{i}\tY{i}\tZ{i}" for i in range(1, n + 1)),
    ]
    rows = ["\t".join([str(i + 1), f"{times[i]:.5f}"] +
                      ["" if np.isnan(v) else cell(v) for v in pts[i].ravel()])
            for i in range(T)]
    path.write_text("\n".join(head + [""] + rows) + "\n", errors="surrogateescape")
    return path


def _points(T: int = 8, n: int = 3, seed: int = 0) -> np.ndarray:
    return np.round(np.random.default_rng(seed).uniform(-900, 900, (T, n, 3)), 3)


# ------------------------------------------------------------------------ TRC
def test_item02_trc_zeros_are_gaps(tmp_path):
    """Item 2: OpenSim writes a missing marker as 0 0 0: it is a gap, not the origin."""
    pts = _points()
    pts[2:5, 1] = 0.0  # missing
    pts[3, :] = 0.0  # a frame with every marker missing
    pts[6, 0, 0] = 0.0  # one coordinate 0 is a real value
    md = read_trc(_trc(tmp_path / "w.trc", pts, cell=lambda v: f"{v:g}"))
    assert md.gap_counts().tolist() == [1, 3, 1]
    assert np.isnan(md.points[3]).all()
    assert md.points[6, 0, 0] == 0.0 and np.isfinite(md.points[6, 0]).all()
    assert "(3 with gaps)" in md.summary()


def test_issue19_marker_at_the_origin_in_every_frame_is_kept(tmp_path):
    """Issue 19 item 4: markers in a segment frame: the origin marker is 0, 0, 0 in every
    frame; it is kept (not a 100 % gap) and said; 0 0 0 in some frames stays a gap."""
    pts = _points()
    pts[:, 0] = 0.0  # the segment frame's origin
    pts[2:4, 1] = 0.0  # a gap
    path = _trc(tmp_path / "seg.trc", pts, cell=lambda v: f"{v:g}")
    with pytest.warns(DataWarning, match=r"marker 'RASI' is at exactly 0, 0, 0 in every frame: "
                                         r"read as the origin"):
        md = read_trc(path)
    assert md.gap_counts().tolist() == [0, 2, 0]
    np.testing.assert_array_equal(md.points[:, 0], 0.0)


def test_issue19_trc_warnings_on_a_file_that_is_read_never_say_cannot_read(tmp_path):
    """Issue 19 item 3: no final newline, or a last row cut: the file is read, and the
    warning does not begin 'cannot read'; strict=True refuses the cut file."""
    pts = _points()
    path = _trc(tmp_path / "t.trc", pts)
    text = path.read_text()
    path.write_text(text.rstrip("\n"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert read_trc(path).n_frames == 8
    assert len(caught) == 1 and "does not end with a newline" in str(caught[0].message)
    assert "cannot read" not in str(caught[0].message)
    path.write_text(text.rstrip("\n")[:-15])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        md = read_trc(path)
    assert md.n_frames == 7
    np.testing.assert_allclose(md.points, pts[:7])
    message = str(caught[0].message)
    assert "ends inside its last row" in message and "cannot read" not in message
    assert "the 7 rows before it are read" in message
    with pytest.raises(DataFileError, match=r"ends inside its last row.*strict reading"):
        read_trc(path, strict=True)


def test_item03_time_column_overrides_a_contradicting_datarate(tmp_path):
    """Item 3: DataRate 250 but the Time column advances 0.04 s per frame: 25 Hz, warned."""
    pts = _points(73)
    path = _trc(tmp_path / "r.trc", pts, rate=250.0, times=np.arange(73) * 0.04)
    with pytest.warns(DataWarning, match=r"DataRate is 250 Hz but the Time column advances "
                                         r"0.04 s per frame \(25 Hz\); using 25 Hz"):
        md = read_trc(path)
    assert md.rate == 25.0
    np.testing.assert_allclose(md.times[-1], 72 * 0.04)


@pytest.mark.parametrize("rate", [120.0, 100.0, 148.148])
def test_time_column_rounded_to_few_decimals_agrees(tmp_path, rate):
    T = 500
    times = np.round(np.arange(T) / rate, 3)  # 3 decimals: up to 0.5 ms off
    path = _trc(tmp_path / "ok.trc", _points(T), rate=rate, times=times)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        assert read_trc(path).rate == rate
    short = _trc(tmp_path / "short.trc", _points(2), rate=rate, times=times[:2])
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        assert read_trc(short).rate == rate


def test_item04_numframes_contradicting_the_rows_warns(tmp_path):
    """Item 4: NumFrames 900 but 73 rows: warned, the rows are read."""
    path = _trc(tmp_path / "n.trc", _points(73), num_frames=900)
    with pytest.warns(DataWarning, match=r"announces 900 frames \(NumFrames\) but 73 data "
                                         r"rows are present \(73 of 900 announced frames are "
                                         r"present\); reading the 73 rows"):
        assert read_trc(path).n_frames == 73
    with pytest.raises(DataFileError, match=r"announces 900 frames \(NumFrames\), only 73 "
                                            r"rows are present \(strict reading\)"):
        read_markers(path, strict=True)


def test_item09_header_values_with_empty_cells(tmp_path):
    """Item 9: OpenSim's `100.0<tab><tab>100.0<tab><tab>238...` value line."""
    pts = _points(238)
    line = "100.0\t\t100.0\t\t238\t\t3\t\tmm\t\t100.0\t\t1\t\t238"
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        md = read_trc(_trc(tmp_path / "e.trc", pts, value_line=line))
    assert (md.rate, md.units, md.n_frames) == (100.0, "mm", 238)
    line_m = "100.0\t\t100.0\t\t238\t\t3\t\tm\t\t100.0\t\t1\t\t238"
    assert read_trc(_trc(tmp_path / "m.trc", pts / 1000, value_line=line_m)).units == "m"


def test_trc_vectorised_parse_equals_values_and_short_rows(tmp_path):
    pts = _points(400, 3)
    pts[10, 2] = np.nan  # empty cells
    path = _trc(tmp_path / "v.trc", pts)
    text = path.read_text().splitlines()
    text[5 + 1 + 20] = "\t".join(text[5 + 1 + 20].split("\t")[:5])  # row cut short
    path.write_text("\n".join(text) + "\n")
    md = read_trc(path)
    expected = pts.copy()
    expected[20, 1:] = np.nan
    np.testing.assert_array_equal(md.points, expected)


@pytest.mark.parametrize("bad", ["inf", "-inf", "1e300", "abc"])
def test_item16_trc_inf_and_huge_values_are_one_clean_error(tmp_path, bad):
    pts = _points(6)
    path = _trc(tmp_path / "h.trc", pts)
    lines = path.read_text().splitlines()
    cells = lines[9].split("\t")
    cells[4] = bad
    lines[9] = "\t".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no numpy RuntimeWarning on the way
        with pytest.raises(DataFileError, match=r"line 10"):
            read_trc(path)


def test_item21_a_single_20mb_trc_line_is_cheap(tmp_path):
    pts = _points(3)
    path = _trc(tmp_path / "big.trc", pts)
    lines = path.read_text().splitlines()
    lines[7] = lines[7] + "\t" + "1.5" * 7_000_000  # one 21 MB cell
    path.write_text("\n".join(lines) + "\n")
    tracemalloc.start()
    try:
        with pytest.raises(DataFileError, match="line 8"):
            read_trc(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 200 * 2**20, peak / 2**20
    lines[7] = "\t".join(["1", "0"] + ["1.0"] * 3_000_000)  # 3 million cells
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataFileError, match="line 8 has 3000002 cells"):
        read_trc(path)


# ------------------------------------------------------------------ Vicon CSV
def _vicon(path: Path, pts: np.ndarray, cell=lambda v: f"{v:.4f}") -> Path:
    T, n, _ = pts.shape
    lines = ["Trajectories", "100", ",," + ",".join(f"S:{lab},," for lab in LABELS[:n]),
             "Frame,Sub Frame," + ",".join("X,Y,Z" for _ in range(n)),
             ",," + ",".join("mm,mm,mm" for _ in range(n))]
    lines += [",".join([str(i + 1), "0"] + ["" if np.isnan(v) else cell(v)
                                             for v in pts[i].ravel()]) for i in range(T)]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_vicon_csv_vectorised_and_inf_refused(tmp_path):
    pts = _points(300)
    pts[5, 1] = np.nan
    md = read_vicon_csv(_vicon(tmp_path / "v.csv", pts))
    np.testing.assert_array_equal(md.points, pts)
    pts[7, 2, 1] = np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(DataFileError, match=r"line 13 holds the value inf"):
            read_vicon_csv(_vicon(tmp_path / "inf.csv", pts))


# ---------------------------------------------------------------------- poses
@pytest.mark.parametrize("ext", [".csv", ".npy"])
def test_item16_pose_files_with_inf_or_huge_values(tmp_path, ext):
    T = np.tile(np.eye(4), (3, 1, 1))
    T[1, 0, 3] = np.inf
    path = tmp_path / f"p{ext}"
    if ext == ".npy":
        np.save(path, T)
    else:
        path.write_text("\n".join(",".join(repr(float(v)) for v in m.ravel()) for m in T))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(DataFileError, match="holds the value inf"):
            read_poses(path)
    T[1, 0, 3] = 1e200
    np.save(tmp_path / "h.npy", T)
    with pytest.raises(DataFileError, match=r"1e\+200"):
        read_poses(tmp_path / "h.npy")


def test_npy_with_a_huge_declared_shape_is_refused_before_allocating(tmp_path):
    path = tmp_path / "bomb.npy"
    np.save(path, np.eye(4)[None])
    raw = path.read_bytes().replace(b"(1, 4, 4)", b"(99999999999, 4, 4)")
    path.write_bytes(raw)
    tracemalloc.start()
    try:
        with pytest.raises(DataFileError, match="truncated"):
            read_poses(path)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 50 * 2**20


@pytest.mark.parametrize("shape", [b"(-1, 4, 4)", b"(-3, 4, 4)", b"(1, -4, 4)", b"(-4, -4)"])
def test_issue19_npy_with_a_negative_declared_shape_is_refused(tmp_path, shape):
    path = tmp_path / "neg.npy"
    np.save(path, np.eye(4)[None])
    raw = path.read_bytes().replace(b"(1, 4, 4)", shape.ljust(9))
    path.write_bytes(raw)
    with pytest.raises(DataFileError, match="negative shape"):
        read_poses(path)


# -------------------------------------------------------------- special files
@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
@pytest.mark.parametrize("ext", [".trc", ".c3d", ".csv"])
def test_item13_devices_are_refused_without_reading(tmp_path, device, ext):
    """Item 13: /dev/zero or /dev/urandom named .trc ran to a MemoryError at 3.7 GB."""
    if not os.path.exists(device):
        pytest.skip(f"{device} is not available")
    link = tmp_path / f"dev{ext}"
    link.symlink_to(device)
    t0 = time.perf_counter()
    with pytest.raises(DataFileError, match="character device, not a regular file"):
        read_markers(link)
    assert time.perf_counter() - t0 < 2
    pose = tmp_path / "dev.npy"
    pose.symlink_to(device)
    with pytest.raises(DataFileError, match="not a regular file"):
        read_poses(pose)


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
@pytest.mark.parametrize("ext", [".trc", ".c3d", ".csv"])
def test_item13_fifo_does_not_block(tmp_path, ext):
    fifo = tmp_path / f"pipe{ext}"
    os.mkfifo(fifo)
    assert stat.S_ISFIFO(fifo.stat().st_mode)
    with pytest.raises(DataFileError, match=r"pipe \(FIFO\), not a regular file"):
        read_markers(fifo)
    for name in ("poses.txt", "poses.npy"):
        os.mkfifo(tmp_path / name)
        with pytest.raises(DataFileError, match="FIFO"):
            read_poses(tmp_path / name)


def test_file_too_large_is_refused_before_reading(tmp_path, monkeypatch):
    from dualkin.io import _common

    path = _trc(tmp_path / "t.trc", _points())
    monkeypatch.setattr(_common, "MAX_FILE_BYTES", 100)
    monkeypatch.setattr(_common.read_bytes, "__defaults__", (100,))
    with pytest.raises(DataFileError, match="more than the 100 bytes accepted"):
        read_trc(path)


# ------------------------------------------------------------------ item 19
def test_item19_non_utf8_names_for_every_reader(tmp_path):
    raw_dir = os.fsencode(tmp_path)
    trc = os.fsdecode(raw_dir + b"/w\xe9.trc")
    _trc(Path(trc), _points())
    assert read_markers(trc).n_frames == 8
    with pytest.raises(DataFileError, match=r"w\\xe9\.c3d': no such file"):
        read_markers(os.fsdecode(raw_dir + b"/w\xe9.c3d"))


def test_datawarning_is_public_and_a_userwarning():
    assert issubclass(dk.errors.DataWarning, UserWarning)
    assert dk.errors.DataWarning is DataWarning
