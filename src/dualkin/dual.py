"""Functions of dual numbers, f(a + ε a0) = f(a) + ε a0 f′(a): ``dk.dual.sin``, ``dk.dual.exp``, …

The same functions are also reachable as ``dk.sin``, ``dk.exp``, … (the names of the first
release); ``dk.dual`` keeps them apart from the exponential and logarithm of displacements.

Examples
--------
>>> import dualkin as dk
>>> y = dk.dual.exp(dk.DualNumber(0.0, 2.0))
>>> float(y.real), float(y.dual)
(1.0, 2.0)
"""

from __future__ import annotations

from .algebra.number import (
    DualNumber,
    arccos,
    arcsin,
    arctan,
    arctan2,
    as_dual_number,
    cos,
    exp,
    log,
    sin,
    sqrt,
    tan,
)

__all__ = [
    "DualNumber",
    "arccos",
    "arcsin",
    "arctan",
    "arctan2",
    "as_dual_number",
    "cos",
    "exp",
    "log",
    "sin",
    "sqrt",
    "tan",
]
