"""calibrate_chain: the joint lines, base and tool of a serial chain from measured poses or points.

Gauss–Newton on the error model of :mod:`.model`, weighted by the measurement noise
(given, or estimated by variance components), with a minimum-norm step in scaled
coordinates.  The base is never separable from a common motion of every joint line and the
tool; dualkin fixes this gauge the way robot models are written: the first joint's line
keeps its nominal place in the robot's base frame (it defines that frame) and the base pose
absorbs the rest (the rotation about and the slide along that line, which are the first
joint's offset and its position along its axis).
"""

from __future__ import annotations

import warnings
from typing import Any, Literal

import numpy as np

from ... import _kernels as K
from ... import _se3
from ...algebra.vector import DualVector
from ...errors import DataWarning, DegenerateMotionWarning, NotConvergedError
from ...kinematics.displacement import Displacement
from .model import (
    State,
    _stack_blocks,
    adjoint,
    commuting_complements,
    point_rows,
    pose_effects,
    products,
)
from .result import ChainCalibration, Identifiability, observability

Kind = Literal["pose", "position", "camera"]

#: Relative singular value below which a combination of parameters is not determined
#: by the stations (in the noise-weighted, scaled identification Jacobian).
IDENTIFIABILITY_RCOND = 1e-8
#: Cost of the base in the minimum-norm gauge (a base change costs 1/BASE_GAUGE² of a joint
#: or tool change of the same size, so the base absorbs the common motion).
BASE_GAUGE = 1e3
#: χ² quantile (99.9 %) per residual dimension used by ``robust=True``.
_CHI2_999 = {3: 16.266, 6: 22.458}


def _as_poses(x: Any, where: str) -> Displacement:
    if isinstance(x, Displacement):
        return x
    a = np.asarray(x, dtype=float)
    if a.ndim < 2 or a.shape[-2:] != (4, 4):
        raise ValueError(f"{where}: expected a Displacement or (N, 4, 4) poses, got shape "
                         f"{a.shape}")
    return Displacement.from_matrix(a)


def _residuals(state: State, q: np.ndarray, meas: Any, kind: str, model: str,
               kinds: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Residuals (N, d) and their Jacobian (N, d, P) against the full parameter blocks."""
    point = kind == "position"
    joints, base, tool, T, BP = pose_effects(state, q, model, kinds, point)
    if point:
        assert state.x is not None
        p = BP.apply(state.x)
        r = meas - p
        rows = point_rows(p)  # dp/dδ; the base block is rows itself (rows @ I)
        return r, -_stack_blocks(rows @ joints, rows, tool)
    if kind == "camera":  # measured C = T⁻¹: δ_C = −Ad_C δ_T
        C = T.inv()
        AdC = adjoint(C.rotation, C.translation)
        joints, base, tool = -(AdC @ joints), -(AdC @ base), -(AdC @ tool)
        pred = C
    else:
        pred = T
    rot = np.ascontiguousarray((meas @ pred.inv()).rotation)
    w = _se3.log_rotation_flat(rot)[0]
    r = np.concatenate([w, meas.translation - pred.translation], axis=-1)
    t = pred.translation
    rows = np.zeros(t.shape[:-1] + (6, 6))
    rows[..., :3, :3] = np.eye(3)
    rows[..., 3:, :3] = -K.skew(t)
    rows[..., 3:, 3:] = np.eye(3)
    return r, -_stack_blocks(rows @ joints, rows @ base, rows @ tool)


def _check_joint_values(robot: Any, qa: np.ndarray) -> None:
    """A DataWarning when recorded joint values lie far outside the joint limits (beyond
    the tolerance of a recording), saying so in degrees too when the values look like
    degrees: a robot's controller logs that IK and the URDF's radians would not."""
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    slack = np.where(np.array([k == "prismatic" for k in robot.kinds]), 1e-3, 0.02)
    out = (qa < lo - slack) | (qa > hi + slack)
    if not out.any():
        return
    st, j = (int(i) for i in np.argwhere(out)[0])
    revolute = robot.kinds[j] != "prismatic"
    # degrees: the column would lie within the limits in radians, and most of it is out
    # (one wild value in a column of radians is not a unit)
    col, as_rad = qa[:, j], np.radians(qa[:, j])
    degrees = revolute and bool(np.max(np.abs(col)) > 2 * np.pi) and bool(
        np.all((as_rad >= lo[j] - slack[j]) & (as_rad <= hi[j] + slack[j]))) and bool(
        2 * np.count_nonzero(out[:, j]) >= len(col))
    warnings.warn(DataWarning(
        f"calibrate_chain: {int(out.sum())} joint value"
        f"{' lies' if out.sum() == 1 else 's lie'} outside the joint limits (the "
        f"first: station {st}, {robot.joint_names[j]} = {qa[st, j]:g} not in "
        f"[{lo[j]:g}, {hi[j]:g}])" + ("; are they in degrees? q is in radians"
                                       if degrees else "")), stacklevel=3)


def calibrate_chain(robot: Any, q: Any, measured: Any, *, kind: Kind = "pose",
                    tool: Any = None, base: Any = None, rotation_sigma: float | None = None,
                    translation_sigma: float | None = None, robust: bool = False,
                    model: Literal["lines", "twists"] = "lines",
                    setup: Literal["eye-in-hand"] = "eye-in-hand",
                    max_iterations: int = 60) -> ChainCalibration:
    """Identify a chain's joint lines, base and tool from measurements at N stations.

    Parameters
    ----------
    robot : Chain
        The nominal model (e.g. from its URDF).
    q : array_like, shape (N, dof)
        Joint positions at the stations (the encoders).
    measured : Displacement (N,), (N, 4, 4) or (N, 3)
        ``kind="pose"``: the tool's pose in the tracker frame; ``"position"``: the tracked
        point's position (N, 3); ``"camera"``: target2cam poses of a camera on the flange
        looking at a fixed target (``setup="eye-in-hand"``; OpenCV's and
        :func:`~dualkin.calibrate_hand_eye`'s convention).
    kind : {"pose", "position", "camera"}
    tool : Displacement, or (3,) for ``kind="position"``, optional
        The measured frame (or point) in the chain's last frame (its tip); default the tip
        itself.  With ``kind="camera"``, an initial cam2gripper (default: from
        :func:`~dualkin.calibrate_hand_eye` on the nominal kinematics).
    base : Displacement, optional
        The robot base's pose in the tracker frame when it is known (e.g. the identity
        when the tracker measures in the base frame): it is held fixed, and every joint
        line, the first one included, is identified in it.  None (default): the base is
        estimated too; then the first joint's line keeps its nominal place in the robot's
        base frame (it defines that frame) and the base absorbs its error.  For
        ``kind="camera"``: target2base, known.
    rotation_sigma, translation_sigma : float, optional
        Measurement noise per axis (rad; the length unit of the chain); estimated from
        the residuals when not given.  Noise model as calibrate_hand_eye's: R ← exp(w̃) R,
        t ← t + e (for positions: p ← p + e, ``translation_sigma``).
    robust : bool
        Leave out stations whose residual is beyond the 99.9 % χ² bound (wrong target,
        a bad tracker frame); ``res.inliers`` says which were kept.
    model : {"lines", "twists"}
        "lines" (default): each joint is a line (revolute) or a direction (prismatic)
        moved rigidly — 4 and 2 parameters, the identifiable ones of He et al. (2010).
        "twists": each joint's screw is free (6 parameters; also pitch and gain, which
        real joints do not have and which the data may not determine).
    setup : {"eye-in-hand"}
        With ``kind="camera"``.
    max_iterations : int

    Returns
    -------
    ChainCalibration

    Raises
    ------
    ValueError
        For inputs of the wrong shape or kind, non-finite values, fewer than 3 stations.
    NotConvergedError
        If Gauss–Newton does not converge.

    Warns
    -----
    DegenerateMotionWarning
        When the stations do not determine some combination of the parameters (a joint
        that does not move, too few or too similar stations, a tool point on the last
        joint's axis); ``res.identifiable`` says which, and :meth:`predict_error` is
        infinite where the prediction depends on them.

    Examples
    --------
    A planar 2R arm whose second joint is 2 mm off, measured at 12 stations:

    >>> import numpy as np, dualkin as dk
    >>> S = dk.DualVector([[0, 0, 1], [0, 0, 1]], [[0, 0, 0], [0, -1, 0]])
    >>> home = dk.Displacement.from_rotation_translation(np.eye(3), [2, 0, 0])
    >>> nominal = dk.Chain.from_screws(S, home)
    >>> true = dk.Chain.from_screws(dk.DualVector(S.real, [[0, 0, 0], [0, -1.002, 0]]), home)
    >>> q = np.random.default_rng(0).uniform(-1, 1, (12, 2))
    >>> cal = dk.calibrate_chain(nominal, q, true.fk(q), rotation_sigma=1e-6,
    ...                          translation_sigma=1e-6)
    >>> T = cal.base @ cal.chain.fk([0.3, -0.2])      # in the measurement frame
    >>> bool(np.allclose(T.as_matrix(), true.fk([0.3, -0.2]).as_matrix()))
    True
    >>> bool(np.allclose(cal.chain.screws.dual[1], [0.0, -1.002, 0.0]))   # joint 2, 2 mm off
    True
    """
    if kind not in ("pose", "position", "camera"):
        raise ValueError(f"calibrate_chain: kind must be 'pose', 'position' or 'camera', "
                         f"got {kind!r}")
    if model not in ("lines", "twists"):
        raise ValueError(f"calibrate_chain: model must be 'lines' or 'twists', got {model!r}")
    if setup != "eye-in-hand":
        raise ValueError("calibrate_chain: only setup='eye-in-hand' is supported with "
                         "kind='camera'")
    for attr in ("screws", "home", "dof", "kinds", "fk"):
        if not hasattr(robot, attr):
            raise TypeError(f"calibrate_chain: robot must be a dk.Chain, got "
                            f"{type(robot).__name__}")
    n = robot.dof
    qa = np.asarray(q, dtype=float)
    if qa.ndim != 2 or qa.shape[1] != n:
        raise ValueError(f"calibrate_chain: q must have shape (N, {n}), got {qa.shape}")
    if not np.all(np.isfinite(qa)):
        raise ValueError("calibrate_chain: q is not finite at station "
                         f"{int(np.flatnonzero(~np.isfinite(qa).all(axis=1))[0])}")
    N = qa.shape[0]
    if N < 3:
        raise ValueError(f"calibrate_chain: at least 3 stations are needed, got {N}")
    _check_joint_values(robot, qa)
    for name, sig in (("rotation_sigma", rotation_sigma), ("translation_sigma", translation_sigma)):
        if sig is not None and not (np.ndim(sig) == 0 and np.isfinite(sig) and sig > 0):
            raise ValueError(f"calibrate_chain: {name} must be a finite number > 0 (or None: "
                             f"estimated), got {sig!r}")
    kinds = tuple(robot.kinds)
    S0 = np.concatenate([robot.screws.real, robot.screws.dual], axis=1)
    if S0.shape[0] != n:
        raise ValueError("calibrate_chain: chains with mimic joints are not supported yet")
    M = robot.home
    point = kind == "position"
    base_fixed = base is not None
    meas: Any
    X_hint = None
    if point:
        if isinstance(measured, Displacement) or np.shape(measured)[-2:] == (4, 4):
            raise ValueError("calibrate_chain: kind='position' needs (N, 3) positions, got "
                             "poses: give their .translation (and the measured point as "
                             "tool=), or kind='pose'")
        meas = np.asarray(measured, dtype=float)
        if meas.shape != (N, 3):
            raise ValueError(f"calibrate_chain: kind='position' needs (N, 3) positions, got "
                             f"{meas.shape}")
        if not np.all(np.isfinite(meas)):
            raise ValueError("calibrate_chain: measured positions are not finite at station "
                             f"{int(np.flatnonzero(~np.isfinite(meas).all(axis=1))[0])}")
        p_t = np.zeros(3) if tool is None else np.asarray(tool, dtype=float).reshape(3)
        Tl = Displacement.from_rotation_translation(np.eye(3), p_t)
        x0 = M.apply(p_t)
        N0 = M
    else:
        meas = _as_poses(measured, "calibrate_chain: measured")
        if meas.shape != (N,):
            raise ValueError(f"calibrate_chain: {N} measured poses are needed, got batch "
                             f"shape {meas.shape}")
        bad = ~(np.isfinite(meas.rotation).all(axis=(1, 2)) &
                np.isfinite(meas.translation).all(axis=1))
        if np.any(bad):
            idx = np.flatnonzero(bad)
            raise ValueError(f"calibrate_chain: {idx.size} measured pose(s) are not finite "
                             f"(station {int(idx[0])}" + (" …" if idx.size > 1 else "") +
                             "); drop those stations (and their rows of q) first")
        x0 = None
        p_t = None
        if kind == "camera":
            from ..handeye import calibrate_hand_eye

            G = robot.fk(qa)
            he = calibrate_hand_eye(G, meas, setup="eye-in-hand") if tool is None or \
                base is None else None
            X_hint = tool if tool is not None else he.X  # type: ignore[union-attr]
            Z = base if base is not None else he.Z  # type: ignore[union-attr]
            Tl = _as_poses(X_hint, "calibrate_chain: tool")
            base = _as_poses(Z, "calibrate_chain: base").inv()
        else:
            Tl = Displacement.identity() if tool is None else _as_poses(tool, "tool")
        N0 = M @ Tl
    P_n = products(S0, qa)[-1]
    if base is None:
        if point:
            from ..points import displacement_from_points

            B0 = displacement_from_points((P_n.apply(x0))[None], meas[None],
                                          on_invalid="raise")[0]
        else:
            B0 = (meas @ (P_n @ N0).inv()).mean(method="chordal")
    else:
        B0 = _as_poses(base, "calibrate_chain: base")
    state = State(S0.copy(), B0, N0, None if x0 is None else x0.copy(),
                  Displacement.identity((n,)))
    pts = meas if point else meas.translation
    L = float(np.sqrt(np.mean(np.sum((pts - pts.mean(axis=0)) ** 2, axis=1)))) or 1.0
    revolute = [k != "prismatic" for k in kinds]

    d = 3 if point else 6
    inliers = np.ones(N, dtype=bool)
    sig_r = rotation_sigma
    sig_t = translation_sigma
    est_r, est_t = 1e-3, 1e-3 * L
    # the basis, residuals and Jacobian at the current state
    cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
    for _outer in range(6 if (sig_r is None or sig_t is None or robust) else 1):
        sr = sig_r if sig_r is not None else est_r
        st = sig_t if sig_t is not None else est_t
        state, cache, it = _gauss_newton(state, qa, meas, kind, model, kinds, revolute, L,
                                         sr, st, inliers, max_iterations, base_fixed, cache)
        basis, r, J = cache
        rr = r[inliers]
        if point:
            red_t = float(rr.size - _rank_used(J, basis, inliers, sr, st, L, point))
            est_t = float(np.sqrt(np.sum(rr**2) / max(red_t, 1)))
            est_r, red_r = 0.0, np.inf
        else:
            est_r, est_t, red_r, red_t = _variance_components(r, J, basis, inliers, sr, st, L)
        if robust:
            w = np.array([1 / sr**2] * 3 + [1 / st**2] * 3)[:d] if not point else \
                np.full(3, 1 / st**2)
            d2 = np.sum(r**2 * w, axis=1)
            scale = max(float(np.median(d2[inliers])) / (d - 2 / 3), 1.0) if \
                (sig_r is None or sig_t is None) else 1.0
            keep = d2 <= _CHI2_999[d] * scale
            if keep.sum() < max(3, N // 2):
                keep = d2 <= np.sort(d2)[max(3, N // 2) - 1]
            if np.array_equal(keep, inliers) and _outer > 0:
                break
            inliers = keep
        elif _outer > 0 and (sig_r is not None or abs(est_r - sr) <= 1e-3 * sr) and \
                (sig_t is not None or abs(est_t - st) <= 1e-3 * st):
            break
    sr = sig_r if sig_r is not None else (est_r if not point else 0.0)
    st = sig_t if sig_t is not None else est_t
    # estimated levels: the covariance widened so that 95 % regions keep their coverage, each
    # level by its own group's redundancy (on the safe side: xArm7, 8 poses, 99 % instead
    # of 84 %; by the total redundancy it was 90 %)
    widen = (1.0 if sig_r is not None or point else _f_ratio_3(red_r),
             1.0 if sig_t is not None else _f_ratio_3(red_t))
    assert cache is not None
    basis, r, J = cache
    if kind != "camera":
        far = _far_from_nominal(S0, state, revolute, robot.joint_names, M, x0, N0)
        if far:
            warnings.warn(DataWarning(far), stacklevel=2)
    return _result(robot, state, qa, r, J, basis, inliers, sr, st, L, kind, model, kinds,
                   revolute, Tl, p_t, M, N0, B0, meas, it, base_fixed, widen)


#: A calibrated joint line (or tool) farther than this fraction of the nominal arm's size
#: from its nominal place, or turned by more than FAR_ANGLE, is said: kinematic errors of
#: real arms are millimetres and tenths of a degree, while measurements in another length
#: unit (mm against a URDF in metres) fit exactly — the lines model places every line
#: anywhere, so a 1000× larger arm closes the residuals to rounding.
FAR_FRACTION = 0.1
FAR_ANGLE = float(np.radians(5.0))


def _far_from_nominal(S0: np.ndarray, state: State, revolute: list[bool],
                      names: Any, M: Displacement, x0: np.ndarray | None,
                      N0: Displacement) -> str:
    """A note when the identified lines or tool are far from the nominal model's."""
    w0, v0, w1, v1 = S0[:, :3], S0[:, 3:], state.S[:, :3], state.S[:, 3:]
    n0, n1 = np.linalg.norm(w0, axis=1), np.linalg.norm(w1, axis=1)
    rev = np.asarray(revolute) & (n0 > 0) & (n1 > 0)
    u0 = np.where(rev[:, None], w0 / np.where(n0 > 0, n0, 1)[:, None], v0)
    u1 = np.where(rev[:, None], w1 / np.where(n1 > 0, n1, 1)[:, None], v1)
    u0 /= np.linalg.norm(u0, axis=1, keepdims=True)
    u1 /= np.linalg.norm(u1, axis=1, keepdims=True)
    ang = np.arccos(np.clip(np.sum(u0 * u1, axis=1), -1.0, 1.0))
    f0 = np.cross(u0, v0 / np.where(n0 > 0, n0, 1)[:, None])  # the feet of the lines
    f1 = np.cross(u1, v1 / np.where(n1 > 0, n1, 1)[:, None])
    d = f0 - f1
    dist = np.where(rev, np.linalg.norm(d - np.sum(d * u1, axis=1)[:, None] * u1, axis=1), 0.0)
    tool0 = x0 if x0 is not None else N0.translation
    tool1 = state.x if state.x is not None else state.N.translation
    size = max(float(np.max(np.linalg.norm(f0[rev], axis=1), initial=0.0)),
               float(np.linalg.norm(M.translation)), float(np.linalg.norm(tool0)))
    if not size > 0:
        return ""
    moved = float(np.linalg.norm(np.asarray(tool1) - np.asarray(tool0)))
    said = [f"joint {names[j]}'s line by {dist[j]:.3g} (length unit) and "
            f"{np.degrees(ang[j]):.3g} deg" for j in range(len(ang))
            if dist[j] > FAR_FRACTION * size or ang[j] > FAR_ANGLE]
    if moved > FAR_FRACTION * size:
        said.append(f"the measured frame's origin by {moved:.3g}")
    if not said:
        return ""
    shown = "; ".join(said[:3]) + (f"; and {len(said) - 3} more" if len(said) > 3 else "")
    return (f"calibrate_chain: the calibrated model is far from the nominal one ({shown}; "
            f"the nominal arm spans {size:.3g}): real kinematic errors are millimetres and "
            "tenths of a degree. Check that the measurements are in the chain's length unit "
            "(a URDF's is metres), q in radians and in the chain's joint order, and the tool")


# No call below hands BLAS or LAPACK a matrix with the stations' rows: OpenBLAS splits such
# calls over threads (its thresholds are ~1e4 elements for a matrix-vector product, ~3e5
# multiply-adds for a matrix product), and on a busy machine the spinning threads made one
# calibration 5-50x slower in CPU time (a 36 x 36 eigh alone: 0.1 ms to 50 ms).  Products
# over the rows are einsums (numpy's own loops) or stacks of per-station products; the
# factorisations are of small m x m matrices only.

def _svd(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(s, Vᵀ) of a tall matrix A: the SVD of its R factor, from QR factors of blocks of rows
    (TSQR: each block's R, stacked, has the same R as A)."""
    rows = max(2 * A.shape[1], 8)
    while A.shape[0] > rows:
        A = np.concatenate([np.linalg.qr(A[i:i + rows], mode="r")
                            for i in range(0, A.shape[0], rows)])
    _, s, Vt = np.linalg.svd(np.linalg.qr(A, mode="r"))
    if s.size < Vt.shape[0]:  # fewer rows than unknowns: the rest are singular values 0
        s = np.concatenate([s, np.zeros(Vt.shape[0] - s.size)])
    return s, Vt


#: Multiply-adds per matrix product in :func:`_gram` (OpenBLAS threads above 4 × 65536).
_GEMM_BUDGET = 65536


def _gram(A: np.ndarray) -> np.ndarray:
    """AᵀA as a sum over blocks of rows, each product below OpenBLAS's threading threshold."""
    m = A.shape[1]
    rows = max(1, _GEMM_BUDGET // max(m * m, 1))
    M = A[:rows].T @ A[:rows]
    for i in range(rows, A.shape[0], rows):
        M += A[i:i + rows].T @ A[i:i + rows]
    return M


def _normal_eig(A: np.ndarray, rcond: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """(s, V) of the combinations of A above ``rcond`` (relative singular value), from the
    eigen-decomposition of AᵀA (its SVD: AᵀA is symmetric positive semi-definite)."""
    _, lam, Vt = np.linalg.svd(_gram(A))
    keep = lam > (rcond**2) * max(float(lam[0]), np.finfo(float).tiny)
    return np.sqrt(lam[keep]), Vt[keep].T


def _normal_svd(A: np.ndarray, rcond: float = 1e-6) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(U, s, V) of the combinations of A above ``rcond`` (relative singular value), from the
    eigen-decomposition of AᵀA: enough for Gauss–Newton steps and leverages, and far
    cheaper than any LAPACK factorisation of the tall A on a busy machine.  The rank and the
    covariance of the result come from the accurate :func:`_svd`."""
    s, V = _normal_eig(A, rcond)
    U = np.einsum("ki,ij->kj", A, V) / s
    return U, s, V


def _design(J: np.ndarray, inliers: np.ndarray, w: np.ndarray, basis: np.ndarray
            ) -> np.ndarray:
    """The weighted identification Jacobian (rows, m) in basis coordinates."""
    return np.matmul(J[inliers] * w[:, None], basis).reshape(-1, basis.shape[1])


def _weights(sr: float, st: float, point: bool) -> np.ndarray:
    if point:
        return np.full(3, 1.0 / st)
    return np.array([1 / sr] * 3 + [1 / st] * 3)


def _basis(state: State, model: str, revolute: list[bool], L: float, point: bool,
           base_fixed: bool = False) -> np.ndarray:
    """Columns: allowed perturbations in the full blocks (joints 6n, base 6, tool 6 or 3),
    scaled (v by L, the base by BASE_GAUGE)."""
    n = state.S.shape[0]
    scale6 = np.array([1, 1, 1, L, L, L], dtype=float)
    size = 6 * n + 6 + (3 if point else 6)
    if model == "lines":
        # the first joint's line defines the base frame unless the base is known: then the
        # base absorbs it
        first = commuting_complements(state.S[:1], revolute[:1], L) if base_fixed else \
            [np.empty((6, 0))]
        Z = first + commuting_complements(state.S[1:], revolute[1:], L)
        Z = [z * scale6[:, None] for z in Z]
    else:
        Z = [np.diag(scale6)] * n
    nb = 0 if base_fixed else 6
    m = sum(z.shape[1] for z in Z) + nb + (3 if point else 6)
    out = np.zeros((size, m))
    c = 0
    for j, z in enumerate(Z):
        out[6 * j:6 * j + 6, c:c + z.shape[1]] = z
        c += z.shape[1]
    i = np.arange(nb)
    out[6 * n + i, c + i] = scale6[i] * BASE_GAUGE
    i = np.arange(3 if point else 6)
    out[6 * n + 6 + i, c + nb + i] = L if point else scale6[i]
    return out


def _apply(state: State, step: np.ndarray, model: str, point: bool) -> State:
    """The state moved by a step: S_j ← Ad(exp ηⱼ) S_j ("lines") or S_j + ηⱼ, B ← exp(β) B,
    N ← exp(τ) N (a point: x ← x + τ), every exponential in one batched call."""
    n = state.S.shape[0]
    lines = model == "lines"
    tw = step[:6 * n + 6] if lines else step[6 * n:6 * n + 6]
    if not point:
        tw = np.concatenate([tw, step[6 * n + 6:]])
    tw = tw.reshape(-1, 6)
    EQ, Er = _se3.exp(np.ascontiguousarray(tw[:, :3]), np.ascontiguousarray(tw[:, 3:]))
    k = n if lines else 0
    if lines:  # every joint line moved at once
        S = np.matmul(adjoint(EQ[:n], Er[:n]), state.S[:, :, None])[..., 0]
        G = Displacement._new(EQ[:n], Er[:n]) @ state.G
    else:
        S, G = state.S + step[:6 * n].reshape(n, 6), state.G

    def moved(i: int, D: Displacement) -> Displacement:
        Q, r = _se3.compose(EQ[i:i + 1], Er[i:i + 1], D.rotation.reshape(1, 3, 3),
                            D.translation.reshape(1, 3))
        return Displacement._new(Q[0], r[0])

    B = moved(k, state.B)
    if point:
        assert state.x is not None
        return State(S, B, state.N, state.x + step[6 * n + 6:], G)
    return State(S, B, moved(k + 1, state.N), None, G)


def _gauss_newton(state: State, q: np.ndarray, meas: Any, kind: str, model: str,
                  kinds: tuple[str, ...], revolute: list[bool], L: float, sr: float,
                  st: float, inliers: np.ndarray, max_iterations: int,
                  base_fixed: bool = False,
                  cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                  ) -> tuple[State, tuple[np.ndarray, np.ndarray, np.ndarray], int]:
    """Gauss–Newton from ``state``; returns the final state, (basis, r, J) there, and the
    iterations.  ``cache``: (basis, r, J) at ``state`` if already known."""
    point = kind == "position"
    w = _weights(sr, st, point)
    for it in range(1, max_iterations + 1):
        if cache is None:
            basis = _basis(state, model, revolute, L, point, base_fixed)
            r, J = _residuals(state, q, meas, kind, model, kinds)
        else:
            (basis, r, J), cache = cache, None
        A = _design(J, inliers, w, basis)
        b = (r[inliers] * w).reshape(-1)
        s, V = _normal_eig(A)
        proj = (np.einsum("ki,k->i", A, b) @ V) / s  # Uᵀb, U = A V / s
        dx = V @ (-proj / s)
        step = basis @ dx
        state = _apply(state, step, model, point)
        dec = float(np.linalg.norm(proj))
        if dec < 1e-10 * max(1.0, float(np.sqrt(b.size))) or np.max(np.abs(dx)) < 1e-13:
            return state, (_basis(state, model, revolute, L, point, base_fixed),
                           *_residuals(state, q, meas, kind, model, kinds)), it
    raise NotConvergedError(f"calibrate_chain: Gauss–Newton did not converge in "
                            f"{max_iterations} iterations")


def _rank_used(J: np.ndarray, basis: np.ndarray, inliers: np.ndarray, sr: float, st: float,
               L: float, point: bool) -> int:
    return int(_normal_eig(_design(J, inliers, _weights(sr, st, point), basis))[0].size)


def _f_ratio_3(nu: float) -> float:
    """3·F₃,ν(0.95) / χ²₃(0.95): how much larger the squared size of a 95 % region in 3
    dimensions (a predicted point) must be when the noise level behind it is estimated with
    ν degrees of freedom (to 0.03 % for ν ≥ 3; exact at ν = 1, 2, log-interpolated
    between; ν < 1, where nothing is left to estimate the noise from, counts as 1)."""
    if nu == np.inf:
        return 1.0
    if nu < 3:
        nu = max(float(nu), 1.0) if np.isfinite(nu) else 1.0
        return float(np.exp(np.interp(nu, [1.0, 2.0, 3.0],
                                      np.log([82.808006, 7.3569902, 3.5612097]))))
    x = 1.0 / nu
    return 1.0 + x * (3.39362328 + x * (7.51547464 + x * (6.25487683 + x * 29.35305024)))


def _variance_components(r: np.ndarray, J: np.ndarray, basis: np.ndarray, inliers: np.ndarray,
                         sr: float, st: float, L: float) -> tuple[float, float, float, float]:
    """σ_r, σ_t from the residuals with the degrees of freedom each group uses (Helmert),
    and those degrees of freedom (the redundancy of each group)."""
    U = _normal_svd(_design(J, inliers, _weights(sr, st, False), basis))[0]
    h = np.sum(U**2, axis=1).reshape(-1, 6)  # leverage per residual
    rr = r[inliers]
    red_r = rr[:, :3].size - h[:, :3].sum()
    red_t = rr[:, 3:].size - h[:, 3:].sum()
    er = float(np.sqrt(np.sum(rr[:, :3] ** 2) / max(red_r, 1e-9)))
    et = float(np.sqrt(np.sum(rr[:, 3:] ** 2) / max(red_t, 1e-9)))
    floor_r, floor_t = 1e-15, 1e-15 * L
    return max(er, floor_r), max(et, floor_t), float(red_r), float(red_t)


def _result(robot: Any, state: State, q: np.ndarray, r: np.ndarray, J: np.ndarray,
            basis: np.ndarray, inliers: np.ndarray, sr: float, st: float, L: float,
            kind: str, model: str, kinds: tuple[str, ...], revolute: list[bool],
            Tl: Displacement, p_t: np.ndarray | None, M: Displacement, N0: Displacement,
            B0: Displacement, meas: Any, iterations: int,
            base_fixed: bool = False, widen: tuple[float, float] = (1.0, 1.0)
            ) -> ChainCalibration:
    point = kind == "position"
    n = state.S.shape[0]
    # the covariance with the estimated variances widened (F/χ² quantile ratio): the rank
    # is unchanged (a finite rescaling of the two row groups)
    wr, wt = (float(np.sqrt(c)) for c in widen)
    s, Vt = _svd(_design(J, inliers, _weights(sr * wr, st * wt, point), basis))
    keep = s > IDENTIFIABILITY_RCOND * s[0]
    rank = int(keep.sum())
    cov_b = (Vt[keep].T / s[keep] ** 2) @ Vt[keep]
    cov_full = basis @ cov_b @ basis.T  # base frame for joints/tool, measurement for base
    null = Vt[~keep].T  # combinations not determined (in basis coordinates)
    expected = _expected_rank(kinds, model, point)
    extra: tuple[str, ...] = ()
    if point and kinds[-1] != "prismatic" and state.x is not None:
        u = state.S[-1, :3] / np.linalg.norm(state.S[-1, :3])
        foot = np.cross(u, state.S[-1, 3:])  # the axis point nearest the origin
        off = state.x - foot
        if np.linalg.norm(off - (off @ u) * u) <= 1e-6 * L:
            extra = (f"the measured point lies on joint {robot.joint_names[-1]}'s axis: its "
                     "rotation does not move the point, so its line is not identifiable from "
                     "positions (put the point off that axis)",)
    ident = Identifiability.from_null(rank, expected, basis @ null if null.size else
                                      np.zeros((basis.shape[0], 0)), robot.joint_names,
                                      n, point, q, base_known=base_fixed, extra=extra)
    if ident.messages:
        warnings.warn(DegenerateMotionWarning("calibrate_chain: " + "; ".join(ident.messages)),
                      stacklevel=3)
    # the chain: screws in the base frame, home from N and the tool offset
    screws = DualVector(state.S[:, :3], state.S[:, 3:])
    if point:
        assert state.x is not None and p_t is not None
        home = Displacement.from_rotation_translation(M.rotation, state.x - M.rotation @ p_t)
    else:
        home = state.N @ Tl.inv()
    from ...errors import ChainError
    from ...kinematics.chain import Chain

    try:
        chain: Any = Chain.from_screws(screws, home, kinds=kinds, limits=robot.limits,
                                       names=robot.joint_names)
    except ChainError:
        # model="twists": screws with a pitch or a speed ratio, which a Chain cannot hold
        chain = None
        ident = Identifiability(ident.rank, ident.expected, (*ident.messages,
                                "the identified screws have a pitch or a speed ratio, which a "
                                "Chain cannot hold: cal.chain is None, use cal.fk(q)"),
                                ident.base_known)
    if chain is not None:
        for attr in ("link_names", "base", "tip", "name"):  # the nominal model's frame names
            if hasattr(robot, attr) and (attr != "link_names" or
                                         len(robot.link_names) == len(chain.link_names)):
                object.__setattr__(chain, attr, getattr(robot, attr))
    return ChainCalibration._build(
        chain=chain, robot=robot, state=state, base=state.B, tool=Tl, cov_full=cov_full,
        identifiable=ident, observability=observability(s[keep], int(inliers.sum())),
        residuals=r, inliers=inliers, rotation_sigma=sr, translation_sigma=st, kind=kind,
        point=point, nominal_S=np.concatenate([robot.screws.real, robot.screws.dual], 1),
        nominal_N=N0, nominal_B=B0, iterations=iterations, null=basis @ null if null.size
        else np.zeros((basis.shape[0], 0)), p_t=p_t, model=model)


def _expected_rank(kinds: tuple[str, ...], model: str, point: bool) -> int:
    if model == "twists":
        return 6 * len(kinds) + (3 if point else 6)
    r = sum(k != "prismatic" for k in kinds)
    p = len(kinds) - r
    return 4 * r + 2 * p + (3 if point else 6)
