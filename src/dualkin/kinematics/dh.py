"""Joint frames of a :class:`~dualkin.Chain` from Denavit–Hartenberg tables (standard and
modified) and from product-of-exponentials screws."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..errors import ChainError

__all__ = ["dh_frames", "parse_kinds", "parse_names", "screw_frames"]

_KINDS = ("revolute", "continuous", "prismatic")


def _rz(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rx(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _compose(*parts: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    Q, p = np.eye(3), np.zeros(3)
    for Qi, pi in parts:
        p = p + Q @ pi
        Q = Q @ Qi
    return Q, p


_COLUMNS = ("theta", "d", "a", "alpha")


def _numbers(x: Any, what: str) -> np.ndarray:
    """``x`` as a float array, or a ChainError saying what it is (never numpy's message)."""
    try:
        a = np.asarray(x)
    except ValueError:  # ragged nested lists
        raise ChainError(f"from_dh: {what} is ragged (rows of different lengths)") from None
    if a.dtype.kind not in "fiub":
        raise ChainError(f"from_dh: {what} must be real numbers, got dtype {a.dtype}"
                         + (" (complex input is refused)" if a.dtype.kind == "c" else ""))
    return a.astype(float)


def _table(table: Any) -> np.ndarray:
    if isinstance(table, Mapping):
        unknown = [str(k) for k in table if k not in _COLUMNS]
        missing = [k for k in _COLUMNS if k not in table]
        if missing or unknown:
            raise ChainError("from_dh: a mapping table has exactly the keys theta, d, a, alpha"
                             + (f"; missing {', '.join(missing)}" if missing else "")
                             + (f"; unknown {', '.join(unknown)}" if unknown else ""))
        cols = [_numbers(table[k], f"column {k!r}").reshape(-1) for k in _COLUMNS]
        lengths = [len(c) for c in cols]
        if len(set(lengths)) != 1:
            got = ", ".join(f"{k}: {m}" for k, m in zip(_COLUMNS, lengths, strict=True))
            raise ChainError(f"from_dh: theta, d, a and alpha need one value per joint, got {got}")
        t = np.stack(cols, axis=1)
    else:
        t = _numbers(table, "the table")
    if t.ndim != 2 or t.shape[1] != 4 or t.shape[0] == 0:
        raise ChainError(f"from_dh: table must have shape (n, 4): rows (theta, d, a, alpha), "
                         f"got {t.shape}")
    bad = np.argwhere(~np.isfinite(t))
    if len(bad):
        j, c = bad[0]
        raise ChainError(f"from_dh: the table has non-finite entries (first: row {j}, "
                         f"{_COLUMNS[c]} = {t[j, c]})")
    return t


def parse_names(names: Any, n: int, where: str) -> list[str]:
    """``n`` distinct joint names (``q1`` … ``qn`` when ``names`` is None)."""
    if names is None:
        return [f"q{j + 1}" for j in range(n)]
    if isinstance(names, str):
        raise ChainError(f"{where}: names must be a sequence of {n} strings, got the string "
                         f"{names!r}")
    try:
        out = [str(x) for x in names]
    except TypeError:
        raise ChainError(f"{where}: names must be a sequence of {n} strings, "
                         f"got {type(names).__name__}") from None
    if len(out) != n:
        raise ChainError(f"{where}: {n} joints need {n} names, got {len(out)}")
    dup = sorted({x for x in out if out.count(x) > 1})
    if dup:
        raise ChainError(f"{where}: joint names must be distinct, repeated: {', '.join(dup)}")
    return out


def dh_frames(table: Any, convention: str, kinds: Any) -> tuple[Any, ...]:
    """(n, kinds, XQ, Xp, LQ, Lp, tipQ, tipp) of a DH table: joint frames along z.

    Joint j's frame is the DH frame in which its variable acts (a rotation or a slide along
    its z axis); the constant rest of the joint's transform (the offsets θ or d, and for the
    standard convention the link's a, α) moves into the next joint's frame, and the child
    link frames (``L``) are the DH frames of the table.
    """
    t = _table(table)
    n = len(t)
    k_t = parse_kinds(kinds, n, None)
    if convention not in ("standard", "modified"):
        raise ChainError(f"from_dh: convention must be 'standard' or 'modified', "
                         f"got {convention!r}")
    XQ, Xp, LQ, Lp = [], [], [], []
    Z = np.zeros(3)
    ident = (np.eye(3), Z)
    after = ident  # the constant part of the previous joint, carried into this joint's frame
    for j in range(n):
        theta, d, a, alpha = t[j]
        if convention == "standard":
            # T_j = Rz(θ) Tz(d) Tx(a) Rx(α); the variable acts first (about/along z)
            rest = _compose((_rz(theta), Z), (np.eye(3), np.array([0.0, 0.0, d])),
                            (np.eye(3), np.array([a, 0.0, 0.0])), (_rx(alpha), Z))
            Qj, pj = after
            after = rest
            link = rest
        else:
            # T_j = Rx(α_{j-1}) Tx(a_{j-1}) Rz(θ) Tz(d): the joint frame after Rx Tx
            pre = _compose((_rx(alpha), Z), (np.eye(3), np.array([a, 0.0, 0.0])))
            Qj, pj = _compose(after, pre)
            after = _compose((_rz(theta), Z), (np.eye(3), np.array([0.0, 0.0, d])))
            link = after
        XQ.append(Qj)
        Xp.append(pj)
        LQ.append(link[0])
        Lp.append(link[1])
    return (n, k_t, np.array(XQ), np.array(Xp), np.array(LQ), np.array(Lp), after[0],
            after[1])


def screw_frames(screws: Any, home: Any, kinds: Any) -> tuple[Any, ...]:
    """(n, kinds, XQ, Xp, axes, mult, last origin) of spatial screws at q = 0.

    Joint j's frame is parallel to the base, at the point of its axis closest to the
    origin (a prismatic joint's at the previous one); its variable scales by ‖ω‖ (‖v‖).
    """
    from ..algebra.vector import DualVector
    from .displacement import Displacement

    if not isinstance(screws, DualVector) or screws.real.ndim != 2:
        raise ChainError("from_screws: screws must be a DualVector of shape (n,)")
    if not isinstance(home, Displacement) or home.shape != ():
        raise ChainError("from_screws: home must be one Displacement")
    w, v = np.asarray(screws.real, float), np.asarray(screws.dual, float)
    n = len(w)
    kinds_t = parse_kinds(kinds, n, w)
    XQ, Xp, axes, mult = [], [], [], []
    prev = np.zeros(3)
    for j in range(n):
        nw, nv = float(np.linalg.norm(w[j])), float(np.linalg.norm(v[j]))
        if kinds_t[j] == "prismatic":
            if nw > 1e-12 * max(1.0, nv) or nv == 0:
                raise ChainError(f"from_screws: prismatic joint {j} needs ω = 0, v ≠ 0")
            axes.append(v[j] / nv)
            mult.append(nv)
            c = prev
        else:
            if nw == 0:
                raise ChainError(f"from_screws: revolute joint {j} needs ω ≠ 0")
            u = w[j] / nw
            if abs(float(u @ v[j])) > 1e-9 * max(1.0, nv):
                raise ChainError(f"from_screws: screw {j} has pitch ω·v ≠ 0 "
                                 "(helical joints are not supported)")
            axes.append(u)
            mult.append(nw)
            c = np.cross(u, v[j] / nw)
        XQ.append(np.eye(3))
        Xp.append(c - prev)
        prev = c
    return (n, kinds_t, np.array(XQ).reshape(n, 3, 3), np.array(Xp).reshape(n, 3),
            np.array(axes).reshape(n, 3), mult, prev)


def parse_kinds(kinds: Any, n: int, w: np.ndarray | None) -> tuple[str, ...]:
    if kinds is None:
        if w is None:
            return ("revolute",) * n
        return tuple("prismatic" if np.linalg.norm(w[j]) == 0 else "revolute"
                     for j in range(n))
    if isinstance(kinds, str):
        letters = {"R": "revolute", "P": "prismatic", "C": "continuous"}
        if len(kinds) != n or any(ch not in letters for ch in kinds.upper()):
            raise ChainError(f"kinds {kinds!r}: expected {n} letters of R, P, C")
        return tuple(letters[ch] for ch in kinds.upper())
    try:
        out = tuple(str(k) for k in kinds)
    except TypeError:
        raise ChainError(f"kinds must be {n} of {', '.join(_KINDS)} (or a string such as "
                         f"{'R' * n!r}), got {kinds!r}") from None
    if len(out) != n or any(k not in _KINDS for k in out):
        raise ChainError(f"kinds must be {n} of {', '.join(_KINDS)}, got {out!r}")
    return out
