"""The ``dualkin axes`` command: helical axes of real and synthetic recordings, its report,
tables and figure, and its input errors.

The ``axes`` runs on the real recordings (``../shared/data``; skipped when absent) are the slow
part and are done once per module.

Shared helpers and fixtures: ``tests/cli_helpers.py`` and ``tests/conftest.py``.
"""

from __future__ import annotations

import json
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from cli_helpers import (
    BASKET,
    FHA_COLUMNS,
    FHA_COLUMNS_LAB,
    FLAG_COLUMNS,
    INT_COLUMNS,
    ISA_COLUMNS,
    PYOMECA_CSV,
    PYOMECA_TRC,
    RACING,
    SIM_AXES,
    TENNIS,
    Run,
    _assert_one_line_error,
    _assert_png_readable,
    _call,
    _has_matplotlib,
    _need,
    _no_temp_files,
    _only_warnings,
    _read_csv_table,
    _read_json_table,
    _run,
    _vec,
    _write_vicon_csv,
)
from dualkin.errors import DataWarning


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

            with warnings.catch_warnings():  # the reference read (the CLI says the warning)
                warnings.simplefilter("ignore", DataWarning)
                md = read_markers(case.path)
            d = tmp_path_factory.mktemp(name)
            csv_path, json_path = d / "axes.csv", d / "axes.json"
            png = d / "axes.png" if _has_matplotlib() else None
            base = ["axes", str(case.path), "--segment", *case.segment,
                    "--reference", *case.reference, "--kind", case.method]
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
    assert _only_warnings(run.err), "progress output although stderr is not a terminal"
    assert res.json_run.code == 0 and res.json_run.err == run.err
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
    # CSV and JSON hold the same numbers (JSON writes null for every non-finite number)
    for k in expected:
        c = np.asarray(cols[k])
        if c.dtype.kind == "f":
            c = np.where(np.isfinite(c), c, np.nan)
        np.testing.assert_array_equal(c, jcols[k], err_msg=k)
    # frames and times: both count the file's frames (its numbers: first_frame + 1 + row)
    np.testing.assert_array_equal(cols["frame"], res.first_frame + 1 + np.arange(n))
    first = res.first_frame + 1
    assert np.all((cols["start_frame"] >= first) & (cols["start_frame"] < first + n))
    np.testing.assert_allclose(cols["time"], (cols["frame"] - 1) / res.rate, rtol=1e-9,
                               atol=1e-9)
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
        np.testing.assert_allclose(cols["slide"][valid], pitch * np.radians(ang),
                                   rtol=1e-6, atol=1e-9)
    # the printed report and the JSON metadata agree
    mean = _mean_from_output(res.run.out)
    assert meta["source"] == str(res.case.path)
    assert meta["kind"] == res.case.method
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
    assert meta["reference"] is None and header == FHA_COLUMNS_LAB


def test_axes_no_valid_axis_exits_1_with_the_reason(capsys, sim: Path, tmp_path: Path) -> None:
    """No valid axis: the report and the table are written (they show why), the exit status
    is 1 and stderr says why in one line."""
    out = tmp_path / "none.csv"
    r = _run(capsys, ["axes", sim, *SIM_AXES, "--min-angle", "179", "-o", out])
    assert r.code == 1, r.err
    assert "no valid axis" in r.out and "mean axis" not in r.out
    assert re.fullmatch(r"dualkin: no valid axis: the rotation from the reference pose never "
                        r"reaches --min-angle 179 deg \(largest [0-9.]+ deg\)\n", r.err), r.err
    _, cols = _read_csv_table(out)
    assert not cols["valid"].any()
    r = _run(capsys, ["axes", sim, *SIM_AXES, "--kind", "isa", "--min-speed", "1e6"])
    assert r.code == 1 and "never reaches --min-speed 1e+06 deg/s" in r.err, r.err


def test_several_plots_are_each_written(capsys, sim: Path, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    pytest.importorskip("plotly")
    png, page = tmp_path / "a.png", tmp_path / "a.html"
    r = _run(capsys, ["axes", sim, *SIM_AXES, "--bootstrap", "0", "--plot", png,
                      "--plot", page])
    assert r.code == 0, r.err
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert page.read_text(encoding="utf-8").lstrip().lower().startswith("<!doctype html>")
    assert f"wrote {png}" in r.out and f"wrote {page}" in r.out
    # the same file twice is refused before any work
    r = _run(capsys, ["axes", sim, *SIM_AXES, "--plot", tmp_path / "b.png", "--plot",
                      tmp_path / "b.png"])
    _assert_one_line_error(r, "same file")
    assert not (tmp_path / "b.png").exists()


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


@pytest.mark.parametrize("argv", [
    ["--start", "50", "--stop", "50"],
    ["--start", "60", "--stop", "50"],
    ["--reference-frame", "100000"],
    ["--kind", "isa", "--smoothing", "-1"],
])
def test_bad_numeric_options(capsys, sim: Path, argv: list[str]) -> None:
    _assert_one_line_error(_run(capsys, ["axes", sim, *SIM_AXES, *argv]))


@pytest.mark.parametrize("sigma", ["-1", "nan"])
def test_bad_sigma(capsys, sim: Path, sigma: str) -> None:
    _assert_one_line_error(_run(capsys, ["axes", sim, *SIM_AXES, "--sigma", sigma]), "--sigma")


def test_axes_units_option_converts_lengths(capsys, sim: Path, tmp_path: Path) -> None:
    out_mm, out_m = tmp_path / "mm.json", tmp_path / "m.json"
    r1 = _run(capsys, ["axes", sim, *SIM_AXES, "--bootstrap", "0", "-o", out_mm])
    r2 = _run(capsys, ["axes", sim, *SIM_AXES, "--bootstrap", "0", "--units", "m", "-o", out_m])
    assert r1.code == 0 and r2.code == 0, (r1.err, r2.err)
    a, b = (json.loads(p.read_text()) for p in (out_mm, out_m))
    assert a["meta"]["units"] == "mm" and b["meta"]["units"] == "m"
    ra, rb = a["rows"][10], b["rows"][10]
    assert rb["slide"] == pytest.approx(ra["slide"] / 1000, rel=1e-9, abs=1e-12)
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
    assert set(range(61, 67)) <= set(flagged), flagged  # rows 60-65 are the file's 61-66
    assert not any(row["outlier"] for row in a["rows"])
    n_out = int(re.search(r"outliers\s+(\d+) axes left out", r2.out).group(1))
    assert n_out == len(flagged)
    assert b["meta"]["mean_axis"]["angular_spread_deg"] < a["meta"]["mean_axis"][
        "angular_spread_deg"]


# ------------------------------------- fit residual, frames, label matching (issue 9)
def _displaced(tmp_path: Path, frames: range, label: str = "Sim:ForearmR1",
               shift: float = 47.0) -> Path:
    from dualkin.io import read_markers

    sim_csv = tmp_path / "sim.csv"
    data = read_markers(sim_csv)
    pts = np.array(data.points)
    pts[frames.start:frames.stop, data.labels.index(label)] += [shift, 0.0, 0.0]
    out = tmp_path / "displaced.csv"
    _write_vicon_csv(out, list(data.labels), pts, data.rate)
    return out


def test_a_displaced_marker_is_flagged_by_the_fit_residual(capsys, sim: Path,
                                                           tmp_path: Path) -> None:
    """A marker displaced by 47 mm in 24 frames: invisible in the axes before, now the
    frames have a large segment_rms, are flagged, and counted in the report."""
    bad = _displaced(tmp_path, range(30, 54))
    out = tmp_path / "axes.json"
    r = _run(capsys, ["axes", bad, *SIM_AXES, "--bootstrap", "0", "-o", out])
    assert r.code == 0, r.err
    assert re.search(r"^fit residual: median [0-9.]+ mm \(segment\), [0-9.]+ mm \(reference\); "
                     r"24 frames above 5 x the median flagged", r.out, re.M), r.out
    meta, header, cols = _read_json_table(out)
    assert header == FHA_COLUMNS
    flagged = cols["frame"][cols["residual_flag"]]
    assert flagged.tolist() == list(range(31, 55))  # rows 30-53: the file's frames 31-54
    res = meta["fit_residual"]
    assert res["factor"] == 5 and res["flagged_frames"] == 24
    assert np.all(cols["segment_rms"][30:54] > 5 * res["segment_median"])
    # about 47 √3 / 4 = 20 mm for one marker of four (less where the rotation absorbs some)
    assert 10 < np.median(cols["segment_rms"][30:54]) < 25
    assert np.all(cols["reference_rms"] < 5 * res["reference_median"])
    # the clean recording: nothing flagged
    clean = tmp_path / "clean.json"
    r2 = _run(capsys, ["axes", sim, *SIM_AXES, "--bootstrap", "0", "-o", clean])
    assert "; 0 frames above 5 x the median" in r2.out
    assert not _read_json_table(clean)[2]["residual_flag"].any()


def test_frame_numbers_are_the_files_after_start(capsys, sim: Path, tmp_path: Path) -> None:
    """--start 31 (the file's Frame 31, row 30): the frame column and the report count the
    file's frames (1 to 120 in this file), like time."""
    out = tmp_path / "axes.csv"
    r = _run(capsys, ["axes", sim, *SIM_AXES, "--bootstrap", "0", "--start", "31", "-o", out])
    assert r.code == 0, r.err
    _, cols = _read_csv_table(out)
    np.testing.assert_array_equal(cols["frame"], np.arange(31, 121))
    np.testing.assert_array_equal(cols["start_frame"], 31)
    np.testing.assert_allclose(cols["time"], (cols["frame"] - 1) / 100.0, rtol=1e-12)
    assert "reference segment at frame 31," in r.out
    assert "90 frames at 100 Hz" in r.out


def test_moved_reference_frame_is_said_in_the_first_lines(capsys, sim: Path,
                                                          tmp_path: Path) -> None:
    """ForearmR2 is missing in rows 50-69 (the file's frames 51-70): --reference-frame 56 moves
    to the next complete frame, 71, and the report says so before the counts."""
    out = tmp_path / "axes.json"
    r = _run(capsys, ["axes", sim, *SIM_AXES, "--bootstrap", "0", "--start", "11",
                      "--reference-frame", "56", "-o", out])
    assert r.code == 0, r.err
    lines = r.out.splitlines()
    note = ("reference frame: frame 56 has no complete marker set; using frame 71, the next "
            "complete one")
    assert note in lines[:5], lines[:6]
    assert "reference segment at frame 71," in r.out
    meta = _read_json_table(out)[0]
    assert meta["reference_frame"] == 71 and meta["first_frame"] == 11


def test_a_pattern_without_exact_match_is_matched_ignoring_case(capsys, sim: Path) -> None:
    r = _run(capsys, ["axes", sim, "--segment", "sim:forearmr*", "--reference", "Sim:ArmR*",
                      "--bootstrap", "0"])
    assert r.code == 0, r.err
    lines = r.out.splitlines()
    assert ("--segment: matched ignoring case (no exact match): 'sim:forearmr*' -> "
            "Sim:ForearmR1, Sim:ForearmR2, Sim:ForearmR3, Sim:ForearmR4") in lines[:5]
    exact = _run(capsys, ["axes", sim, *SIM_AXES, "--bootstrap", "0"])
    assert [ln for ln in lines if "ignoring case" not in ln] == exact.out.splitlines()
    # an exact match wins: no case folding then
    r2 = _run(capsys, ["axes", sim, *SIM_AXES, "--bootstrap", "0"])
    assert "ignoring case" not in r2.out
    # nothing even ignoring case: the error names the closest labels
    r3 = _run(capsys, ["axes", sim, "--segment", "forarm*", "--reference", "Sim:ArmR*"])
    _assert_one_line_error(r3, "'forarm*'", "closest")
