"""``repr()`` of the per-frame result objects is a numpy-like summary (it was ~44,000 characters
for a 600-frame trial), and still names every field."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest

import dualkin as dk
from dualkin.biomech.trial import analyse_axes
from dualkin.demo import simulate_joint


@pytest.fixture(scope="module")
def results() -> list[object]:
    demo = simulate_joint(seed=0)
    seg, ref = demo.markers.select("ForearmR*"), demo.markers.select("ArmR*")
    rel = dk.segment_poses(seg, ref)
    return [rel, rel.segment, dk.finite_helical_axes(rel, min_angle=np.radians(5)),
            dk.instantaneous_helical_axes(rel, times=seg.times),
            analyse_axes(demo.markers, ["ForearmR*"], ["ArmR*"], bootstrap=0)]


def test_repr_is_short_and_names_every_field(results: list[object]) -> None:
    for obj in results:
        text = repr(obj)
        assert len(text) < 1500, (type(obj).__name__, len(text))
        assert text.startswith(type(obj).__name__ + "(")
        if type(obj).__name__ != "AxesAnalysis":  # nested reprs are cut at 200 characters
            for f in fields(obj):  # type: ignore[arg-type]
                if f.repr:
                    assert f"{f.name}=" in text, (type(obj).__name__, f.name)
    axes = results[2]
    assert "shape=(600,)" in repr(axes) and "..." in repr(axes)


def test_short_arrays_are_shown_in_full() -> None:
    rel = dk.segment_poses(simulate_joint(n_frames=5, seed=0).markers.select("ForearmR*"))
    assert "array([ True,  True,  True,  True,  True])" in repr(rel)
