"""Tests of dualkin.io: marker readers (C3D, TRC, Vicon CSV), MarkerData, poses, atomic writes."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

from dualkin.errors import DataFileError, DataWarning, LabelNotFoundError
from dualkin.io import (
    MarkerData,
    OutputExistsError,
    atomic_write_bytes,
    atomic_write_text,
    read_c3d,
    read_markers,
    read_poses,
    read_trc,
    read_vicon_csv,
    write_poses,
)

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"

LABELS = ("Sub:ArmR1", "Sub:ArmR2", "Sub:ForearmR1", "Head")


def _points(n_frames: int = 6, n_markers: int = 4) -> np.ndarray:
    """Distinct, exactly representable coordinates of shape (T, n, 3), with two gaps."""
    pts = np.arange(n_frames * n_markers * 3, dtype=float).reshape(n_frames, n_markers, 3) + 0.5
    pts[2, 1] = np.nan  # Sub:ArmR2 missing in frame 2
    pts[4, 3] = np.nan  # Head missing in frame 4
    return pts


def _fmt(v: float) -> str:
    return "" if np.isnan(v) else repr(float(v))


def _write_trc(path: Path, pts: np.ndarray, labels=LABELS, *, sep="\t", units="mm",
               rate=100.0, first=1, num_frames=None) -> Path:
    n_frames, n = pts.shape[:2]
    head = [
        sep.join(["PathFileType", "4", "(X/Y/Z)", path.name]),
        sep.join(["DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units",
                  "OrigDataRate", "OrigDataStartFrame", "OrigNumFrames"]),
        sep.join(str(v) for v in [rate, rate, num_frames or n_frames, n, units, rate, first,
                                  n_frames]),
        sep.join(["Frame#", "Time", *[c for lab in labels for c in (lab, "", "")]]),
        sep.join(["", "", *[f"{a}{i + 1}" for i in range(n) for a in "XYZ"]]),
        "",
    ]
    rows = [
        sep.join([str(first + k), f"{k / rate:.5f}", *[_fmt(v) for v in pts[k].ravel()]])
        for k in range(n_frames)
    ]
    path.write_text("\n".join(head + rows) + "\n")
    return path


def _write_vicon(path: Path, pts: np.ndarray, labels=LABELS, *, units="mm", rate=100,
                 first=1, devices=False) -> Path:
    n_frames, n = pts.shape[:2]
    ncol = 2 + 3 * n
    pad = lambda cells: ",".join(cells + [""] * (ncol - len(cells)))  # noqa: E731
    lines = []
    if devices:  # a Devices section before the trajectories, as Nexus writes it
        lines += ["Devices", "1000", ",,Force Plate 1", "Frame,Sub Frame,Fx,Fy,Fz",
                  ",,N,N,N", "1,0,1.0,2.0,3.0", "1,1,1.1,2.1,3.1", ""]
    lines += [
        pad(["Trajectories"]),
        pad([str(rate)]),
        ",".join(["", "", *[c for lab in labels for c in (lab, "", "")]]),
        ",".join(["Frame", "Sub Frame", *["X", "Y", "Z"] * n]),
        ",".join(["", "", *[units] * (3 * n)]),
    ]
    lines += [
        ",".join([str(first + k), "0", *[_fmt(v) for v in pts[k].ravel()]])
        for k in range(n_frames)
    ]
    path.write_bytes(("\r\n".join(lines) + "\r\n").encode())
    return path


def _write_c3d(path: Path, pts: np.ndarray, labels=LABELS, *, units="mm", rate=100.0) -> Path:
    ezc3d = pytest.importorskip("ezc3d")
    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [rate]
    c["parameters"]["POINT"]["LABELS"]["value"] = tuple(labels)
    c["parameters"]["POINT"]["UNITS"]["value"] = [units]
    data = np.ones((4, pts.shape[1], pts.shape[0]))
    data[:3] = np.transpose(pts, (2, 1, 0))
    c["data"]["points"] = data
    tmp = path.with_name(path.stem + "_tmp.c3d")  # ezc3d appends ".c3d" to other suffixes
    c.write(str(tmp))
    tmp.replace(path)
    return path


# --------------------------------------------------------------------------- MarkerData


def _md(**kw) -> MarkerData:
    args = dict(labels=LABELS, points=_points(), rate=100.0, units="mm", first_frame=3)
    args.update(kw)
    return MarkerData(**args)


def test_markerdata_basics():
    md = _md(units="Millimeters")
    assert md.units == "mm"
    assert (md.n_frames, md.n_markers) == (6, 4)
    assert md.points.dtype == np.float64 and md.points.shape == (6, 4, 3)
    np.testing.assert_allclose(md.times, (3 + np.arange(6)) / 100.0)
    with pytest.raises(ValueError):
        md.points[0, 0, 0] = 1.0  # read-only
    with pytest.raises(AttributeError):
        md.rate = 50.0  # type: ignore[misc]
    assert md.gap_counts().tolist() == [0, 1, 0, 1]
    assert "4 markers x 6 frames" in repr(md)


def test_markerdata_copies_input_and_validates():
    pts = _points()
    md = _md(points=pts)
    pts[0, 0, 0] = -99.0
    assert md.points[0, 0, 0] != -99.0
    with pytest.raises(ValueError, match="shape"):
        _md(points=np.zeros((6, 4)))
    with pytest.raises(ValueError, match="labels"):
        _md(labels=LABELS[:3])
    with pytest.raises(ValueError, match="rate"):
        _md(rate=0.0)
    with pytest.raises(ValueError, match="units"):
        _md(units="inch")


def test_partial_nan_becomes_full_gap():
    pts = _points()
    pts[0, 0, 1] = np.nan
    md = _md(points=pts)
    assert np.isnan(md.points[0, 0]).all()


def test_labels_made_unique():
    with pytest.warns(DataWarning, match="renamed to keep labels unique"):
        md = MarkerData(["A", "A", " ", "B "], np.zeros((1, 4, 3)), 10, "m")
    assert md.labels == ("A", "A_2", "M003", "B")


@pytest.mark.parametrize(
    ("patterns", "expected"),
    [
        ("Sub:ArmR1", ("Sub:ArmR1",)),
        ("ArmR1", ("Sub:ArmR1",)),  # part after the subject prefix
        ("Sub:*", LABELS[:3]),
        ("ArmR*", LABELS[:2]),
        (["Head", "ArmR?"], ("Sub:ArmR1", "Sub:ArmR2", "Head")),  # file order
        (["ArmR1", "Sub:ArmR1", "*R1"], ("Sub:ArmR1", "Sub:ForearmR1")),  # no duplicates
        ("*", LABELS),
    ],
)
def test_select(patterns, expected):
    md = _md()
    sel = md.select(patterns)
    assert sel.labels == expected
    idx = [LABELS.index(lab) for lab in expected]
    np.testing.assert_array_equal(sel.points, md.points[:, idx])
    assert (sel.rate, sel.units, sel.first_frame) == (md.rate, md.units, md.first_frame)


def test_select_unknown_lists_closest_in_one_line():
    md = _md(source="trial.c3d")
    with pytest.raises(LabelNotFoundError) as info:
        md.select(["ArmR3", "ArmR1", "Nothing*"])
    msg = str(info.value)
    assert "\n" not in msg
    assert "'ArmR3'" in msg and "'Nothing*'" in msg and "'ArmR1' (" not in msg
    assert "Sub:ArmR1" in msg  # closest match suggested
    assert "trial.c3d" in msg
    assert isinstance(info.value, KeyError)


def test_to_units_round_trip():
    md = _md()
    m = md.to_units("m")
    assert m.units == "m"
    np.testing.assert_allclose(m.points, md.points / 1000)
    np.testing.assert_allclose(m.to_units("MM").points, md.points)
    assert md.to_units("millimetres") is md
    with pytest.raises(ValueError):
        md.to_units("ft")


def test_frames_slicing():
    md = _md()
    part = md.frames(2, 5)
    assert part.n_frames == 3 and part.first_frame == 5
    np.testing.assert_array_equal(part.points, md.points[2:5])
    np.testing.assert_allclose(part.times, md.times[2:5])
    assert md.frames(-2).n_frames == 2
    assert md.frames(stop=1).first_frame == 3
    assert md.frames(4, 2).n_frames == 0


def test_summary_lists_every_marker():
    text = _md(source="x.trc").summary()
    lines = text.splitlines()
    assert lines[0].endswith("x.trc")
    assert any("100 Hz" in ln for ln in lines)
    assert any("6 frames at 100 Hz" in ln and "0.06 s" in ln for ln in lines)
    assert sum(lab in text for lab in LABELS) == 4
    head = next(ln for ln in lines if "Head" in ln and "missing" in ln)
    assert "1 missing" in head and "16.7%" in head


# --------------------------------------------------------------------------- TRC


@pytest.mark.parametrize("sep", ["\t", ","])
def test_trc_round_trip(tmp_path, sep):
    pts = _points()
    path = _write_trc(tmp_path / "t.trc", pts, sep=sep, first=11, num_frames=999)
    with pytest.warns(DataWarning, match="announces 999 frames"):
        md = read_trc(path)
    assert md.labels == LABELS
    assert md.rate == 100.0 and md.units == "mm" and md.first_frame == 10
    assert md.source == str(path)
    np.testing.assert_array_equal(md.points, pts)  # NaN where the cells were empty
    assert md.gap_counts().tolist() == [0, 1, 0, 1]


def test_trc_short_rows_nan_and_units(tmp_path):
    pts = _points()
    pts[:, 3] = np.nan
    path = _write_trc(tmp_path / "t.TRC", pts, units="m")
    # rows cut after the last present marker, as some writers do
    text = path.read_text().replace("\t\t\t\n", "\n")
    path.write_text(text)
    md = read_markers(path)
    assert md.units == "m"
    assert np.isnan(md.points[:, 3]).all()
    np.testing.assert_array_equal(md.points[:, :3], pts[:, :3])
    assert read_markers(path, units="mm").units == "mm"


def test_trc_errors(tmp_path):
    bad = tmp_path / "bad.trc"
    bad.write_text("Trajectories\n100\n")
    with pytest.raises(DataFileError, match="PathFileType"):
        read_trc(bad)
    path = _write_trc(tmp_path / "x.trc", _points())
    lines = path.read_text().splitlines()
    lines[7] = lines[7].replace("0.5", "abc", 1) if "0.5" in lines[7] else lines[7] + "\tabc"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataFileError, match=r"line 8"):
        read_trc(bad)
    bad.write_text("\n".join(lines[:6]))
    with pytest.raises(DataFileError, match="no data rows"):
        read_trc(bad)
    lines = path.read_text().splitlines()
    lines[2] = lines[2].replace("\t4\tmm", "\t5\tmm")
    bad.write_text("\n".join(lines))
    with pytest.raises(DataFileError, match="5 markers"):
        read_trc(bad)


# --------------------------------------------------------------------------- Vicon CSV


@pytest.mark.parametrize("devices", [False, True])
def test_vicon_csv_round_trip(tmp_path, devices):
    pts = _points()
    path = _write_vicon(tmp_path / "v.csv", pts, first=101, devices=devices)
    md = read_vicon_csv(path)
    assert md.labels == LABELS
    assert md.rate == 100.0 and md.units == "mm" and md.first_frame == 100
    np.testing.assert_array_equal(md.points, pts)
    assert md.select("Sub:*").n_markers == 3


def test_vicon_csv_units_and_following_section(tmp_path):
    pts = _points()
    path = _write_vicon(tmp_path / "v.CSV", pts, units="m")
    with path.open("ab") as fh:
        fh.write(b"\r\nModel Outputs\r\n100\r\n,,Sub:Angle\r\n")
        fh.write(b"Frame,Sub Frame,X,Y,Z\r\n1,0,1,2,3\r\n")
    md = read_markers(path)
    assert md.units == "m" and md.n_frames == pts.shape[0]


def test_vicon_csv_errors(tmp_path):
    other = tmp_path / "other.csv"
    other.write_text("a,b,c\n1,2,3\n")
    with pytest.raises(DataFileError, match="Trajectories"):
        read_vicon_csv(other)
    trc_named_csv = tmp_path / "t.csv"
    trc_named_csv.write_text(_write_trc(tmp_path / "t.trc", _points()).read_text())
    with pytest.raises(DataFileError, match="TRC"):
        read_markers(trc_named_csv)
    path = _write_vicon(tmp_path / "v.csv", _points())
    text = path.read_bytes().replace(b"\r\n3,0,", b"\r\n3,0,oops,", 1)
    path.write_bytes(text)
    with pytest.raises(DataFileError, match=r"line 8.*oops"):
        read_vicon_csv(path)


# --------------------------------------------------------------------------- C3D


def test_c3d_round_trip(tmp_path):
    pts = _points()
    path = _write_c3d(tmp_path / "s.c3d", pts, rate=120.0)
    md = read_markers(path)
    assert md.labels == LABELS
    assert md.rate == 120.0 and md.units == "mm" and md.first_frame == 0
    np.testing.assert_allclose(md.points, pts, rtol=1e-6)  # float32 storage
    assert md.gap_counts().tolist() == [0, 1, 0, 1]
    assert read_markers(path, units="m").select("Head").points.shape == (6, 1, 3)


def test_c3d_units_metres(tmp_path):
    path = _write_c3d(tmp_path / "s.C3D", _points() / 1000, units="m")
    assert read_c3d(path).units == "m"


def test_c3d_truncated(tmp_path):
    path = _write_c3d(tmp_path / "s.c3d", _points(n_frames=200))
    data = path.read_bytes()
    cut = tmp_path / "cut.c3d"
    cut.write_bytes(data[: len(data) - 1500])
    with pytest.raises(DataFileError, match="truncated"):
        read_c3d(cut, strict=True)
    with pytest.warns(DataWarning, match="of 200 announced frames are present"):
        part = read_c3d(cut)  # the complete frames of an interrupted recording
    assert 0 < part.n_frames < 200
    cut.write_bytes(data[:600])
    with pytest.raises(DataFileError, match=r"cut\.c3d"):
        read_c3d(cut)


def test_c3d_without_ezc3d(tmp_path, monkeypatch):
    path = _write_c3d(tmp_path / "s.c3d", _points())
    monkeypatch.setitem(sys.modules, "ezc3d", None)  # makes `import ezc3d` fail
    assert read_c3d(path).n_frames == 6  # dualkin's own reader needs no ezc3d


# --------------------------------------------------------------------------- bad files


@pytest.mark.parametrize("ext", [".c3d", ".trc", ".csv"])
@pytest.mark.parametrize(
    "content",
    [b"", b"  \n", b"hello, this is text\nnot markers\n", bytes(range(256)) * 8,
     b"\x02\x50" + b"\x00" * 40],
    ids=["empty", "blank", "text", "binary", "short-c3d-header"],
)
def test_bad_files_give_one_line_data_file_error(tmp_path, ext, content):
    path = tmp_path / f"bad{ext}"
    path.write_bytes(content)
    with pytest.raises(DataFileError) as info:
        read_markers(path)
    msg = str(info.value)
    assert "\n" not in msg and "bad" + ext in msg


def test_missing_and_unknown_files(tmp_path):
    with pytest.raises(DataFileError, match=r"cannot read '.*x\.c3d': no such file"):
        read_markers(tmp_path / "x.c3d")
    with pytest.raises(DataFileError, match="no such file"):
        read_trc(tmp_path / "x.trc")
    odd = tmp_path / "x.mat"
    odd.write_bytes(b"MATLAB")
    with pytest.raises(DataFileError, match=r"\.c3d, \.trc, \.csv"):
        read_markers(odd)
    with pytest.raises(DataFileError, match="directory"):
        read_markers(tmp_path)


def test_latin1_labels(tmp_path):
    path = _write_vicon(tmp_path / "v.csv", _points(), labels=("Sub:Épaule", "B", "C", "D"))
    path.write_bytes(path.read_bytes().decode().encode("latin-1"))
    assert read_vicon_csv(path).labels[0] == "Sub:Épaule"


# --------------------------------------------------------------------------- poses


def _poses(n: int = 5) -> np.ndarray:
    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.normal(size=(n, 3, 3)))
    T = np.zeros((n, 4, 4))
    T[:, :3, :3] = q
    T[:, :3, 3] = rng.normal(size=(n, 3))
    T[:, 3, 3] = 1.0
    return T


@pytest.mark.parametrize("ext", [".npy", ".csv", ".txt"])
def test_poses_round_trip(tmp_path, ext):
    T = _poses()
    T[2] = np.nan  # a frame without pose survives
    path = tmp_path / f"p{ext}"
    write_poses(path, T)
    back = read_poses(path)
    assert back.shape == (5, 4, 4) and back.dtype == np.float64
    np.testing.assert_array_equal(back, T)  # bit-exact, NaN included
    with pytest.raises(DataFileError, match="--force"):
        write_poses(path, T)
    write_poses(path, T[:2], force=True)
    assert read_poses(path).shape == (2, 4, 4)


def test_poses_single_and_12_columns(tmp_path):
    np.save(tmp_path / "one.npy", np.eye(4))
    assert read_poses(tmp_path / "one.npy").shape == (1, 4, 4)
    T = _poses(3)
    rows = "\n".join(" ".join(repr(float(v)) for v in t[:3].ravel()) for t in T)
    (tmp_path / "p12.txt").write_text("# my poses\nr00 r01 r02 x r10 r11 r12 y r20 r21 r22 z\n"
                                      + rows + "\n")
    np.testing.assert_allclose(read_poses(tmp_path / "p12.txt"), T)


@pytest.mark.parametrize(
    ("name", "content", "match"),
    [
        ("a.csv", "1,2,3\n", "3 numbers"),
        ("b.csv", ",".join(["0"] * 16) + "\n" + ",".join(["0"] * 12) + "\n", "earlier"),
        ("c.csv", "h\n" + ",".join(["0"] * 15 + ["x"]) + "\n", "line 2"),
        ("d.csv", "", "empty"),
        ("e.csv", "T00,T01\n", "no poses"),
        ("f.npy", "not numpy", ".npy"),
        ("g.json", "[]", "supported"),
    ],
)
def test_poses_errors(tmp_path, name, content, match):
    path = tmp_path / name
    path.write_text(content)
    with pytest.raises(DataFileError, match=match) as info:
        read_poses(path)
    assert "\n" not in str(info.value)


def test_poses_bad_shapes(tmp_path):
    np.save(tmp_path / "s.npy", np.zeros((3, 3, 3)))
    with pytest.raises(DataFileError, match=r"\(3, 3, 3\)"):
        read_poses(tmp_path / "s.npy")
    with pytest.raises(ValueError, match="shape"):
        write_poses(tmp_path / "w.npy", np.zeros((2, 3, 4)))
    with pytest.raises(DataFileError, match="supported"):
        write_poses(tmp_path / "w.xyz", np.eye(4))
    with pytest.raises(DataFileError, match="no such file"):
        read_poses(tmp_path / "none.npy")


# --------------------------------------------------------------------------- atomic writes


def test_atomic_write_refuses_overwrite_and_leaves_no_temp(tmp_path):
    out = tmp_path / "out.txt"
    atomic_write_text(out, "first\n")
    with pytest.raises(OutputExistsError, match="exists; use --force to overwrite") as info:
        atomic_write_text(out, "second\n")
    assert isinstance(info.value, DataFileError) and isinstance(info.value, FileExistsError)
    assert out.read_text() == "first\n"
    atomic_write_text(out, "second\n", force=True)
    assert out.read_text() == "second\n"
    atomic_write_bytes(tmp_path / "b.bin", b"\x00\x01")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.bin", "out.txt"]


def test_atomic_write_failure_keeps_old_file(tmp_path, monkeypatch):
    out = tmp_path / "out.txt"
    out.write_text("old")

    def boom(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(DataFileError, match="no space left"):
        atomic_write_text(out, "new", force=True)
    assert out.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.txt"]


def test_atomic_write_bad_targets(tmp_path):
    with pytest.raises(DataFileError, match="does not exist"):
        atomic_write_text(tmp_path / "nodir" / "x.txt", "x")
    with pytest.raises(DataFileError, match="directory"):
        atomic_write_text(tmp_path, "x", force=True)


def test_atomic_write_permissions_follow_umask(tmp_path):
    out = tmp_path / "p.txt"
    atomic_write_text(out, "x")
    if os.name == "posix":
        umask = os.umask(0)
        os.umask(umask)
        assert out.stat().st_mode & 0o777 == 0o666 & ~umask


# --------------------------------------------------------------------------- real recordings


def _real(name: str) -> Path:
    path = DATA / name
    if not path.exists():
        pytest.skip(f"real recordings not found at {DATA}")
    return path


@pytest.mark.parametrize(
    ("name", "n_markers", "rate", "n_frames"),
    [
        ("kinematics_racing_propulsion.c3d", 41, 70.0, 700),
        ("kinematics_basket_sprint.c3d", 26, 120.0, 3678),
        ("kinematics_tennis_serve.c3d", 39, 50.0, 1092),
    ],
)
def test_real_c3d(name, n_markers, rate, n_frames):
    md = read_markers(_real(name))
    assert (md.n_markers, md.n_frames, md.units, md.first_frame) == (
        n_markers, n_frames, "m", 0)
    assert md.rate == pytest.approx(rate, abs=0.01)
    present = md.points[~np.isnan(md.points)]
    assert np.abs(present).max() < 20  # metres, not millimetres


def test_real_racing_propulsion_clusters():
    md = read_markers(_real("kinematics_racing_propulsion.c3d"))
    for side in "RL":
        assert md.select(f"Arm{side}*").labels == tuple(f"Arm{side}{i}" for i in (1, 2, 3))
        assert md.select(f"Forearm{side}*").labels == tuple(
            f"Forearm{side}{i}" for i in (1, 2, 3))
    arm = md.select("ArmR*")
    assert arm.gap_counts().sum() == 0
    d = np.linalg.norm(arm.points[:, 0] - arm.points[:, 1], axis=-1)
    assert d.std() < 0.005  # a rigid cluster, in metres
    gaps = dict(zip(md.labels, md.gap_counts(), strict=True))
    assert all(gaps[f"Probe{i}"] == 700 for i in range(1, 7))  # never recorded
    assert gaps["Sternum"] == 679


def test_real_basket_sprint_gaps_and_prefixes():
    md = read_markers(_real("kinematics_basket_sprint.c3d"))
    for group in ("SWL", "WheelchairL", "ArmL", "ForearmL"):
        sel = md.select(f"{group}:*")
        assert sorted(sel.labels) == [f"{group}:Marker{i}" for i in (1, 2, 3, 4)]
    gaps = md.gap_counts()
    assert (gaps > 0).all() and gaps.sum() == 37068
    assert np.isnan(md.points).any(axis=2).sum() == gaps.sum()
    assert md.select("SWL:Marker1").gap_counts().tolist() == [710]


def test_real_tennis_serve_prefix_lookup():
    md = read_markers(_real("kinematics_tennis_serve.c3d"))
    assert md.select(["RELB", "RWRA"]).labels == ("Derrick:RELB", "Derrick:RWRA")
    assert md.gap_counts().sum() == 0
    with pytest.raises(LabelNotFoundError, match="Derrick:RELB"):
        md.select("RELBOW")


def test_real_pyomeca_csv_and_trc():
    csv_md = read_markers(_real("pyomeca_markers.csv"))
    with pytest.warns(DataWarning, match="announces 652 frames"):  # a cut export
        trc_md = read_markers(_real("pyomeca_markers.trc"))
    assert (csv_md.n_markers, csv_md.n_frames, csv_md.rate, csv_md.units) == (51, 580, 100, "mm")
    assert (trc_md.n_markers, trc_md.n_frames, trc_md.rate, trc_md.units) == (51, 93, 100, "mm")
    assert csv_md.first_frame == trc_md.first_frame == 0
    np.testing.assert_allclose(trc_md.times[:3], [0.0, 0.01, 0.02])
    # gaps: empty CSV cells are NaN (305 missing marker-frames); the TRC has none
    assert csv_md.gap_counts().sum() == 305
    assert csv_md.select("SCAP_CP").gap_counts().tolist() == [92]
    assert trc_md.gap_counts().sum() == 0
    # same marker set: the TRC drops the "Daphnee:" prefix and writes "boite:x" as "boite_x"
    renamed = {lab.split(":", 1)[1] if lab.startswith("Daphnee:") else lab.replace(":", "_")
               for lab in csv_md.labels}
    assert renamed == set(trc_md.labels)
    # The two files do not hold the same frames (first frames differ by ~10-60 mm), but the
    # rigid box agrees: distances between its 8 markers match within 1 mm on the first frame.
    box_csv = csv_md.select("boite:*")
    box_trc = trc_md.select([lab.replace(":", "_") for lab in box_csv.labels])
    order = [box_trc.labels.index(lab.replace(":", "_")) for lab in box_csv.labels]
    a = box_csv.points[0]
    b = box_trc.points[0][order]
    da = np.linalg.norm(a[:, None] - a[None], axis=-1)
    db = np.linalg.norm(b[:, None] - b[None], axis=-1)
    np.testing.assert_allclose(da, db, atol=1.0)
    assert da.max() > 400  # the box is about half a metre across, in mm


def test_real_c3d_truncated_copy(tmp_path):
    data = _real("kinematics_basket_sprint.c3d").read_bytes()
    cut = tmp_path / "cut.c3d"
    cut.write_bytes(data[:200_000])  # ezc3d alone would return 472 frames without a word
    with pytest.raises(DataFileError, match=r"truncated.*3678 frames"):
        read_c3d(cut, strict=True)
    with pytest.warns(DataWarning, match=r"\d+ of 3678 announced frames are present"):
        part = read_c3d(cut)  # the complete frames, said (issue 19)
    full = read_c3d(_real("kinematics_basket_sprint.c3d"))
    np.testing.assert_array_equal(part.points, full.points[: part.n_frames])
    assert 400 < part.n_frames < 3678


def test_trc_cut_inside_its_last_row_drops_it(tmp_path) -> None:
    """A TRC cut mid-row (no final newline, cells missing) never yields a cut value."""
    import dualkin.io as _io
    from dualkin.demo import simulate_joint

    data = simulate_joint(seed=0).markers.frames(0, 40)
    path = tmp_path / "arm.trc"
    _io.write_trc(path, data)
    text = path.read_text()
    cut = text.rstrip("\n")
    cut = cut[: cut.rindex("\t") - 30]  # inside the last row, a few cells short
    bad = tmp_path / "cut.trc"
    bad.write_text(cut)
    with pytest.warns(DataWarning, match="ends inside its last row"), \
            pytest.warns(DataWarning, match="39 of 40 announced frames"):
        got = _io.read_markers(bad)
    assert got.n_frames == data.n_frames - 1
    np.testing.assert_allclose(got.points, data.points[:-1], atol=1e-4, equal_nan=True)
    whole = tmp_path / "nolf.trc"
    whole.write_text(text.rstrip("\n"))  # complete, only the final newline missing
    with pytest.warns(DataWarning, match="does not end with a newline"):
        assert _io.read_markers(whole).n_frames == data.n_frames
