"""The ``dualkin info`` command: what a marker file holds.

Shared helpers and fixtures: ``tests/cli_helpers.py`` and ``tests/conftest.py``.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from cli_helpers import (
    BASKET,
    PYOMECA_CSV,
    PYOMECA_TRC,
    RACING,
    TENNIS,
    _need,
    _only_warnings,
    _run,
    _write_vicon_csv,
)
from dualkin.errors import DataWarning

INFO_FILES = [RACING, BASKET, TENNIS, PYOMECA_CSV, PYOMECA_TRC]


@pytest.mark.parametrize("path", INFO_FILES, ids=lambda p: p.name)
def test_info_real_files(capsys: pytest.CaptureFixture[str], path: Path) -> None:
    _need(path)
    from dualkin.io import read_markers

    with warnings.catch_warnings():  # the reference read (the CLI says the warning)
        warnings.simplefilter("ignore", DataWarning)
        md = read_markers(path)
    r = _run(capsys, ["info", path])
    assert r.code == 0, r.err
    assert _only_warnings(r.err), r.err
    out = r.out
    assert re.search(rf"^rate:\s+{md.rate:g} Hz$", out, re.M), out[:400]
    assert re.search(rf"^frames:\s+{md.n_frames}\b", out, re.M)
    assert re.search(rf"^units:\s+{md.units}$", out, re.M)
    m = re.search(r"^markers:\s+(\d+) \((\d+) with gaps\)$", out, re.M)
    assert m and int(m.group(1)) == md.n_markers
    gaps = md.gap_counts()
    assert int(m.group(2)) == int(np.count_nonzero(gaps))
    listed = dict(re.findall(r"^\s+(\S+)\s+(\d+) missing frames \(", out, re.M))
    assert sorted(listed) == sorted(md.labels)  # grouped by prefix, each once
    assert {k: int(v) for k, v in listed.items()} == dict(zip(md.labels, gaps.tolist(),
                                                              strict=True))
    _groups_select_what_they_list(out, md)


def _groups_select_what_they_list(out: str, md) -> None:
    """Issue 20: each group heading names a pattern that selects exactly its markers."""
    blocks = re.findall(r"^  '([^']+)' \(([^;]+); (\d+) markers?\):\n((?:    .*\n?)+)", out, re.M)
    assert blocks, out
    seen: list[str] = []
    for pattern, _what, k, body in blocks:
        members = re.findall(r"^    (\S+)\s+\d+ missing frames", body, re.M)
        assert len(members) == int(k)
        seen += members
        if not pattern.endswith(",…"):
            assert md.select(pattern).labels == tuple(m for m in md.labels if m in members)
    assert sorted(seen) == sorted(md.labels)


def test_info_groups_labels_by_prefix(capsys: pytest.CaptureFixture[str],
                                      tmp_path: Path) -> None:
    """Issue 20: subject and side prefixes, numbered stems; the pattern of each group."""
    labels = ["Subj:LASI", "Subj:RASI", "Subj:LPSI", "Subj:RPSI", "Subj:LKNE", "Subj:RKNE",
              "Subj:ArmR1", "Subj:ArmR2", "Subj:ArmR3", "Subj:CLAV", "Subj:STRN"]
    path = tmp_path / "groups.csv"
    _write_vicon_csv(path, labels, np.ones((3, len(labels), 3)), 100.0)
    r = _run(capsys, ["info", path])
    assert r.code == 0, r.err
    assert "subject:  Subj (every label; 'Subj:*' selects them all)" in r.out
    assert "  'L*' (prefix L; 3 markers):" in r.out
    assert "  'R*' (prefix R; 3 markers):" in r.out
    assert "  'ArmR*' (prefix ArmR; 3 markers):" in r.out
    assert "  'CLAV,STRN' (no common prefix; 2 markers):" in r.out
    assert "comma-separated ('LASI,RASI,SACR')" in r.out
    from dualkin.io import read_markers

    _groups_select_what_they_list(r.out, read_markers(path))


def test_unknown_pattern_lists_the_groups_and_points_to_info(capsys, tmp_path: Path) -> None:
    """Issue 19/20: an unmatched pattern says which labels exist and where to see them."""
    labels = ["LASI", "RASI", "LPSI", "RPSI", "CLAV"]
    path = tmp_path / "g.csv"
    _write_vicon_csv(path, labels, np.ones((3, 5, 3)), 100.0)
    r = _run(capsys, ["axes", path, "--segment", "Forearm*", "--reference", "LASI,RASI,LPSI"])
    assert r.code == 2
    assert r.err.count("\n") == 1, r.err
    assert "no marker label matches 'Forearm*'" in r.err
    assert "LASI LPSI (2 with prefix L: 'L*'); RASI RPSI (2 with prefix R: 'R*'); CLAV" in r.err
    assert f"'dualkin info {path}' lists them all" in r.err


def test_comma_separated_labels_and_repeated_labels_said(tmp_path: Path) -> None:
    from dualkin.errors import DataWarning
    from dualkin.io import MarkerData, read_markers

    md = MarkerData(["A", "B", "C"], np.zeros((2, 3, 3)), 100, "mm")
    assert md.select("C, A").labels == ("A", "C")
    assert md.select(["B", "A,C"]).labels == ("A", "B", "C")
    with pytest.warns(DataWarning, match=r"repeated marker labels are renamed to keep labels "
                                         r"unique: 'A' \(marker 3\) -> 'A_2'"):
        twice = MarkerData(["A", "B", "A"], np.zeros((2, 3, 3)), 100, "mm")
    assert twice.labels == ("A", "B", "A_2")
    path = tmp_path / "twice.csv"
    _write_vicon_csv(path, ["S:A", "S:A"], np.ones((2, 2, 3)), 100.0)
    with pytest.warns(DataWarning, match=r"twice\.csv': repeated marker labels"):
        assert read_markers(path).labels == ("S:A", "S:A_2")


def test_info_synthetic_counts_gaps(capsys: pytest.CaptureFixture[str], sim: Path) -> None:
    r = _run(capsys, ["info", sim])
    assert r.code == 0, r.err
    assert re.search(r"^\s+Sim:Ghost1\s+120 missing frames \(100\.0%\)", r.out, re.M)
    assert re.search(r"^\s+Sim:ForearmR2\s+\d+ missing frames", r.out, re.M)
    assert re.search(r"^\s+Sim:ArmR1\s+0 missing frames \(0\.0%\)", r.out, re.M)
    assert "rate:     100 Hz" in r.out and "units:    mm" in r.out


def test_info_says_frames_at_rate(capsys, sim: Path, tmp_path: Path) -> None:
    """"T frames at R Hz" and the time they cover (not (T - 1)/R: one frame is not 0 s)."""
    r = _run(capsys, ["info", sim])
    assert re.search(r"^frames:\s+120 frames at 100 Hz \(1\.2 s; first frame 0\)$", r.out, re.M)
    assert "duration" not in r.out
    from dualkin.io import read_markers

    data = read_markers(sim)
    one = tmp_path / "one.csv"
    _write_vicon_csv(one, list(data.labels), np.asarray(data.points)[:1], data.rate)
    r1 = _run(capsys, ["info", one])
    assert re.search(r"^frames:\s+1 frame at 100 Hz \(0\.01 s;", r1.out, re.M), r1.out


def test_info_escapes_control_characters(capsys, tmp_path: Path) -> None:
    from dualkin.demo import simulate_joint

    md = simulate_joint(n_frames=3).markers
    labels = list(md.labels)
    labels[2] = "Evil\x1b]0;owned\x07"
    path = tmp_path / "evil\x1b[1m.csv"
    _write_vicon_csv(path, labels, np.asarray(md.points), md.rate)
    r = _run(capsys, ["info", path])
    assert r.code == 0, r.err
    assert "\x1b" not in r.out and "\x07" not in r.out
    assert "Evil\\x1b]0;owned\\x07" in r.out and "evil\\x1b[1m.csv" in r.out


def test_strict_refuses_an_interrupted_recording(capsys, tmp_path: Path) -> None:
    """Issue 19: header and POINT:FRAMES announce 100 frames, 30 are present: info reads them
    with one warning line; --strict refuses in one error line (info and axes)."""
    import c3dgen as g

    pts = g.sample_points(30, 3, seed=5)
    path = tmp_path / "cut.c3d"
    path.write_bytes(g.Spec(pts, ["A", "B", "C"], header_frames=100, point_frames=100).build())
    r = _run(capsys, ["info", path])
    assert r.code == 0, r.err
    assert r.err == (f"dualkin: warning: '{path}': 30 of 100 announced frames are present (the "
                     "header 100, POINT:FRAMES 100); the complete frames are read (an "
                     "interrupted recording? strict=True or --strict refuses it)\n")
    assert re.search(r"^frames:\s+30 frames at 100 Hz", r.out, re.M)
    for argv in (["info", "--strict", path], ["axes", path, "--segment", "A,B,C", "--strict"]):
        r = _run(capsys, argv)
        assert r.code == 2 and r.out == "", r
        assert r.err.startswith("dualkin: error: cannot read") and r.err.count("\n") == 1
        assert "announces 100 frames, only 30 are complete" in r.err
