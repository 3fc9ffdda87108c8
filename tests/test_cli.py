"""The ``dualkin`` command: ``info``, ``axes``, ``screw``, ``demo``, errors, atomic outputs.

Most tests call :func:`dualkin.cli.main` in-process (``main([...])``); a few run the
installed console script and ``python -m dualkin`` through :mod:`subprocess`.

Real recordings are read from ``../shared/data`` (the tests skip when it is absent); the
``axes`` runs on them are the slow part and are done once per module.  The error-path
tests use a small synthetic Vicon CSV written here, so they run without the real data.
Plots are rendered through matplotlib's Agg canvas (``dualkin.plot`` never uses pyplot).
"""

from __future__ import annotations

import contextlib
import csv
import errno
import io
import json
import math
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from dualkin import cli
from dualkin.cli import main

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
RACING = DATA / "kinematics_racing_propulsion.c3d"
BASKET = DATA / "kinematics_basket_sprint.c3d"
TENNIS = DATA / "kinematics_tennis_serve.c3d"
PYOMECA_CSV = DATA / "pyomeca_markers.csv"
PYOMECA_TRC = DATA / "pyomeca_markers.trc"

FHA_COLUMNS = [
    "frame", "start_frame", "time", "angle_deg", "translation", "pitch",
    "dir_x", "dir_y", "dir_z", "point_x", "point_y", "point_z",
    "dir_error_deg", "pos_error", "valid", "small_angle", "gap", "outlier",
]
ISA_COLUMNS = [
    "frame", "start_frame", "time", "angular_speed_deg_s", "sliding_speed", "pitch",
    "dir_x", "dir_y", "dir_z", "point_x", "point_y", "point_z",
    "dir_error_deg", "pos_error", "valid", "slow", "gap", "outlier",
]
SCREW_COLUMNS = [
    "index", "angle_deg", "translation", "pitch", "dir_x", "dir_y", "dir_z",
    "point_x", "point_y", "point_z", "is_identity", "is_translation",
]
FLAG_COLUMNS = {"valid", "small_angle", "slow", "gap", "outlier", "is_identity",
                "is_translation"}
INT_COLUMNS = {"frame", "start_frame", "index"}

ERROR_LINE = re.compile(r"^dualkin: error: \S.*\n\Z")
#: argparse errors of a subcommand are prefixed with its name ("dualkin axes: error: ...")
USAGE_LINE = re.compile(r"^dualkin( [a-z]+)?: error: \S.*\n\Z")


# ------------------------------------------------------------------- helpers
def _need(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"real data file {path} is not available (expected in ../shared/data)")
    if path.suffix.lower() == ".c3d":
        pytest.importorskip("ezc3d", reason="reading C3D files needs ezc3d")
    return path


def _has_matplotlib() -> bool:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return False
    return True


@dataclass
class Run:
    code: int
    out: str
    err: str


def _call(argv: list[str]) -> Run:
    """``main(argv)`` with stdout/stderr captured (usable from module-scoped fixtures)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:  # argparse: usage errors, --help, --version
            code = exc.code if isinstance(exc.code, int) else 1
    return Run(code, out.getvalue(), err.getvalue())


def _run(capsys: pytest.CaptureFixture[str], argv: list[object]) -> Run:
    capsys.readouterr()
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    cap = capsys.readouterr()
    return Run(code, cap.out, cap.err)


def _assert_one_line_error(r: Run, *contains: str, usage: bool = False) -> str:
    """Exit 2, nothing on stdout, exactly one ``dualkin: error:`` line, no traceback."""
    assert r.code == 2, (r.code, r.out, r.err)
    assert "Traceback" not in r.err + r.out
    assert r.out == ""
    pattern = USAGE_LINE if usage else ERROR_LINE
    assert pattern.match(r.err), repr(r.err)
    for text in contains:
        assert text in r.err, (text, r.err)
    return r.err


def _dir_snapshot(d: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir()) if p.is_file()}


def _no_temp_files(d: Path) -> None:
    leftovers = [p.name for p in d.iterdir() if p.name.endswith(".tmp") or p.name.startswith(".")]
    assert leftovers == [], leftovers


def _read_csv_table(path: Path) -> tuple[list[str], dict[str, np.ndarray]]:
    with path.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], rows[1:]
    assert all(len(r) == len(header) for r in body)
    cols = {}
    for j, name in enumerate(header):
        if name in FLAG_COLUMNS:
            cells = {r[j] for r in body}
            assert cells <= {"0", "1"}, (name, cells)
            cols[name] = np.array([r[j] == "1" for r in body], dtype=bool)
        elif name in INT_COLUMNS:
            cols[name] = np.array([int(r[j]) for r in body], dtype=np.int64)
        else:
            cols[name] = np.array([float(r[j]) for r in body], dtype=np.float64)
    return header, cols


def _json_number(v: object) -> float:
    if v is None:
        return math.nan
    if isinstance(v, str):  # +-inf are written as strings (JSON has no infinity)
        return float(v)
    assert isinstance(v, (int, float)) and not isinstance(v, bool), v
    return float(v)


def _read_json_table(path: Path) -> tuple[dict, list[str], dict[str, np.ndarray]]:
    doc = json.loads(path.read_text(encoding="utf-8"))
    assert set(doc) == {"meta", "rows"}
    rows = doc["rows"]
    header = list(rows[0]) if rows else []
    assert all(list(r) == header for r in rows)
    cols = {}
    for name in header:
        if name in FLAG_COLUMNS:
            assert all(isinstance(r[name], bool) for r in rows), name
            cols[name] = np.array([r[name] for r in rows], dtype=bool)
        elif name in INT_COLUMNS:
            assert all(isinstance(r[name], int) and not isinstance(r[name], bool) for r in rows)
            cols[name] = np.array([r[name] for r in rows], dtype=np.int64)
        else:
            cols[name] = np.array([_json_number(r[name]) for r in rows], dtype=np.float64)
    return doc["meta"], header, cols


def _assert_png_readable(path: Path) -> np.ndarray:
    """The PNG decodes, has a sensible size and is not blank."""
    mpl_image = pytest.importorskip("matplotlib.image")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    img = mpl_image.imread(path)
    assert img.ndim == 3 and img.shape[2] in (3, 4)
    assert img.shape[0] >= 300 and img.shape[1] >= 500, img.shape
    rgb = img[..., :3].astype(np.float64)
    assert float(rgb.std()) > 0.05, "the image is (almost) uniform"
    ink = np.mean(rgb.min(axis=2) < 0.9)  # non-white pixels
    assert ink > 0.02, f"only {ink:.1%} of the pixels are not white"
    return img


def _vec(text: str) -> np.ndarray:
    return np.array([float(x) for x in text.split(",")])


# ------------------------------------------------------- a synthetic recording
def _write_vicon_csv(path: Path, labels: list[str], points: np.ndarray, rate: float) -> None:
    """A Vicon Nexus ``Trajectories`` export of points (T, n, 3) in mm, NaN as empty cells."""
    n = len(labels)
    lines = ["Trajectories", f"{rate:g}", ",," + ",".join(f"{lab},," for lab in labels),
             "Frame,Sub Frame," + ",".join(["X,Y,Z"] * n), ",," + ",".join(["mm"] * (3 * n))]
    for t, frame in enumerate(points):
        cells = ["" if math.isnan(v) else repr(float(v)) for v in frame.ravel()]
        lines.append(f"{t + 1},0," + ",".join(cells))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


@pytest.fixture(scope="module")
def synthetic_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The demo's arm and forearm (``Sim:ArmR1..4``, ``Sim:ForearmR1..4``) plus three
    markers without any data (``Sim:Ghost1..3``), 120 frames at 100 Hz, as a Vicon CSV."""
    from dualkin.demo import simulate_joint

    demo = simulate_joint(n_frames=120, seed=1)
    md = demo.markers
    ghosts = np.full((md.n_frames, 3, 3), np.nan)
    points = np.concatenate([np.asarray(md.points), ghosts], axis=1)
    labels = [f"Sim:{lab}" for lab in md.labels] + ["Sim:Ghost1", "Sim:Ghost2", "Sim:Ghost3"]
    path = tmp_path_factory.mktemp("synthetic") / "sim.csv"
    _write_vicon_csv(path, labels, points, md.rate)
    return path


@pytest.fixture
def sim(synthetic_csv: Path, tmp_path: Path) -> Path:
    """A private copy of the synthetic recording in this test's tmp_path."""
    dst = tmp_path / "sim.csv"
    shutil.copyfile(synthetic_csv, dst)
    return dst


SIM_AXES = ["--segment", "Sim:ForearmR*", "--reference", "Sim:ArmR*"]


# ======================================================================= info
INFO_FILES = [RACING, BASKET, TENNIS, PYOMECA_CSV, PYOMECA_TRC]


@pytest.mark.parametrize("path", INFO_FILES, ids=lambda p: p.name)
def test_info_real_files(capsys: pytest.CaptureFixture[str], path: Path) -> None:
    _need(path)
    from dualkin.io import read_markers

    md = read_markers(path)
    r = _run(capsys, ["info", path])
    assert r.code == 0, r.err
    assert r.err == ""
    out = r.out
    assert re.search(rf"^rate:\s+{md.rate:g} Hz$", out, re.M), out[:400]
    assert re.search(rf"^frames:\s+{md.n_frames}\b", out, re.M)
    assert re.search(rf"^units:\s+{md.units}$", out, re.M)
    m = re.search(r"^markers:\s+(\d+) \((\d+) with gaps\)$", out, re.M)
    assert m and int(m.group(1)) == md.n_markers
    gaps = md.gap_counts()
    assert int(m.group(2)) == int(np.count_nonzero(gaps))
    listed = dict(re.findall(r"^\s+(\S+)\s+(\d+) missing frames \(", out, re.M))
    assert list(listed) == list(md.labels)
    assert [int(v) for v in listed.values()] == gaps.tolist()


def test_info_synthetic_counts_gaps(capsys: pytest.CaptureFixture[str], sim: Path) -> None:
    r = _run(capsys, ["info", sim])
    assert r.code == 0, r.err
    assert re.search(r"^\s+Sim:Ghost1\s+120 missing frames \(100\.0%\)", r.out, re.M)
    assert re.search(r"^\s+Sim:ForearmR2\s+\d+ missing frames", r.out, re.M)
    assert re.search(r"^\s+Sim:ArmR1\s+0 missing frames \(0\.0%\)", r.out, re.M)
    assert "rate:     100 Hz" in r.out and "units:    mm" in r.out


# ======================================================================= axes
@dataclass(frozen=True)
class AxesCase:
    path: Path
    segment: tuple[str, ...]
    reference: tuple[str, ...]
    method: str = "fha"


AXES_CASES = {
    "racing-forearm-fha": AxesCase(RACING, ("ForearmR*",), ("ArmR*",)),
    "racing-forearm-isa": AxesCase(RACING, ("ForearmR*",), ("ArmR*",), "isa"),
    "basket-forearm": AxesCase(BASKET, ("ForearmL:*",), ("ArmL:*",)),
    "basket-wheel": AxesCase(BASKET, ("SWL:*",), ("WheelchairL:*",)),
    # Plug-in Gait: forearm (forearm marker, both wrist bars) relative to the upper arm
    # (elbow, upper-arm wand, shoulder); the finger marker would add the wrist joint
    "tennis-forearm": AxesCase(TENNIS, ("Derrick:RFRM", "Derrick:RWRA", "Derrick:RWRB"),
                               ("Derrick:RELB", "Derrick:RUPA", "Derrick:RSHO")),
    # pyomeca: forearm cluster LARM* relative to the arm cluster ARM*
    "pyomeca-csv-forearm": AxesCase(PYOMECA_CSV, ("Daphnee:LARM*",), ("Daphnee:ARM*",)),
    "pyomeca-trc-forearm": AxesCase(PYOMECA_TRC, ("LARM*",), ("ARM*",), "isa"),
}


@dataclass
class AxesResult:
    case: AxesCase
    run: Run  # the run writing the CSV (and the plot)
    json_run: Run  # the run writing the JSON
    csv: Path
    json: Path
    png: Path | None
    n_frames: int
    rate: float
    first_frame: int


_AXES_CACHE: dict[str, AxesResult] = {}


@pytest.fixture(scope="module")
def axes_result(tmp_path_factory: pytest.TempPathFactory):
    """``dualkin axes`` on a real recording, run once per case and module."""

    def get(name: str) -> AxesResult:
        case = AXES_CASES[name]
        _need(case.path)
        if name not in _AXES_CACHE:
            from dualkin.io import read_markers

            md = read_markers(case.path)
            d = tmp_path_factory.mktemp(name)
            csv_path, json_path = d / "axes.csv", d / "axes.json"
            png = d / "axes.png" if _has_matplotlib() else None
            base = ["axes", str(case.path), "--segment", *case.segment,
                    "--reference", *case.reference, "--method", case.method]
            run = _call([*base, "-o", str(csv_path),
                         *(["--plot", str(png)] if png is not None else [])])
            json_run = _call([*base, "-o", str(json_path)])
            _AXES_CACHE[name] = AxesResult(case, run, json_run, csv_path, json_path, png,
                                           md.n_frames, md.rate, md.first_frame)
        return _AXES_CACHE[name]

    return get


def _mean_from_output(out: str) -> dict[str, object]:
    """The mean-axis block of the ``axes`` report."""
    head = re.search(r"^mean axis \(coordinates of the reference segment at frame (\d+), "
                     r"(mm|m)\):$", out, re.M)
    assert head, out
    block = out[head.end():]

    def field(pattern: str) -> re.Match[str]:
        m = re.search(pattern, block, re.M)
        assert m, (pattern, block)
        return m

    direction = field(r"^\s+direction\s+\(([^)]*)\)")
    point = field(r"^\s+point\s+\(([^)]*)\)")
    spread = field(r"^\s+angular spread\s+([0-9.]+) deg \(weighted RMS over (\d+) axes\)")
    distance = field(r"^\s+distance spread\s+([0-9.eE+-]+) (mm|m) \(RMS\)")
    return {"frame": int(head.group(1)), "units": head.group(2),
            "direction": _vec(direction.group(1)), "point": _vec(point.group(1)),
            "spread_deg": float(spread.group(1)), "n": int(spread.group(2)),
            "distance_spread": float(distance.group(1))}


AXES_IDS = list(AXES_CASES)


@pytest.mark.parametrize("name", AXES_IDS)
def test_axes_report(axes_result, name: str) -> None:
    res = axes_result(name)
    run = res.run
    assert run.code == 0, run.err
    assert run.err == "", "progress output although stderr is not a terminal"
    assert res.json_run.code == 0 and res.json_run.err == ""
    out = run.out
    case = res.case
    assert f"{res.n_frames} frames at {res.rate:g} Hz" in out
    m = re.search(r": (\d+) of (\d+) frames valid", out)
    assert m and int(m.group(2)) == res.n_frames and int(m.group(1)) > 0
    mean = _mean_from_output(out)
    assert mean["n"] == int(m.group(1))
    assert abs(np.linalg.norm(mean["direction"]) - 1) < 1e-3
    assert np.isfinite(mean["spread_deg"]) and np.isfinite(mean["distance_spread"])
    assert "expected error" in out
    assert f"wrote {res.csv}" in out
    assert f"wrote {res.json}" in res.json_run.out
    if res.png is not None:
        assert f"wrote {res.png}" in out
    # both runs print the same report
    strip = [ln for ln in out.splitlines() if not ln.startswith("wrote ")]
    strip_json = [ln for ln in res.json_run.out.splitlines() if not ln.startswith("wrote ")]
    assert strip == strip_json
    assert ("instantaneous screw axes" in out) == (case.method == "isa")


@pytest.mark.parametrize("name", AXES_IDS)
def test_axes_tables(axes_result, name: str) -> None:
    res = axes_result(name)
    assert res.run.code == 0 and res.json_run.code == 0
    expected = ISA_COLUMNS if res.case.method == "isa" else FHA_COLUMNS
    header, cols = _read_csv_table(res.csv)
    meta, jheader, jcols = _read_json_table(res.json)
    assert header == expected
    assert jheader == expected
    n = res.n_frames
    assert all(len(v) == n for v in cols.values())
    # CSV and JSON hold the same numbers
    for k in expected:
        np.testing.assert_array_equal(cols[k], jcols[k], err_msg=k)
    # frames and times
    np.testing.assert_array_equal(cols["frame"], np.arange(n))
    assert np.all((cols["start_frame"] >= 0) & (cols["start_frame"] < n))
    np.testing.assert_allclose(cols["time"], (res.first_frame + cols["frame"]) / res.rate,
                               rtol=1e-9, atol=1e-9)
    # the valid frames are finite and consistent
    valid = cols["valid"]
    assert valid.any()
    value_cols = [k for k in expected if k not in FLAG_COLUMNS and k not in INT_COLUMNS]
    for k in value_cols:
        assert np.all(np.isfinite(cols[k][valid])), f"{k} not finite in a valid frame"
    d = np.stack([cols["dir_x"], cols["dir_y"], cols["dir_z"]], axis=1)[valid]
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-9)
    assert np.all(cols["dir_error_deg"][valid] > 0)
    assert np.all(cols["pos_error"][valid] > 0)
    if res.case.method == "isa":
        assert not np.any(valid & cols["slow"])
        assert np.all(cols["angular_speed_deg_s"][valid] >= 30.0 - 1e-9)
    else:
        assert not np.any(valid & cols["small_angle"])
        ang = cols["angle_deg"][valid]
        assert np.all((ang >= 5.0 - 1e-9) & (ang <= 180.0 + 1e-9))
        pitch = cols["pitch"][valid]
        np.testing.assert_allclose(cols["translation"][valid], pitch * np.radians(ang),
                                   rtol=1e-6, atol=1e-9)
    # the printed report and the JSON metadata agree
    mean = _mean_from_output(res.run.out)
    assert meta["source"] == str(res.case.path)
    assert meta["method"] == res.case.method
    assert meta["units"] == mean["units"]
    assert meta["reference_frame"] == mean["frame"]
    assert len(meta["segment"]) >= 3 and len(meta["reference"]) >= 3
    assert not set(meta["segment"]) & set(meta["reference"])
    ma = meta["mean_axis"]
    assert ma["n"] == int(np.count_nonzero(valid)) == mean["n"]
    np.testing.assert_allclose(ma["direction"], mean["direction"], atol=6e-5)
    np.testing.assert_allclose(ma["point"], mean["point"], atol=6e-3)  # printed to 2 decimals
    assert abs(ma["angular_spread_deg"] - mean["spread_deg"]) <= 6e-3


@pytest.mark.parametrize("name", AXES_IDS)
def test_axes_plot(axes_result, name: str) -> None:
    pytest.importorskip("matplotlib")
    res = axes_result(name)
    assert res.run.code == 0, res.run.err
    assert res.png is not None and res.png.is_file()
    _assert_png_readable(res.png)
    _no_temp_files(res.png.parent)


def test_wheel_axle_is_a_hinge(axes_result) -> None:
    """The wheel turns about its axle: the mean axis is tight, unlike the elbow's."""
    wheel = _mean_from_output(axes_result("basket-wheel").run.out)
    elbow = _mean_from_output(axes_result("basket-forearm").run.out)
    assert wheel["spread_deg"] < 5.0, wheel
    assert wheel["spread_deg"] < elbow["spread_deg"] / 4
    assert wheel["n"] > 500
    _, cols = _read_csv_table(axes_result("basket-wheel").csv)[0:2]
    # the wheel turns by large angles (several revolutions in the sprint)
    assert np.nanmax(cols["angle_deg"][cols["valid"]]) > 170


def test_racing_fha_and_isa_agree_on_frames(axes_result) -> None:
    fha = _read_csv_table(axes_result("racing-forearm-fha").csv)[1]
    isa = _read_csv_table(axes_result("racing-forearm-isa").csv)[1]
    np.testing.assert_array_equal(fha["time"], isa["time"])
    assert np.count_nonzero(isa["valid"]) > 0.5 * len(isa["valid"])


def test_axes_synthetic_without_reference_and_json(capsys, sim: Path, tmp_path: Path) -> None:
    """No --reference: the segment relative to the laboratory."""
    out = tmp_path / "lab.json"
    r = _run(capsys, ["axes", sim, "--segment", "Sim:ForearmR*", "-o", out])
    assert r.code == 0, r.err
    assert "reference: (laboratory)" in r.out
    meta, header, _ = _read_json_table(out)
    assert meta["reference"] is None and header == FHA_COLUMNS


def test_axes_no_valid_axis_is_not_an_error(capsys, sim: Path, tmp_path: Path) -> None:
    out = tmp_path / "none.csv"
    r = _run(capsys, ["axes", sim, *SIM_AXES, "--min-angle", "179", "-o", out])
    assert r.code == 0, r.err
    assert "no valid axis" in r.out and "mean axis" not in r.out
    _, cols = _read_csv_table(out)
    assert not cols["valid"].any()


# ====================================================================== screw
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


def _check_screw_table(cols: dict[str, np.ndarray]) -> None:
    np.testing.assert_array_equal(cols["index"], np.arange(4))
    np.testing.assert_array_equal(cols["is_identity"], [True, False, False, False])
    np.testing.assert_array_equal(cols["is_translation"], [False, True, False, False])
    # identity: no angle, no translation, no axis
    assert cols["angle_deg"][0] == 0 and cols["translation"][0] == 0
    assert all(math.isnan(cols[k][0]) for k in ("dir_x", "dir_y", "dir_z"))
    # pure translation: along (1, 2, 3)/|.|, infinite pitch
    d1 = np.array([cols["dir_x"][1], cols["dir_y"][1], cols["dir_z"][1]])
    np.testing.assert_allclose(d1, np.array([1, 2, 3]) / math.sqrt(14), atol=1e-12)
    assert cols["angle_deg"][1] == 0
    np.testing.assert_allclose(cols["translation"][1], math.sqrt(14), rtol=1e-12)
    assert math.isinf(cols["pitch"][1])
    # the screw: 0.5 rad about +z through (0.5, 2, 0), slide 0.3, pitch 0.6
    np.testing.assert_allclose(cols["angle_deg"][2], math.degrees(0.5), rtol=1e-12)
    np.testing.assert_allclose(cols["translation"][2], 0.3, rtol=1e-9)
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
        assert meta == {"source": str(src), "poses": 4}
    assert header == SCREW_COLUMNS
    _check_screw_table(cols)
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


# ======================================================================= demo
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


# ================================================================= bad inputs
def test_missing_file(capsys, tmp_path: Path) -> None:
    for cmd in (["info"], ["axes"]):
        f = tmp_path / "nope.c3d"
        extra = SIM_AXES if cmd == ["axes"] else []
        r = _run(capsys, [*cmd, f, *extra])
        _assert_one_line_error(r, "nope.c3d", "no such file")


def test_directory(capsys, tmp_path: Path) -> None:
    d = tmp_path / "trial.c3d"
    d.mkdir()
    _assert_one_line_error(_run(capsys, ["info", d]), "directory")
    _assert_one_line_error(_run(capsys, ["info", tmp_path]), "directory")


def test_unreadable_file(capsys, sim: Path) -> None:
    sim.chmod(0)
    try:
        if os.access(sim, os.R_OK):
            pytest.skip("running as root (or similar): chmod 000 does not prevent reading")
        r = _run(capsys, ["info", sim])
        _assert_one_line_error(r, "permission denied")
    finally:
        sim.chmod(0o644)


@pytest.mark.parametrize(
    ("name", "content", "needle"),
    [
        ("text.c3d", b"Trajectories\n100\nhello, world\n", "C3D"),
        ("binary.csv", bytes(range(256)) * 8, "binary"),
        ("binary.trc", b"\x00\x01\x02\x03" * 100, "binary"),
        ("empty.c3d", b"", "empty"),
        ("empty.csv", b"", "empty"),
        ("empty.trc", b"", "empty"),
        ("plain.csv", b"a,b,c\n1,2,3\n", "Trajectories"),
        ("trial.xyz", b"whatever", "unknown marker file type"),
        ("noext", b"whatever", "unknown marker file type"),
    ],
)
def test_wrong_content(capsys, tmp_path: Path, name: str, content: bytes, needle: str) -> None:
    if name.endswith(".c3d"):
        pytest.importorskip("ezc3d")
    f = tmp_path / name
    f.write_bytes(content)
    for argv in (["info", f], ["axes", f, *SIM_AXES]):
        r = _run(capsys, argv)
        _assert_one_line_error(r, name, needle)


def test_c3d_renamed_csv_and_truncated_c3d(capsys, tmp_path: Path) -> None:
    _need(TENNIS)
    as_csv = tmp_path / "serve.csv"
    shutil.copyfile(TENNIS, as_csv)
    _assert_one_line_error(_run(capsys, ["info", as_csv]), "binary")
    cut = tmp_path / "cut.c3d"
    cut.write_bytes(TENNIS.read_bytes()[:300_000])
    _assert_one_line_error(_run(capsys, ["info", cut]), "truncated")


def test_label_not_found_names_closest(capsys, sim: Path) -> None:
    r = _run(capsys, ["axes", sim, "--segment", "Sim:ForarmR*", "--reference", "Sim:ArmR*"])
    err = _assert_one_line_error(r, "'Sim:ForarmR*'", "closest")
    assert "ForearmR" in err
    r2 = _run(capsys, ["axes", sim, "--segment", "Sim:ForearmR*", "--reference", "ArmQ*"])
    _assert_one_line_error(r2, "'ArmQ*'")


def test_label_not_found_real_file(capsys) -> None:
    _need(RACING)
    r = _run(capsys, ["axes", RACING, "--segment", "ForarmR*", "--reference", "ArmR*"])
    _assert_one_line_error(r, "closest", "ForearmR1")


def test_too_few_markers(capsys, sim: Path) -> None:
    r = _run(capsys, ["axes", sim, "--segment", "Sim:ForearmR1", "Sim:ForearmR2",
                      "--reference", "Sim:ArmR*"])
    _assert_one_line_error(r, "2 usable marker", "at least 3")
    r2 = _run(capsys, ["axes", sim, "--segment", "Sim:ForearmR*", "--reference", "Sim:ArmR1"])
    _assert_one_line_error(r2, "--reference", "1 usable marker")


def test_all_nan_segment(capsys, sim: Path) -> None:
    r = _run(capsys, ["axes", sim, "--segment", "Sim:Ghost*", "--reference", "Sim:ArmR*"])
    _assert_one_line_error(r, "Ghost1", "NaN")
    r2 = _run(capsys, ["axes", sim, "--segment", "Sim:ForearmR*", "--reference", "Sim:Ghost*"])
    _assert_one_line_error(r2, "--reference", "NaN")


def test_all_nan_segment_real_file(capsys) -> None:
    _need(RACING)
    r = _run(capsys, ["axes", RACING, "--segment", "Probe*", "--reference", "ArmR*"])
    _assert_one_line_error(r, "Probe1", "NaN")


def test_partly_missing_segment(capsys, sim: Path) -> None:
    """Three markers of which one never has data: no pose in any frame."""
    r = _run(capsys, ["axes", sim, "--segment", "Sim:ForearmR1", "Sim:ForearmR3", "Sim:Ghost1",
                      "--reference", "Sim:ArmR*"])
    _assert_one_line_error(r)


def test_shared_markers(capsys, sim: Path) -> None:
    r = _run(capsys, ["axes", sim, "--segment", "Sim:ForearmR*",
                      "--reference", "Sim:ArmR*", "Sim:ForearmR1"])
    _assert_one_line_error(r, "share", "Sim:ForearmR1")


@pytest.mark.parametrize("option", ["-o", "--plot"])
@pytest.mark.parametrize("force", [False, True])
def test_output_is_the_input(capsys, sim: Path, option: str, force: bool) -> None:
    before = sim.read_bytes()
    r = _run(capsys, ["axes", sim, *SIM_AXES, option, sim, *(["--force"] if force else [])])
    _assert_one_line_error(r, "input")
    assert sim.read_bytes() == before


def test_output_is_the_input_by_another_name(capsys, sim: Path, monkeypatch) -> None:
    before = sim.read_bytes()
    link = sim.with_name("link.csv")
    link.symlink_to(sim)
    monkeypatch.chdir(sim.parent)
    for out in ("./sim.csv", "../" + sim.parent.name + "/sim.csv", str(link)):
        r = _run(capsys, ["axes", "sim.csv", *SIM_AXES, "-o", out, "--force"])
        _assert_one_line_error(r, "input")
        assert sim.read_bytes() == before
    assert link.is_symlink()


@pytest.mark.parametrize("option", ["-o", "--plot"])
def test_existing_output_needs_force(capsys, sim: Path, tmp_path: Path, option: str) -> None:
    if option == "--plot":
        pytest.importorskip("matplotlib")
    out = tmp_path / ("out.csv" if option == "-o" else "out.png")
    out.write_bytes(b"precious")
    r = _run(capsys, ["axes", sim, *SIM_AXES, option, out])
    _assert_one_line_error(r, "exists", "--force")
    assert out.read_bytes() == b"precious"
    r2 = _run(capsys, ["axes", sim, *SIM_AXES, option, out, "--force"])
    assert r2.code == 0, r2.err
    assert out.read_bytes() != b"precious"
    if option == "-o":
        assert _read_csv_table(out)[0] == FHA_COLUMNS
    else:
        _assert_png_readable(out)
    _no_temp_files(tmp_path)


def test_existing_plot_refused_before_any_output(capsys, sim: Path, tmp_path: Path) -> None:
    """An existing --plot file is refused before the table is written."""
    png = tmp_path / "fig.png"
    png.write_bytes(b"old")
    out = tmp_path / "table.csv"
    r = _run(capsys, ["axes", sim, *SIM_AXES, "-o", out, "--plot", png])
    _assert_one_line_error(r, "exists")
    assert not out.exists() and png.read_bytes() == b"old"


@pytest.mark.parametrize("option", ["-o", "--plot"])
def test_output_in_missing_directory(capsys, sim: Path, tmp_path: Path, option: str) -> None:
    name = "out.csv" if option == "-o" else "out.png"
    out = tmp_path / "no" / "such" / name
    r = _run(capsys, ["axes", sim, *SIM_AXES, option, out])
    _assert_one_line_error(r, "does not exist")
    assert not (tmp_path / "no").exists()


@pytest.mark.parametrize(("option", "name", "needle"), [
    ("-o", "out.txt", ".csv or .json"),
    ("-o", "out.png", ".csv or .json"),
    ("--plot", "out.pdf", ".png"),
    ("--plot", "out.csv", ".png"),
])
def test_wrong_output_extension(capsys, sim: Path, tmp_path: Path, option, name, needle) -> None:
    out = tmp_path / name
    r = _run(capsys, ["axes", sim, *SIM_AXES, option, out])
    _assert_one_line_error(r, needle)
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sim.csv"]


def test_output_and_plot_same_file(capsys, sim: Path, tmp_path: Path) -> None:
    out = tmp_path / "same.png"
    r = _run(capsys, ["axes", sim, *SIM_AXES, "-o", out, "--plot", out])
    _assert_one_line_error(r, "use a .csv or .json")  # tables and figures never share a name
    assert not out.exists()


@pytest.mark.parametrize("argv", [
    ["--start", "50", "--stop", "51"],
    ["--reference-frame", "100000"],
    ["--method", "isa", "--smoothing", "-1"],
])
def test_bad_numeric_options(capsys, sim: Path, argv: list[str]) -> None:
    _assert_one_line_error(_run(capsys, ["axes", sim, *SIM_AXES, *argv]))


@pytest.mark.parametrize("sigma", ["-1", "nan"])
def test_bad_sigma(capsys, sim: Path, sigma: str) -> None:
    _assert_one_line_error(_run(capsys, ["axes", sim, *SIM_AXES, "--sigma", sigma]), "--sigma")


def test_demo_bad_seed_names_option(capsys) -> None:
    _assert_one_line_error(_run(capsys, ["demo", "--no-plot", "--seed", "-1"]), "seed")


def test_demo_bad_seed_is_one_line(capsys) -> None:
    _assert_one_line_error(_run(capsys, ["demo", "--no-plot", "--seed", "-1"]))


@pytest.mark.parametrize("argv", [
    ["bogus"],
    [],
    ["axes", "x.c3d"],  # missing --segment
    ["axes", "x.c3d", "--segment", "A*", "--method", "foo"],
    ["info"],
    ["info", "a", "b"],
    ["screw", "p.npy", "--tol", "abc"],
    ["demo", "--seed", "x"],
    ["axes", "x.c3d", "--segment"],
])
def test_usage_errors(capsys, argv: list[str]) -> None:
    r = _run(capsys, argv)
    _assert_one_line_error(r, usage=True)
    assert "--help" in r.err


def test_help_and_version(capsys) -> None:
    r = _run(capsys, ["--help"])
    assert r.code == 0
    for cmd in ("info", "axes", "screw", "demo"):
        assert cmd in r.out
    r = _run(capsys, ["axes", "--help"])
    assert r.code == 0
    for opt in ("--segment", "--reference", "--method", "--min-angle", "--plot", "--force"):
        assert opt in r.out
    import dualkin

    r = _run(capsys, ["--version"])
    assert r.code == 0 and dualkin.__version__ in r.out


# ============================================================ atomic writing
def _enospc(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


@pytest.mark.parametrize("ext", [".csv", ".json"])
def test_failed_write_leaves_nothing(capsys, sim: Path, tmp_path: Path, monkeypatch,
                                     ext: str) -> None:
    """The disk fills up after the data went to the temporary file: no output, no temp file."""
    import dualkin.io.atomic as atomic

    out = tmp_path / f"axes{ext}"
    before = _dir_snapshot(tmp_path)
    monkeypatch.setattr(atomic.os, "fsync", _enospc)
    r = _run(capsys, ["axes", sim, *SIM_AXES, "-o", out])
    _assert_one_line_error(r, "cannot write", "no space left")
    assert not out.exists()
    assert _dir_snapshot(tmp_path) == before
    _no_temp_files(tmp_path)


def test_failed_rename_keeps_old_output(capsys, sim: Path, tmp_path: Path, monkeypatch) -> None:
    """--force over an existing file, and the rename fails: the old file is intact."""
    import dualkin.io.atomic as atomic

    out = tmp_path / "axes.csv"
    out.write_bytes(b"old contents")
    monkeypatch.setattr(atomic.os, "replace", _enospc)
    monkeypatch.setattr(atomic.os, "link", _enospc)
    r = _run(capsys, ["axes", sim, *SIM_AXES, "-o", out, "--force"])
    _assert_one_line_error(r, "cannot write")
    assert out.read_bytes() == b"old contents"
    _no_temp_files(tmp_path)


def test_interrupted_write_leaves_nothing(capsys, sim: Path, tmp_path: Path,
                                          monkeypatch) -> None:
    import dualkin.io.atomic as atomic

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    out = tmp_path / "axes.json"
    monkeypatch.setattr(atomic.os, "fsync", interrupt)
    r = _run(capsys, ["axes", sim, *SIM_AXES, "-o", out])
    assert r.code == 130
    assert r.err == "dualkin: interrupted\n"
    assert not out.exists()
    _no_temp_files(tmp_path)


def test_failed_plot_leaves_no_png(capsys, sim: Path, tmp_path: Path, monkeypatch) -> None:
    """The renderer fails midway (after drawing started): no PNG, no temp file."""
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    def broken_savefig(self, fname, *args, **kwargs):
        if hasattr(fname, "write"):
            fname.write(b"\x89PNG\r\n\x1a\n partial")
        raise ValueError("renderer failed midway")

    monkeypatch.setattr(Figure, "savefig", broken_savefig)
    png = tmp_path / "fig.png"
    r = _run(capsys, ["axes", sim, *SIM_AXES, "--plot", png])
    _assert_one_line_error(r, "renderer failed")
    assert not png.exists()
    _no_temp_files(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sim.csv"]


def test_failed_plot_write_leaves_no_png(capsys, sim: Path, tmp_path: Path, monkeypatch) -> None:
    pytest.importorskip("matplotlib")
    import dualkin.io.atomic as atomic

    monkeypatch.setattr(atomic.os, "fsync", _enospc)
    png = tmp_path / "fig.png"
    r = _run(capsys, ["axes", sim, *SIM_AXES, "--plot", png])
    _assert_one_line_error(r, "cannot write")
    assert not png.exists()
    _no_temp_files(tmp_path)


def test_failed_plot_leaves_no_table(capsys, sim: Path, tmp_path: Path, monkeypatch) -> None:
    import dualkin.plot

    def no_matplotlib(*args, **kwargs):
        raise ImportError("plotting needs matplotlib: pip install 'dualkin[plot]'")

    monkeypatch.setattr(dualkin.plot, "helical_axes_figure", no_matplotlib)
    out, png = tmp_path / "table.csv", tmp_path / "fig.png"
    r = _run(capsys, ["axes", sim, *SIM_AXES, "-o", out, "--plot", png])
    _assert_one_line_error(r, "matplotlib")
    assert not png.exists()
    assert not out.exists()


def test_unexpected_exception_is_one_line(capsys, sim: Path, monkeypatch) -> None:
    """A bug (not bad input) still prints one line, exit status 1, no traceback."""
    import dualkin.biomech.trial

    def boom(*args, **kwargs):
        raise RuntimeError("something broke")

    monkeypatch.delenv("DUALKIN_DEBUG", raising=False)
    monkeypatch.setattr(dualkin.biomech.trial, "finite_helical_axes", boom)
    r = _run(capsys, ["axes", sim, *SIM_AXES])
    assert r.code == 1
    assert "Traceback" not in r.err
    assert re.match(r"^dualkin: internal error: RuntimeError: something broke\n\Z", r.err)


# =================================================================== progress
def test_no_progress_when_stderr_is_not_a_terminal(capsys, sim: Path) -> None:
    r = _run(capsys, ["axes", sim, *SIM_AXES])
    assert r.code == 0
    assert r.err == ""
    assert "\r" not in r.out and "\x1b" not in r.out


def test_progress_enabled_writes_stages(capsys) -> None:
    p = cli._common.Progress(enabled=True)
    p("reading trial.c3d")
    p("fitting 700 poses")
    p.done()
    cap = capsys.readouterr()
    assert cap.out == ""
    assert "reading trial.c3d" in cap.err and "fitting 700 poses" in cap.err
    assert re.search(r"\[\s*\d+\.\d s\]", cap.err)
    assert cap.err.endswith("\r\x1b[K")  # the line is cleared at the end
    q = cli._common.Progress(enabled=False)
    q("hidden")
    q.done()
    assert capsys.readouterr().err == ""


def test_progress_on_a_terminal(capsys, sim: Path, monkeypatch) -> None:
    """With a terminal on stderr, axes reports its stages there; stdout is unchanged."""
    plain = _run(capsys, ["axes", sim, *SIM_AXES])
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    r = _run(capsys, ["axes", sim, *SIM_AXES])
    assert r.code == 0
    assert r.out == plain.out
    assert "reading" in r.err and "helical axes" in r.err
    assert r.err.endswith("\r\x1b[K")


# ============================================================ installed command
def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("DUALKIN_DEBUG", None)
    env["MPLBACKEND"] = "Agg"
    return env


def test_console_script_help() -> None:
    exe = shutil.which("dualkin")
    if exe is None:
        pytest.skip("the dualkin console script is not on PATH")
    p = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=60, env=_env())
    assert p.returncode == 0, p.stderr
    assert "axes" in p.stdout and p.stderr == ""


def test_python_m_dualkin_info(synthetic_csv: Path) -> None:
    p = subprocess.run([sys.executable, "-m", "dualkin", "info", str(synthetic_csv)],
                       capture_output=True, text=True, timeout=60, env=_env())
    assert p.returncode == 0, p.stderr
    assert "Sim:ForearmR1" in p.stdout and "rate:" in p.stdout


def test_python_m_dualkin_info_real_file() -> None:
    path = _need(RACING)
    p = subprocess.run([sys.executable, "-m", "dualkin", "info", str(path)],
                       capture_output=True, text=True, timeout=60, env=_env())
    assert p.returncode == 0, p.stderr
    assert "ForearmR1" in p.stdout


@pytest.mark.parametrize("argv", [["info", "/nonexistent/x.c3d"], ["nonsense"]])
def test_console_script_error(argv: list[str]) -> None:
    exe = shutil.which("dualkin")
    if exe is None:
        pytest.skip("the dualkin console script is not on PATH")
    p = subprocess.run([exe, *argv], capture_output=True, text=True, timeout=60, env=_env())
    assert p.returncode == 2
    assert "Traceback" not in p.stderr
    assert USAGE_LINE.match(p.stderr), p.stderr
    assert p.stdout == ""


def test_closed_stdout_no_traceback(synthetic_csv: Path) -> None:
    """``dualkin info f | head -1``: at most one line on stderr, never a traceback."""
    p = subprocess.Popen([sys.executable, "-m", "dualkin", "info", str(synthetic_csv)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_env())
    assert p.stdout is not None and p.stderr is not None
    p.stdout.close()
    err = p.stderr.read().decode()
    p.wait(timeout=60)
    p.stderr.close()
    assert "Traceback" not in err
    assert err.count("\n") <= 1


def test_axes_units_option_converts_lengths(capsys, sim: Path, tmp_path: Path) -> None:
    out_mm, out_m = tmp_path / "mm.json", tmp_path / "m.json"
    r1 = _run(capsys, ["axes", sim, *SIM_AXES, "--bootstrap", "0", "-o", out_mm])
    r2 = _run(capsys, ["axes", sim, *SIM_AXES, "--bootstrap", "0", "--units", "m", "-o", out_m])
    assert r1.code == 0 and r2.code == 0, (r1.err, r2.err)
    a, b = (json.loads(p.read_text()) for p in (out_mm, out_m))
    assert a["meta"]["units"] == "mm" and b["meta"]["units"] == "m"
    ra, rb = a["rows"][10], b["rows"][10]
    assert rb["translation"] == pytest.approx(ra["translation"] / 1000, rel=1e-9, abs=1e-12)
    assert rb["point_x"] == pytest.approx(ra["point_x"] / 1000, rel=1e-9)
    assert rb["angle_deg"] == pytest.approx(ra["angle_deg"], rel=1e-9)
    assert "units m" in r2.out


def test_axes_prints_bootstrap_uncertainty(capsys, sim: Path) -> None:
    r = _run(capsys, ["axes", sim, *SIM_AXES, "--bootstrap", "4"])
    assert r.code == 0, r.err
    line = next(x for x in r.out.splitlines() if x.strip().startswith("uncertainty"))
    assert "95 %" in line and "4 replicates" in line


def test_robust_mean_leaves_out_and_flags_outliers(capsys, sim: Path, tmp_path: Path) -> None:
    """--robust: a few corrupted frames (a marker swapped) do not move the mean axis; they
    are counted in the report and flagged in the table."""
    from dualkin.io import read_markers

    data = read_markers(sim)
    pts = np.array(data.points)
    i, j = data.labels.index("Sim:ForearmR1"), data.labels.index("Sim:ForearmR3")
    pts[60:66, [i, j]] = pts[60:66, [j, i]]  # a label swap in 6 frames
    bad = tmp_path / "swapped.csv"
    _write_vicon_csv(bad, list(data.labels), pts, data.rate)
    plain, robust = tmp_path / "plain.json", tmp_path / "robust.json"
    r1 = _run(capsys, ["axes", bad, *SIM_AXES, "--bootstrap", "0", "--min-angle", "10",
                       "-o", plain])
    r2 = _run(capsys, ["axes", bad, *SIM_AXES, "--bootstrap", "0", "--min-angle", "10",
                       "--robust", "-o", robust])
    assert r1.code == 0 and r2.code == 0, (r1.err, r2.err)
    a, b = (json.loads(p.read_text()) for p in (plain, robust))
    flagged = [row["frame"] for row in b["rows"] if row["outlier"]]
    assert set(range(60, 66)) <= set(flagged), flagged
    assert not any(row["outlier"] for row in a["rows"])
    n_out = int(re.search(r"outliers\s+(\d+) axes left out", r2.out).group(1))
    assert n_out == len(flagged)
    assert b["meta"]["mean_axis"]["angular_spread_deg"] < a["meta"]["mean_axis"][
        "angular_spread_deg"]


@pytest.mark.parametrize("n", ["0", "1"])
def test_demo_bootstrap_needs_two_replicates(capsys, n) -> None:
    r = _run(capsys, ["demo", "--no-plot", "--bootstrap", n])
    assert r.code == 2
    assert re.match(r"^dualkin: error: demo: argument --bootstrap: expected a whole number >= 2",
                    r.err)
