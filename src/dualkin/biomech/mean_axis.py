"""The mean axis of a set of helical axes, with its angular and distance dispersion."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _kernels as K
from .._validate import freeze as _freeze
from ..algebra.vector import DualVector
from ..kinematics.screw import InstantaneousScrew, Screw

__all__ = ["MeanAxis", "mean_axis"]


# ------------------------------------------------------------------ results
@dataclass(frozen=True, eq=False, repr=False)
class MeanAxis:
    """The mean of a set of axes (lines) and their dispersion: the result of :func:`mean_axis`.

    Attributes
    ----------
    direction : ndarray, shape (3,)
        Unit mean direction: the principal eigenvector of Σ w u uᵀ (sign:
        see :func:`mean_axis`).
    point : ndarray, shape (3,)
        A point of the mean axis: the least-squares point closest to all the
        axes (or, with ``at``, the one in the plane through ``at`` normal to
        ``direction``).
    angular_spread : float
        Weighted RMS angle (radians) between the axes and the mean direction,
        each taken in [0, π/2] (axes are lines: u and −u agree).
    distance_spread : float
        Weighted RMS distance from ``point`` to the axes.
    n : int
        Number of axes used (finite, weight > 0).
    angles, distances : ndarray, shape (K,)
        Per axis, to the mean axis (NaN for the axes not used: weight 0 or NaN;
        outliers are reported).
    outliers : ndarray of bool, shape (K,)
        Axes left out as outliers (``robust=True``; all False otherwise).
    """

    direction: np.ndarray
    point: np.ndarray
    angular_spread: float
    distance_spread: float
    n: int
    angles: np.ndarray
    distances: np.ndarray
    outliers: np.ndarray | None = None

    def __post_init__(self) -> None:
        _freeze(self)

    def __repr__(self) -> str:
        with np.printoptions(precision=4, suppress=True):
            return (f"MeanAxis(direction={self.direction}, point={self.point}, "
                    f"angular_spread={self.angular_spread_deg:.3g} deg, "
                    f"distance_spread={self.distance_spread:.3g}, n={self.n})")

    @property
    def angular_spread_deg(self) -> float:
        """:attr:`angular_spread` in degrees."""
        return float(np.degrees(self.angular_spread))

    @property
    def line(self) -> DualVector:
        """The mean axis as a unit line (Plücker dual vector), shape (3,)."""
        return DualVector.from_line(self.point, self.direction)

    @property
    def closest_to_origin(self) -> np.ndarray:
        """The point of the mean axis closest to the origin, shape (3,)."""
        u = self.direction
        return self.point - float(self.point @ u) * u

    def distance_to(self, point: Any) -> np.ndarray:
        """Distance from ``point`` (shape (..., 3)) to the mean axis, shape (...).

        Examples
        --------
        >>> import dualkin as dk
        >>> lines = dk.DualVector.from_line([[0.0, 0, 0], [0.0, 2, 0]], [[0.0, 0, 1], [0.0, 0, 1]])
        >>> m = dk.mean_axis(lines)  # half-way between two parallel lines
        >>> m.distance_to([[0.0, 1.0, 0.0], [3.0, 5.0, 9.0]])
        array([0., 5.])
        """
        p = np.asarray(point, dtype=np.float64) - self.point
        return K.norm(K.cross(p, np.broadcast_to(self.direction, p.shape)))

    def nearest_point(self, point: Any) -> np.ndarray:
        """The point of the mean axis nearest to ``point`` (shape (..., 3)), shape (..., 3).

        Examples
        --------
        >>> import dualkin as dk
        >>> lines = dk.DualVector.from_line([[0.0, 0, 0], [0.0, 2, 0]], [[0.0, 0, 1], [0.0, 0, 1]])
        >>> dk.mean_axis(lines).nearest_point([3.0, 1.0, 7.0])  # the axis x = 0, y = 1
        array([0., 1., 7.])
        """
        x = np.asarray(point, dtype=np.float64)
        u = self.direction
        out: np.ndarray = self.point + K.dot(x - self.point, u)[..., None] * u
        return out

    def angle_to(self, direction: Any) -> np.ndarray:
        """Angle (radians, in [0, π/2]) between the mean axis and the line(s) along ``direction``.

        Axes have no sign here: a direction and its opposite are at angle 0.

        Examples
        --------
        >>> import dualkin as dk
        >>> m = dk.mean_axis(dk.DualVector.from_line([[0.0, 0, 0]], [[0.0, 0, 1]]))
        >>> np.degrees(m.angle_to([[0.0, 0.0, -1.0], [1.0, 0.0, 1.0]]))
        array([ 0., 45.])
        """
        d = np.asarray(direction, dtype=np.float64)
        d = d / K.norm(d)[..., None]
        c = np.abs(K.dot(d, np.broadcast_to(self.direction, d.shape)))
        s = K.norm(K.cross(d, np.broadcast_to(self.direction, d.shape)))
        out: np.ndarray = np.arctan2(s, c)
        return out



# --------------------------------------------------------------- mean axis
def mean_axis(axes: Any, weights: Any = None, *, orient: Any = None, at: Any = None,
              robust: bool = False) -> MeanAxis:
    """The mean axis of a set of axes, with its angular and distance dispersion.

    Parameters
    ----------
    axes : HelicalAxes, InstantaneousHelicalAxes, Screw, InstantaneousScrew or DualVector
        K axes (a batch of shape (K,) or any shape, flattened).  For the helical
        axes results only the ``valid`` ones are used; lines (DualVector) are
        normalised first.  Axes with NaN are skipped.
    weights : array_like, shape (K,), optional
        Non-negative weights (default 1).
    orient : array_like, shape (3,), optional
        Choose the sign of the mean direction so that direction · orient ≥ 0.
        Default: so that Σ w (u · direction) ≥ 0 (the majority orientation).
    at : array_like, shape (3,), optional
        Report the point of the mean axis in the plane through ``at`` normal
        to the mean direction, and measure the distance spread there (e.g. at
        a joint landmark).  The mean axis line itself does not depend on
        ``at``.  Default: the least-squares point closest to all axes.
    robust : bool
        Leave out outlying axes (marker swaps, noise-dominated small
        rotations): iteratively, axes whose angle to the mean axis or whose
        distance from its point exceeds 3 robust standard deviations get
        weight 0, and the mean is recomputed, until the set is stable.  They
        are marked in ``MeanAxis.outliers``.  An angle and a distance are
        each the size of a two-dimensional error (two directions normal to
        the axis), not a signed one-dimensional deviation: for an isotropic
        Gaussian error of σ per direction the size is Rayleigh distributed,
        with median σ √(2 ln 2) = 1.1774 σ.  The robust standard deviation is
        therefore the median over the kept axes / 1.1774, and the cut
        3 × that, 2.548 × the median (a Gaussian axis lies beyond it with
        probability e^(−9/2) = 1.1 %, in angle or in distance).  (The 1-D
        factor 1.4826 of the median absolute deviation, applied here, would
        put the cut at 5.2 σ.)

    Returns
    -------
    MeanAxis

    Raises
    ------
    ValueError
        No usable axis, bad weights.

    Notes
    -----
    Mean direction e: the eigenvector of the largest eigenvalue of
    M = Σ w u uᵀ / Σ w, insensitive to the sign of each u (a flexion and an
    extension give opposite FHA directions).  Mean point: x minimising
    Σ w dist(x, axisᵢ)², i.e. A x = Σ w (I − u uᵀ) pᵢ with A = Σ w (I − u uᵀ)
    (pᵢ any point of axis i), solved with a pseudo-inverse (relative cut-off
    1e-10, so that exactly parallel axes give the point closest to the
    origin).  The mean axis is the line through x along e.  Because
    A = Σw (I − M) has e as an eigenvector, the least-squares point within
    any plane normal to e (``at``) lies on that same line: x is the "waist" of
    the bundle, where the axes come closest (for nearly parallel axes it is
    poorly located along e — use ``at``).  Angular spread: RMS of
    atan2(‖u × e‖, abs(u · e)) ∈ [0, π/2]; distance spread: RMS distance from
    the reported point to each axis.

    Examples
    --------
    >>> lines = DualVector.from_line([[1.0, 0, 0], [-1, 0, 0]], [[0, 0, 1.0], [0, 0, -1]])
    >>> m = mean_axis(lines)
    >>> m.direction, m.point + 0.0, m.distance_spread, m.n
    (array([0., 0., 1.]), array([0., 0., 0.]), 1.0, 2)
    """
    w_extra = None
    if hasattr(axes, "screws") and hasattr(axes, "valid"):  # HelicalAxes, InstantaneousHelicalAxes
        w_extra = axes.valid.astype(np.float64)
        axes = axes.screws
    if isinstance(axes, (Screw, InstantaneousScrew)):
        u = np.asarray(axes.direction, dtype=np.float64)
        p = np.asarray(axes.point, dtype=np.float64)
    elif isinstance(axes, DualVector):
        unit = axes.normalized()
        u = np.asarray(unit.real, dtype=np.float64)
        p = K.cross(u, np.asarray(unit.dual, dtype=np.float64))
    else:
        raise TypeError(
            "mean_axis: expected HelicalAxes, Screw, InstantaneousScrew or DualVector lines, "
            f"got {type(axes).__name__}"
        )
    shape = u.shape[:-1]
    u = u.reshape(-1, 3)
    p = p.reshape(-1, 3)
    w = np.ones(shape) if weights is None else np.asarray(weights, dtype=np.float64)
    try:
        w = np.broadcast_to(w, shape).reshape(-1)
    except ValueError:
        raise ValueError(f"mean_axis: weights of shape {w.shape} for {shape} axes") from None
    if np.any(w < 0) or np.any(np.isnan(w)):
        raise ValueError("mean_axis: weights must be >= 0")
    if w_extra is not None:
        w = w * w_extra.reshape(-1)
    finite = np.asarray(np.isfinite(u).all(axis=-1) & np.isfinite(p).all(axis=-1))
    use = np.asarray((w > 0) & finite)
    if not np.any(use):
        raise ValueError("mean_axis: no usable axis (all NaN, invalid or with weight 0)")
    us_all = np.where(finite[:, None], u, 0.0)
    ps_all = np.where(finite[:, None], p, 0.0)
    e, x, ang, dist = _solve_mean_axis(us_all, ps_all, np.where(use, w, 0.0), orient, at)
    outliers = np.zeros(u.shape[0], dtype=bool)
    if robust:
        for _ in range(_ROBUST_ITERATIONS):
            inl = use & ~outliers
            s_ang = _ROBUST_K * float(np.median(ang[inl])) / _RAYLEIGH_MEDIAN
            s_dist = _ROBUST_K * float(np.median(dist[inl])) / _RAYLEIGH_MEDIAN
            new = use & ((ang > s_ang) | (dist > s_dist))
            new &= (ang > 1e-12) | (dist > 1e-12 * (1.0 + float(np.abs(x).max())))
            if np.array_equal(new, outliers) or np.count_nonzero(use & ~new) < 2:
                break
            outliers = new
            e, x, ang, dist = _solve_mean_axis(
                us_all, ps_all, np.where(use & ~outliers, w, 0.0), orient, at)
    used = use & ~outliers
    wu = np.where(used, w, 0.0)
    W = float(wu.sum())
    ang_spread = float(np.sqrt((wu * ang**2).sum() / W))
    dist_spread = float(np.sqrt((wu * dist**2).sum() / W))
    nanv = np.full(u.shape[0], np.nan)
    return MeanAxis(
        direction=e + 0.0, point=x + 0.0, angular_spread=ang_spread,
        distance_spread=dist_spread, n=int(np.count_nonzero(used)),
        angles=np.where(use, ang, nanv).reshape(shape),
        distances=np.where(use, dist, nanv).reshape(shape),
        outliers=outliers.reshape(shape),
    )


#: Robust mean axis: axes farther than this many robust standard deviations (the median of
#: the angles, and of the distances, to the mean axis / :data:`_RAYLEIGH_MEDIAN`) are outliers.
_ROBUST_K = 3.0
#: Median of the size of a two-dimensional isotropic Gaussian error of σ = 1 per direction
#: (Rayleigh): √(2 ln 2).  Angles between lines and distances of a line from a point are
#: such sizes; 1.4826 (= 1/Φ⁻¹(3/4)) is the factor for |x| of a one-dimensional x.
_RAYLEIGH_MEDIAN = float(np.sqrt(2.0 * np.log(2.0)))
_ROBUST_ITERATIONS = 10


def _solve_mean_axis(us: np.ndarray, ps: np.ndarray, wu: np.ndarray, orient: Any,
                     at: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Direction e, point x of the weighted mean axis; angle and distance of every axis to it."""
    W = float(wu.sum())
    M = (wu[:, None, None] * us[:, :, None] * us[:, None, :]).sum(axis=0) / W
    _, vec = np.linalg.eigh(M)
    e = vec[:, 2]
    ref = np.asarray(orient, dtype=np.float64) if orient is not None else (wu[:, None] * us).sum(0)
    s = float(e @ ref)
    if s == 0.0:  # tie: make the largest component positive
        s = float(e[np.argmax(np.abs(e))])
    e = e if s >= 0 else -e
    # projectors I − u uᵀ
    P = np.eye(3) - us[:, :, None] * us[:, None, :]
    A = (wu[:, None, None] * P).sum(axis=0) / W
    b = (wu[:, None] * np.einsum("kij,kj->ki", P, ps)).sum(axis=0) / W
    if at is None:
        lam_a, vec_a = np.linalg.eigh(A)
        keep = lam_a > 1e-10 * lam_a[-1]
        coef = np.where(keep, (vec_a.T @ b) / np.where(keep, lam_a, 1.0), 0.0)
        x = vec_a @ coef
    else:
        c = np.asarray(at, dtype=np.float64).reshape(3)
        # basis of the plane normal to e
        _, _, vt = np.linalg.svd(e[None, :])
        B = vt[1:].T  # (3, 2)
        y = np.linalg.solve(B.T @ A @ B, B.T @ (b - A @ c))
        x = c + B @ y
    cosang = np.abs(us @ e)
    sinang = K.norm(K.cross(us, np.broadcast_to(e, us.shape)))
    ang = np.arctan2(sinang, cosang)
    dist = K.norm(np.einsum("kij,kj->ki", P, x[None, :] - ps))
    return e, x, ang, dist


