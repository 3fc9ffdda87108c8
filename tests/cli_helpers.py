"""Helpers of the ``dualkin`` command tests: running the CLI, reading its tables, a synthetic
recording.

Most tests call :func:`dualkin.cli.main` in-process (``main([...])``); a few run ``python -m
dualkin`` (or the installed console script) through :mod:`subprocess`.  Real recordings are
read from ``../shared/data`` (the tests skip when it is absent).  Plots are rendered through
matplotlib's Agg canvas.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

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
    "segment_rms", "reference_rms", "residual_flag",
]
#: without --reference: no reference cluster, no reference_rms
FHA_COLUMNS_LAB = [c for c in FHA_COLUMNS if c != "reference_rms"]


ISA_COLUMNS = [
    "frame", "start_frame", "time", "angular_speed_deg_s", "sliding_speed", "pitch",
    "dir_x", "dir_y", "dir_z", "point_x", "point_y", "point_z",
    "dir_error_deg", "pos_error", "valid", "slow", "gap", "outlier",
    "segment_rms", "reference_rms", "residual_flag",
]


SCREW_COLUMNS = [
    "index", "angle_deg", "translation", "pitch", "dir_x", "dir_y", "dir_z",
    "point_x", "point_y", "point_z", "is_identity", "is_translation",
]


FLAG_COLUMNS = {"valid", "small_angle", "slow", "gap", "outlier", "is_identity",
                "is_translation", "residual_flag"}


INT_COLUMNS = {"frame", "start_frame", "index"}


ERROR_LINE = re.compile(r"^dualkin: error: \S.*\n\Z")


USAGE_LINE = re.compile(r"^dualkin( [a-z]+)?: error: \S.*\n\Z")


def _need(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"real data file {path} is not available (expected in ../shared/data)")
    return path  # C3D files are read by dualkin's own reader (no ezc3d needed)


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
    if isinstance(v, str):  # dualkin 0.1 wrote +-inf as strings; now null, like NaN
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


def _write_vicon_csv(path: Path, labels: list[str], points: np.ndarray, rate: float) -> None:
    """A Vicon Nexus ``Trajectories`` export of points (T, n, 3) in mm, NaN as empty cells."""
    n = len(labels)
    lines = ["Trajectories", f"{rate:g}", ",," + ",".join(f"{lab},," for lab in labels),
             "Frame,Sub Frame," + ",".join(["X,Y,Z"] * n), ",," + ",".join(["mm"] * (3 * n))]
    for t, frame in enumerate(points):
        cells = ["" if math.isnan(v) else repr(float(v)) for v in frame.ravel()]
        lines.append(f"{t + 1},0," + ",".join(cells))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


SIM_AXES = ["--segment", "Sim:ForearmR*", "--reference", "Sim:ArmR*"]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("DUALKIN_DEBUG", None)
    env["MPLBACKEND"] = "Agg"
    return env


def _only_warnings(err: str) -> bool:
    """stderr holds nothing but one-line ``dualkin: warning:`` lines (e.g. the readers' notes
    on a real file), and no progress output."""
    return all(ln.startswith("dualkin: warning: ") for ln in err.splitlines()) and "\r" not in err
