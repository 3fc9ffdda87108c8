"""Serial chains in dual form: the product of exponentials as a product of displacements.

A chain of n joints maps a configuration q (..., n) to the pose of its tip,

    T(q) = exp(θ₁ S₁) exp(θ₂ S₂) ⋯ exp(θₙ Sₙ) M,

where Sⱼ is joint j's screw at q = 0 in the base frame (a unit line ω + ε p × ω for a revolute
joint, a free vector ε v for a prismatic one), each factor an orthogonal dual tensor and M the
home pose of the tip.  The same map is evaluated here as Pinocchio evaluates it, joint frame
after joint frame (each joint's frame Xⱼ in the previous one, the joint's motion about its own
axis aⱼ), which needs no exponential of a general screw: the rotation of a revolute joint is
I + sin θ K + (1 − cos θ) K² with the constant matrices Xⱼ K, Xⱼ K² folded into one product
per joint (a (3N, 3) × (3, 9) matrix product over the batch).

Mimic joints (URDF ``<mimic>``) move with θⱼ = m qₖ + o: the chain has ``dof`` variables and
possibly more moving joints.  See ``docs/robots.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from .._backend import get_backend
from .._validate import frozen_getstate, frozen_setstate
from ..algebra.vector import DualVector
from ..errors import ChainError
from . import chain_fk
from .chain_jacobian import ChainJacobian, Singularity, jacobian_jets, singularity_of
from .displacement import Displacement

__all__ = ["Chain"]

_KINDS = ("revolute", "continuous", "prismatic")
_FRAMES = ("spatial", "body", "hybrid")
_NUMBA: list[Any] = []  # the module of compiled kernels, once loaded


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def _limits(limits: Any, names: tuple[str, ...]) -> np.ndarray:
    """(n, 2) float limits, checked: one (lower, upper) pair per joint, lower <= upper, no
    NaN, no lower of +inf or upper of -inf (a ChainError naming the joint otherwise)."""
    n = len(names)
    try:
        a = np.array(limits, dtype=float)
    except (TypeError, ValueError):
        raise ChainError(f"limits must be {n} (lower, upper) pairs of numbers, shape ({n}, 2)"
                         ) from None
    if n == 1 and a.shape == (2,):
        a = a.reshape(1, 2)
    if a.shape != (n, 2):
        hint = " (lower bounds then upper bounds, like rtb's qlim: pass its transpose)" if (
            a.shape == (2, n)) else ""
        raise ChainError(f"limits must have shape ({n}, 2), one (lower, upper) row per joint, "
                         f"got {a.shape}{hint}")
    for j, (lo, hi) in enumerate(a):
        if math.isnan(lo) or math.isnan(hi) or lo > hi or lo == math.inf or hi == -math.inf:
            raise ChainError(f"limits of joint {j} ({names[j]!r}): lower {lo:g}, upper {hi:g}; "
                             "need lower <= upper (lower may be -inf, upper +inf)")
    return a


def _mount_pose(pose: Any, where: str) -> tuple[np.ndarray, np.ndarray]:
    """(Q, p) of one pose given as a Displacement or a 4×4 matrix (checked)."""
    if not isinstance(pose, Displacement):
        try:
            a = np.asarray(pose, dtype=float)
        except (TypeError, ValueError):
            a = np.zeros(0)
        if a.shape != (4, 4):
            raise TypeError(f"{where}: the pose must be one Displacement or a 4x4 matrix, got "
                            f"{type(pose).__name__} of shape {np.shape(pose)}")
        pose = Displacement.from_matrix(a)
    if pose.shape != ():
        raise ChainError(f"{where}: one pose, not a batch of shape {pose.shape}")
    Q = np.asarray(pose.rotation, dtype=float)
    p = np.asarray(pose.translation, dtype=float)
    if not (np.all(np.isfinite(Q)) and np.all(np.isfinite(p))):
        raise ChainError(f"{where}: the pose is not finite")
    return Q, p


def _mount_name(name: Any, default: str, others: Sequence[str], where: str) -> str:
    """The new frame's name: ``default`` for None, otherwise a non-empty name that is not
    already another frame of the chain (``others``: a chain with two frames of one name
    writes a URDF with a duplicate link and cannot join a FrameGraph)."""
    if name is None:
        return default
    new = str(name)
    if not new:
        raise ChainError(f"{where}: name must be a non-empty frame name, got ''")
    if new in others:
        raise ChainError(f"{where}: name {new!r} is already a frame of the chain (its frames: "
                         f"{', '.join(map(repr, others))}); give the new frame its own name")
    return new


class Chain:
    """A serial kinematic chain (a robot arm): forward kinematics, Jacobians, IK.

    Build one with :meth:`from_urdf`, :meth:`from_dh` or :meth:`from_screws`.  Every method
    is batched over leading axes of the configuration ``q`` (shape ``(..., dof)``, radians for
    revolute joints and metres — the URDF's unit — for prismatic ones).

    Attributes
    ----------
    dof : int
        Number of joint variables.
    joint_names : tuple of str
        Names of the variables (the moving joints that are not mimic joints).
    kinds : tuple of str
        ``"revolute"``, ``"continuous"`` (a revolute joint without limits) or ``"prismatic"``.
    limits : ndarray, shape (dof, 2)
        Lower and upper limits; ±inf where there are none (continuous joints).
    link_names : tuple of str
        The child link of each moving joint, then the tip (the frames of ``fk(q, links=True)``).

    Examples
    --------
    >>> import numpy as np, dualkin as dk
    >>> S = dk.DualVector([[0, 0, 1], [0, 0, 1]], [[0, 0, 0], [0, -1, 0]])  # z axes at x=0, 1
    >>> arm = dk.Chain.from_screws(S, dk.Displacement.from_rotation_translation(np.eye(3),
    ...                                                                         [2, 0, 0]))
    >>> arm.fk([np.pi / 2, 0]).translation.round(12)
    array([0., 2., 0.])
    >>> arm.jacobian([0, 0], frame="hybrid").as_array()
    array([[0., 0.],
           [0., 0.],
           [1., 1.],
           [0., 0.],
           [2., 1.],
           [0., 0.]])
    """

    _Xa: np.ndarray
    _XQ: np.ndarray
    _Xp: np.ndarray
    _L: tuple[np.ndarray, np.ndarray]
    _P: np.ndarray
    _cache: dict[str, Any]
    _shape1: tuple[int]
    _mult: np.ndarray
    _off: np.ndarray
    _rev: np.ndarray
    _src: np.ndarray
    _tipQ: np.ndarray
    _tipp: np.ndarray
    base: str
    joint_names: tuple[str, ...]
    kinds: tuple[str, ...]
    limits: np.ndarray
    link_names: tuple[str, ...]
    moving_names: tuple[str, ...]
    name: str
    tip: str
    __slots__ = tuple(__annotations__)

    # ------------------------------------------------------------------ building
    def __init__(self, *, names: Sequence[str], kinds: Sequence[str], XQ: Any, Xp: Any,
                 axes: Any, tipQ: Any, tipp: Any, limits: Any,
                 moving_names: Sequence[str] | None = None, src: Sequence[int] | None = None,
                 mult: Any = None, off: Any = None, revolute: Sequence[bool] | None = None,
                 links: tuple[np.ndarray, np.ndarray] | None = None,
                 link_names: Sequence[str] | None = None, base: str = "base",
                 tip: str = "tip", name: str = "") -> None:
        """Low-level (use ``from_*``): joint frames ``XQ``, ``Xp`` in the previous ones, unit
        ``axes`` in them, the tip in the last; joint j moves by θ = mult[j] q[src[j]] + off[j]."""
        n = len(names)
        m = len(XQ)
        kinds = tuple(kinds)
        if len(kinds) != n or any(k not in _KINDS for k in kinds):
            raise ChainError(f"kinds must be {n} of {', '.join(_KINDS)}, got {kinds!r}")
        src = list(range(n)) if src is None else [int(s) for s in src]
        if len(src) != m or any(s < 0 or s >= n for s in src):
            raise ChainError("every moving joint needs the index of its variable")
        mult = np.ones(m) if mult is None else np.asarray(mult, dtype=float)
        off = np.zeros(m) if off is None else np.asarray(off, dtype=float)
        rev = (np.array([kinds[s] != "prismatic" for s in src]) if revolute is None
               else np.asarray(revolute, dtype=bool))
        axes = np.asarray(axes, dtype=float).reshape(m, 3)
        norms = np.linalg.norm(axes, axis=1)
        if np.any(~np.isfinite(norms)) or np.any(norms < 1e-12):
            raise ChainError("a joint axis is zero or not finite")
        axes = axes / norms[:, None]
        limits = _limits(limits, tuple(str(x) for x in names))
        for arr in (XQ, Xp, tipQ, tipp, mult, off):
            if not np.all(np.isfinite(arr)):
                raise ChainError("joint frames, multipliers and offsets must be finite")
        XQ = np.asarray(XQ, dtype=float).reshape(m, 3, 3)
        Xp = np.asarray(Xp, dtype=float).reshape(m, 3)
        ro = object.__setattr__
        ro(self, "joint_names", tuple(str(s) for s in names))
        ro(self, "kinds", kinds)
        ro(self, "moving_names", tuple(moving_names) if moving_names is not None
           else self.joint_names)
        ro(self, "link_names", tuple(link_names) if link_names is not None
           else (*(f"link{j + 1}" for j in range(m)), tip))
        if len(self.moving_names) != m or len(self.link_names) != m + 1:
            raise ChainError("one name per moving joint and per link (plus the tip)")
        ro(self, "base", base)
        ro(self, "tip", tip)
        ro(self, "name", name)
        P = np.empty((m, 3, 9))
        for j in range(m):
            K = _skew(axes[j])
            P[j, :, 0:3] = XQ[j]
            P[j, :, 3:6] = XQ[j] @ K
            P[j, :, 6:9] = XQ[j] @ K @ K
        if links is None:
            LQ, Lp = np.broadcast_to(np.eye(3), (m, 3, 3)), np.zeros((m, 3))
        else:
            LQ, Lp = np.asarray(links[0], float).reshape(m, 3, 3), np.asarray(
                links[1], float).reshape(m, 3)
        for k, v in (("_XQ", XQ), ("_Xp", Xp), ("_Xa", np.einsum("jab,jb->ja", XQ, axes)),
                     ("_P", P), ("_tipQ", np.asarray(tipQ, float).reshape(3, 3)),
                     ("_tipp", np.asarray(tipp, float).reshape(3)), ("_mult", mult),
                     ("_off", off), ("_rev", rev), ("_src", np.asarray(src, dtype=np.int64)),
                     ("limits", limits), ("_L", (np.array(LQ), np.array(Lp)))):
            if isinstance(v, tuple):
                for a in v:
                    a.setflags(write=False)
            else:
                v = np.array(v)
                v.setflags(write=False)
            ro(self, k, v)
        ro(self, "_cache", {})
        ro(self, "_shape1", (len(self.joint_names),))  # the shape of one configuration

    def __setattr__(self, name: str, value: Any) -> None:  # frozen
        raise AttributeError("Chain is immutable")

    def __getstate__(self) -> dict[str, Any]:
        """Pickle and copy (e.g. to worker processes) by the frozen attributes; the cache of
        derived arrays starts empty and is rebuilt on demand."""
        return frozen_getstate(self, {"_cache": {}})

    __setstate__ = frozen_setstate  # the arrays read-only again

    @classmethod
    def from_urdf(cls, source: Any, base: str | None = None, tip: str | None = None) -> Chain:
        """The chain from ``base`` to ``tip`` of a URDF (a file path or the XML text).

        Parameters
        ----------
        source : str or path-like or bytes
            A URDF file, or its text (a string starting with ``<``).
        base, tip : str, optional
            Link names; ``base`` defaults to the root link, ``tip`` to the only leaf (a tree
            with branches — a gripper's fingers, a head beside an arm — needs ``tip``).  On
            two branches (a sole and a hand), the path climbs from ``base`` to their common
            ancestor, the joints on the way up moving by −q, then goes down to ``tip``.

        Raises
        ------
        URDFError
            One line for a missing or ambiguous link (listing the links), a hostile or
            malformed file (DOCTYPE/ENTITY, larger than 32 MiB, cycles, missing parents, zero
            axes, non-finite numbers), xacro, or a floating/planar joint on the path.

        Examples
        --------
        >>> import dualkin as dk
        >>> urdf = '''<robot name="r"><link name="a"/><link name="b"/>
        ...   <joint name="j" type="revolute"><parent link="a"/><child link="b"/>
        ...   <axis xyz="0 0 1"/><limit lower="-1" upper="1"/></joint></robot>'''
        >>> arm = dk.Chain.from_urdf(urdf)
        >>> arm.joint_names, arm.limits.tolist()
        (('j',), [[-1.0, 1.0]])
        """
        from .urdf import read_urdf

        path = read_urdf(source, base, tip)
        joints = path.joints
        moving = [j.name for j in joints]
        # the variables: the joints of the path that mimic none, then the joints off the path
        # that joints on it mimic (moving only through them)
        free = [j for j in (*joints, *path.sources) if j.mimic is None]
        index = {j.name: i for i, j in enumerate(free)}
        by_name = {j.name: j for j in (*joints, *path.sources)}
        src, mult, off = [], [], []
        lims = {j.name: (j.lower, j.upper) for j in free}
        for j in joints:
            m_, o_, cur = 1.0, 0.0, j
            seen = {j.name}
            while cur.mimic is not None:
                target, mm, oo = cur.mimic
                o_ = o_ + m_ * oo
                m_ = m_ * mm
                if target in seen:
                    raise ChainError(f"mimic joints form a cycle through {target!r}")
                seen.add(target)
                cur = by_name[target]
            sign = -1.0 if j.reversed else 1.0  # walked up: the motion is by −θ
            src.append(index[cur.name])
            mult.append(sign * m_)
            off.append(sign * o_)
            if cur is not j and m_ != 0.0:  # a mimic joint's own limits narrow its source's
                a, b = sorted(((j.lower - o_) / m_, (j.upper - o_) / m_))
                lims[cur.name] = (max(lims[cur.name][0], a), min(lims[cur.name][1], b))
                if lims[cur.name][0] > lims[cur.name][1]:
                    raise ChainError(
                        f"joint {j.name!r} mimics {cur.name!r} ({m_:g} q + {o_:g}) but its "
                        f"limits [{j.lower:g}, {j.upper:g}] allow no value within "
                        f"{cur.name!r}'s")
        if not free:
            raise ChainError(f"no moving joint between {path.base!r} and {path.tip!r}")
        links = None  # each link frame in its joint's frame after the motion
        if any(j.reversed for j in joints):
            eye = (np.eye(3), np.zeros(3))
            links = (np.array([(j.link or eye)[0] for j in joints]),
                     np.array([(j.link or eye)[1] for j in joints]))
        return cls(
            names=[j.name for j in free], kinds=[j.kind for j in free],
            XQ=np.array([j.rotation for j in joints]).reshape(-1, 3, 3),
            Xp=np.array([j.translation for j in joints]).reshape(-1, 3),
            axes=np.array([j.axis for j in joints]).reshape(-1, 3),
            tipQ=path.tip_rotation, tipp=path.tip_translation,
            limits=[lims[j.name] for j in free], moving_names=moving, src=src,
            mult=mult, off=off, revolute=[j.kind != "prismatic" for j in joints],
            links=links, link_names=[*(j.child for j in joints), path.tip], base=path.base,
            tip=path.tip, name=path.robot)

    @classmethod
    def from_screws(cls, screws: DualVector, home: Displacement, *,
                    kinds: Sequence[str] | str | None = None, limits: Any = None,
                    names: Sequence[str] | None = None) -> Chain:
        """The chain of the product of exponentials exp(q₁ S₁) ⋯ exp(qₙ Sₙ) M.

        Parameters
        ----------
        screws : DualVector, shape (n,)
            Each joint's twist at q = 0 in the base frame, (ω, v): a revolute joint's line
            ω + ε p × ω (‖ω‖ = 1, or the joint's speed ratio), a prismatic joint's ε v.
        home : Displacement
            M, the tip's pose at q = 0.
        kinds : sequence of str or str, optional
            Per joint ``"revolute"``/``"continuous"``/``"prismatic"`` (or a string such as
            ``"RRP"``); default: revolute where ω ≠ 0, prismatic where ω = 0.
        limits : array_like, shape (n, 2), optional
            Default ±inf.

        Raises
        ------
        ChainError
            For a screw with pitch (ω · v ≠ 0: helical joints are not supported), a zero
            screw, or kinds that contradict the screws.

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> slide = dk.Chain.from_screws(dk.DualVector([[0, 0, 0]], [[1, 0, 0]]),
        ...                              dk.Displacement.identity(), limits=[[0, 0.5]])
        >>> slide.kinds, slide.fk([0.2]).translation
        (('prismatic',), array([0.2, 0. , 0. ]))
        """
        from .dh import parse_names, screw_frames

        n, kinds_t, XQ, Xp, axes, mult, prev = screw_frames(screws, home, kinds)
        lim = np.tile([-math.inf, math.inf], (n, 1)) if limits is None else limits
        return cls(names=parse_names(names, n, "from_screws"), kinds=kinds_t,
                   XQ=XQ, Xp=Xp, axes=axes, tipQ=home.rotation,
                   tipp=np.asarray(home.translation) - prev, limits=lim, mult=mult)

    @classmethod
    def from_dh(cls, table: Any, convention: str = "standard", *,
                kinds: Sequence[str] | str | None = None, limits: Any = None,
                names: Sequence[str] | None = None) -> Chain:
        """The chain of a Denavit–Hartenberg table.

        Parameters
        ----------
        table : array_like, shape (n, 4), or mapping
            Rows ``(theta, d, a, alpha)`` (or a mapping with those keys, each of length n):
            θ is the offset added to a revolute joint's variable, d the offset added to a
            prismatic one's.
        convention : {"standard", "modified"}
            Standard (distal): Tᵢ = Rz(θᵢ) Tz(dᵢ) Tx(aᵢ) Rx(αᵢ); modified (proximal, Craig):
            Tᵢ = Rx(αᵢ) Tx(aᵢ) Rz(θᵢ) Tz(dᵢ), row i holding α_{i−1}, a_{i−1} as Craig's
            table does (and as the Robotics Toolbox's ``mdh=True`` links).
        kinds : sequence of str or str, optional
            Per joint ``"revolute"``, ``"continuous"`` or ``"prismatic"``, or one string of
            the letters R, C, P such as ``"RRPRRR"``; default all revolute.
        limits : array_like, shape (n, 2), optional
            (lower, upper) per joint, in the units of its variable (±inf for none: the
            default). Not (2, n) as the Robotics Toolbox's ``qlim``: pass ``qlim.T``.
        names : sequence of str, optional
            n distinct joint names; default ``q1`` … ``qn``.

        Returns
        -------
        Chain
            Its tip is the last DH frame (frame n); ``fk(q, links=True)`` gives frames 1 … n
            and the tip. A base or tool transform (the Robotics Toolbox's ``base`` and
            ``tool``) is added with :meth:`with_base` and :meth:`with_tool`.

        Raises
        ------
        ChainError
            For a table that is not (n, 4) finite real numbers (or a mapping of exactly the
            four keys), an unknown convention, kinds, limits or names that do not fit.

        Notes
        -----
        Equal, to rounding, to the Robotics Toolbox's ``DHRobot`` of ``RevoluteDH`` /
        ``PrismaticDH`` links (``RevoluteMDH`` / ``PrismaticMDH`` for "modified") with
        identity base and tool: a revolute link's row is ``(offset, d, a, alpha)``, a
        prismatic link's ``(theta, offset, a, alpha)`` (the toolbox ignores its ``d``). A
        link with ``flip=True`` turns by −q: use −q for that joint (its limits negated and
        swapped, its Jacobian column negated).

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> planar = dk.Chain.from_dh([[0, 0, 1, 0], [0, 0, 1, 0]])  # two links of length 1
        >>> planar.fk([0, np.pi / 2]).translation.round(12)
        array([1., 1., 0.])
        """
        from .dh import dh_frames, parse_names

        n, k_t, XQ, Xp, LQ, Lp, tipQ, tipp = dh_frames(table, convention, kinds)
        lim = np.tile([-math.inf, math.inf], (n, 1)) if limits is None else limits
        return cls(names=parse_names(names, n, "from_dh"), kinds=k_t, XQ=XQ, Xp=Xp,
                   axes=np.tile([0.0, 0.0, 1.0], (n, 1)), tipQ=tipQ, tipp=tipp, limits=lim,
                   links=(LQ, Lp))

    # ---------------------------------------------------------------- properties
    @property
    def dof(self) -> int:
        """Number of joint variables."""
        return len(self.joint_names)

    @property
    def screws(self) -> DualVector:
        """Each moving joint's twist at q = 0 in the base frame, DualVector (m,).

        ω + ε p × ω for revolute joints (times the mimic multiplier), ε v for prismatic ones:
        with θⱼ = m qₖ + o, ``fk(q) = Π exp(qₖ Sⱼ + o Ŝⱼ) @ home`` (m = dof unless mimic).
        """
        c = self._cache.get("screws")
        if c is None:
            q0 = np.zeros(self.dof)
            w, pj, _, _ = self._forward(q0[None], joints=True, offsets=False)
            w, pj = w[0], pj[0]
            real = np.where(self._rev[:, None], w, 0.0) * self._mult[:, None]
            dual = np.where(self._rev[:, None], np.cross(pj, w), w) * self._mult[:, None]
            c = DualVector._new(real, dual)
            self._cache["screws"] = c
        return c

    @property
    def home(self) -> Displacement:
        """M, the tip's pose with every moving joint at θ = 0 (q = 0 unless mimic offsets).

        ``fk(q) = exp(θ₁ S₁) ⋯ exp(θₘ Sₘ) @ home`` with θⱼ = qⱼ (θⱼ = m qₖ + o for a mimic
        joint, S the unscaled :attr:`screws` divided by m).
        """
        *_, Q, p = self._forward(np.zeros((1, self.dof)), offsets=False)
        return Displacement._new(Q[0], p[0])

    def to_urdf(self, path: Any = None, *, name: str | None = None) -> str:
        """The chain as URDF text (and written to ``path``, atomically, when given).

        Each joint frame is parallel to the base frame and sits on the joint's axis, so a
        calibrated chain (:func:`~dualkin.calibrate_chain`) goes back to the tools that read
        URDF; :meth:`from_urdf` of the text gives the same forward kinematics to rounding.

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> S = dk.DualVector([[0, 0, 1], [0, 0, 1]], [[0, 0, 0], [0, -1, 0]])
        >>> arm = dk.Chain.from_screws(S, dk.Displacement.from_rotation_translation(
        ...     np.eye(3), [2, 0, 0]))
        >>> again = dk.Chain.from_urdf(arm.to_urdf(), base="base", tip=arm.tip)
        >>> bool(np.allclose(again.fk([0.4, -1.0]).as_matrix(), arm.fk([0.4, -1.0]).as_matrix()))
        True
        """
        import os
        import tempfile

        from .urdf_write import chain_to_urdf

        text = chain_to_urdf(self, name)
        if path is not None:
            target = os.fspath(path)
            fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(target)) or ".",
                                       prefix=".urdf-", suffix=".tmp")
            try:
                with os.fdopen(fd, "w", encoding="utf-8") as fh:
                    fh.write(text)
                os.replace(tmp, target)
            except BaseException:
                if os.path.exists(tmp):
                    os.unlink(tmp)
                raise
        return text

    def __repr__(self) -> str:
        return f"Chain({self.name or 'robot'}: {self.base} -> {self.tip}, dof={self.dof})"

    # ---------------------------------------------------------------- mounting
    def with_base(self, pose: Any, *, name: str | None = None) -> Chain:
        """The same chain mounted at ``pose`` in a new base frame: ``fk(q)`` becomes
        ``pose @ fk(q)``, and the spatial and hybrid Jacobians are in the new base's axes.

        Parameters
        ----------
        pose : Displacement or array_like (4, 4)
            The pose of the chain's base (its old base frame) in the new base frame, e.g.
            the Robotics Toolbox's ``robot.base`` or a robot standing on a table.
        name : str, optional
            The new base frame's name (default: the old one's); not the name of a link.

        Raises
        ------
        TypeError
            ``pose`` is neither a Displacement nor a 4 × 4 matrix.
        ChainError
            ``pose`` is a batch or not finite, or ``name`` is empty or a link's name.

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> arm = dk.Chain.from_dh([[0, 0, 1, 0], [0, 0, 1, 0]])
        >>> B = dk.Displacement.from_rotation_translation(np.eye(3), [0, 0, 0.5])
        >>> E = dk.Displacement.from_rotation_translation(np.eye(3), [0.1, 0, 0])
        >>> mounted = arm.with_base(B, name="table").with_tool(E, name="tcp")
        >>> q = [0.3, -0.2]
        >>> bool(mounted.fk(q).allclose(B @ arm.fk(q) @ E)), mounted.base, mounted.tip
        (True, 'table', 'tcp')
        """
        BQ, Bp = _mount_pose(pose, "with_base")
        if len(self._XQ) == 0:
            tipQ, tipp = BQ @ self._tipQ, BQ @ self._tipp + Bp
            XQ, Xp = self._XQ, self._Xp
        else:
            XQ, Xp = np.array(self._XQ), np.array(self._Xp)
            XQ[0], Xp[0] = BQ @ self._XQ[0], BQ @ self._Xp[0] + Bp
            tipQ, tipp = self._tipQ, self._tipp
        base = _mount_name(name, self.base, self.link_names, "with_base")
        return self._rebuilt(XQ=XQ, Xp=Xp, tipQ=tipQ, tipp=tipp, base=base)

    def with_tool(self, pose: Any, *, name: str | None = None) -> Chain:
        """The same chain with a tool at ``pose`` in its tip frame: ``fk(q)`` becomes
        ``fk(q) @ pose``, and the body and hybrid Jacobians are those of the tool frame.

        Parameters
        ----------
        pose : Displacement or array_like (4, 4)
            The pose of the tool (the TCP) in the old tip frame, e.g. the Robotics
            Toolbox's ``robot.tool`` or a gripper's fingertip offset.
        name : str, optional
            The new tip frame's name (default: the old one's); the last of
            :attr:`link_names`; not the name of the base or of another link.

        Raises
        ------
        TypeError
            ``pose`` is neither a Displacement nor a 4 × 4 matrix.
        ChainError
            ``pose`` is a batch or not finite, or ``name`` is empty or another frame's name.

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> arm = dk.Chain.from_dh([[0, 0, 1, 0]])                 # one link of length 1
        >>> tcp = dk.Displacement.from_rotation_translation(np.eye(3), [0.2, 0, 0])
        >>> arm.with_tool(tcp).fk([np.pi / 2]).translation.round(12) + 0.0
        array([0. , 1.2, 0. ])
        """
        EQ, Ep = _mount_pose(pose, "with_tool")
        tip = _mount_name(name, self.tip, (self.base, *self.link_names[:-1]), "with_tool")
        return self._rebuilt(tipQ=self._tipQ @ EQ, tipp=self._tipQ @ Ep + self._tipp, tip=tip,
                             link_names=(*self.link_names[:-1], tip))

    def _rebuilt(self, **changes: Any) -> Chain:
        """A new Chain of this one's description with some of its parts changed."""
        axes = np.einsum("jba,jb->ja", self._XQ, self._Xa) if len(self._XQ) else np.zeros(
            (0, 3))  # the axes in their joint frames (_Xa = XQ axis)
        parts: dict[str, Any] = dict(
            names=self.joint_names, kinds=self.kinds, XQ=self._XQ, Xp=self._Xp, axes=axes,
            tipQ=self._tipQ, tipp=self._tipp, limits=self.limits,
            moving_names=self.moving_names, src=self._src, mult=self._mult, off=self._off,
            revolute=self._rev, links=self._L, link_names=self.link_names, base=self.base,
            tip=self.tip, name=self.name)
        parts.update(changes)
        return Chain(**parts)

    # ---------------------------------------------------------------- internals
    def _q(self, q: Any, where: str) -> tuple[np.ndarray, tuple[int, ...]]:
        if type(q) is np.ndarray and q.dtype == np.float64 and q.shape == self._shape1:
            return q[None], ()  # one configuration, as it comes (the common call)
        a = q if type(q) is np.ndarray else np.asarray(q)
        if a.dtype.kind not in "fiub":
            raise TypeError(f"{where}: q must be a real array, got dtype {a.dtype}")
        a = a.astype(np.float64, copy=False)
        if a.ndim == 0 or a.shape[-1] != self.dof:
            raise ChainError(f"{where}: q must have shape (..., {self.dof}), got {a.shape}")
        return a.reshape(-1, self.dof), a.shape[:-1]

    def _theta(self, q2: np.ndarray, offsets: bool = True) -> np.ndarray:
        th = q2[:, self._src] * self._mult
        return th + self._off if offsets else th

    def _forward(self, q2: np.ndarray, *, joints: bool = False, links: bool = False,
                 offsets: bool = True) -> tuple[Any, ...]:
        """The numpy FK of a flat batch, batch axis first: (W, PJ (B, m, 3), Q, p[, LQ, LP]).

        ``W``: each moving joint's axis in the base frame, ``PJ``: its frame's origin;
        ``links``: also the child-link frames (lists of (B, 3, 3), (B, 3)).
        """
        out = chain_fk.forward(self, q2, joints=joints, links=links, offsets=offsets)
        W, PJ, Q, p = out[:4]
        res: list[Any] = [None if W is None else W.transpose(2, 0, 1),
                          None if PJ is None else PJ.transpose(2, 0, 1),
                          Q.transpose(2, 0, 1), p.T]
        if links:
            res += [[a.transpose(2, 0, 1) for a in out[4]], [a.T for a in out[5]]]
        return tuple(res)

    def _numba(self) -> Any:  # the compiled kernels (imports numba: that backend only)
        if get_backend() != "numba":
            return None
        if not _NUMBA:
            from .. import _numba_chain
            _NUMBA.append(_numba_chain)
        return _NUMBA[0]

    # ------------------------------------------------------------- kinematics
    def fk(self, q: Any, *, links: bool = False) -> Displacement:
        """The tip's pose T(q) in the base frame, batch shape ``q.shape[:-1]``.
        With ``links=True`` the frames of every moving joint's child link then the tip,
        batch shape ``q.shape[:-1] + (m + 1,)`` (m = dof unless there are mimic joints),
        named by :attr:`link_names`.

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> arm = dk.Chain.from_dh([[0, 0, 1, 0], [0, 0, 1, 0]])
        >>> arm.fk(np.zeros((4, 3, 2))).shape, arm.fk([0, 0], links=True).shape
        ((4, 3), (3,))
        """
        q2, shape = self._q(q, "fk")
        nb = self._numba()
        if links:
            *_, Q, p, LQ, LP = self._forward(q2, links=True)
            Qa = np.stack([*LQ, Q], axis=1)
            pa = np.stack([*LP, p], axis=1)
            m1 = Qa.shape[1]
            return Displacement._new(Qa.reshape(*shape, m1, 3, 3), pa.reshape(*shape, m1, 3))
        if nb is not None:
            Q, p = nb.fk(self, q2)
        elif q2.shape[0] <= chain_fk.SMALL:
            Q, p = chain_fk.small_batch(self, q2, None)
        elif q2.shape[0] <= chain_fk.CHUNK:  # one chunk: its arrays as views, batch first
            _, _, Qc, pc = chain_fk.forward(self, q2)
            Q, p = Qc.transpose(2, 0, 1), pc.T
        else:
            Q, p = np.empty((len(q2), 3, 3)), np.empty((len(q2), 3))
            C = chain_fk.CHUNK
            for i in range(0, len(q2), C):
                _, _, Qc, pc = chain_fk.forward(self, q2[i:i + C])
                Q[i:i + C] = Qc.transpose(2, 0, 1)
                p[i:i + C] = pc.T
        # fresh arrays of this call, never seen by the caller: wrapped as they are
        if not shape:
            return Displacement._wrap(Q[0], p[0])
        return Displacement._wrap(Q.reshape(shape + (3, 3)), p.reshape(shape + (3,)))

    def _columns(self, q2: np.ndarray, frame: str) -> tuple[np.ndarray, np.ndarray]:
        """Jacobian parts (B, n, 3) ω and v in ``frame`` (flat batch)."""
        if frame not in _FRAMES:
            raise ChainError(f"frame must be one of {', '.join(_FRAMES)}, got {frame!r}")
        nb = self._numba()
        if nb is not None:
            return nb.jacobian(self, q2, _FRAMES.index(frame))
        if q2.shape[0] <= chain_fk.SMALL:
            return chain_fk.small_batch(self, q2, frame)
        C = chain_fk.CHUNK
        if q2.shape[0] > C:
            out_w, out_v = np.empty((len(q2), self.dof, 3)), np.empty((len(q2), self.dof, 3))
            for i in range(0, len(q2), C):
                out_w[i:i + C], out_v[i:i + C], _, _ = chain_fk.columns(self, q2[i:i + C], frame)
            return out_w, out_v
        w, v, _, _ = chain_fk.columns(self, q2, frame)
        return w, v

    def _aggregate(self, cols: np.ndarray, batch_last: bool = False) -> np.ndarray:
        """Moving-joint columns → variable columns (mimic multipliers): (B, m, 3) → (B, n, 3),
        or with ``batch_last`` (m, 3, B) → (n, 3, B)."""
        if len(self._src) == self.dof and np.all(self._src == np.arange(self.dof)) and np.all(
                self._mult == 1.0):
            return cols
        c = cols if batch_last else cols.transpose(1, 2, 0)
        out = np.zeros((self.dof, *c.shape[1:]))
        np.add.at(out, self._src, c * self._mult[:, None, None])
        return out if batch_last else out.transpose(2, 0, 1)

    def jacobian(self, q: Any, frame: str = "spatial") -> ChainJacobian:
        """The geometric Jacobian: column i is the twist of the tip per unit speed of joint i.

        Parameters
        ----------
        q : array_like, shape (..., dof)
        frame : {"spatial", "body", "hybrid"}
            ``"spatial"``: twists in the base frame, v the velocity of the body point at the
            base origin (Pinocchio's WORLD); ``"body"``: in the tip frame (Pinocchio's LOCAL,
            rtb's ``jacobe``); ``"hybrid"``: base axes, v the tip point's velocity (Pinocchio's
            LOCAL_WORLD_ALIGNED, rtb's ``jacob0``).

        Returns
        -------
        ChainJacobian, batch shape (..., dof)
            A DualVector of the columns; ``.as_array()`` is (..., 6, dof) in (ω, v) order.

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> arm = dk.Chain.from_dh([[0, 0, 1, 0], [0, 0, 1, 0]])
        >>> J = arm.jacobian(np.zeros((5, 2)), frame="body")
        >>> J.shape, J.as_array().shape, J.frame
        ((5, 2), (5, 6, 2), 'body')
        """
        q2, shape = self._q(q, "jacobian")
        w, v = self._columns(q2, frame)
        n = self.dof
        return ChainJacobian._make(w.reshape(*shape, n, 3), v.reshape(*shape, n, 3), frame)

    def jacobian_derivative(self, q: Any, dq: Any, *higher: Any, frame: str = "spatial",
                            order: int = 1) -> ChainJacobian:
        """The time derivative of order ``order`` of the Jacobian along a joint trajectory.

        Müller's Lie-bracket formulas: in the spatial frame J̇ᵢ = Σ_{j<i} [Jⱼ, Jᵢ] q̇ⱼ (the
        bracket [a, b] = (ω_a × ω_b, ω_a × v_b − ω_b × v_a)); the body and hybrid Jacobians
        are Ad(P⁻¹) J with P the tip pose (or its translation), whose derivatives follow
        from d/dt Ad(P⁻¹) X = Ad(P⁻¹)(Ẋ − [V_P, X]).  Higher orders apply the same rules
        with Leibniz's formula, given ``q̈, q⃛, …`` as ``higher`` (``order − 1`` arrays):
        the result is exact at every order (no series, no finite differences).

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> arm = dk.Chain.from_dh([[0, 0, 1, 0], [0, 0, 1, 0]])
        >>> dJ = arm.jacobian_derivative([0.3, 0.2], [1.0, 0.0], frame="hybrid")
        >>> dJ.as_array().shape
        (6, 2)
        """
        if not isinstance(order, (int, np.integer)) or order < 1:
            raise ChainError(f"jacobian_derivative: order must be an integer >= 1, got {order!r}")
        if len(higher) != order - 1:
            raise ChainError(f"jacobian_derivative: order {order} needs q, dq and "
                             f"{order - 1} higher derivatives (ddq, ...), got {len(higher)}")
        if frame not in _FRAMES:
            raise ChainError(f"frame must be one of {', '.join(_FRAMES)}, got {frame!r}")
        arrays = [np.asarray(a, dtype=float) for a in (q, dq, *higher)]
        try:
            shape = np.broadcast_shapes(*(a.shape for a in arrays))
        except ValueError:
            raise ChainError("jacobian_derivative: q and its derivatives do not broadcast "
                             f"({', '.join(str(a.shape) for a in arrays)})") from None
        arrays = [np.broadcast_to(a, shape) for a in arrays]
        q2, bshape = self._q(arrays[0], "jacobian_derivative")
        ders = [self._theta(a.reshape(-1, self.dof), offsets=False) for a in arrays[1:]]
        W, PJ, Q, p = self._forward(q2, joints=True)
        w, v = jacobian_jets(W, PJ, self._rev, Q, p, ders, order, frame)
        n = self.dof
        return ChainJacobian._make(self._aggregate(w).reshape(*bshape, n, 3),
                                   self._aggregate(v).reshape(*bshape, n, 3), frame)

    def manipulability(self, q: Any, *, axes: str = "all") -> np.ndarray:
        """Yoshikawa's manipulability √det(J Jᵀ) of the hybrid Jacobian, shape (...).

        ``axes="all"``: the whole 6 × n Jacobian, 0 for chains with fewer than 6 joints
        (J Jᵀ is singular); ``"trans"``: its linear rows only, the tip point's velocity in the
        base axes (0 below 3 joints); ``"rot"``: its angular rows only. Equal to the Robotics
        Toolbox's ``manipulability(q, axes=...)`` (its ``jacob0``).

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> arm = dk.Chain.from_dh([[0, 0.3, 0, np.pi / 2], [0, 0, 0.4, 0], [0, 0, 0.3, 0],
        ...                         [0, 0.2, 0, np.pi / 2], [0, 0.1, 0, -np.pi / 2],
        ...                         [0, 0.1, 0, 0]])
        >>> m = arm.manipulability(np.array([[0.1, 0.5, -0.7, 0.3, 0.9, 0.0],
        ...                                  [0.1, 0.5, 0.0, 0.3, 0.9, 0.0]]))  # 2nd: stretched
        >>> bool(m[0] > 1e-3), bool(m[1] < 1e-6)
        (True, True)
        >>> arm3 = dk.Chain.from_dh([[0, 0.3, 0, np.pi / 2], [0, 0, 0.4, 0], [0, 0, 0.3, 0]])
        >>> q3 = [0.1, 0.5, -0.7]
        >>> float(arm3.manipulability(q3)), round(float(arm3.manipulability(q3, axes="trans")), 4)
        (0.0, 0.0499)
        """
        rows = {"all": slice(0, 6), "rot": slice(0, 3), "trans": slice(3, 6)}
        if axes not in rows:
            raise ValueError(f"manipulability: axes is 'all', 'trans' or 'rot', got {axes!r}")
        q2, shape = self._q(q, "manipulability")
        if self.dof < (6 if axes == "all" else 3):  # 0, or NaN for a non-finite q
            return np.where(np.isfinite(q2).all(axis=-1), 0.0, np.nan).reshape(shape)
        w, v = self._columns(q2, "hybrid")
        J = np.concatenate([w, v], axis=-1)[..., rows[axes]]  # (B, n, k): Jᵀ, n >= k
        # √det(J Jᵀ) is the product of J's k singular values, = |det J| when J is square and
        # |det R| of Jᵀ = Q R otherwise: these factorisations are backward stable, so at a
        # singularity the measure is ~1e-16 ‖J‖ᵏ, where √ of the rounded det(J Jᵀ) would be
        # ~1e-8 ‖J‖ᵏ (half the digits lost).  The SVD has less call overhead than QR for a
        # few configurations.  A non-finite J is NaN, not given to LAPACK (whose pivoting
        # may take a NaN for a zero and answer 0).
        bad = ~np.isfinite(J).all(axis=(-2, -1))
        if bad.any():
            J = np.where(bad[:, None, None], 0.0, J)
        if J.shape[-2] == J.shape[-1]:
            m = np.abs(np.linalg.det(J))
        elif len(J) > 16:
            R = np.linalg.qr(J, mode="r")
            m = np.abs(np.prod(np.diagonal(R, axis1=-2, axis2=-1), axis=-1))
        else:
            m = np.prod(np.linalg.svd(J, compute_uv=False), axis=-1)
        return np.where(bad, np.nan, m).reshape(shape)

    def singularity(self, q: Any, *, tol: float = 1e-6) -> Singularity:
        """The twists the arm cannot produce at q and the wrenches it resists without effort.

        The spatial Jacobian's columns are the joint lines (twists); where they become
        linearly dependent (a singular value ≤ ``tol`` times the largest) some twist is out of
        reach.  See :class:`Singularity`.

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> arm = dk.Chain.from_dh([[0, 0, 1, 0], [0, 0, 1, 0]])
        >>> s = arm.singularity([0.3, 0.0])  # stretched: both lines in one plane with the tip
        >>> int(s.rank), s.twists.shape
        (2, (4,))
        """
        J = self.jacobian(q, "spatial")
        return singularity_of(J, tol, self.joint_names)

    def ik(self, target: Displacement, q0: Any = None, *, position_tol: float = 1e-4,
           rotation_tol: float = 1e-3, limits: bool = True, restarts: int = 50,
           seed: Any = None, mask: Any = None, max_iterations: int = 100) -> Any:
        """Inverse kinematics: configurations whose tip pose is ``target`` (batched LM).

        Levenberg–Marquardt on the hybrid Jacobian, batched over the targets, with restarts
        from random configurations within the limits; never leaves them.  ``success`` is
        decided from a fresh FK: both errors within their tolerances.  See
        :func:`dualkin.kinematics.ik.solve_ik` for every parameter and :class:`IKResult`.

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> arm = dk.Chain.from_dh([[0, 0, 1, 0], [0, 0, 1, 0]], limits=[[-3, 3], [-3, 3]])
        >>> sol = arm.ik(arm.fk([[0.4, 0.9], [1.0, -0.5]]), seed=0)
        >>> sol.success, sol.q.shape
        (array([ True,  True]), (2, 2))
        """
        from .ik import solve_ik

        return solve_ik(self, target, q0, position_tol=position_tol, rotation_tol=rotation_tol,
                        limits=limits, restarts=restarts, seed=seed, mask=mask,
                        max_iterations=max_iterations)
