"""The ``dualkin info`` command: what a marker file holds.

Shared helpers and fixtures: ``tests/cli_helpers.py`` and ``tests/conftest.py``.
"""

from __future__ import annotations

import re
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

INFO_FILES = [RACING, BASKET, TENNIS, PYOMECA_CSV, PYOMECA_TRC]


@pytest.mark.parametrize("path", INFO_FILES, ids=lambda p: p.name)
def test_info_real_files(capsys: pytest.CaptureFixture[str], path: Path) -> None:
    _need(path)
    from dualkin.io import read_markers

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
    assert list(listed) == list(md.labels)
    assert [int(v) for v in listed.values()] == gaps.tolist()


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
