"""One frame numbering in and out (``dualkin batch`` and ``dk.batch_axes``): ``--start``,
``--stop`` (included) and ``--reference-frame`` take each file's frame numbers, as ``dualkin
axes`` does; the table's ``first_frame``, ``last_frame`` and ``reference_frame`` columns use the
same numbers; a frame outside a trial's recording makes that trial an error row naming its
valid range, and the batch goes on."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import dualkin as dk
from cli_helpers import _assert_one_line_error, _run
from dualkin import study as S
from dualkin.demo import simulate_joint
from dualkin.io import read_markers, write_c3d, write_trc

SEG = ["--segment", "ForearmR*", "--reference", "ArmR*"]
N = 120


@pytest.fixture(scope="module")
def trials(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Three trimmed recordings that start at different frames: a C3D at 705 (705-824), a TRC
    at 701 (701-820) and a TRC at 1 (1-120)."""
    folder = tmp_path_factory.mktemp("frames")
    out = {}
    for name, first, write in (("late.c3d", 705, write_c3d), ("mid.trc", 701, write_trc),
                               ("early.trc", 1, write_trc)):
        md = simulate_joint(n_frames=N, seed=first, cycles=1.0).markers
        path = folder / name
        write(path, replace(md, first_frame=first - 1))
        assert read_markers(path).frame_numbers[0] == first
        out[name] = path
    return out


def _rows(out: Path) -> dict[str, dict]:
    return {Path(r["file"]).name: dict(r) for r in S.BatchTable.read(out)}


def test_options_and_columns_use_each_files_numbers(capsys, trials, tmp_path) -> None:
    out = tmp_path / "t.json"
    r = _run(capsys, ["batch", trials["late.c3d"], trials["mid.trc"], *SEG, "--start", "720",
                      "--stop", "790", "--reference-frame", "725", "--workers", "1", "-o", out])
    assert r.code == 0, r.err
    rows = _rows(out)
    for name in ("late.c3d", "mid.trc"):
        row = rows[name]
        assert row["status"] == "ok", row["error"]
        assert (row["frames"], row["first_frame"], row["last_frame"],
                row["reference_frame"]) == (71, 720, 790, 725)
    meta = S.BatchTable.read(out).meta
    opts = meta["options"]
    assert (opts["start"], opts["stop"], opts["reference_frame"]) == (720, 790, 725)
    assert opts["frame_numbering"] == "file" and meta["format_version"] == 2
    for c in ("first_frame", "last_frame", "reference_frame"):
        assert "as numbered in the file" in meta["columns"][c]["description"], c


def test_a_row_equals_dualkin_axes_with_the_same_frame_options(capsys, trials,
                                                               tmp_path) -> None:
    frames = ["--start", "720", "--stop", "800", "--reference-frame", "730"]
    out = tmp_path / "t.csv"
    r = _run(capsys, ["batch", trials["late.c3d"], *SEG, *frames, "--bootstrap", "3",
                      "--workers", "1", "-o", out])
    assert r.code == 0, r.err
    (row,) = S.BatchTable.read(out)
    a = tmp_path / "a.json"
    r = _run(capsys, ["axes", trials["late.c3d"], *SEG, *frames, "--bootstrap", "3",
                      "--seed", row["seed"], "-o", a])
    assert r.code == 0, r.err
    meta = json.loads(a.read_text())["meta"]
    assert meta["reference_frame"] == row["reference_frame"] == 730
    assert meta["first_frame"] == row["first_frame"] == 720
    got = [row[f"direction_{c}"] for c in "xyz"] + [row[f"point_{c}"] for c in "xyz"]
    m = meta["mean_axis"]
    np.testing.assert_allclose(got, m["direction"] + m["point"], rtol=0, atol=1e-12)
    assert row["direction_95_deg"] == pytest.approx(m["uncertainty"]["direction_95_deg"],
                                                    abs=1e-12)


def test_the_default_reference_is_the_first_frame_used(capsys, trials, tmp_path) -> None:
    out = tmp_path / "t.csv"
    r = _run(capsys, ["batch", *trials.values(), *SEG, "--workers", "1", "-o", out])
    assert r.code == 0, r.err
    rows = _rows(out)
    assert [(rows[n]["first_frame"], rows[n]["last_frame"], rows[n]["reference_frame"])
            for n in ("late.c3d", "mid.trc", "early.trc")] == [
        (705, 824, 705), (701, 820, 701), (1, 120, 1)]
    out2 = tmp_path / "t2.csv"
    r = _run(capsys, ["batch", trials["late.c3d"], *SEG, "--start", "750", "--workers", "1",
                      "-o", out2])
    assert r.code == 0, r.err
    (row,) = S.BatchTable.read(out2)
    assert (row["first_frame"], row["reference_frame"], row["frames"]) == (750, 750, 75)


@pytest.mark.parametrize(("argv", "errors"), [
    # early.trc has frames 1-120: --start 720 is outside it; the others go on
    (["--start", "720"], {"early.trc": "--start 720 is outside the recording: '{f}' has "
                                       "frames 1 to 120"}),
    (["--stop", "822"], {"mid.trc": "--stop 822 is outside the recording: '{f}' has frames "
                                    "701 to 820",
                         "early.trc": "--stop 822 is outside the recording: '{f}' has frames "
                                      "1 to 120"}),
    (["--reference-frame", "703"], {
        "late.c3d": "--reference-frame 703 is outside the recording: frames 705 to 824",
        "early.trc": "--reference-frame 703 is outside the recording: frames 1 to 120"}),
    (["--start", "710", "--stop", "815", "--reference-frame", "707"], {
        "late.c3d": "--reference-frame 707 is outside the frames selected by --start/--stop: "
                    "frames 710 to 815",
        "mid.trc": "--reference-frame 707 is outside the frames selected by --start/--stop: "
                   "frames 710 to 815",
        "early.trc": "--start 710 is outside the recording: '{f}' has frames 1 to 120"}),
])
def test_a_frame_outside_a_recording_is_an_error_row(capsys, trials, tmp_path, argv,
                                                      errors) -> None:
    out = tmp_path / "t.csv"
    r = _run(capsys, ["batch", *trials.values(), *SEG, *argv, "--workers", "1", "-o", out])
    assert r.code == 1 and "Traceback" not in r.err
    rows = _rows(out)
    assert len(rows) == 3  # the batch did not stop
    for name, row in rows.items():
        if name in errors:
            want = errors[name].format(f=trials[name])
            assert row["status"] == "error" and row["error"] == want, row["error"]
            assert f"  failed: {trials[name]}: {want}" in r.out
            # the very line dualkin axes prints for that file
            a = _run(capsys, ["axes", trials[name], *SEG, *argv, "--bootstrap", "0"])
            _assert_one_line_error(a)
            assert a.err == f"dualkin: error: {want}\n"
        else:
            assert row["status"] == "ok", (name, row["error"])


def test_python_api_takes_the_files_numbers(trials) -> None:
    t = dk.batch_axes([trials["late.c3d"], trials["mid.trc"]], "ForearmR*", "ArmR*",
                      start=720, stop=790, reference_frame=725, workers=1)
    assert [(r["first_frame"], r["last_frame"], r["reference_frame"]) for r in t] == [
        (720, 790, 725)] * 2
    # the same analysis from rows, in memory: analyse_axes takes rows
    md = read_markers(trials["late.c3d"])
    part = md.frames(md.rows_of_frames(720), md.rows_of_frames(790) + 1)
    res = dk.analyse_axes(part, ["ForearmR*"], ["ArmR*"], bootstrap=0,
                          reference_frame=part.rows_of_frames(725))
    assert float(res.mean.direction[0]) == t[0]["direction_x"]
    with pytest.raises(ValueError, match=r"give the reference frame as reference_frame= "
                       r"\(the file's frame number\), not in options"):
        dk.batch_axes(trials["late.c3d"], "ForearmR*",
                      options=dk.biomech.AxesOptions(reference_frame=5))
    with pytest.raises(TypeError, match="start must be a frame number"):
        dk.batch_axes(trials["late.c3d"], "ForearmR*", start=720.5)  # type: ignore[arg-type]


def test_help_says_frames_are_the_files_numbers(capsys) -> None:
    r = _run(capsys, ["batch", "--help"])
    text = " ".join(r.out.split())
    assert "0-based" not in text
    assert "--start, --stop (included) and --reference-frame are each file's frame numbers" \
        in text
    assert "last frame to use, as numbered in the file" in text


@pytest.mark.parametrize("workers", ["1", "2"])
def test_strict_reaches_every_trial_of_a_batch(capsys, tmp_path, workers) -> None:
    """``dualkin batch --strict`` refuses an interrupted recording (an error row naming it),
    also in worker processes; without it the complete frames are read, with a warning."""
    import c3dgen as g

    md = simulate_joint(n_frames=N, seed=3, cycles=1.0).markers
    folder = tmp_path / "in"
    folder.mkdir()
    (folder / "cut.c3d").write_bytes(g.Spec(md.points, list(md.labels), rate=md.rate,
                                            header_frames=N + 50, point_frames=N + 50).build())
    write_trc(folder / "whole.trc", md)
    out = tmp_path / "strict.csv"
    r = _run(capsys, ["batch", folder, *SEG, "--strict", "--workers", workers, "-o", out])
    assert r.code != 2, r.err
    rows = _rows(out)
    assert rows["whole.trc"]["status"] == "ok"
    assert rows["cut.c3d"]["status"] == "error"
    assert f"announces {N + 50} frames, only {N} are complete" in rows["cut.c3d"]["error"]
    assert S.BatchTable.read(out).meta["options"]["strict"] is True
    out2 = tmp_path / "lenient.csv"
    r = _run(capsys, ["batch", folder, *SEG, "--workers", workers, "-o", out2])
    assert r.code == 0, r.err
    assert _rows(out2)["cut.c3d"]["status"] == "ok"
    assert "strict" not in S.BatchTable.read(out2).meta["options"]
    # the Python API: strict=True, and the context of strict_reading
    t = dk.study.batch_axes(folder / "cut.c3d", "ForearmR*", "ArmR*", strict=True, workers=1)
    assert t[0]["status"] == "error"
    with dk.io.read.strict_reading():
        t = dk.study.batch_axes(folder / "cut.c3d", "ForearmR*", "ArmR*", workers=1)
    assert t[0]["status"] == "error"
