"""dualkin's strict C3D reader against generated files of every class, two independent
readers (the ``c3d`` package and ezc3d, where ezc3d is right) and the real recordings.

Items refer to issue 9 ("Trust in input files"); each was a wrong or refused reading, a
crash or a hang before.
"""

from __future__ import annotations

import os
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import c3dgen as g
from dualkin.errors import DataFileError, DataWarning
from dualkin.io import MarkerData, printable, read_c3d, read_markers

DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"
REAL = ["kinematics_racing_propulsion.c3d", "kinematics_basket_sprint.c3d",
        "kinematics_tennis_serve.c3d"]


def _real(name: str) -> Path:
    path = DATA / name
    if not path.exists():
        pytest.skip(f"real data file {path} is not available (expected in ../shared/data)")
    return path


def _write(tmp_path: Path, spec_or_bytes, name: str = "x.c3d") -> Path:
    raw = spec_or_bytes.build() if isinstance(spec_or_bytes, g.Spec) else spec_or_bytes
    path = tmp_path / name
    path.write_bytes(raw)
    return path


def _truth(spec: g.Spec) -> np.ndarray:
    pts = np.array(spec.points, dtype=np.float64)
    if spec.invalid is not None:
        pts[spec.invalid] = np.nan
    return pts


def _c3d_package(path: Path) -> tuple[np.ndarray, list[str]]:
    """(T, n, 3) points (NaN where invalid) and labels read by the ``c3d`` package."""
    c3d = pytest.importorskip("c3d")
    with open(path, "rb") as fh, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reader = c3d.Reader(fh)
        frames = [p.copy() for _, p, _ in reader.read_frames()]
        labels = [lab.strip() for lab in reader.point_labels]
    arr = np.array(frames, dtype=np.float64)
    pts = arr[..., :3].copy()
    pts[arr[..., 3] < 0] = np.nan
    return pts, labels


def _ezc3d(path: Path) -> np.ndarray:
    ezc3d = pytest.importorskip("ezc3d")
    c = ezc3d.c3d(str(path))
    pts = np.asarray(c["data"]["points"], dtype=np.float64)[:3].transpose(2, 1, 0).copy()
    res = np.asarray(c["data"]["meta_points"]["residuals"])[0].T
    pts[res < 0] = np.nan
    return pts


# ------------------------------------------------------------------ valid classes
CLASSES = [(proc, storage) for proc in (g.INTEL, g.DEC, g.MIPS) for storage in ("float", "int")]


@pytest.mark.parametrize(("proc", "storage"), CLASSES,
                         ids=[f"{p}-{s}" for p, s in CLASSES])
def test_every_processor_and_storage_equals_truth_and_oracles(tmp_path, proc, storage):
    """Item 7: MIPS (big-endian) files are read, like Intel and DEC (VAX floats)."""
    pts = g.sample_points(25, 3, seed=proc, storage=storage)
    invalid = np.zeros((25, 3), bool)
    invalid[[2, 7, 7], [0, 1, 2]] = True
    spec = g.Spec(pts, ["Sub:A", "Sub:B", "C"], processor=proc, storage=storage,
                  invalid=invalid, rate=120.0, first_frame=11)
    path = _write(tmp_path, spec)
    md = read_c3d(path)
    truth = _truth(spec)
    np.testing.assert_array_equal(md.points, truth)  # exact, NaN where invalid
    assert md.labels == ("Sub:A", "Sub:B", "C")
    assert (md.rate, md.units, md.first_frame, md.model_outputs) == (120.0, "mm", 10, ())
    other, labels = _c3d_package(path)
    assert labels == list(md.labels)
    np.testing.assert_allclose(md.points, other[:25], rtol=1e-7, atol=1e-9)  # float32 there
    if proc != g.MIPS:  # ezc3d refuses MIPS files
        np.testing.assert_allclose(md.points, _ezc3d(path), rtol=1e-7, atol=1e-9)


def test_dec_float_conversion_is_exact_on_edge_values(tmp_path):
    from dualkin.io.c3d import _dec_to_float

    edge = np.array([0.0, 1.0, -1.0, 0.5, 3.0e-37, 1.7e38, -1.7e38, -2.5e-3, 1234.5678],
                    dtype=np.float32).astype(np.float64)
    words = np.frombuffer(g.dec_bytes(edge), dtype="<u4")
    np.testing.assert_array_equal(_dec_to_float(words), edge)
    vals = np.array([0.0, 1.0, -1.0, 0.5, 3.0e-7, 1.7e8, -2.5e-3, 1234.5678],
                    dtype=np.float32).astype(np.float64)
    pts = np.zeros((1, 3, 3))
    pts.ravel()[: vals.size] = vals
    pts[0, 2] = [7.0, 8.0, 9.0]
    path = _write(tmp_path, g.Spec(pts, ["A", "B", "C"], processor=g.DEC))
    # 0,0,0 with a valid residual is a real sample in C3D (unlike TRC): not a gap
    np.testing.assert_array_equal(read_c3d(path).points, pts)


def test_item07_mips_is_read_and_no_dependency_tracker_in_messages(tmp_path):
    spec = g.Spec(g.sample_points(5, 2), ["A", "B"], processor=g.MIPS)
    path = _write(tmp_path, spec)
    np.testing.assert_array_equal(read_c3d(path).points, _truth(spec))
    bad = bytearray(spec.build())
    bad[g.BLOCK + 3] = 90  # unknown processor type
    with pytest.raises(DataFileError, match="unknown processor type 90") as err:
        read_c3d(_write(tmp_path, bytes(bad), "bad.c3d"))
    assert "github" not in str(err.value).lower()


def test_units_metres_and_labels_continued(tmp_path):
    n = 260  # more than 255 points: LABELS then LABELS2
    labels = [f"M{i}" for i in range(n)]
    spec = g.Spec(g.sample_points(3, n), None, units="m",
                  extra=[g.Param("POINT", "LABELS", "char", labels[:255]),
                         g.Param("POINT", "LABELS2", "char", labels[255:])])
    raw = spec.build()
    path = _write(tmp_path, raw)
    md = read_c3d(path)
    assert md.units == "m" and md.n_markers == n
    assert md.labels[254:257] == ("M254", "M255", "M256")


def test_analog_between_frames_with_analog_parameters(tmp_path):
    pts = g.sample_points(12, 2)
    analog = np.arange(12 * 12, dtype=float).reshape(12, 12)  # 4 channels x 3 samples
    spec = g.Spec(pts, ["A", "B"], analog=analog, analog_used=4, analog_rate=300.0,
                  header_analog_per_frame=3)
    path = _write(tmp_path, spec)
    np.testing.assert_array_equal(read_c3d(path).points, pts)
    other, _ = _c3d_package(path)
    np.testing.assert_allclose(read_c3d(path).points, other[:12], rtol=1e-7)


@pytest.mark.parametrize("storage", ["float", "int"])
def test_item01_elite_analog_announced_by_the_header_only(tmp_path, storage):
    """Item 1: 18 analog values per frame announced by the header, no ANALOG:USED (or 0):
    the frame stride comes from what the file size proves."""
    pts = g.sample_points(40, 4, seed=3, storage=storage)
    analog = np.random.default_rng(1).uniform(-500, 500, (40, 18)).round()
    for used in (None, 0):
        spec = g.Spec(pts, ["C1", "C2", "C3", "C4"], storage=storage, analog=analog,
                      analog_used=used)
        path = _write(tmp_path, spec, f"elite{used}.c3d")
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no warning: the file is consistent
            md = read_c3d(path)
        np.testing.assert_array_equal(md.points, pts)
        d = np.linalg.norm(md.points[:, 0] - md.points[:, 1], axis=-1)
        np.testing.assert_allclose(d, np.linalg.norm(pts[:, 0] - pts[:, 1], axis=-1))
    # the c3d package reads the header-only form right (independent oracle) ...
    other, _ = _c3d_package(tmp_path / "eliteNone.c3d")
    np.testing.assert_allclose(md.points, other[:40], rtol=1e-6)
    # ... ezc3d does not (it skips the analog values): the defect this replaces
    if storage == "float":
        assert not np.allclose(_ezc3d(tmp_path / "eliteNone.c3d")[1:], pts[1:])


def test_item08_optotrak_frame_count_that_parameters_and_bytes_agree_on(tmp_path):
    """Item 8: header 1149 frames, POINT:FRAMES 29, the data hold 29: read 29, warn."""
    pts = g.sample_points(29, 3, seed=8)
    spec = g.Spec(pts, ["A", "B", "C"], header_frames=1149)
    path = _write(tmp_path, spec)
    with pytest.warns(DataWarning, match=r"the header says 1149\); reading 29 frames, the "
                                         r"count POINT:FRAMES and the data size agree on"):
        md = read_c3d(path)
    np.testing.assert_array_equal(md.points, pts)
    np.testing.assert_allclose(md.points, _ezc3d(path), rtol=1e-7)
    other, _ = _c3d_package(path)  # reads on into the block padding
    np.testing.assert_allclose(md.points, other[:29], rtol=1e-7)


def test_long_recording_header_count_saturated(tmp_path):
    """Header frame words overflow past 65535 frames: the size decides (padding ignored)."""
    pts = g.sample_points(7, 2)
    raw = g.Spec(pts, ["A", "B"], point_frames=-1).build()
    raw = g.set_header_word(raw, 5, 65535)  # last frame saturated
    with pytest.warns(DataWarning, match="frame counts disagree"):
        md = read_c3d(_write(tmp_path, raw))
    np.testing.assert_array_equal(md.points, pts)


def test_item05_model_outputs_are_not_markers(tmp_path):
    """Item 5: points listed by POINT:ANGLES, MOMENTS… are listed apart, not read as markers."""
    labels = ["Sub:LELB", "Sub:LWRA", "Sub:LKneeAngles", "Sub:LHipMoment", "Sub:LHipPower",
              "Sub:RHipForce", "Sub:CentreOfMass", "Sub:LGroundReaction"]
    pts = g.sample_points(10, len(labels), seed=5)
    spec = g.Spec(pts, labels, model_outputs={
        "ANGLES": ["Sub:LKneeAngles"], "MOMENTS": ["LHipMoment"], "POWERS": ["Sub:LHipPower"],
        "FORCES": ["Sub:RHipForce"], "SCALARS": ["Sub:CentreOfMass"],
        "REACTIONS": ["Sub:LGroundReaction"]})
    path = _write(tmp_path, spec)
    md = read_c3d(path)
    assert md.labels == ("Sub:LELB", "Sub:LWRA")
    np.testing.assert_array_equal(md.points, pts[:, :2])
    assert md.model_outputs == (
        ("Sub:LKneeAngles", "angle"), ("Sub:LHipMoment", "moment"), ("Sub:LHipPower", "power"),
        ("Sub:RHipForce", "force"), ("Sub:CentreOfMass", "scalar"),
        ("Sub:LGroundReaction", "reaction"))
    text = md.summary()
    assert ("outputs:  6 model outputs (angles, moments, powers, forces, scalars, "
            "reactions) not used") in text
    assert "LKneeAngles" not in text.split("not used")[1]
    other, _ = _c3d_package(path)  # the oracle sees all points; ours are its markers
    np.testing.assert_allclose(md.points, other[:10, :2], rtol=1e-7)
    np.testing.assert_allclose(md.points, _ezc3d(path)[:, :2], rtol=1e-7)
    only = g.Spec(pts[:, 2:4], labels[2:4], model_outputs={"ANGLES": labels[2:4]})
    with pytest.raises(DataFileError, match="all model outputs"):
        read_c3d(_write(tmp_path, only, "only.c3d"))


def test_residual_and_nan_are_gaps(tmp_path):
    pts = g.sample_points(6, 2)
    pts[4, 1, 2] = np.nan  # a NaN coordinate in float storage
    invalid = np.zeros((6, 2), bool)
    invalid[1, 0] = True
    md = read_c3d(_write(tmp_path, g.Spec(pts, ["A", "B"], invalid=invalid)))
    assert np.isnan(md.points[1, 0]).all() and np.isnan(md.points[4, 1]).all()
    assert md.gap_counts().tolist() == [1, 1]


def test_huge_and_infinite_coordinates_are_refused(tmp_path):
    pts = g.sample_points(4, 2)
    pts[2, 1, 0] = 3e30
    with pytest.raises(DataFileError, match=r"frame 3 of marker 'B' holds the coordinate 3e\+30"):
        read_c3d(_write(tmp_path, g.Spec(pts, ["A", "B"])))
    pts[2, 1, 0] = np.inf
    with pytest.raises(DataFileError, match="inf"):
        read_c3d(_write(tmp_path, g.Spec(pts, ["A", "B"]), "inf.c3d"))


def test_bytes_after_the_last_frame_warn(tmp_path):
    spec = g.Spec(g.sample_points(5, 2), ["A", "B"], point_frames=5)
    raw = spec.build() + b"\x01" * 2048
    with pytest.warns(DataWarning, match="bytes after the last of its 5 frames are ignored"):
        md = read_c3d(_write(tmp_path, raw))
    np.testing.assert_array_equal(md.points, spec.points)


# --------------------------------------------------------------------- real files
@pytest.mark.parametrize("name", REAL)
def test_real_files_equal_ezc3d_and_c3d(name):
    path = _real(name)
    md = read_c3d(path)
    np.testing.assert_array_equal(md.points, _ezc3d(path))
    try:
        other, labels = _c3d_package(path)
    except AssertionError:  # c3d 0.6 refuses this file's int16 POINT:SCALE
        if name != "kinematics_racing_propulsion.c3d":
            raise
        return
    assert labels == list(md.labels)
    np.testing.assert_allclose(md.points, other[: md.n_frames], rtol=1e-6, atol=1e-6)


def test_item06_real_file_cut_at_1292_bytes(tmp_path):
    """Item 6: the first 1292 bytes of a real file are refused, not 700 frames of zeros."""
    data = _real("kinematics_racing_propulsion.c3d").read_bytes()
    with pytest.raises(DataFileError, match="truncated"):
        read_c3d(_write(tmp_path, data[:1292]))


def test_item06_synthetic_cut_in_parameters_and_in_data(tmp_path):
    spec = g.Spec(g.sample_points(700, 2), ["A", "B"], units="m", param_blocks=3)
    raw = spec.build()
    with pytest.raises(DataFileError, match=r"truncated: its parameter section should span 3"):
        read_c3d(_write(tmp_path, raw[:1292]))
    data_offset = 4 * g.BLOCK
    cut = data_offset + 100 * 32 + 5  # 100 complete frames of 2 float points
    path = _write(tmp_path, raw[:cut], "cut.c3d")
    with pytest.raises(DataFileError, match=r"announces 700 frames, only 100 are complete"):
        read_c3d(path, strict=True)
    with pytest.warns(DataWarning, match=r"100 of 700 announced frames are present"):
        md = read_c3d(path)
    np.testing.assert_array_equal(md.points, spec.points[:100])


@pytest.mark.parametrize("name", REAL)
def test_item11_real_truncations_1420_to_1552_never_hang(tmp_path, name):
    data = _real(name).read_bytes()
    path = tmp_path / "cut.c3d"
    path.write_bytes(data[:1553])
    for cut in range(1552, 1419, -4):
        os.truncate(path, cut)
        with pytest.raises(DataFileError):
            read_c3d(path)


# ------------------------------------------------------------ names and labels
def test_item19_non_utf8_file_name(tmp_path):
    spec = g.Spec(g.sample_points(3, 2), ["A", "B"])
    raw_name = os.fsencode(tmp_path) + b"/caf\xe9.c3d"
    with open(raw_name, "wb") as fh:
        fh.write(spec.build())
    name = os.fsdecode(raw_name)
    md = read_markers(name)
    np.testing.assert_array_equal(md.points, spec.points)
    assert "caf\\xe9.c3d" in md.summary().splitlines()[0]
    with open(raw_name, "wb") as fh:
        fh.write(b"not a c3d file at all" * 40)
    with pytest.raises(DataFileError, match=re.escape("caf\\xe9.c3d")) as err:
        read_markers(name)
    str(err.value).encode("utf-8")  # printable: no lone surrogates


def test_item19_control_characters_in_labels_are_escaped(tmp_path):
    labels = ["A\x1b[2J", "B\nC", "D\tE"]
    spec = g.Spec(g.sample_points(3, 3), labels)
    md = read_c3d(_write(tmp_path, spec))
    assert md.labels == tuple(labels)  # kept as in the file
    text = md.summary()
    assert "\x1b" not in text and "B\\nC" in text and "A\\x1b[2J" in text
    assert all(ln.isprintable() for ln in text.splitlines())
    with pytest.raises(KeyError) as err:
        md.select("A\x1b[2K")
    assert "\x1b" not in str(err.value)
    assert printable("ok") == "ok"


def test_markerdata_model_outputs_field_round_trips():
    md = MarkerData(["A"], np.zeros((2, 1, 3)), 10, "mm",
                    model_outputs=[("LKneeAngles", "angle")])
    assert md.model_outputs == (("LKneeAngles", "angle"),)
    assert md.select("A").model_outputs == md.model_outputs
    assert "1 model output (angles) not used" in md.summary()


@given(
    T=st.integers(1, 30), n=st.integers(1, 5),
    proc=st.sampled_from([g.INTEL, g.DEC, g.MIPS]), storage=st.sampled_from(["float", "int"]),
    analog=st.integers(0, 24), declare=st.sampled_from(["header", "used0", "params"]),
    seed=st.integers(0, 2**16), frames_off=st.sampled_from([0, 0, 5, 1000]),
)
@settings(suppress_health_check=[HealthCheck.function_scoped_fixture])
def test_any_generated_file_reads_exactly(tmp_path, T, n, proc, storage, analog, declare,
                                          seed, frames_off):
    """Any processor, storage, number of analog values between frames (declared by the
    header only, with ANALOG:USED = 0, or by the ANALOG parameters) and header frame count
    off by some frames: the points equal what was written, and what the ``c3d`` package
    reads (where its reading is defined: not with ANALOG:USED = 0)."""
    rng = np.random.default_rng(seed)
    pts = g.sample_points(T, n, seed=seed, storage=storage)
    invalid = rng.random((T, n)) < 0.2
    values = rng.uniform(-300, 300, (T, analog)).round() if analog else None
    used = {"header": None, "used0": 0, "params": analog}[declare] if analog else None
    spec = g.Spec(pts, [f"P{i}" for i in range(n)], processor=proc, storage=storage,
                  invalid=invalid, analog=values, analog_used=used,
                  header_frames=T + frames_off if frames_off else None)
    path = tmp_path / f"h{seed}.c3d"
    path.write_bytes(spec.build())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        md = read_c3d(path)
    np.testing.assert_array_equal(md.points, _truth(spec))
    if declare != "used0" or not analog:
        other, _ = _c3d_package(path)  # it may read the block padding as more frames
        np.testing.assert_allclose(md.points, other[:T], rtol=1e-6, atol=1e-6)
