"""The public hand-eye solvers: :func:`calibrate_hand_eye`, :func:`solve_ax_xb`,
:func:`solve_ax_zb`."""

from __future__ import annotations

import warnings
from typing import Any, Literal

import numpy as np

from ... import _se3
from ..._hints import Hinted
from ...errors import DegenerateMotionWarning, LoopClosureWarning
from ...kinematics.displacement import Displacement
from .closed_form import _dual_polar_axxb, _solve_lines
from .degeneracy import _unobservable_rows
from .diagnosis import _loop_closure
from .inputs import _as_rt, _require_count, _require_motion
from .model import _identity_maps, _inversion_map, _loop, _noise_setup, _Problem
from .result import HandEyeResult
from .run import _LINES_NOTE, _run

Setup = Literal["eye-in-hand", "eye-to-hand"]


def calibrate_hand_eye(robot: Any, camera: Any, *, setup: Setup = "eye-in-hand",
                       robust: bool = False, rotation_sigma: Any = None,
                       translation_sigma: Any = None,
                       method: Literal["ml", "dual-tensor"] = "ml",
                       _check_loops: bool = True) -> HandEyeResult:
    """Hand-eye calibration from robot and camera poses at N stations.

    Parameters
    ----------
    robot : Displacement, batch shape (N,), or array_like, shape (N, 4, 4)
        The gripper's pose in the robot base frame at each station (OpenCV's
        gripper2base: it maps gripper coordinates to base coordinates).
    camera : Displacement, batch shape (N,), or array_like, shape (N, 4, 4)
        The calibration target's pose in the camera frame (target2cam), same
        stations, same length unit (any unit).
    setup : {"eye-in-hand", "eye-to-hand"}
        ``"eye-in-hand"`` (camera on the gripper): ``res.X`` = cam2gripper, ``res.Z``
        = target2base, and base←target = Gᵢ X Cᵢ.  ``"eye-to-hand"`` (camera fixed,
        target on the gripper): ``res.X`` = cam2base, ``res.Z`` = target2gripper,
        Gᵢ Z = X Cᵢ.
    robust : bool
        Find and leave out inconsistent stations (wrong camera poses, late robot
        poses, mis-detected targets): a screw-invariant screen, a least-median
        search and iterative trimming of the loop residuals; ``res.inliers`` says
        which stations were kept.
    rotation_sigma, translation_sigma : float or (float, float), optional
        Noise per axis of the rotations (rad) and translations (length unit) of
        the poses, one value for robot and camera alike or a (robot, camera) pair.
        Each one not given is estimated from the loop residuals (variance-component
        estimation with the degrees-of-freedom correction): the rotation noise of
        robot and camera separately (a robot rotation error swings the target about
        the gripper, a camera rotation error does not, so the loops tell them
        apart), the translation noise as one value for both (it enters the loops
        alike; the value is the root mean square of the two levels).
    method : {"ml", "dual-tensor"}
        ``"ml"`` (default, the most accurate): the closed form refined by maximum
        likelihood over the station loops, each loop weighted by its own
        covariance (rotation and translation noise of every pose, lever arms
        included).  ``"dual-tensor"``: the closed form alone (orthogonal dual tensor
        mapping the screw axes of the motion pairs; consecutive and half-way pairs).

    Returns
    -------
    HandEyeResult
        X and Z with their covariances (left perturbations, (ω, v) order),
        residuals, inliers, noise levels, degeneracy.

    Raises
    ------
    ValueError
        Wrong shapes, different numbers of stations, fewer than 3 stations, NaN
        poses, bad ``setup``/``method``/noise values.
    NotOrthogonalError
        A 4×4 input that is not a rigid displacement.
    DegenerateMotionError
        The robot poses are all the same (no motion): nothing can be determined.
    NotConvergedError
        The least-squares problem is numerically singular.

    Warns
    -----
    DegenerateMotionWarning
        When the motions do not determine some direction of X (e.g. planar motion:
        the translation along the common rotation axis), or only poorly; the
        message names the direction, the reason and the reference it is set to.

    Notes
    -----
    The noise model: every pose gets independent rotation noise R ← exp(w̃) R and
    translation noise t ← t + e (per axis σ).  Each station's loop residual is
    linearised in that noise, so its 6×6 covariance carries the lever arms (a
    robot rotation error moves the target by its distance from the gripper); the
    maximum-likelihood estimate minimises Σ rᵢᵀ Σᵢ⁻¹ rᵢ by Gauss–Newton on left
    perturbations of X and Z; the covariance is the inverse of the information
    matrix (the Cramér–Rao bound of this model at the estimate).  Cost is linear in
    N.  See docs/hand-eye.md.

    Examples
    --------
    >>> import dualkin as dk
    >>> rng = np.random.default_rng(0)
    >>> X = dk.Displacement.exp(dk.DualVector([0.2, 0.1, -0.3], [0.03, -0.02, 0.08]))
    >>> Z = dk.Displacement.exp(dk.DualVector([0.0, 0.0, 0.4], [0.7, 0.1, 0.0]))
    >>> G = dk.Displacement.random(rng, (10,))             # gripper2base
    >>> C = X.inv() @ G.inv() @ Z                          # target2cam
    >>> res = dk.calibrate_hand_eye(G.as_matrix(), C.as_matrix())
    >>> bool(res.X.allclose(X, atol=1e-9)), bool(res.Z.allclose(Z, atol=1e-9))
    (True, True)
    >>> res.X_covariance.shape, bool(res.inliers.all())
    ((6, 6), True)
    """
    if setup not in ("eye-in-hand", "eye-to-hand"):
        raise ValueError(f"calibrate_hand_eye: setup must be 'eye-in-hand' or 'eye-to-hand', "
                         f"got {setup!r}")
    RG, tG = _as_rt(robot, "calibrate_hand_eye: robot")
    RC, tC = _as_rt(camera, "calibrate_hand_eye: camera")
    if len(RG) != len(RC):
        raise ValueError(f"calibrate_hand_eye: robot has {len(RG)} stations but camera has "
                         f"{len(RC)}")
    if len(RG) < 3:
        raise ValueError(f"calibrate_hand_eye: need at least 3 stations, got {len(RG)}")
    _require_count(len(RG), "calibrate_hand_eye", "stations")
    _require_motion(RG, tG, "calibrate_hand_eye", "robot poses")
    var, estimate = _noise_setup(rotation_sigma, translation_sigma)
    n = len(RG)
    if setup == "eye-in-hand":
        p = _Problem(RG, tG, RC, tC, _identity_maps(n), _identity_maps(n))
        frame, origin = "gripper frame", "gripper origin"
    else:
        RGi, tGi = _se3.inverse(RG, tG)
        p = _Problem(RGi, tGi, RC, tC, _inversion_map(RG, tG), _identity_maps(n))
        frame, origin = "base frame", "base origin"
    out = _run(p, method=method, robust=robust, var=var, estimate=estimate, frame=frame,
               origin=origin, where="calibrate_hand_eye")
    fit = out.fit
    cov = out.cov
    r, _ = _loop(p, fit.RX, fit.tX, fit.RZ, fit.tZ)
    deg = out.deg
    rows = _unobservable_rows(deg)
    var_f = fit.var
    rot_res = np.sqrt(np.einsum("ni,ni->n", r[:, :3], r[:, :3]))
    tr_res = np.sqrt(np.einsum("ni,ni->n", r[:, 3:], r[:, 3:]))
    msgs = tuple(out.messages)
    note = (_loop_closure(calibrate_hand_eye, robot, camera, setup, robust, method, rot_res,
                          tr_res, tC, out.inliers, noise_given=not bool(np.all(estimate))) or ""
            ) if _check_loops else ""
    if note:  # under a wrong convention the noise looks huge and the motions small
        caveat = ("(the loops do not close, so this may only be an effect of a wrong pose "
                  "convention or of wrong noise levels) ")
        msgs = tuple(caveat + m for m in msgs)
    for category, text in out.said:
        if note and issubclass(category, DegenerateMotionWarning):
            text = "calibrate_hand_eye: " + caveat + text.removeprefix("calibrate_hand_eye: ")
        warnings.warn(text, category, stacklevel=2)
    if note:
        warnings.warn(Hinted("calibrate_hand_eye: ", note), LoopClosureWarning, stacklevel=2)
        msgs = (*msgs, note)
    return HandEyeResult(
        X=Displacement._new(np.ascontiguousarray(fit.RX), np.ascontiguousarray(fit.tX)),
        Z=Displacement._new(np.ascontiguousarray(fit.RZ), np.ascontiguousarray(fit.tZ)),
        X_covariance=cov[:6, :6].copy(),
        Z_covariance=cov[6:, 6:].copy(),
        covariance=cov,
        rotation_residuals=rot_res,
        translation_residuals=tr_res,
        station_chi2=fit.chi2,
        inliers=out.inliers,
        degenerate=bool(len(rows)),
        unobservable=rows,
        rotation_sigma=np.sqrt(var_f[[0, 2]]),
        translation_sigma=np.sqrt(var_f[[1, 3]]),
        noise_estimated=(bool(estimate[0]), bool(estimate[2])),
        dof=fit.redundancy,
        setup=setup,
        method=method,
        iterations=fit.iterations,
        effective_stations=float(out.inliers.sum() / (fit.serial[1] if fit.serial else 1.0)),
        correlation_lag=int(fit.serial[0]) if fit.serial else 0,
        messages=msgs,
        covariance_method=("block-dispersion" if fit.blocks is not None else
                           "autocorrelation" if fit.serial else "information"),
        block_dispersion=(np.array(fit.blocks[0], dtype=np.float64) if fit.blocks is not None
                          else np.zeros(0)),
    )


def solve_ax_xb(A: Any, B: Any, *, method: Literal["ml", "dual-tensor", "lines"] = "ml",
                rotation_sigma: Any = None, translation_sigma: Any = None) -> Displacement:
    """X with Aₖ X = X Bₖ for relative motions (Aₖ, Bₖ), k = 1 … K.

    Parameters
    ----------
    A, B : Displacement, batch shape (K,), or array_like, shape (K, 4, 4)
        Corresponding relative motions (e.g. Aₖ = Gⱼ⁻¹Gᵢ of a gripper and
        Bₖ = CⱼCᵢ⁻¹ of a camera), K ≥ 2 with non-parallel rotation axes.
    method : {"ml", "dual-tensor", "lines"}
        ``"dual-tensor"``: the closed form — the screw vectors ψ = α u = ω + ε v
        (labelled screw axes) satisfy ψ_A = X ψ_B, so X is the orthogonal factor of
        the dual polar decomposition of M = Σ ψ_A ⊗ ψ_B = X S: Re X = the polar
        factor of Re M, and the translation from the skew part of (Re X)ᵀ Du M.
        ``"lines"``: the unit screw axes of A and B as lines through
        :func:`~dualkin.displacement_from_lines` (weights sin²(α/2)); pure
        translations are left out.  ``"ml"`` (default): the closed form refined by
        Gauss–Newton on the residuals log(Aₖ X Bₖ⁻¹ X⁻¹), each weighted by its
        covariance under rotation and translation noise on every Aₖ and Bₖ
        (estimated unless given, as in :func:`calibrate_hand_eye`).
    rotation_sigma, translation_sigma : float or (float, float), optional
        Noise of the motions (A, B) for ``"ml"``.

    Returns
    -------
    Displacement, batch shape ()

    Warns
    -----
    DegenerateMotionWarning
        With every method (one degeneracy analysis): all rotation axes of A parallel
        (the translation of X along them is then set to 0, and a closed form takes the
        rotation about them from the translations; ``"lines"``, which needs two
        non-parallel axes, then gives the dual-tensor closed form's X and says so), or X
        only poorly determined.

    Examples
    --------
    >>> import dualkin as dk
    >>> X = dk.Displacement.exp(dk.DualVector([0.3, -0.1, 0.2], [0.1, 0.0, -0.05]))
    >>> A = dk.Displacement.random(np.random.default_rng(3), (6,))
    >>> B = X.inv() @ A @ X
    >>> bool(dk.solve_ax_xb(A, B).allclose(X, atol=1e-9))
    True
    >>> bool(dk.solve_ax_xb(A, B, method="lines").allclose(X, atol=1e-9))
    True
    """
    RA, tA = _as_rt(A, "solve_ax_xb: A")
    RB, tB = _as_rt(B, "solve_ax_xb: B")
    if len(RA) != len(RB):
        raise ValueError(f"solve_ax_xb: A has {len(RA)} motions but B has {len(RB)}")
    if len(RA) < 2:
        raise ValueError(f"solve_ax_xb: need at least 2 motions, got {len(RA)}")
    _require_count(len(RA), "solve_ax_xb", "motions")
    _require_motion(RA, tA, "solve_ax_xb", "motions A", from_identity=True)
    if method not in ("ml", "dual-tensor", "lines"):
        raise ValueError(f"solve_ax_xb: method must be 'ml', 'dual-tensor' or 'lines', "
                         f"got {method!r}")
    var, estimate = _noise_setup(rotation_sigma, translation_sigma)

    def closed_form(planar: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, str]:
        RX, tX, how = _dual_polar_axxb(RA, tA, RB, tB, planar=planar)
        return RX, tX, RX, tX, how

    start = closed_form(False)
    notes: tuple[str, ...] = ()
    if method == "lines":
        lines = _solve_lines(RA, tA, RB, tB)
        if lines is None:
            notes = (_LINES_NOTE,)
        else:
            start = (*lines, *lines, "lines")
    RBi, tBi = _se3.inverse(RB, tB)
    p = _Problem(RA, tA, RBi, tBi, _identity_maps(len(RA)), _inversion_map(RB, tB), tied=True)
    out = _run(p, method=method, robust=False, var=var, estimate=estimate,
               frame="frame of A", origin="origin of A's frame", where="solve_ax_xb",
               start=start, closed_form=closed_form, notes=notes)
    for category, text in out.said:
        warnings.warn(text, category, stacklevel=2)
    fit = out.fit
    return Displacement._new(np.ascontiguousarray(fit.RX), np.ascontiguousarray(fit.tX))


def solve_ax_zb(A: Any, B: Any, *, method: Literal["ml", "dual-tensor"] = "ml",
                rotation_sigma: Any = None, translation_sigma: Any = None
                ) -> tuple[Displacement, Displacement]:
    """X and Z with Aᵢ X = Z Bᵢ, i = 1 … N (robot–world / hand–eye form).

    Parameters
    ----------
    A, B : Displacement, batch shape (N,), or array_like, shape (N, 4, 4)
        N ≥ 3 corresponding poses.  Eye-in-hand calibration is Aᵢ = Gᵢ
        (gripper2base) and Bᵢ = Cᵢ⁻¹ (cam2target): then X = cam2gripper and Z =
        target2base.
    method : {"ml", "dual-tensor"}
        As in :func:`calibrate_hand_eye` (noise on every Aᵢ and Bᵢ).
    rotation_sigma, translation_sigma : float or (float, float), optional
        Noise of (A, B) for ``"ml"``; estimated when not given.

    Returns
    -------
    (X, Z) : tuple of Displacement, batch shape ()

    Examples
    --------
    >>> import dualkin as dk
    >>> rng = np.random.default_rng(2)
    >>> X = dk.Displacement.exp(dk.DualVector([0.3, -0.1, 0.2], [0.1, 0.0, -0.05]))
    >>> Z = dk.Displacement.exp(dk.DualVector([-0.2, 0.4, 0.1], [1.0, 0.5, 0.2]))
    >>> A = dk.Displacement.random(rng, (6,))
    >>> B = Z.inv() @ A @ X
    >>> Xh, Zh = dk.solve_ax_zb(A, B)
    >>> bool(Xh.allclose(X, atol=1e-9)), bool(Zh.allclose(Z, atol=1e-9))
    (True, True)
    """
    RA, tA = _as_rt(A, "solve_ax_zb: A")
    RB, tB = _as_rt(B, "solve_ax_zb: B")
    if len(RA) != len(RB):
        raise ValueError(f"solve_ax_zb: A has {len(RA)} poses but B has {len(RB)}")
    if len(RA) < 3:
        raise ValueError(f"solve_ax_zb: need at least 3 poses, got {len(RA)}")
    _require_count(len(RA), "solve_ax_zb", "poses")
    _require_motion(RA, tA, "solve_ax_zb", "poses A")
    var, estimate = _noise_setup(rotation_sigma, translation_sigma)
    RBi, tBi = _se3.inverse(RB, tB)
    p = _Problem(RA, tA, RBi, tBi, _identity_maps(len(RA)), _inversion_map(RB, tB))
    out = _run(p, method=method, robust=False, var=var, estimate=estimate,
               frame="frame of A's moving body", origin="origin of A's moving frame",
               where="solve_ax_zb")
    for category, text in out.said:
        warnings.warn(text, category, stacklevel=2)
    fit = out.fit
    return (Displacement._new(np.ascontiguousarray(fit.RX), np.ascontiguousarray(fit.tX)),
            Displacement._new(np.ascontiguousarray(fit.RZ), np.ascontiguousarray(fit.tZ)))
