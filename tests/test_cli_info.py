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
    _run,
)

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
