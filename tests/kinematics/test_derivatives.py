"""The differentiator's weights (dk.kinematics.derivative_weights) against its impulse response."""

from __future__ import annotations

import numpy as np
import pytest

import dualkin as dk


def _probe(t: np.ndarray, j: int, smoothing: float | None) -> np.ndarray:
    """Twist (x component of ω) at every sample per unit rotation impulse at sample j."""
    eps = 1e-7
    w = np.zeros((t.size, 3))
    w[j, 0] = eps
    R = dk.Displacement.exp(dk.DualVector(w, 0.0))
    return dk.kinematics.twists_from_displacements(R, t, smoothing=smoothing).real[:, 0] / eps


@pytest.mark.parametrize("smoothing", [None, 6.0])
@pytest.mark.parametrize("uneven", [False, True])
def test_weights_are_the_impulse_response(smoothing, uneven, rng) -> None:
    n = 80
    t = np.arange(n) * 0.01
    if uneven:
        t = t + rng.uniform(-0.003, 0.003, n)
    for k in (0, 1, n // 2, n - 2, n - 1):
        idx, g = dk.kinematics.derivative_weights(t, k, smoothing=smoothing)
        full = np.zeros(n)
        full[idx] = g
        # the impulse at j shows up in the twist at k with weight g_j: column k of the responses
        resp = np.array([_probe(t, j, smoothing)[k] for j in range(max(0, k - 30),
                                                                  min(n, k + 31))])
        want = full[max(0, k - 30):min(n, k + 31)]
        np.testing.assert_allclose(resp, want, atol=1e-6 * np.abs(g).max())
        assert abs(g.sum()) < 1e-9 * np.abs(g).max()


def test_central_difference_weights() -> None:
    idx, g = dk.kinematics.derivative_weights(np.arange(6) * 0.5, 3)
    assert idx.tolist() == [2, 3, 4]
    np.testing.assert_allclose(g, [-1.0, 0.0, 1.0])


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="at least 3"):
        dk.kinematics.derivative_weights([0.0, 1.0], 0)
    with pytest.raises(IndexError):
        dk.kinematics.derivative_weights(np.arange(5.0), 5)
    with pytest.raises(ValueError, match="increasing"):
        dk.kinematics.derivative_weights([0.0, 2.0, 1.0], 1)
    with pytest.raises(ValueError, match="smoothing window"):
        dk.kinematics.derivative_weights(np.arange(10) * 0.01, 5, smoothing=200.0)
