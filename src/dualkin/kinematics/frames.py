"""A graph of coordinate frames: static and time-varying poses composed along paths.

Each edge (a, b) holds the pose of frame b in frame a, T_ab: it maps coordinates
in b to coordinates in a, so that ``g.get(a, b) == T_ab`` and, along a path
a → c → b, T_ab = T_ac @ T_cb (an edge walked backwards contributes its inverse).
An edge may be a time series, interpolated on the group (screw interpolation,
:class:`~dualkin.ScrewInterpolator`), and may carry the covariance of its left
perturbation, which is propagated along the path with
:func:`~dualkin.kinematics.compose_covariance` (first order).
"""

from __future__ import annotations

import itertools
from collections.abc import Hashable, Iterator
from dataclasses import dataclass
from typing import Any, Literal, cast

import numpy as np

from ..errors import FrameGraphError
from .covariance import _as_cov as _checked_cov
from .covariance import compose_covariance, invert_covariance
from .displacement import Displacement
from .interpolate import ScrewInterpolator

__all__ = ["FrameGraph", "FrameGraphError"]


#: At most this many paths (and their results) are kept; beyond, all are dropped and found
#: again as they are looked up.
_KEEP = 4096


class _Root:
    """The parent of a tree's root in FrameGraph._up (a frame may be named anything, None
    too): one object, which pickle and copy keep as that object (by its module name)."""

    __slots__ = ()

    def __reduce__(self) -> str:
        return "_ROOT"

    def __repr__(self) -> str:
        return "<root>"


class _Inverse:
    """In FrameGraph._step, for an edge walked backwards: its 4×4 inverse, made when a path
    first needs it (one object, kept by pickle and copy as that object)."""

    __slots__ = ()

    def __reduce__(self) -> str:
        return "_INVERSE"


_INVERSE = _Inverse()


def _inverse4(M: np.ndarray) -> np.ndarray:
    """The inverse of a rigid 4×4, [Qᵀ, -Qᵀρ; 0, 1], read-only."""
    Mi = np.zeros((4, 4))
    Mi[:3, :3] = Qt = M[:3, :3].T
    Mi[:3, 3] = Qt.dot(M[:3, 3])
    Mi[:3, 3] *= -1.0
    Mi[3, 3] = 1.0
    Mi.setflags(write=False)
    return Mi


_ROOT: Any = _Root()


@dataclass(frozen=True, eq=False)
class _Edge:
    parent: Hashable
    child: Hashable
    pose: Displacement | None  # static
    interp: ScrewInterpolator | None  # time series
    times: np.ndarray | None
    cov: np.ndarray | None  # (..., 6, 6) static, or (T, ..., 6, 6) for a time series
    mat: np.ndarray | None = None  # a single static pose: its 4×4 (float64, read-only)

    def at(self, t: np.ndarray | None, want_cov: bool) -> tuple[Displacement, np.ndarray | None]:
        if self.interp is None:
            assert self.pose is not None
            return self.pose, self.cov if want_cov else None
        if t is None:
            raise FrameGraphError(
                f"the edge {self.parent!r} → {self.child!r} is a time series: pass times= "
                f"(its samples span {self.times[0]:g} … {self.times[-1]:g})")  # type: ignore[index]
        pose = self.interp(t)
        cov = None
        if want_cov and self.cov is not None:
            cov = _interp_cov(self.times, self.cov, t)  # type: ignore[arg-type]
        return pose, cov


def _interp_cov(times: np.ndarray, cov: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Covariances linearly interpolated in time (a convex combination stays PSD)."""
    i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, times.size - 2)
    h = (t - times[i]) / (times[i + 1] - times[i])
    h = h.reshape(h.shape + (1,) * (cov.ndim - 1))
    return (1 - h) * cov[i] + h * cov[i + 1]


def _as_pose(pose: Any, where: str) -> Displacement:
    if isinstance(pose, Displacement):
        return pose
    try:
        a = np.asarray(pose, dtype=float)
    except (TypeError, ValueError):
        a = np.zeros(0)
    if a.shape[-2:] == (4, 4):
        return Displacement.from_matrix(a)
    raise TypeError(f"{where}: a pose must be a Displacement or a (..., 4, 4) matrix, got "
                    f"{type(pose).__name__} of shape {np.shape(pose)}")


def _as_cov(cov: Any, batch: tuple[int, ...], where: str) -> np.ndarray:
    c = np.asarray(cov, dtype=float)
    if c.shape[-2:] != (6, 6):
        raise ValueError(f"{where}: covariance must have shape (..., 6, 6), got {c.shape}")
    try:
        joint = np.broadcast_shapes(c.shape[:-2], batch)
    except ValueError:
        joint = None
    if joint != batch:  # the covariances must broadcast to the poses (not widen them)
        raise ValueError(f"{where}: covariance batch shape {c.shape[:-2]} does not broadcast "
                         f"to the poses' {batch}")
    if not np.all(np.isfinite(c)):
        raise ValueError(f"{where}: covariance is not finite")
    # symmetric and positive semi-definite, as compose_covariance will need it: said now,
    # naming the edge, not at a lookup (a fresh array, kept read-only)
    out = _checked_cov(c, f"{where}: covariance")
    out.setflags(write=False)
    return out


class FrameGraph:
    """Named coordinate frames connected by poses; look up the pose of any frame in any other.

    Examples
    --------
    >>> import dualkin as dk
    >>> g = dk.FrameGraph()
    >>> X = dk.Displacement.from_rotation_translation(np.eye(3), [0.0, 0.0, 0.1])
    >>> g.add("gripper", "camera", X)               # the camera's pose in the gripper
    >>> g.add("base", "gripper", dk.Displacement.exp(dk.DualVector([0, 0, 0.5], [1, 0, 0])))
    >>> T = g.get("base", "camera")                 # base ← gripper ← camera
    >>> T.allclose(g.get("base", "gripper") @ X)
    True
    >>> g.get("camera", "base").allclose(T.inv())   # walked backwards: the inverse
    True
    >>> g.path("camera", "base")
    ['camera', 'gripper', 'base']
    """

    def __init__(self) -> None:
        self._edges: dict[tuple[Hashable, Hashable], _Edge] = {}
        self._adj: dict[Hashable, dict[Hashable, tuple[Hashable, Hashable]]] = {}
        # _step[u][w]: the 4×4 of T_uw when the edge is one static pose (else None);
        # _INVERSE until a path walking the edge backwards needs it
        self._step: dict[Hashable, dict[Hashable, np.ndarray | _Inverse | None]] = {}
        self._cache: dict[tuple[Hashable, Hashable], Displacement] = {}
        # (a, b) -> (path, the 4×4 matrices along it, or None when an edge is not one static
        # pose); a replaced edge renews the matrices of the paths through it and drops their
        # kept results (_renew)
        self._routes: dict[tuple[Hashable, Hashable],
                           tuple[list[Hashable], list[np.ndarray] | None]] = {}
        # a frame -> the keys of the kept paths through it (in a tree, a path through both
        # ends of an edge runs through the edge)
        self._through: dict[Hashable, list[tuple[Hashable, Hashable]]] = {}
        # the graph is a forest (a second path between two frames is refused): each frame's
        # neighbour towards the root of its tree (_ROOT at a root), so that a path is two
        # climbs to the common ancestor
        self._up: dict[Hashable, Hashable] = {}

    # ---------------------------------------------------------------- building
    def add(self, parent: Hashable, child: Hashable, pose: Any, *, covariance: Any = None,
            kind: Literal["linear", "cubic"] = "linear") -> None:
        """Add (or replace) the edge parent → child: the pose of ``child`` in ``parent``.

        Parameters
        ----------
        parent, child : hashable
            Frame names (new names create frames).
        pose : Displacement, (..., 4, 4) array, or (times, poses) / (times, poses, covariances)
            A static pose (any batch shape: a batch of scenes), or a time series:
            strictly increasing ``times`` (T,) and poses of batch shape (T, ...),
            interpolated on the group between samples (``kind`` of
            :class:`~dualkin.ScrewInterpolator`: "linear" screw interpolation, exact
            for a constant twist, or "cubic"); times outside the samples are an error.
        covariance : array_like, shape (..., 6, 6), keyword-only
            Covariance of the pose's left perturbation (ω, v) (for a time series,
            one per sample, linearly interpolated in time).
        kind : {"linear", "cubic"}, keyword-only

        Raises
        ------
        FrameGraphError
            If parent == child, or the edge would close a cycle (the frames are
            already connected through other frames).
        TypeError, ValueError
            For a pose or covariance that is not one.

        Examples
        --------
        >>> import dualkin as dk
        >>> g = dk.FrameGraph()
        >>> xi = dk.DualVector([0.0, 0.0, 1.0], [0.2, 0.0, 0.0])
        >>> t = np.linspace(0.0, 1.0, 11)
        >>> g.add("world", "body", (t, dk.Displacement.exp(xi * t)))
        >>> g.get("world", "body", times=0.55).allclose(dk.Displacement.exp(xi * 0.55))
        True
        """
        where = f"FrameGraph.add({parent!r}, {child!r})"
        if parent is child or parent == child:  # (a NaN name is one dict key, yet != itself)
            raise FrameGraphError(f"{where}: a frame cannot be its own parent")
        key = (parent, child)
        joined = key not in self._edges and (child, parent) not in self._edges
        if joined and parent in self._adj and child in self._adj \
                and self._find(parent, child) is not None:
            raise FrameGraphError(
                f"{where}: {parent!r} and {child!r} are already connected "
                f"(through {' → '.join(map(repr, self.path(parent, child)))}); "
                "a second path would let two poses disagree")
        if isinstance(pose, tuple):
            if len(pose) not in (2, 3):
                raise TypeError(f"{where}: a time series is (times, poses) or "
                                "(times, poses, covariances)")
            if len(pose) == 3:
                if covariance is not None:
                    raise TypeError(f"{where}: covariances given twice")
                covariance = pose[2]
            # a copy, read-only: the caller's array may change after (the covariances are
            # interpolated over these times)
            times = np.array(pose[0], dtype=float)
            times.setflags(write=False)
            poses = _as_pose(pose[1], where)
            interp = ScrewInterpolator(times, poses, kind=kind)
            cov = None if covariance is None else _as_cov(covariance, poses.shape, where)
            if cov is not None and cov.shape[:1] != times.shape:
                raise ValueError(f"{where}: one covariance per sample is needed "
                                 f"({times.size}), got shape {cov.shape}")
            edge = _Edge(parent, child, None, interp, times, cov)
        else:
            p = _as_pose(pose, where)
            cov = None if covariance is None else _as_cov(covariance, p.shape, where)
            M = None
            if p.shape == ():  # read-only: one-edge lookups return views of it
                # float64 (a float32 pose too): lookups compose in float64 into float64 buffers
                M = np.zeros((4, 4))
                M[:3, :3] = p.rotation
                M[:3, 3] = p.translation
                M[3, 3] = 1.0
                M.setflags(write=False)
            edge = _Edge(parent, child, p, None, None, cov, M)
        # the graph changes only now that the edge is valid (a bad pose leaves it as it was)
        self._edges.pop((child, parent), None)
        self._link(edge)
        self._up.setdefault(parent, _ROOT)
        self._up.setdefault(child, _ROOT)
        if joined:  # two trees become one: child's tree hangs from parent, rooted at child
            self._reroot(child)
            self._up[child] = parent
        else:
            self._renew(parent, child)
        # a new edge changes no kept path or result: a forest's paths are unique, and every
        # kept one joins frames that were connected before

    def _link(self, edge: _Edge) -> None:
        """Store an edge under (parent, child), both ways in the adjacency and the steps
        (its frames created when new)."""
        u, w = edge.parent, edge.child
        self._edges[(u, w)] = edge
        self._adj.setdefault(u, {})[w] = self._adj.setdefault(w, {})[u] = (u, w)
        self._step.setdefault(u, {})[w] = edge.mat
        self._step.setdefault(w, {})[u] = None if edge.mat is None else _INVERSE
        self._through.setdefault(u, [])
        self._through.setdefault(w, [])

    def _renew(self, parent: Hashable, child: Hashable) -> None:
        """After the edge parent–child was replaced: drop the kept results whose path
        runs through it and renew the matrices of the kept paths (the paths stay)."""
        step = self._step
        routes = self._routes
        for rk in self._through.get(child, ()):
            p, mats = routes[rk]
            if parent not in p:
                continue
            self._cache.pop(rk, None)
            i, j = p.index(parent), p.index(child)
            new = cast("np.ndarray | None", step[parent][child]) if j == i + 1 \
                else self._backwards(parent, child)  # (the edge as added is never _INVERSE)
            if new is None:
                routes[rk] = (p, None)
            elif mats is not None:
                mats[min(i, j)] = new
            else:
                routes[rk] = self._steps(p)

    def add_chain(self, base: Hashable, robot: Any, q: Any, *, times: Any = None,
                  kind: Literal["linear", "cubic"] = "linear", prefix: str = "") -> None:
        """Add every link of a serial chain as a frame attached to ``base``.

        Parameters
        ----------
        base : hashable
            The frame of the chain's base (an existing frame of the graph, or new).
        robot : Chain
            Anything with ``fk(q, links=True)`` (the pose of each joint's child link,
            then the tip, in the base) and ``link_names`` (their names).
        q : array_like, shape (n,) or (T, n)
            Joint positions; with ``times`` (T,), a time series.
        times : array_like, shape (T,), keyword-only
        kind : {"linear", "cubic"}, keyword-only
            Interpolation of a time series.
        prefix : str, keyword-only
            Prepended to every link name (``"left_"``: two arms of one URDF in one graph).

        Raises
        ------
        FrameGraphError
            If ``base`` is one of the link names, or a link is already connected to the
            graph other than through ``base`` (the graph is then left as it was: all the
            links are added, or none).

        Examples
        --------
        >>> import dualkin as dk
        >>> class Arm:      # any object with fk(q, links=True) and link_names
        ...     link_names = ["upper", "tool"]
        ...     def fk(self, q, links=False):
        ...         turn = dk.Displacement.exp(dk.DualVector([0, 0, q[0]], [0, 0, 0]))
        ...         reach = dk.Displacement.from_rotation_translation(np.eye(3), [1.0, 0, 0])
        ...         return dk.Displacement._new(np.stack([turn.rotation, (turn @ reach).rotation]),
        ...                                     np.stack([turn.translation,
        ...                                               (turn @ reach).translation]))
        >>> g = dk.FrameGraph()
        >>> g.add_chain("base", Arm(), [np.pi / 2])
        >>> np.round(g.get("base", "tool").translation, 12) + 0.0
        array([0., 1., 0.])
        """
        names = list(getattr(robot, "link_names", []))
        if prefix:
            names = [f"{prefix}{n}" for n in names]
        qa = np.asarray(q, dtype=float)
        Ts = robot.fk(qa, links=True)
        if not names or len(names) != Ts.shape[-1]:
            raise TypeError("FrameGraph.add_chain: robot.link_names must name each frame of "
                            f"robot.fk(q, links=True) ({Ts.shape[-1]}), got {names!r}")
        if base in names:
            raise FrameGraphError(
                f"FrameGraph.add_chain: the base frame {base!r} is a link of the chain (its "
                f"links: {', '.join(map(repr, names))}); give the frame the chain's base "
                "link is attached to")
        # all the links or none: a refused edge (a link already connected to the graph
        # elsewhere, e.g. a second robot with the same link names) leaves the graph as it was
        saved = (dict(self._edges), {k: dict(v) for k, v in self._adj.items()},
                 {k: dict(v) for k, v in self._step.items()}, dict(self._up))
        try:
            for i, name in enumerate(names):
                pose = Ts[..., i]
                if times is None:
                    self.add(base, name, pose)
                else:
                    self.add(base, name, (np.asarray(times, dtype=float), pose), kind=kind)
        except BaseException:
            self._edges, self._adj, self._step, self._up = saved
            self._forget()
            raise

    def _forget(self) -> None:
        """Drop every kept path and result (they are found again when looked up)."""
        self._cache.clear()
        self._routes.clear()
        for keys in self._through.values():
            keys.clear()
        for f in self._adj:
            self._through.setdefault(f, [])

    # ---------------------------------------------------------------- pickle and copy
    def __getstate__(self) -> dict[str, Any]:
        """The frames once each, the edges and the links towards the roots by the frames'
        numbers (pickle writes a float anew wherever it occurs: a NaN frame would become
        several unequal frames); the kept paths and results are found again."""
        frames = list(self._adj)
        number = {f: i for i, f in enumerate(frames)}
        edges = [(number[u], number[w], e.pose, e.interp, e.times, e.cov, e.mat)
                 for (u, w), e in self._edges.items()]
        up = [-1 if self._up[f] is _ROOT else number[self._up[f]] for f in frames]
        return {"frames": frames, "edges": edges, "up": up}

    def __setstate__(self, state: dict[str, Any]) -> None:
        FrameGraph.__init__(self)
        frames = state["frames"]
        for f in frames:  # in their order (a frame without edges too)
            self._adj[f] = {}
            self._step[f] = {}
            self._through[f] = []
        for i, j, pose, interp, times, cov, mat in state["edges"]:
            for arr in (times, cov, mat):  # (read-only as added; pickle makes them writable)
                if arr is not None:
                    arr.setflags(write=False)
            self._link(_Edge(frames[i], frames[j], pose, interp, times, cov, mat))
        self._up = {f: _ROOT if k < 0 else frames[k]
                    for f, k in zip(frames, state["up"], strict=True)}

    # ---------------------------------------------------------------- queries
    @property
    def frames(self) -> list[Hashable]:
        """Every frame, in the order they were added."""
        return list(self._adj)

    def __contains__(self, frame: object) -> bool:
        return frame in self._adj

    def __iter__(self) -> Iterator[Hashable]:
        return iter(self._adj)

    def __len__(self) -> int:
        return len(self._adj)

    def __repr__(self) -> str:
        return f"FrameGraph({len(self._adj)} frames, {len(self._edges)} edges)"

    def _check(self, frame: Hashable) -> None:
        if frame not in self._adj:
            known = ", ".join(map(repr, list(self._adj)[:20]))
            more = f" and {len(self._adj) - 20} more" if len(self._adj) > 20 else ""
            raise FrameGraphError(f"unknown frame {frame!r}; the frames are {known}{more}"
                                  if self._adj else f"unknown frame {frame!r}: the graph is "
                                  "empty")

    def _reroot(self, f: Hashable) -> None:
        """Make f the root of its tree (reverse the links from f to the old root)."""
        up = self._up
        prev: Hashable = _ROOT
        x: Hashable = f
        while x is not _ROOT:
            nxt = up[x]
            up[x] = prev
            prev, x = x, nxt

    def _find(self, a: Hashable, b: Hashable) -> list[Hashable] | None:
        """The path a … b (the one path of a forest), or None if they are not connected."""
        up = self._up
        climb_a: list[Hashable] = []
        at: dict[Hashable, int] = {}
        x: Hashable = a
        while x is not _ROOT:
            at[x] = len(climb_a)
            climb_a.append(x)
            x = up[x]
        climb_b: list[Hashable] = []
        y: Hashable = b
        while y not in at:
            if y is _ROOT:
                return None
            climb_b.append(y)
            y = up[y]
        return climb_a[:at[y] + 1] + climb_b[::-1]

    def path(self, a: Hashable, b: Hashable) -> list[Hashable]:
        """The frames from ``a`` to ``b``, both included.

        Examples
        --------
        >>> import dualkin as dk
        >>> g = dk.FrameGraph()
        >>> g.add("a", "b", dk.Displacement.identity())
        >>> g.add("b", "c", dk.Displacement.identity())
        >>> g.path("c", "a")
        ['c', 'b', 'a']
        """
        self._check(a)
        self._check(b)
        p = self._find(a, b)
        if p is None:
            raise FrameGraphError(f"frames {a!r} and {b!r} are not connected")
        return p

    def _route(self, a: Hashable, b: Hashable
               ) -> tuple[list[Hashable], list[np.ndarray] | None]:
        """The path from a to b and its edges' 4×4 matrices (None unless every edge is a
        single static pose), found once: a forest's paths never change, and a replaced
        edge renews the matrices (_renew)."""
        key = (a, b)
        hit = self._routes.get(key)
        if hit is not None:
            return hit
        p = self.path(a, b)
        if len(self._routes) >= _KEEP:  # a bound on what is kept (a graph that keeps growing)
            self._forget()
        hit = self._routes[key] = self._steps(p)
        through = self._through
        for f in p:
            through[f].append(key)
        return hit

    def _steps(self, p: list[Hashable]) -> tuple[list[Hashable], list[np.ndarray] | None]:
        """The path p with its edges' 4×4 matrices (None unless every edge is static)."""
        step = self._step
        mats: list[np.ndarray] = []
        u = p[0]
        for w in p[1:]:
            m = step[u][w]
            if m is None:
                return p, None
            if m is _INVERSE:
                m = self._backwards(w, u)
            mats.append(m)  # type: ignore[arg-type]
            u = w
        return p, mats

    def _backwards(self, u: Hashable, w: Hashable) -> np.ndarray | None:
        """The 4×4 of T_wu for the edge u → w (made from T_uw once, then kept)."""
        m = self._step[w][u]
        if m is _INVERSE:
            m = self._step[w][u] = _inverse4(self._step[u][w])  # type: ignore[arg-type]
        return m  # type: ignore[return-value]

    def _static_product(self, p: list[Hashable], mats: list[np.ndarray] | None
                        ) -> Displacement | None:
        """The product along a path of static edges with batched poses as plain (Q, ρ)
        arithmetic; None if an edge is a time series.  (Single poses, ``mats``, are
        multiplied in :meth:`get`.)"""
        if mats is not None and not mats:  # a == b
            return Displacement.identity()
        Q: np.ndarray | None = None
        rho: np.ndarray | None = None
        for u, w in itertools.pairwise(p):
            ekey = self._adj[u][w]
            edge = self._edges[ekey]
            if edge.pose is None:
                return None
            Qe, re = edge.pose.rotation, edge.pose.translation
            if ekey != (u, w):  # walked backwards: (Qᵀ, −Qᵀρ)
                Qe = np.swapaxes(Qe, -1, -2)
                re = -np.matmul(Qe, re[..., None])[..., 0]
            if Q is None:
                Q, rho = Qe, re
            else:
                rho = np.matmul(Q, re[..., None])[..., 0] + rho
                Q = np.matmul(Q, Qe)
        if Q is None:
            return Displacement.identity()
        assert rho is not None
        return Displacement._new(np.array(Q), np.array(rho))

    def get(self, a: Hashable, b: Hashable, times: Any = None, *,
            covariance: bool = False) -> Any:
        """The pose of frame ``b`` in frame ``a`` (T_ab), composed along the path.

        Parameters
        ----------
        a, b : hashable
        times : array_like, optional
            When the path has time series: the times to evaluate (any shape; the
            result has batch shape times.shape + the edges' batch).  On a path without
            one, the static lookup's pose (without covariance).
        covariance : bool, keyword-only
            Also return the covariance (…, 6, 6) of the result's left perturbation,
            propagated to first order from the edges that carry one (the others
            count as exact).

        Returns
        -------
        Displacement, or (Displacement, ndarray) with ``covariance=True``

        Examples
        --------
        >>> import dualkin as dk
        >>> g = dk.FrameGraph()
        >>> g.add("a", "b", dk.Displacement.exp(dk.DualVector([0, 0, 1.0], [1.0, 0, 0])),
        ...       covariance=np.eye(6) * 1e-4)
        >>> T, C = g.get("b", "a", covariance=True)
        >>> C.shape
        (6, 6)
        """
        key = (a, b)
        if times is None and not covariance:  # the static lookup: kept, or a few products
            hit = self._cache.get(key)
            if hit is not None:
                return hit
            p, mats = self._routes.get(key) or self._route(a, b)
            if mats:
                # ndarray.dot of 2-D arrays: the cheapest call for a small product (no
                # dispatch); the result's blocks are views of M, made read-only once
                M = mats[0]
                if len(mats) > 1:  # into two fresh buffers in turn (out=: no allocation each)
                    out, spare = np.empty((4, 4)), np.empty((4, 4))
                    for m in mats[1:]:
                        M = M.dot(m, out)
                        out, spare = spare, out
                M.setflags(write=False)
                fast = Displacement._wrap(M[:3, :3], M[:3, 3], readonly=True)
            else:
                fast = self._static_product(p, mats)  # type: ignore[assignment]
            if fast is not None:
                self._cache[key] = fast
                return fast
        else:
            p, _ = self._route(a, b)
            if times is not None:
                times = np.asarray(times, dtype=float)
            if not covariance and all(self._edges[self._adj[u][w]].interp is None
                                      for u, w in itertools.pairwise(p)):
                # no time series on the path: the static lookup (kept, in float64 for single
                # poses), whatever was looked up before
                return self.get(a, b)
        t = times
        pose: Displacement | None = None
        cov: np.ndarray | None = None
        for u, w in itertools.pairwise(p):
            ekey = self._adj[u][w]
            edge = self._edges[ekey]
            T, C = edge.at(t, covariance)
            if ekey != (u, w):  # walked backwards
                if covariance and C is not None:
                    T, C = invert_covariance(T, C)
                else:
                    T = T.inv()
            if covariance:
                if C is None:
                    C = np.zeros(T.shape + (6, 6))
                if pose is None:
                    pose, cov = T, np.broadcast_to(C, T.shape + (6, 6))
                else:
                    pose, cov = compose_covariance(pose, cov, T, C)
            else:
                pose = T if pose is None else pose @ T
        if pose is None:  # a == b
            pose = Displacement.identity()
            cov = np.zeros((6, 6))
        if covariance:
            return pose, cov
        return pose
