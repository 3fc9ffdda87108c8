"""Denavit–Hartenberg tables (standard and modified) as joint frames of a :class:`Chain`."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from ..errors import ChainError

__all__ = ["dh_frames"]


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


def _table(table: Any) -> np.ndarray:
    if isinstance(table, Mapping):
        try:
            cols = [np.asarray(table[k], dtype=float).reshape(-1)
                    for k in ("theta", "d", "a", "alpha")]
        except KeyError as exc:
            raise ChainError(f"from_dh: the table needs keys theta, d, a, alpha ({exc})") from None
        lengths = {len(c) for c in cols}
        if len(lengths) != 1:
            raise ChainError("from_dh: theta, d, a and alpha need one value per joint")
        t = np.stack(cols, axis=1)
    else:
        t = np.asarray(table, dtype=float)
    if t.ndim != 2 or t.shape[1] != 4 or t.shape[0] == 0:
        raise ChainError(f"from_dh: table must have shape (n, 4): rows (theta, d, a, alpha), "
                         f"got {t.shape}")
    if not np.all(np.isfinite(t)):
        raise ChainError("from_dh: the table has non-finite entries")
    return t


def dh_frames(table: Any, convention: str, kinds: Any) -> tuple[Any, ...]:
    """(n, kinds, XQ, Xp, LQ, Lp, tipQ, tipp) of a DH table: joint frames along z.

    Joint j's frame is the DH frame in which its variable acts (a rotation or a slide along
    its z axis); the constant rest of the joint's transform (the offsets θ or d, and for the
    standard convention the link's a, α) moves into the next joint's frame, and the child
    link frames (``L``) are the DH frames of the table.
    """
    from .chain import _parse_kinds

    t = _table(table)
    n = len(t)
    k_t = _parse_kinds(kinds, n, None)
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
