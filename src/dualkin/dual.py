"""The dual algebra: dual numbers, vectors and tensors and the functions of them.

Functions of dual numbers, f(a + ε a0) = f(a) + ε a0 f′(a) — ``dk.dual.sin``,
``dk.dual.exp``, ``dk.dual.log`` … — and the operations on dual vectors and tensors:
``spin`` (the cross-product tensor), ``dyad``, ``triple``, ``reciprocal_basis`` and
``line_dual_angle``.  This namespace is the public face of the bottom layer,
:mod:`dualkin.algebra`; ``dk.exp`` and ``dk.log`` are not at the top level, where they
would be confused with the exponential and logarithm of displacements
(:meth:`~dualkin.Displacement.exp`, :meth:`~dualkin.Displacement.log`).

Examples
--------
>>> import dualkin as dk
>>> y = dk.dual.exp(dk.DualNumber(0.0, 2.0))
>>> float(y.real), float(y.dual)
(1.0, 2.0)
>>> dk.dual.spin(dk.DualVector([0.0, 0.0, 1.0], [1.0, 0.0, 0.0])).real[0]
array([ 0., -1.,  0.])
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
from .algebra.tensor import BASIS_TOL, DualTensor, dyad, reciprocal_basis, spin
from .algebra.vector import DualVector, line_dual_angle, triple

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
