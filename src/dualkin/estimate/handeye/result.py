"""The result of a hand-eye calibration, with its bounds and plain-text report."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ... import _so3
from ..._hints import Hint, spelled
from ..._validate import freeze
from ...kinematics.displacement import Displacement
from .covariance import _translation_cov
from .degeneracy import _fmt


@dataclass(frozen=True, eq=False)
class HandEyeResult:
    """The result of :func:`calibrate_hand_eye`.

    Which transform is which (``setup``):

    * ``"eye-in-hand"``: ``X`` = the camera's pose in the gripper frame
      (cam2gripper), ``Z`` = the target's pose in the robot base frame
      (target2base); every station closes base←target = Gᵢ X Cᵢ.
    * ``"eye-to-hand"``: ``X`` = the camera's pose in the base frame (cam2base),
      ``Z`` = the target's pose in the gripper frame (target2gripper); Gᵢ Z = X Cᵢ.

    Attributes
    ----------
    X, Z : Displacement, batch shape ()
        The two fixed transforms (see above), in the length unit of the input.
    X_covariance, Z_covariance : ndarray, shape (6, 6)
        Covariance of ξ = (X_true ∘ X̂⁻¹).log() written as (ξ.real, ξ.dual) —
        a left perturbation X_true = exp(ξ) X̂, rotation (rad) first, then the
        dual part (length).  Directions reset to a reference (see
        ``unobservable``) have zero variance.
    covariance : ndarray, shape (12, 12)
        Joint covariance of (ξ_X, ξ_Z) in the same coordinates.
    rotation_residuals, translation_residuals : ndarray, shape (N,)
        Angle (rad) and translation (length) of each station's loop
        Eᵢ = Z⁻¹ Gᵢ X Cᵢ (eye-in-hand) or Z⁻¹ Gᵢ⁻¹ X Cᵢ (eye-to-hand).
    station_chi2 : ndarray, shape (N,)
        Each loop's squared Mahalanobis distance under the noise model
        (≈ χ² with 6 degrees of freedom for inliers).
    inliers : ndarray of bool, shape (N,)
        Stations used in the final fit (all of them unless ``robust=True``).
    degenerate : bool
        Whether some direction of X is not (or only poorly) determined.
    unobservable : ndarray, shape (k, 6)
        Unit rows in the ξ coordinates of X: (u, 0) for a rotation axis, (0, u) for
        a translation direction; empty (0, 6) when everything is determined.
    rotation_sigma, translation_sigma : ndarray, shape (2,)
        Noise levels (robot, camera) used for the weights and the covariances:
        given, or estimated from the residuals (variance components, with the
        degrees-of-freedom correction).
    noise_estimated : tuple of bool
        (rotation, translation): whether each was estimated.
    dof : float
        Degrees of freedom of the fit (6 × inliers − number of determined unknowns).
    setup, method : str
        As requested.
    iterations : int
        Gauss–Newton iterations of the final fit (noise-level rounds included).
    effective_stations : float
        The number of inliers, or, when the loop errors are correlated along the station
        sequence (stations sampled from streams), the number of independent stations they
        are worth (inliers / the integrated autocorrelation); the covariances then come
        from the autocorrelation of the scores.
    correlation_lag : int
        0, or the window (in stations) of that autocorrelation.
    covariance_method : str
        How ``X_covariance`` and ``Z_covariance`` were obtained: ``"information"``
        (independent stations: the inverse information matrix of the noise model,
        widened for estimated noise levels), ``"autocorrelation"`` (stations in
        sequence with correlated loop errors: a sandwich with the scores'
        autocorrelation) or ``"block-dispersion"`` (at least 160 inliers in sequence,
        e.g. samples of continuous streams, whose loop errors are serially correlated or
        whose contiguous blocks disagree beyond the noise model: the information
        covariance scaled by that disagreement, extrapolated to the whole sequence;
        see docs/hand-eye.md).
    block_dispersion : ndarray, shape (3,)
        For ``"block-dispersion"``: the dispersion ratios φ_B of the sequence cut into
        4, 8 and 16 blocks (≈ 1 for independent stations); empty otherwise.
    messages : tuple of str
        The plain-words degeneracy messages (also issued as
        :class:`~dualkin.errors.DegenerateMotionWarning`).

    Examples
    --------
    >>> import dualkin as dk
    >>> rng = np.random.default_rng(1)
    >>> X = dk.Displacement.exp(dk.DualVector([0.1, -0.2, 0.3], [0.02, 0.05, 0.1]))
    >>> Z = dk.Displacement.exp(dk.DualVector([0.0, 0.5, 0.1], [0.6, 0.1, -0.2]))
    >>> G = dk.Displacement.random(rng, (8,))               # gripper2base
    >>> C = X.inv() @ G.inv() @ Z                          # target2cam: G X C = Z
    >>> res = dk.calibrate_hand_eye(G, C)
    >>> bool(res.X.allclose(X, atol=1e-9)), bool(res.Z.allclose(Z, atol=1e-9))
    (True, True)
    >>> res.degenerate, res.unobservable.shape
    (False, (0, 6))
    """

    X: Displacement
    Z: Displacement
    X_covariance: np.ndarray
    Z_covariance: np.ndarray
    covariance: np.ndarray
    rotation_residuals: np.ndarray
    translation_residuals: np.ndarray
    station_chi2: np.ndarray
    inliers: np.ndarray
    degenerate: bool
    unobservable: np.ndarray
    rotation_sigma: np.ndarray
    translation_sigma: np.ndarray
    noise_estimated: tuple[bool, bool]
    dof: float
    setup: str
    method: str
    iterations: int
    effective_stations: float = 0.0
    correlation_lag: int = 0
    messages: tuple[str, ...] = ()
    covariance_method: str = "information"
    block_dispersion: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        freeze(self)

    @property
    def n_stations(self) -> int:
        """Number of stations given (inliers and outliers)."""
        return int(self.inliers.size)

    def bounds(self, which: Literal["X", "Z"] = "X", level: float = 0.95
               ) -> tuple[np.ndarray, np.ndarray]:
        """Per-axis half-widths of the ``level`` confidence intervals of X (or Z).

        Returns
        -------
        rotation : ndarray, shape (3,)
            Half-widths (rad) of the rotation error about the parent frame's axes
            (the components of ξ.real).
        translation : ndarray, shape (3,)
            Half-widths (length) of the error of the translation vector.

        Examples
        --------
        >>> import dualkin as dk
        >>> rng = np.random.default_rng(1)
        >>> X = dk.Displacement.exp(dk.DualVector([0.1, -0.2, 0.3], [0.02, 0.05, 0.1]))
        >>> G = dk.Displacement.random(rng, (8,))
        >>> noise = dk.Displacement.exp(dk.DualVector(rng.normal(0, 1e-3, (8, 3)),
        ...                                           rng.normal(0, 1e-3, (8, 3))))
        >>> C = X.inv() @ G.inv() @ noise                  # target at the base origin
        >>> rot, trans = dk.calibrate_hand_eye(G, C, rotation_sigma=1e-3,
        ...                                    translation_sigma=1e-3).bounds()
        >>> rot.shape, bool(np.all(rot > 0)), bool(np.all(trans > 0))
        ((3,), True, True)
        """
        if which not in ("X", "Z"):
            raise ValueError(f"bounds: which must be 'X' or 'Z', got {which!r}")
        if not 0 < level < 1:
            raise ValueError(f"bounds: level must be in (0, 1), got {level}")
        from statistics import NormalDist

        z = NormalDist().inv_cdf(0.5 + level / 2)
        C = self.X_covariance if which == "X" else self.Z_covariance
        T = self.X if which == "X" else self.Z
        Ct = _translation_cov(C, np.asarray(T.translation))
        rot = z * np.sqrt(np.clip(np.diag(C)[:3], 0.0, None))
        trans = z * np.sqrt(np.clip(np.diag(Ct), 0.0, None))
        return rot, trans

    def summary(self, unit: str = "", *, spell: Callable[[Hint], str] | None = None) -> str:
        """A plain-text report: X and Z with 95 % bounds, residuals, inliers, degeneracy.

        Parameters
        ----------
        unit : str
            Name of the length unit, for the text only (e.g. ``"mm"``).
        spell : callable, optional
            How the messages write the parameters they name (a :class:`dualkin._hints.Hint`
            to words); default the library's keywords (``robust=True``).  The command
            line gives its options.

        Examples
        --------
        >>> import dualkin as dk
        >>> rng = np.random.default_rng(1)
        >>> X = dk.Displacement.exp(dk.DualVector([0.1, -0.2, 0.3], [0.02, 0.05, 0.1]))
        >>> G = dk.Displacement.random(rng, (8,))
        >>> print(dk.calibrate_hand_eye(G, X.inv() @ G.inv()).summary("m").splitlines()[0])
        hand-eye calibration (eye-in-hand): 8 stations, 8 inliers
        """
        u = f" {unit}" if unit else ""
        names = (("X", "camera in gripper (cam2gripper)", "Z", "target in base (target2base)")
                 if self.setup == "eye-in-hand" else
                 ("X", "camera in base (cam2base)", "Z", "target in gripper (target2gripper)"))
        lines = [f"hand-eye calibration ({self.setup}): {self.n_stations} stations, "
                 f"{int(self.inliers.sum())} inliers"]
        for key, desc in (("X", names[1]), ("Z", names[3])):
            T = self.X if key == "X" else self.Z
            rot, trans = self.bounds("X" if key == "X" else "Z")
            q, t = T.as_quaternion_translation()
            ang = np.degrees(_so3.log_rotation(np.asarray(T.rotation))[1])
            axis = _so3.log_rotation(np.asarray(T.rotation))[0]
            lines.append(f"{key} = {desc}:")
            lines.append(f"  translation     {_fmt(t, 5)}{u}  ± {_fmt(trans, 5)}{u} (95 %)")
            if self.degenerate and np.any(self.unobservable[:, 3:]):
                lines.append("                  (along the directions that the motions do not "
                             "determine it is set by convention, with no bound: see below)")
            ax = "—" if not np.all(np.isfinite(axis)) else _fmt(axis, 4)
            lines.append(f"  rotation        {float(ang):.4f} deg about {ax}  "
                         f"± {_fmt(np.degrees(rot), 4)} deg (95 %, about the axes)")
            lines.append(f"  quaternion      (w, x, y, z) = {_fmt(q, 6)}")
        inl = self.inliers
        rr = np.degrees(self.rotation_residuals[inl])
        tr = self.translation_residuals[inl]
        lines.append("loop residuals of the inliers:")
        lines.append(f"  rotation        RMS {np.sqrt(np.mean(rr ** 2)):.4f} deg, "
                     f"median {np.median(rr):.4f}, max {np.max(rr):.4f}")
        lines.append(f"  translation     RMS {np.sqrt(np.mean(tr ** 2)):.5g}{u}, "
                     f"median {np.median(tr):.5g}, max {np.max(tr):.5g}")
        how = {(True, True): "estimated", (False, False): "given",
               (True, False): "rotation estimated, translation given",
               (False, True): "rotation given, translation estimated"}[self.noise_estimated]
        sr = np.degrees(self.rotation_sigma)
        ts = self.translation_sigma
        if self.noise_estimated[1]:  # one level for both: the loops cannot tell them apart
            tr_text = f"translation {ts[0]:.4g}{u} (robot and camera alike: one level)"
        else:
            tr_text = f"translation robot {ts[0]:.4g} / camera {ts[1]:.4g}{u}"
        lines.append(f"noise per axis ({how}): rotation robot {sr[0]:.4f} / camera "
                     f"{sr[1]:.4f} deg, {tr_text}")
        if self.covariance_method == "block-dispersion":
            ph = ", ".join(f"{float(v):.3g}" for v in self.block_dispersion)
            lines.append(f"loop errors are correlated along the station sequence (over "
                         f"{self.correlation_lag} stations) and do not average out: blocks of "
                         f"the sequence disagree {ph} times more than the noise model says "
                         f"(4, 8, 16 blocks); the bounds use that dispersion, extrapolated to "
                         f"the whole sequence (covariance: block-dispersion), worth about "
                         f"{self.effective_stations:.0f} independent stations")
        elif self.correlation_lag:
            lines.append(f"loop errors are correlated along the station sequence (over "
                         f"{self.correlation_lag} stations): the bounds use that correlation "
                         f"(covariance: autocorrelation), worth about "
                         f"{self.effective_stations:.0f} independent stations")
        if not inl.all():
            out = np.flatnonzero(~inl)
            shown = ", ".join(str(int(i)) for i in out[:20]) + (" …" if len(out) > 20 else "")
            lines.append(f"outliers ({len(out)}): stations {shown}")
        loops = [m for m in self.messages if m.startswith("the station loops do not close")]
        others = [m for m in self.messages if m not in loops]
        if self.degenerate:
            lines.append("degenerate motions:")
            lines.extend(f"  {spelled(m, spell)}" for m in others)
        else:
            lines.append("motions: every direction of X and Z is determined")
        lines.extend(f"loops: {spelled(m, spell)}" for m in loops)
        return "\n".join(lines)

    def __repr__(self) -> str:
        _, t = self.X.as_quaternion_translation()
        return (f"HandEyeResult(setup={self.setup!r}, stations={self.n_stations}, "
                f"inliers={int(self.inliers.sum())}, X translation={_fmt(t, 4)}, "
                f"degenerate={self.degenerate})")
