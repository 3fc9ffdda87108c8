"""Dual algebra (seed §2–3): dual numbers and functions, dual vectors and lines, dual tensors,
bases.

The bottom layer: it imports nothing else of dualkin but the private helpers at the package root.
"""

from __future__ import annotations

from .number import (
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
from .tensor import BASIS_TOL, DualTensor, dyad, reciprocal_basis, spin
from .vector import DualVector, line_dual_angle, triple

__all__ = [
    "BASIS_TOL",
    "DualNumber",
    "DualTensor",
    "DualVector",
    "arccos",
    "arcsin",
    "arctan",
    "arctan2",
    "as_dual_number",
    "cos",
    "dyad",
    "exp",
    "line_dual_angle",
    "log",
    "reciprocal_basis",
    "sin",
    "spin",
    "sqrt",
    "tan",
    "triple",
]
