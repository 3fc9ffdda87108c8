"""One frame numbering in and out (``dualkin axes``): ``--start``, ``--stop`` and
``--reference-frame`` take the file's frame numbers (the C3D header's first frame, what Nexus
and QTM show), and the report, the table, the JSON meta and the figures use the same numbers;
a frame outside the recording is a one-line error naming the valid range."""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cli_helpers import _assert_one_line_error, _read_json_table, _run
from dualkin.demo import simulate_joint
from dualkin.io import read_markers, write_c3d

AXES = ["--segment", "ForearmR*", "--reference", "ArmR*", "--bootstrap", "0",
        "--min-angle", "10"]
#: the header's first frame (a trimmed Qualisys capture starts at any frame)
FIRST = 705
N = 200


@pytest.fixture(scope="module")
def trimmed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The simulated elbow as a C3D whose header's first frame is 705 (frames 705-904)."""
    md = simulate_joint(n_frames=N, seed=3).markers
    path = tmp_path_factory.mktemp("frames") / "trimmed.c3d"
    write_c3d(path, replace(md, first_frame=FIRST - 1))
    back = read_markers(path)
    assert back.frame_numbers[0] == FIRST and back.frame_numbers[-1] == FIRST + N - 1
    return path


def test_options_and_outputs_use_the_files_numbers(capsys, trimmed: Path,
                                                   tmp_path: Path) -> None:
    out = tmp_path / "t.json"
    r = _run(capsys, ["axes", trimmed, *AXES, "--start", "720", "--stop", "790",
                      "--reference-frame", "725", "-o", out])
    assert r.code == 0, r.err
    assert "71 frames at 100 Hz" in r.out  # 720 to 790, both included
    assert "reference segment at frame 725," in r.out
    meta, _, cols = _read_json_table(out)
    np.testing.assert_array_equal(cols["frame"], np.arange(720, 791))
    np.testing.assert_array_equal(cols["start_frame"], 725)
    np.testing.assert_allclose(cols["time"], (cols["frame"] - 1) / 100.0, rtol=1e-12)
    assert meta["reference_frame"] == 725 and meta["first_frame"] == 720
    # the same analysis from Python, with rows: the numbers are the same
    import dualkin as dk

    md = read_markers(trimmed)
    part = md.frames(md.rows_of_frames(720), md.rows_of_frames(790) + 1)
    rel = dk.segment_poses(part.select("ForearmR*"), part.select("ArmR*"),
                           reference_frame=part.rows_of_frames(725))
    assert part.frame_numbers[rel.reference_frame] == 725


def test_the_default_reference_is_the_first_frame_used(capsys, trimmed: Path,
                                                       tmp_path: Path) -> None:
    r = _run(capsys, ["axes", trimmed, *AXES, "--start", "750"])
    assert r.code == 0, r.err
    assert "reference segment at frame 750," in r.out
    r = _run(capsys, ["axes", trimmed, *AXES])
    assert "reference segment at frame 705," in r.out


def test_figures_use_the_files_numbers(capsys, trimmed: Path, tmp_path: Path) -> None:
    pytest.importorskip("plotly")
    page = tmp_path / "f.html"
    r = _run(capsys, ["axes", trimmed, *AXES, "--start", "720", "--reference-frame", "725",
                      "--plot", page])
    assert r.code == 0, r.err
    text = page.read_text(encoding="utf-8")
    for words in ("segment markers at frame 725", "reference markers at frame 725",
                  "reference pose (frame 725)"):
        assert words in text, words
    assert "frame 5)" not in text and "at frame 5\"" not in text
    # the colour bar runs over the file's numbers of the frames used
    assert re.search(r'"cmin":\s*720', text) and re.search(r'"cmax":\s*904', text)


def test_the_png_legend_uses_the_files_numbers(trimmed: Path) -> None:
    pytest.importorskip("matplotlib")
    import dualkin as dk
    from dualkin.plot import axes_figure

    md = read_markers(trimmed).frames(15, None)  # rows 15… = the file's frames 720…
    seg, ref = md.select("ForearmR*"), md.select("ArmR*")
    rel = dk.segment_poses(seg, ref, reference_frame=5)
    fha = dk.finite_helical_axes(rel, min_angle=np.radians(10))
    fig = axes_figure(fha, rel, seg, ref, mean=fha.mean())
    labels = [t.get_text() for t in fig.axes[0].get_legend().texts]
    assert "segment markers at frame 725" in labels
    assert fig.axes[1].get_ylim() == (720.0, 904.0)  # the colour bar
    assert "reference pose (frame 725)" in [t.get_text() for t in fig.axes[2].get_legend().texts]


@pytest.mark.parametrize(("argv", "words"), [
    (["--start", "10"], "--start 10 is outside the recording: "),
    (["--stop", "905"], "--stop 905 is outside the recording"),
    (["--start", "704"], "frames 705 to 904"),
    (["--reference-frame", "0"], "--reference-frame 0 is outside the recording: frames 705 to 904"),
    (["--start", "800", "--reference-frame", "705"],
     "--reference-frame 705 is outside the frames selected by --start/--stop: frames 800 to 904"),
    (["--start", "800", "--stop", "800"], "select 1 frame(s); need at least 2"),
    (["--start", "850", "--stop", "800"], "need at least 2"),
])
def test_a_frame_outside_the_recording_names_the_range(capsys, trimmed: Path,
                                                       argv: list[str], words: str) -> None:
    r = _run(capsys, ["axes", trimmed, *AXES, *argv])
    _assert_one_line_error(r, words)


def test_the_json_meta_says_how_frames_are_numbered(capsys, trimmed: Path,
                                                    tmp_path: Path) -> None:
    out = tmp_path / "t.json"
    r = _run(capsys, ["axes", trimmed, *AXES, "-o", out])
    assert r.code == 0, r.err
    doc = json.loads(out.read_text())
    assert doc["meta"]["first_frame"] == FIRST
    assert doc["rows"][0]["frame"] == FIRST
