"""Jacobians of serial chains as dual vectors (joint lines), their time derivatives, and
singularities as the linear dependence of the joint lines."""

from __future__ import annotations

from dataclasses import dataclass
from math import comb
from typing import Any

import numpy as np

from ..algebra.vector import DualVector
from ..errors import ChainError

__all__ = ["ChainJacobian", "Singularity", "jacobian_jets", "singularity_of"]

_PIN = np.array([3, 4, 5, 0, 1, 2])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


class ChainJacobian(DualVector):
    """A chain's Jacobian: one twist (a DualVector ω + ε v) per joint, batch shape (..., n).

    ``frame`` says in which frame the twists are ("spatial", "body" or "hybrid", see
    :meth:`Chain.jacobian`).  :meth:`as_array` gives the 6 × n matrix.

    Examples
    --------
    >>> import numpy as np, dualkin as dk
    >>> J = dk.Chain.from_dh([[0, 0, 1, 0]]).jacobian([0.0], frame="hybrid")
    >>> J.as_array()[:, 0], J.as_array(linear_first=True)[:, 0]
    (array([0., 0., 1., 0., 1., 0.]), array([0., 1., 0., 0., 0., 1.]))
    """

    __slots__ = ("_frame",)

    @classmethod
    def _make(cls, w: np.ndarray, v: np.ndarray, frame: str) -> ChainJacobian:
        J = cls._new(w, v)
        object.__setattr__(J, "_frame", frame)
        return J

    @classmethod
    def from_array(cls, array: Any, frame: str | None = None, *,
                   linear_first: bool = False) -> ChainJacobian:
        """A ChainJacobian from a Jacobian matrix, shape (..., 6, n), e.g. Pinocchio's or the
        Robotics Toolbox's.

        Parameters
        ----------
        array : array_like, shape (..., 6, n)
            Rows (ω, v), dualkin's order, or (v, ω) with ``linear_first=True`` (Pinocchio,
            rtb: ``pin.computeFrameJacobian``, ``robot.jacob0``).
        frame : {"spatial", "body", "hybrid"}, optional
            The frame of its twists (Pinocchio's WORLD, LOCAL, LOCAL_WORLD_ALIGNED; rtb's
            ``jacobe`` is "body", ``jacob0`` "hybrid").
        linear_first : bool, keyword-only

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> arm = dk.Chain.from_dh([[0, 0, 1, 0]] * 3)
        >>> J = arm.jacobian([0.1, 0.2, 0.3], frame="hybrid")
        >>> J_rtb = J.as_array(linear_first=True)            # as rtb's jacob0 gives it
        >>> back = dk.kinematics.ChainJacobian.from_array(J_rtb, "hybrid", linear_first=True)
        >>> bool(np.array_equal(back.as_array(), J.as_array())), back.frame
        (True, 'hybrid')
        """
        if frame not in (None, "spatial", "body", "hybrid"):
            raise ValueError("ChainJacobian.from_array: frame is 'spatial', 'body' or 'hybrid', "
                             f"got {frame!r}")
        try:
            raw = np.asarray(array) if not isinstance(array, str) else None
        except ValueError:  # ragged
            raw = None
        if raw is None or raw.dtype.kind not in "fiub":  # complex: its imaginary part dropped
            raise TypeError("ChainJacobian.from_array: expected an array of real numbers, "
                            f"shape (..., 6, n), got {type(array).__name__}"
                            + ("" if raw is None else f" of dtype {raw.dtype}"))
        A = np.array(raw, dtype=float)
        if A.ndim < 2 or A.shape[-2] != 6:
            hint = (" (one column per joint: pass its transpose)"
                    if A.ndim >= 2 and A.shape[-1] == 6 else "")
            raise ChainError("ChainJacobian.from_array: expected shape (..., 6, n), six rows "
                             f"and a column per joint, got {A.shape}{hint}")
        if linear_first:
            A = A[..., _PIN, :]
        T = np.swapaxes(A, -1, -2)  # (..., n, 6)
        return cls._make(np.ascontiguousarray(T[..., :3]), np.ascontiguousarray(T[..., 3:]),
                         frame)  # type: ignore[arg-type]

    @property
    def frame(self) -> str | None:
        """The frame of the twists: "spatial", "body" or "hybrid"."""
        return getattr(self, "_frame", None)

    # The last batch axis runs over the joints. An operation that keeps it whole keeps the
    # ChainJacobian (and its frame); one that indexes, merges or stretches it gives plain
    # twists (a DualVector), never a "Jacobian" whose columns are not the joints.
    def _as(self, w: np.ndarray, v: np.ndarray, joints_kept: bool) -> DualVector:
        if joints_kept:
            return ChainJacobian._make(w, v, self.frame)  # type: ignore[arg-type]
        return DualVector._new(w, v)

    def __getitem__(self, key: Any) -> DualVector:  # type: ignore[override]
        """Index the batch axes; J[i] picks configuration i, J[..., j] joint j's twists.

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> J = dk.Chain.from_dh([[0, 0, 1, 0]] * 3).jacobian(np.zeros((4, 3)))
        >>> type(J[1]).__name__, J[1].shape, type(J[..., 0]).__name__, J[..., 0].shape
        ('ChainJacobian', (3,), 'DualVector', (4,))
        """
        k = self._key(key)
        n = self.shape[-1] if self.shape else 0
        # the joint numbers, with a core axis of length 1 for the key's core slice
        cols = np.broadcast_to(np.arange(n)[:, None], self.shape + (1,))[k][..., 0]
        kept = bool(cols.ndim >= 1 and cols.shape[-1] == n
                    and np.array_equal(cols, np.broadcast_to(np.arange(n), cols.shape)))
        return self._as(self._real[k], self._dual[k], kept)

    def reshape(self, *shape: Any) -> DualVector:  # type: ignore[override]
        """Reshape the batch axes; a ChainJacobian still if the joint axis stays last and whole.

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> J = dk.Chain.from_dh([[0, 0, 1, 0]] * 3).jacobian(np.zeros((4, 3)))
        >>> type(J.reshape(2, 2, 3)).__name__, type(J.reshape(12)).__name__
        ('ChainJacobian', 'DualVector')
        """
        out = DualVector.reshape(self, *shape)
        kept = bool(out.shape and self.shape and out.shape[-1] == self.shape[-1])
        return self._as(out.real, out.dual, kept)

    def broadcast_to(self, shape: int | tuple[int, ...]) -> DualVector:  # type: ignore[override]
        """Broadcast the batch axes; a ChainJacobian still if the joint axis is unchanged.

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> J = dk.Chain.from_dh([[0, 0, 1, 0]] * 3).jacobian(np.zeros(3))
        >>> J.broadcast_to((5, 3)).as_array().shape
        (5, 6, 3)
        """
        out = DualVector.broadcast_to(self, shape)
        kept = bool(out.shape and self.shape and out.shape[-1] == self.shape[-1])
        return self._as(out.real, out.dual, kept)

    def astype(self, dtype: Any) -> ChainJacobian:
        out = DualVector.astype(self, dtype)
        return ChainJacobian._make(out.real, out.dual, self.frame)  # type: ignore[arg-type]

    def __reduce__(self) -> tuple[Any, ...]:
        return (ChainJacobian._make, (np.array(self._real), np.array(self._dual), self.frame))

    def as_array(self, *, linear_first: bool = False) -> np.ndarray:
        """The Jacobian matrix, shape (..., 6, n): rows (ω, v) (dualkin's order).

        ``linear_first=True`` gives rows (v, ω), the order of Pinocchio and of the Robotics
        Toolbox (``J_pin = J.as_array(linear_first=True)``; back:
        ``J_pin[..., [3, 4, 5, 0, 1, 2], :]``).

        Examples
        --------
        >>> import dualkin as dk
        >>> dk.Chain.from_dh([[0, 0, 1, 0]] * 3).jacobian([0.1, 0.2, 0.3]).as_array().shape
        (6, 3)
        """
        A = np.swapaxes(np.concatenate([self.real, self.dual], axis=-1), -1, -2)
        return A[..., _PIN, :] if linear_first else A

    def singular_values(self) -> np.ndarray:
        """Singular values of :meth:`as_array`, shape (..., min(6, n)), largest first.

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> J = dk.Chain.from_dh([[0, 0, 1, 0], [0, 0, 1, 0]]).jacobian(np.zeros((4, 2)))
        >>> J.singular_values().shape
        (4, 2)

        A Jacobian with a non-finite entry (the configuration had one) has NaN singular
        values.
        """
        A = self.as_array()
        bad = ~np.isfinite(A).all(axis=(-2, -1))
        if not bad.any():
            return np.linalg.svd(A, compute_uv=False)
        S = np.linalg.svd(np.where(bad[..., None, None], 0.0, A), compute_uv=False)
        S[bad] = np.nan
        return S


def _bracket(aw: np.ndarray, av: np.ndarray, bw: np.ndarray,
             bv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lie bracket of twists [a, b] = (ω_a × ω_b, ω_a × v_b − ω_b × v_a)."""
    return _cross(aw, bw), _cross(aw, bv) - _cross(bw, av)


def jacobian_jets(W: np.ndarray, PJ: np.ndarray, rev: np.ndarray, Q: np.ndarray,
                  p: np.ndarray, ders: list[np.ndarray], order: int,
                  frame: str) -> tuple[np.ndarray, np.ndarray]:
    """The ``order``-th time derivative of the moving joints' Jacobian columns (B, m, 3) × 2.

    ``W``, ``PJ`` (B, m, 3): joint axes and frame origins in the base frame; ``Q``, ``p``:
    the tip pose; ``ders[r - 1]`` (B, m): the r-th derivative of each joint's angle.
    Spatial columns obey Cⱼ' = [V_{j−1}, Cⱼ] (V_{j−1} the spatial twist of the link before
    joint j), differentiated with Leibniz's rule; body and hybrid columns are Ad(P⁻¹) C with
    P the tip (or its translation), (Ad(P⁻¹)X)' = Ad(P⁻¹)(X' − [U, X]), U = P's twist.
    """
    B, m, _ = W.shape
    K = order
    r3 = rev[None, :, None]
    cw0 = np.where(r3, W, 0.0)
    cv0 = np.where(r3, _cross(PJ, W), W)
    # jets of every column: cw[k], cv[k] (B, m, 3), k = 0..K
    cw = [cw0] + [np.zeros_like(cw0) for _ in range(K)]
    cv = [cv0] + [np.zeros_like(cv0) for _ in range(K)]
    Vw = [np.zeros((B, 3)) for _ in range(K)]  # jets 0..K-1 of the twist before joint j
    Vv = [np.zeros((B, 3)) for _ in range(K)]
    for j in range(m):
        for k in range(1, K + 1):
            sw = np.zeros((B, 3))
            sv = np.zeros((B, 3))
            for mm in range(k):
                c = comb(k - 1, mm)
                bw, bv = _bracket(Vw[mm], Vv[mm], cw[k - 1 - mm][:, j], cv[k - 1 - mm][:, j])
                sw += c * bw
                sv += c * bv
            cw[k][:, j] = sw
            cv[k][:, j] = sv
        for mm in range(K):
            for r in range(mm + 1):
                c = comb(mm, r) * ders[mm - r][:, j, None]
                Vw[mm] = Vw[mm] + c * cw[r][:, j]
                Vv[mm] = Vv[mm] + c * cv[r][:, j]
    if frame == "spatial":
        return cw[K], cv[K]
    # the twist U of the moving frame P, jets 0..K-1
    if frame == "body":
        Uw, Uv = Vw, Vv
    else:  # hybrid: P = translation by p(t); U = (0, p')
        pj = [p]
        for mm in range(K):
            acc = Vv[mm] + sum((comb(mm, r) * _cross(Vw[r], pj[mm - r]) for r in range(mm + 1)),
                               np.zeros((B, 3)))
            pj.append(acc)
        Uw = [np.zeros((B, 3)) for _ in range(K)]
        Uv = pj[1:]
    Zw, Zv = cw, cv
    for _ in range(K):
        nw, nv = [], []
        for mm in range(len(Zw) - 1):
            aw, av = Zw[mm + 1].copy(), Zv[mm + 1].copy()
            for r in range(mm + 1):
                c = comb(mm, r)
                bw, bv = _bracket(Uw[r][:, None, :], Uv[r][:, None, :], Zw[mm - r], Zv[mm - r])
                aw -= c * bw
                av -= c * bv
            nw.append(aw)
            nv.append(av)
        Zw, Zv = nw, nv
    w, v = Zw[0], Zv[0]
    v = v + _cross(w, p[:, None, :])  # Ad(P⁻¹): v − p × ω
    if frame == "body":
        w, v = w @ Q, v @ Q
    return w, v


@dataclass(frozen=True)
class Singularity:
    """What a chain cannot do at a configuration: the lost twists and the free wrenches.

    Attributes
    ----------
    singular_values : ndarray, shape (..., 6)
        Of the spatial Jacobian (ω, v) rows, largest first (zeros beyond the dof).
    rank : ndarray of int, shape (...)
        Number of singular values above ``tol`` times the largest.
    twists : DualVector, shape (..., k)
        Unit (in ω, v) twists orthogonal to every joint line: the directions of motion the
        arm cannot produce, weakest first (spatial, base frame); k = 6 − the smallest rank.
    wrenches : DualVector, shape (..., k)
        The wrenches (force real, moment dual, about the base origin) that do no work on
        any joint twist: the arm resists them with zero joint effort.
    lost : ndarray of bool, shape (..., k)
        Which of the k directions are lost at each batch element.
    """

    singular_values: np.ndarray
    rank: np.ndarray
    twists: DualVector
    wrenches: DualVector
    lost: np.ndarray
    joint_names: tuple[str, ...] = ()

    @property
    def is_singular(self) -> np.ndarray:
        """True where the arm cannot produce every twist (rank < 6)."""
        return self.rank < 6

    def describe(self) -> str:
        """In words: the rank and each lost twist as a rotation about a line or a translation.

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> arm = dk.Chain.from_dh([[0, 0, 1, 0], [0, 0, 1, 0]])
        >>> print(arm.singularity([0.0, 0.0]).describe().splitlines()[0])
        rank 2 of 6 (2 joints): 4 twists cannot be produced
        """
        sv, rank = np.asarray(self.singular_values), np.asarray(self.rank)
        lines: list[str] = []
        for idx in np.ndindex(rank.shape):
            head = "" if rank.ndim == 0 else f"[{', '.join(map(str, idx))}] "
            k = int(np.count_nonzero(self.lost[idx]))
            n = len(self.joint_names)
            lines.append(f"{head}rank {int(rank[idx])} of 6 ({n} joints): "
                         + (f"{k} twist{'s' if k != 1 else ''} cannot be produced" if k
                            else "every twist can be produced (not singular)"))
            for i in range(k):
                w = np.asarray(self.twists.real[idx][i])
                v = np.asarray(self.twists.dual[idx][i])
                nw = float(np.linalg.norm(w))
                if nw > 1e-9:
                    u = w / nw
                    point = np.cross(w, v) / nw**2
                    pitch = float(w @ v) / nw**2
                    text = (f"rotation about the line through ({_fmt(point)}) along "
                            f"({_fmt(u)})" + (f", pitch {pitch:.4g}" if abs(pitch) > 1e-9
                                              else ""))
                else:
                    text = f"translation along ({_fmt(v / np.linalg.norm(v))})"
                lines.append(f"  lost twist {i + 1}: {text}")
                f = np.asarray(self.wrenches.real[idx][i])
                mo = np.asarray(self.wrenches.dual[idx][i])
                nf = float(np.linalg.norm(f))
                if nf > 1e-9:
                    text = (f"a force along the line through ({_fmt(np.cross(f, mo) / nf**2)}) "
                            f"along ({_fmt(f / nf)})")
                    pitch = float(f @ mo) / nf**2
                    text += f", with moment pitch {pitch:.4g}" if abs(pitch) > 1e-9 else ""
                else:
                    text = f"a pure moment about ({_fmt(mo / np.linalg.norm(mo))})"
                lines.append(f"  resisted without effort: {text}")
            if k:
                small = ", ".join(f"{float(x):.3g}" for x in sv[idx][rank[idx]:])
                lines.append(f"  smallest singular values: {small}")  # as they are
            if len(lines) > 200:
                lines.append("  …")
                break
        return "\n".join(lines)


def _fmt(a: Any) -> str:
    """Entries to 4 digits; rounding noise (below 1e-12 of the largest, or of 1) reads 0."""
    x = np.ravel(np.asarray(a, dtype=float))
    noise = 1e-12 * max(1.0, float(np.max(np.abs(x), initial=0.0)))
    return ", ".join("0" if abs(v) < noise else f"{v:.4g}" for v in x.tolist())


def singularity_of(J: ChainJacobian, tol: float, names: tuple[str, ...]) -> Singularity:
    """The :class:`Singularity` of a spatial Jacobian."""
    if not (np.isfinite(tol) and tol > 0):
        raise ValueError(f"singularity: tol must be a finite number > 0, got {tol!r}")
    A = J.as_array()  # (..., 6, n)
    bad = ~np.isfinite(A).all(axis=(-2, -1))
    if bad.any():
        at = tuple(int(i) for i in np.argwhere(bad)[0])
        raise ValueError("singularity: the configuration has non-finite entries"
                         + (f" (first at batch index {at})" if at else ""))
    U, S, _ = np.linalg.svd(A, full_matrices=True)
    sv = np.zeros(A.shape[:-2] + (6,))
    sv[..., :S.shape[-1]] = S
    top = sv[..., :1]
    lost_all = sv <= tol * np.maximum(top, np.finfo(float).tiny)
    rank = np.count_nonzero(~lost_all, axis=-1)
    k = int(6 - rank.min()) if rank.size else 0
    cols = U[..., :, ::-1][..., :, :k]  # weakest first, (..., 6, k)
    lost = lost_all[..., ::-1][..., :k]
    vec = np.swapaxes(cols, -1, -2)  # (..., k, 6)
    tw = DualVector._new(vec[..., :3].copy(), vec[..., 3:].copy())
    wr = DualVector._new(vec[..., 3:].copy(), vec[..., :3].copy())
    for a in (sv, rank, lost):
        a.setflags(write=False)
    return Singularity(sv, rank, tw, wr, lost, names)
