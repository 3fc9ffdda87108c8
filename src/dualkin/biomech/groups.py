"""Statistics of a group of trials: the robust mean direction of their axes, its angular
dispersion and the outlier trials (what :meth:`dualkin.study.BatchTable.groups` reports).

The robust scale is that of a 2-D quantity: the angle between a trial's direction and the group
mean is the norm of a 2-D tangent deviation, so for isotropic Gaussian scatter of σ per
tangent coordinate it follows a Rayleigh law, whose median is σ·sqrt(2 ln 2) ≈ 1.1774 σ — not
the 1-D Gaussian's 0.6745 σ (the MAD factor 1.4826 = 1/0.6745 would make "3 robust standard
deviations" a cut at 3 × 1.4826 × 1.1774 ≈ 5.2 σ).  See :func:`robust_sigma_2d`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["OUTLIER_K", "RAYLEIGH_MEDIAN", "GroupSummary", "group_summary", "robust_sigma_2d",
           "undirected_angles"]

#: Median of a Rayleigh variable of scale 1 (the norm of a 2-D standard Gaussian):
#: sqrt(2 ln 2) = 1.17741…
RAYLEIGH_MEDIAN = math.sqrt(2.0 * math.log(2.0))

#: Outliers of a group: beyond this many robust standard deviations (:func:`robust_sigma_2d`).
OUTLIER_K = 3.0


def robust_sigma_2d(r: Any) -> float:
    """The robust σ per coordinate of 2-D isotropic Gaussian deviations, from their norms.

    For deviations ``e`` ~ N(0, σ² I₂), ``r = |e|`` is Rayleigh(σ): its median is
    σ·sqrt(2 ln 2) ≈ 1.1774 σ, so σ̂ = median(r) / 1.1774 (:data:`RAYLEIGH_MEDIAN`), and a
    cut at ``k`` σ̂ leaves out the fraction exp(−k²/2) of the samples: 1.1 % at k = 3.  (The
    1-D factor 1.4826 × median would cut at 5.2 σ for k = 3, leaving out 1e-6.)  The median
    breaks down only when half the samples are outliers.

    Parameters
    ----------
    r : array_like
        Norms of the deviations (angles, distances …), NaN ignored.

    Returns
    -------
    float
        σ̂, NaN when ``r`` holds no number.

    Examples
    --------
    >>> r = np.random.default_rng(0).rayleigh(2.0, 100_000)
    >>> round(robust_sigma_2d(r), 2)
    2.0
    >>> round(float(np.mean(r > 3 * robust_sigma_2d(r))), 4), round(math.exp(-4.5), 4)
    (0.0114, 0.0111)
    """
    a = np.asarray(r, dtype=np.float64).ravel()
    a = a[~np.isnan(a)]
    return float(np.median(a)) / RAYLEIGH_MEDIAN if a.size else float("nan")


def undirected_angles(a: Any, b: Any) -> np.ndarray:
    """Angles in [0, π/2] between the lines along unit vectors ``a`` and ``b``, shape (..., 3)
    broadcast (atan2 of the cross and the absolute dot product: accurate at 0 and π/2).

    Examples
    --------
    >>> np.degrees(undirected_angles(np.array([0.0, 0, 1]), np.array([[0.0, 0, -1], [0, 1, 0]])))
    array([ 0., 90.])
    """
    from .. import _kernels as K

    a, b = np.broadcast_arrays(np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64))
    out: np.ndarray = np.arctan2(K.norm(K.cross(a, b)), np.abs(K.dot(a, b)))
    return out


@dataclass(frozen=True, eq=False)
class GroupSummary:
    """One group of trials in a study summary (:func:`group_summary`,
    :meth:`dualkin.study.BatchTable.groups`).

    Attributes
    ----------
    by : str or None
        The grouping column (None: the whole table).
    value : str or None
        The group's value of ``by``.
    n_trials, n_ok : int
        Rows in the group, and rows with status ok.
    n_used : int
        Ok rows with a mean axis that entered the group mean (outliers excluded).
    direction : ndarray, shape (3,)
        Mean direction of the trials' mean axes (axes are lines: u and −u agree; sign: the
        majority's), NaN when no trial has an axis.
    angular_dispersion_deg : float
        RMS angle between the trials' directions (outliers excluded) and the group mean, degrees.
    trials : tuple of str
        The names of the trials with an axis, in table order.
    angles_deg : ndarray, shape (len(trials),)
        Angle of each of them to the group mean direction, degrees (in [0, 90]).
    outliers : tuple of (str, float)
        Trials whose direction is an outlier within the group (see :func:`group_summary`),
        with their angle to the group mean in degrees; they are left out of the mean and the
        dispersion.
    """

    by: str | None
    value: str | None
    n_trials: int
    n_ok: int
    n_used: int
    direction: np.ndarray
    angular_dispersion_deg: float
    trials: tuple[str, ...]
    angles_deg: np.ndarray
    outliers: tuple[tuple[str, float], ...]

    def __post_init__(self) -> None:
        for name in ("direction", "angles_deg"):
            a = np.array(getattr(self, name), dtype=np.float64)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    def line(self) -> str:
        """The group's line(s) of the text summary: counts, mean direction, dispersion, and a
        line per outlier trial."""
        label = "all trials" if self.by is None else f"{self.by} = {self.value}"
        head = f"{label}: {self.n_trials} trials, {self.n_ok} ok"
        if not np.isfinite(self.direction).all():
            return head + "; no mean axis"
        d = ", ".join(f"{v:.4f}" for v in self.direction)
        out = [f"{head}; mean direction ({d}), angular dispersion "
               f"{self.angular_dispersion_deg:.2f} deg (RMS over {self.n_used} trials)"]
        for name, ang in self.outliers:
            out.append(f"  outlier: {name} ({ang:.2f} deg from the group mean)")
        return "\n".join(out)


def _medoid(u: np.ndarray) -> int:
    """The index of the direction with the smallest median angle to the others (pairs in
    blocks of rows: memory stays a few MB however many trials)."""
    k = len(u)
    med = np.empty(k)
    step = max(1, (1 << 18) // k)
    for lo in range(0, k, step):
        hi = min(lo + step, k)
        a = undirected_angles(u[lo:hi, None, :], u[None, :, :])
        a[np.arange(hi - lo), np.arange(lo, hi)] = np.nan
        med[lo:hi] = np.nanmedian(a, axis=1)
    return int(np.argmin(med))


def group_summary(directions: Any, names: Sequence[str], *, by: str | None = None,
                  value: Any = None, n_trials: int | None = None, n_ok: int | None = None,
                  k: float = OUTLIER_K) -> GroupSummary:
    """Robust mean direction of a group of trials' axes, its dispersion and the outliers.

    Parameters
    ----------
    directions : array_like, shape (K, 3)
        The direction of each trial's mean axis (any length; a row with a NaN: no axis).
    names : sequence of str, length K
        The trials' names.
    by, value : optional
        The grouping column and the group's value (for the summary line).
    n_trials, n_ok : int, optional
        Trials in the group and trials with status ok (default K).
    k : float, default 3
        The outlier cut, in robust standard deviations.

    Returns
    -------
    GroupSummary

    Notes
    -----
    The trials with an axis are averaged as undirected lines through the origin (directions
    only) by :func:`~dualkin.mean_axis`.  Outliers (with 3 trials or more): starting from the
    medoid (the trial with the smallest median angle to the others, so that one wild trial
    cannot drag the start), a trial farther than ``k`` robust standard deviations —
    ``k`` × median(angle) / 1.1774 (:func:`robust_sigma_2d`: the angles are norms of 2-D
    deviations, Rayleigh-distributed), the median over all the group's trials — from the mean
    of the kept trials is left out and the mean recomputed, until the set is stable.  With
    isotropic Gaussian scatter, k = 3 leaves out 1.1 % of the trials.

    Examples
    --------
    >>> dirs = [[0.0, y, 1.0] for y in (0.01, -0.01, 0.0, 0.02, 0.5)]
    >>> g = group_summary(dirs, ["t0", "t1", "t2", "t3", "t4"], by="subject", value="S1")
    >>> g.n_used, [(name, round(angle)) for name, angle in g.outliers]
    (4, [('t4', 26)])
    >>> round(g.angular_dispersion_deg, 2), g.line().splitlines()[1]
    (0.64, '  outlier: t4 (26.28 deg from the group mean)')
    """
    from ..algebra.vector import DualVector
    from .mean_axis import mean_axis

    dirs = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
    if len(names) != len(dirs):
        raise ValueError(f"group_summary: {len(dirs)} directions but {len(names)} names")
    n_all = len(dirs) if n_trials is None else int(n_trials)
    n_good = len(dirs) if n_ok is None else int(n_ok)
    has = np.isfinite(dirs).all(axis=1) & (np.linalg.norm(np.nan_to_num(dirs), axis=1) > 0)
    kept_names = tuple(str(n) for n, h in zip(names, has.tolist(), strict=True) if h)
    if not has.any():
        return GroupSummary(by, value, n_all, n_good, 0, np.full(3, np.nan), float("nan"), (),
                            np.zeros(0), ())
    u = dirs[has] / np.linalg.norm(dirs[has], axis=1, keepdims=True)
    lines = DualVector.from_line(np.zeros_like(u), u)
    keep = np.ones(len(u), dtype=bool)
    if len(u) >= 3:
        ang = undirected_angles(u[_medoid(u)], u)
        for _ in range(10):
            limit = k * robust_sigma_2d(ang)
            new = (ang <= limit) | (ang <= 1e-12)
            if np.count_nonzero(new) < 2 or np.array_equal(new, keep):
                break
            keep = new
            ang = np.asarray(mean_axis(lines, weights=keep.astype(np.float64)).angle_to(u))
    m = mean_axis(lines, weights=keep.astype(np.float64))
    angles = np.degrees(m.angle_to(u))
    outliers = tuple((n, float(a)) for n, a, o in zip(kept_names, angles, (~keep).tolist(),
                                                     strict=True) if o)
    return GroupSummary(by, value, n_all, n_good, int(m.n), m.direction,
                        float(m.angular_spread_deg), kept_names, angles, outliers)
