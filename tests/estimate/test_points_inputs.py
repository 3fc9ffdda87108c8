"""The marker fit never writes into its inputs (read-only arrays, one frame, gaps)."""

from __future__ import annotations

import numpy as np

import dualkin as dk


def test_inputs_are_left_alone():
    rng = np.random.default_rng(0)
    R = dk.Displacement.random(rng)
    # arrays whose (3, n, m) transpose is already contiguous: a fit that centres "its copy"
    # in place would write into them
    p0 = np.ascontiguousarray(rng.normal(size=(3, 5))).T[None]
    p1 = np.ascontiguousarray(R.apply(p0[0]).T).T[None].copy(order="F")
    p1 = np.ascontiguousarray(p1.transpose(2, 1, 0)).transpose(2, 1, 0)
    p1[0, 2] = np.nan  # a gap
    for a in (p0, p1):
        a.setflags(write=False)
    keep0, keep1 = p0.copy(), p1.copy()
    got = dk.estimate.displacement_from_points(p0, p1)
    assert got.shape == (1,) and got[0].allclose(R)
    np.testing.assert_array_equal(p0, keep0)
    np.testing.assert_array_equal(p1, keep1)
