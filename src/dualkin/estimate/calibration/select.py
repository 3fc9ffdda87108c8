"""Choosing calibration poses, and each joint's line from a motion of that joint alone."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ..._validate import freeze
from ...algebra.vector import DualVector
from ...kinematics.displacement import Displacement
from .model import State, products

Index = Literal["O1", "O2", "O3", "O4", "O5"]


def _candidate_rows(robot: Any, q: np.ndarray, kind: str, tool: Any) -> np.ndarray:
    """Scaled identification Jacobians (C, d, m) of the nominal model at the candidates,
    restricted to the identifiable combinations."""
    from .fit import _basis, _normal_svd, _residuals

    n = robot.dof
    S0 = np.concatenate([robot.screws.real, robot.screws.dual], axis=1)
    M = robot.home
    point = kind == "position"
    if point:
        p_t = np.zeros(3) if tool is None else np.asarray(tool, dtype=float).reshape(3)
        state = State(S0.copy(), Displacement.identity(), M, M.apply(p_t),
                      Displacement.identity((n,)))
        meas: Any = (products(S0, q)[-1]).apply(state.x)
        pts = meas
    else:
        Tl = Displacement.identity() if tool is None else tool
        state = State(S0.copy(), Displacement.identity(), M @ Tl, None,
                      Displacement.identity((n,)))
        meas = products(S0, q)[-1] @ state.N
        pts = meas.translation
    L = float(np.sqrt(np.mean(np.sum((pts - pts.mean(axis=0)) ** 2, axis=1)))) or 1.0
    revolute = [k != "prismatic" for k in robot.kinds]
    basis = _basis(state, "lines", revolute, L, point)
    _, J = _residuals(state, q, meas, "position" if point else "pose", "lines",
                      tuple(robot.kinds))
    w = np.full(3, 1.0 / L) if point else np.array([1, 1, 1, 1 / L, 1 / L, 1 / L])
    A = (J * w[None, :, None]) @ basis  # (C, d, m)
    _, _, V = _normal_svd(A.reshape(-1, A.shape[-1]))
    return A @ V


def _score(G: np.ndarray, index: str) -> np.ndarray:
    lam = np.clip(np.linalg.eigvalsh(G), 0.0, None)
    s = np.sqrt(lam)[..., ::-1]
    tiny = np.finfo(float).tiny
    if index == "O1":
        return np.sum(np.log(np.maximum(lam, tiny)), axis=-1)
    if index == "O2":
        return s[..., -1] / np.maximum(s[..., 0], tiny)
    if index == "O3":
        return s[..., -1]
    if index == "O4":
        return s[..., -1] ** 2 / np.maximum(s[..., 0], tiny)
    return 1.0 / np.sum(1.0 / np.maximum(s, tiny), axis=-1)


def select_calibration_poses(robot: Any, candidates: Any, n: int, *,
                             kind: Literal["pose", "position"] = "pose", index: Index = "O1",
                             tool: Any = None) -> np.ndarray:
    """Indices of ``n`` of the candidate configurations that make a good calibration.

    Greedy: each step adds the candidate that most increases the chosen observability
    index of the stations chosen so far (O1, the geometric mean of the singular values, is
    the determinant criterion of D-optimal design); the Jacobians are those of the nominal
    model, in the scaled coordinates of :func:`calibrate_chain`.

    Parameters
    ----------
    robot : Chain
    candidates : array_like, shape (C, dof)
    n : int
        How many to choose (≤ C).
    kind : {"pose", "position"}
    index : {"O1", "O2", "O3", "O4", "O5"}
    tool : as in :func:`calibrate_chain`

    Returns
    -------
    ndarray of int, shape (n,)
        In the order chosen.

    Examples
    --------
    >>> import numpy as np, dualkin as dk
    >>> S = dk.DualVector([[0, 0, 1], [0, 0, 1]], [[0, 0, 0], [0, -1, 0]])
    >>> arm = dk.Chain.from_screws(S, dk.Displacement.from_rotation_translation(
    ...     np.eye(3), [2, 0, 0]))
    >>> cand = np.random.default_rng(0).uniform(-1, 1, (40, 2))
    >>> dk.select_calibration_poses(arm, cand, 5).shape
    (5,)
    """
    q = np.asarray(candidates, dtype=float)
    if q.ndim != 2 or q.shape[1] != robot.dof:
        raise ValueError(f"select_calibration_poses: candidates must have shape (C, "
                         f"{robot.dof}), got {q.shape}")
    if not 1 <= int(n) <= q.shape[0]:
        raise ValueError(f"select_calibration_poses: n must be 1 … {q.shape[0]}, got {n}")
    if index not in ("O1", "O2", "O3", "O4", "O5"):
        raise ValueError(f"select_calibration_poses: unknown index {index!r}")
    A = _candidate_rows(robot, q, kind, tool)
    H = np.swapaxes(A, -1, -2) @ A  # (C, m, m)
    m = H.shape[-1]
    eps = 1e-9 * float(np.mean(np.trace(H, axis1=-2, axis2=-1))) / m
    G = np.eye(m) * eps
    chosen: list[int] = []
    free = np.ones(q.shape[0], dtype=bool)
    for _ in range(int(n)):
        score = _score(G[None] + H, index)
        score = np.where(free, score, -np.inf)
        best = int(np.argmax(score))
        chosen.append(best)
        free[best] = False
        G = G + H[best]
    return np.array(chosen, dtype=np.int64)


@dataclass(frozen=True, eq=False)
class JointAxes:
    """Each joint's line from a motion of that joint alone (:func:`joint_axes_from_motion`).

    ``screws`` are unit lines (revolute: ω + ε p × ω; prismatic: ε u) in the frame of the
    recorded poses — a start model for :meth:`~dualkin.Chain.from_screws`;
    ``direction_std`` (rad) and ``point_std`` (length) are the standard errors of each
    mean line from the scatter of its per-frame axes.
    """

    screws: DualVector
    direction_std: np.ndarray
    point_std: np.ndarray
    kinds: tuple[str, ...]

    def __post_init__(self) -> None:
        freeze(self)


def joint_axes_from_motion(recordings: Any, *, kinds: Any = None,
                           min_angle: float = np.radians(5.0)) -> JointAxes:
    """Each joint's line from recordings in which that joint alone moves.

    Parameters
    ----------
    recordings : sequence of Displacement, each of batch shape (T_j,)
        For joint j, tracked poses of the flange (or of any body after joint j, e.g. a
        marker cluster fitted with :func:`~dualkin.fit_displacement`) while joint j alone
        moves, in the tracker frame.
    kinds : sequence of {"revolute", "prismatic"}, optional
        Default revolute.
    min_angle : float
        Revolute joints: frames turned less than this from the first are left out (their
        axes are poorly defined).

    Returns
    -------
    JointAxes

    Examples
    --------
    >>> import numpy as np, dualkin as dk
    >>> line = dk.DualVector.from_line([0.0, 0.2, 0.0], [0.0, 0.0, 1.0])
    >>> frames = dk.Displacement.exp(line * np.linspace(0, 1.5, 30))
    >>> axes = dk.joint_axes_from_motion([frames])
    >>> np.round(axes.screws.real, 12) + 0.0, np.round(axes.screws.dual, 12) + 0.0
    (array([[0., 0., 1.]]), array([[0.2, 0. , 0. ]]))
    """
    recs = list(recordings)
    kinds_t = tuple(kinds) if kinds is not None else ("revolute",) * len(recs)
    if len(kinds_t) != len(recs):
        raise ValueError("joint_axes_from_motion: one kind per recording")
    W, V, ds, ps = [], [], [], []
    for j, (rec, kind) in enumerate(zip(recs, kinds_t, strict=True)):
        if not isinstance(rec, Displacement) or rec.ndim != 1 or rec.shape[0] < 3:
            raise ValueError(f"joint_axes_from_motion: recording {j} must be a Displacement "
                             "of batch shape (T,), T ≥ 3")
        rel = rec[1:] @ rec[0].inv()
        if kind == "prismatic":
            t = rel.translation
            nrm = np.linalg.norm(t, axis=1)
            ok = nrm > 1e-12 * max(1.0, float(nrm.max(initial=0.0)))
            u = (t[ok] / nrm[ok, None])
            u = u * np.sign(u @ u[np.argmax(nrm[ok])])[:, None]
            mean = u.mean(axis=0)
            mean /= np.linalg.norm(mean)
            W.append(np.zeros(3))
            V.append(mean)
            ds.append(float(np.std(np.arccos(np.clip(u @ mean, -1, 1))) / np.sqrt(len(u))))
            ps.append(0.0)
            continue
        sc = rel.screw()
        ok = sc.angle >= min_angle
        if ok.sum() < 2:
            raise ValueError(f"joint_axes_from_motion: recording {j} turns less than "
                             f"{np.degrees(min_angle):.3g}° in all but {int(ok.sum())} frames")
        u, p, wgt = sc.direction[ok], sc.point[ok], sc.angle[ok] ** 2
        u = u * np.sign(u @ u[np.argmax(wgt)])[:, None]
        Mw = (u * wgt[:, None]).T @ u
        mean = np.linalg.eigh(Mw)[1][:, -1]
        mean = mean * np.sign(mean @ u[np.argmax(wgt)])
        P = np.eye(3) - np.outer(mean, mean)
        pts = p @ P
        c = (pts * wgt[:, None]).sum(axis=0) / wgt.sum()
        neff = wgt.sum() ** 2 / np.sum(wgt**2)
        ang = np.arccos(np.clip(np.abs(u @ mean), -1, 1))
        ds.append(float(np.sqrt(np.sum(wgt * ang**2) / wgt.sum() / max(neff - 1, 1))))
        ps.append(float(np.sqrt(np.sum(wgt * np.sum((pts - c) ** 2, axis=1)) / wgt.sum()
                                / max(neff - 1, 1))))
        W.append(mean)
        V.append(np.cross(c, mean))
    return JointAxes(DualVector(np.array(W), np.array(V)), np.array(ds), np.array(ps), kinds_t)
