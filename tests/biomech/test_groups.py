"""``dualkin.biomech.groups``: the robust scale of 2-D deviations and a study group's outliers.

The angle between a trial's axis and the group mean is the norm of a 2-D tangent deviation:
with isotropic Gaussian scatter it is Rayleigh-distributed, so "k robust standard deviations"
must flag the fraction exp(-k²/2) of the trials — checked here by simulation (the 1-D MAD
factor 1.4826 would cut at 5.2 σ for k = 3 and flag about 1e-6).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dualkin.biomech.groups import (
    RAYLEIGH_MEDIAN,
    group_summary,
    robust_sigma_2d,
    undirected_angles,
)


def test_rayleigh_median_constant() -> None:
    """The median of the norm of a 2-D standard Gaussian: P(R <= m) = 1 - exp(-m²/2) = 1/2."""
    assert RAYLEIGH_MEDIAN == pytest.approx(1.1774100225154747, rel=1e-15)
    assert 1.0 - math.exp(-RAYLEIGH_MEDIAN**2 / 2) == pytest.approx(0.5, rel=1e-15)


@pytest.mark.parametrize("k", [1.0, 2.0, 3.0])
def test_a_cut_at_k_robust_sigmas_flags_the_rayleigh_fraction(k: float) -> None:
    rng = np.random.default_rng(int(10 * k))
    n, sigma = 200_000, 0.7
    r = np.linalg.norm(rng.normal(0.0, sigma, (n, 2)), axis=1)  # Rayleigh(sigma)
    s = robust_sigma_2d(r)
    assert s == pytest.approx(sigma, rel=0.01)
    p = math.exp(-k * k / 2)
    flagged = np.count_nonzero(r > k * s)
    sd = math.sqrt(n * p * (1 - p))
    # the scale is estimated: allow for its error too (d p / d s = p k² / s, rel. error 0.3 %)
    tol = 5 * sd + n * p * k * k * 0.006
    assert abs(flagged - n * p) < tol, (flagged, n * p)
    # the 1-D MAD factor would flag far fewer at k = 3 (it cuts at ~5.2 sigma)
    if k == 3.0:
        assert np.count_nonzero(r > k * 1.4826 * np.median(r)) < n * p / 100


def test_robust_sigma_ignores_nan_and_handles_empty() -> None:
    assert robust_sigma_2d([1.0, np.nan, 1.0]) == pytest.approx(1.0 / RAYLEIGH_MEDIAN)
    assert math.isnan(robust_sigma_2d([]))
    assert math.isnan(robust_sigma_2d([np.nan]))


@pytest.mark.parametrize(("k", "seed"), [(3.0, 0), (3.0, 1), (2.0, 2)])
def test_group_outliers_of_isotropic_scatter(k: float, seed: int) -> None:
    """Directions with 2-D isotropic Gaussian scatter about one axis: the group's outlier cut
    at k robust sigmas leaves out exp(-k²/2) of them (1.1 % at k = 3), and the mean is the
    axis."""
    rng = np.random.default_rng(seed)
    n, sigma = 2000, 0.02
    axis = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
    t1 = np.cross(axis, [1.0, 0.0, 0.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(axis, t1)
    e = rng.normal(0.0, sigma, (n, 2))
    dirs = axis + e[:, :1] * t1 + e[:, 1:] * t2
    dirs *= np.where(rng.random(n) < 0.5, -1.0, 1.0)[:, None]  # lines: the sign is free
    g = group_summary(dirs, [f"t{i}" for i in range(n)], k=k)
    p = math.exp(-k * k / 2)
    sd = math.sqrt(n * p * (1 - p))
    assert abs(len(g.outliers) - n * p) < 5 * sd + 0.05 * n * p, (len(g.outliers), n * p)
    assert g.n_used == n - len(g.outliers)
    assert np.degrees(undirected_angles(g.direction, axis)) < 0.1
    # the dispersion of the kept trials: the RMS of a Rayleigh(sigma) truncated at k sigma
    rms = math.sqrt(2 - k * k * p / (1 - p)) * sigma
    assert math.radians(g.angular_dispersion_deg) == pytest.approx(rms, rel=0.05)


def test_group_summary_edge_cases() -> None:
    g = group_summary(np.full((2, 3), np.nan), ["a", "b"], n_trials=3)
    assert g.n_used == 0 and g.n_trials == 3 and g.n_ok == 2 and g.trials == ()
    assert "no mean axis" in g.line()
    g = group_summary([[0.0, 0.0, 2.0], [0.0, 0.0, 0.0]], ["a", "zero"])
    assert g.trials == ("a",)  # a zero direction is no axis
    with pytest.raises(ValueError, match="2 directions but 1 names"):
        group_summary(np.eye(3)[:2], ["a"])
    g = group_summary([[0.0, 0.0, 1.0]] * 4, list("abcd"))
    assert not g.outliers and g.n_used == 4  # identical directions: nothing to cut
