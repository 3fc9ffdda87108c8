"""Planar motion from a jet: velocity and acceleration poles, inflection and Bresse circles.

A motion with one rotation axis direction n (ω̇ ∥ ω, velocities ⟂ n) moves every
plane perpendicular to n in itself.  In such a plane the body point at r has
velocity v₀ + ω J r and acceleration a₀ + (α J − ω²) r, with J the quarter turn,
ω = ω·n and α = ω̇·n: these two affine maps give the classical instantaneous
invariants (Bresse, Euler–Savary) in closed form.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _kernels as K
from .._validate import freeze
from .jet import MotionJet

__all__ = ["PLANAR_TOL", "PlanarInvariants", "planar_invariants"]

#: Relative tolerance of the planarity checks of :func:`planar_invariants`.
PLANAR_TOL = 1e-9


@dataclass(frozen=True, eq=False)
class PlanarInvariants:
    """Instantaneous invariants of a planar motion, in the plane's coordinates.

    The plane of motion is the one through the origin perpendicular to the
    rotation axis ``normal`` n (sign: its largest component positive); its
    coordinates are (x, y) along ``basis`` = (e₁, e₂) with e₁ × e₂ = n (e₁ the
    projection of the first world axis not parallel to n: for n = z these are
    the world x and y).  ``to_world`` maps plane points back to 3-D.  In the
    plane a point r moves with velocity v₀ + ω J r and acceleration
    a₀ + (α J − ω²) r (J the quarter turn, ω = ω·n, α = ω̇·n).

    * ``velocity_pole`` P (the instant centre): v = 0;
    * ``acceleration_pole`` Q: a = 0, unique unless ω = α = 0;
    * ``inflection_center``/``inflection_radius``: the inflection circle
      (first Bresse circle), the points whose acceleration is along their
      velocity (their paths inflect): centre P + a_P/(2ω²), radius ‖a_P‖/(2ω²),
      through P;
    * ``bresse_center``/``bresse_radius``: the second Bresse circle, points with
      zero tangential acceleration: centre P + J a_P/(2α), radius ‖a_P‖/(2abs(α)),
      through P and Q (when α = 0 it is the line through P along a_P: centre
      NaN, radius inf).

    a_P is the acceleration of the body point at the pole; its direction is
    the pole normal.  Arrays have the jet's batch shape (...), points (..., 2).
    """

    normal: np.ndarray
    basis: np.ndarray  #: (..., 2, 3): e₁, e₂
    omega: np.ndarray
    alpha: np.ndarray
    velocity_pole: np.ndarray
    acceleration_pole: np.ndarray
    pole_acceleration: np.ndarray  #: a_P, (..., 2)
    inflection_center: np.ndarray
    inflection_radius: np.ndarray
    bresse_center: np.ndarray
    bresse_radius: np.ndarray

    def __post_init__(self) -> None:
        freeze(self)

    def to_world(self, xy: Any) -> np.ndarray:
        """Plane coordinates (..., 2) to points (..., 3) of the fixed frame.

        Examples
        --------
        >>> xi = dk.DualVector([0.0, 0.0, 1.0], [0.0, -1.0, 0.0])
        >>> inv = dk.planar_invariants(dk.MotionJet.from_twists(dk.Displacement.identity(),
        ...                                                     [xi, 0 * xi]))
        >>> inv.to_world(inv.velocity_pole)
        array([1., 0., 0.])
        """
        xy = np.asarray(xy, dtype=float)
        return xy[..., 0, None] * self.basis[..., 0, :] + xy[..., 1, None] * self.basis[..., 1, :]


def planar_invariants(jet: MotionJet, *, tol: float = PLANAR_TOL) -> PlanarInvariants:
    """Velocity and acceleration poles, inflection and Bresse circles of a planar motion.

    Parameters
    ----------
    jet : MotionJet, order ≥ 2
    tol : float, keyword-only
        Relative tolerance of the planarity checks (ω̇ ∥ ω, v ⟂ ω, v̇ ⟂ ω).

    Raises
    ------
    ValueError
        If the order is below 2, or the motion is not planar at some batch
        index (named), or ω = 0 (no plane).

    Examples
    --------
    A wheel of radius 1 rolling along x at unit speed (centre at height 1):
    the contact point is the velocity pole, the centre the acceleration pole.

    >>> xi = dk.DualVector([0.0, 0.0, -1.0], [-1.0, 0.0, 0.0])   # ω = −1 about z, through (0, 1)
    >>> jet = dk.MotionJet.from_twists(dk.Displacement.identity(), [xi, 0 * xi])
    >>> inv = dk.planar_invariants(jet)
    >>> inv.velocity_pole.round(12) + 0.0, inv.acceleration_pole.round(12) + 0.0
    (array([0., 0.]), array([0., 1.]))
    """
    if not isinstance(jet, MotionJet):
        raise TypeError(f"planar_invariants: expected a MotionJet, got {type(jet).__name__}")
    if jet.order < 2:
        raise ValueError("planar_invariants: needs a jet of order ≥ 2 (the twist and its rate)")
    w, v, wd, vd = jet._w[0], jet._v[0], jet._w[1], jet._v[1]
    nw = K.norm(w)
    if np.any(~(nw > 0)):
        raise ValueError("planar_invariants: ω = 0 (no rotation: no plane of motion) at batch "
                         f"index {tuple(int(i) for i in np.argwhere(~(nw > 0))[0])}")
    n = w / nw[..., None]
    big = np.take_along_axis(n, np.argmax(np.abs(n), axis=-1)[..., None], axis=-1)
    n = n * np.sign(big)
    scale_v = np.maximum(K.norm(v), nw * 0 + np.finfo(float).tiny)
    checks = [
        ("ω̇ is not parallel to ω", K.norm(K.cross(n, wd)), np.maximum(K.norm(wd), nw)),
        ("the velocity has a component along ω (a screw motion, not planar)",
         np.abs(K.dot(n, v)), scale_v),
        ("the velocity's rate has a component along ω", np.abs(K.dot(n, vd)),
         np.maximum(K.norm(vd), scale_v * nw)),
    ]
    for what, err, ref in checks:
        bad = err > tol * ref
        if np.any(bad):
            idx = tuple(int(i) for i in np.argwhere(bad)[0]) if bad.ndim else ()
            raise ValueError(f"planar_invariants: the motion is not planar at batch index "
                             f"{idx}: {what}")
    # in-plane basis
    axes = np.eye(3)
    first = np.where((np.abs(n[..., 0]) < 0.9)[..., None], axes[0], axes[1])
    e1 = first - n * K.dot(n, first)[..., None]
    e1 = e1 / K.norm(e1)[..., None]
    e2 = K.cross(n, e1)
    om = K.dot(n, w)
    al = K.dot(n, wd)
    _, b2 = jet._affine(2)
    a0_3 = b2  # acceleration of the body point at the origin
    v0 = np.stack([K.dot(v, e1), K.dot(v, e2)], axis=-1)
    a0 = np.stack([K.dot(a0_3, e1), K.dot(a0_3, e2)], axis=-1)

    def J(x: np.ndarray) -> np.ndarray:
        return np.stack([-x[..., 1], x[..., 0]], axis=-1)

    with np.errstate(invalid="ignore", divide="ignore"):
        P = J(v0) / om[..., None]
        den = al**2 + om**4
        Qp = (al[..., None] * J(a0) + (om**2)[..., None] * a0) / den[..., None]
        aP = a0 + al[..., None] * J(P) - (om**2)[..., None] * P
        infl_c = P + aP / (2 * om**2)[..., None]
        infl_r = K.norm(np.concatenate([aP, np.zeros_like(aP[..., :1])], axis=-1)) / (2 * om**2)
        bres_c = np.where((al != 0)[..., None], P + J(aP) / (2 * al)[..., None], np.nan)
        bres_r = np.where(al != 0, np.hypot(aP[..., 0], aP[..., 1]) / (2 * np.abs(al)), np.inf)
    return PlanarInvariants(n, np.stack([e1, e2], axis=-2), om, al, P, Qp, aP, infl_c,
                            infl_r, bres_c, bres_r)


