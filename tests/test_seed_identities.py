"""The remaining identities of the seed's section 3 (eq. 15–18, Remark 1), as properties.

Each side is computed through a different route: the left side with dualkin's tensor
operations on the components, the right side through the dual basis (dyads, triple and
cross products of dual vectors).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import dualkin as dk
from strategies import assert_dual_close, dual_bases, dual_numbers, dual_tensors, over_shapes


def _scale(*objs: Any) -> tuple[np.ndarray, np.ndarray]:
    r = sum(np.abs(o.real).max() for o in objs)
    d = sum(np.abs(o.dual).max() for o in objs)
    return np.asarray(1.0 + r), np.asarray(1.0 + r + d)


def _basis_condition(e: list[dk.DualVector]) -> float:
    E = np.stack([x.real for x in e], axis=-1)
    return float(np.max(np.linalg.cond(E)))


def _term_sizes(pairs: list[tuple[dk.DualVector, dk.DualVector]]) -> tuple[Any, Any]:
    """Sizes of the real and dual parts of Σ a_i ∘ b_i (a bilinear product ∘ of dual vectors):
    the scale of the terms that are summed, against which rounding is measured."""
    def n(x: np.ndarray) -> np.ndarray:
        return np.linalg.norm(x, axis=-1)

    real = sum(n(a.real) * n(b.real) for a, b in pairs)
    dual = sum(n(a.dual) * n(b.real) + n(a.real) * n(b.dual) for a, b in pairs)
    return np.max(real), np.max(dual)


@over_shapes
@given(data=st.data())
def test_eq15_trace_by_triple_products(shape, data):
    """trace T = (<Te1,e2,e3> + <e1,Te2,e3> + <e1,e2,Te3>) / <e1,e2,e3>."""
    T = data.draw(dual_tensors(shape))
    e = data.draw(dual_bases(shape))
    num = (dk.dual.triple(T @ e[0], e[1], e[2]) + dk.dual.triple(e[0], T @ e[1], e[2])
           + dk.dual.triple(e[0], e[1], T @ e[2]))
    got = num / dk.dual.triple(*e)
    k = _basis_condition(e)
    r_ = dk.dual.reciprocal_basis(*e)
    r, d = _term_sizes([(T @ e[i], r_[i]) for i in range(3)])  # the same sum, written with e^i
    assert_dual_close(got, T.trace(), r * k, d * k, 1e-12, "eq. 15")


@over_shapes
@given(data=st.data())
def test_eq16_linearity_of_vect_and_trace(shape, data):
    """vect and trace are linear over the dual numbers."""
    T1, T2 = data.draw(dual_tensors(shape)), data.draw(dual_tensors(shape))
    l1, l2 = data.draw(dual_numbers(shape)), data.draw(dual_numbers(shape))
    comb = T1 * l1 + T2 * l2
    r, d = _scale(T1, T2, l1, l2)
    assert_dual_close(comb.vect(), T1.vect() * l1 + T2.vect() * l2, r * r, d * d, 1e-13,
                      "vect")
    assert_dual_close(comb.trace(), l1 * T1.trace() + l2 * T2.trace(), r * r, d * d, 1e-13,
                      "trace")


@over_shapes
@given(data=st.data())
def test_eq17_transpose_through_the_basis(shape, data):
    """Tᵀ = e^i ⊗ (T e_i)."""
    T = data.draw(dual_tensors(shape))
    e = data.draw(dual_bases(shape))
    r_ = dk.dual.reciprocal_basis(*e)
    dyad = dk.dual.dyad
    got = dyad(r_[0], T @ e[0]) + dyad(r_[1], T @ e[1]) + dyad(r_[2], T @ e[2])
    k = _basis_condition(e)
    r, d = _term_sizes([(r_[i], T @ e[i]) for i in range(3)])
    assert_dual_close(got, T.T, r * k, d * k, 1e-12, "eq. 17")


@over_shapes
@given(data=st.data())
def test_eq18_vect_through_the_basis(shape, data):
    """vect T = ½ e^i × (T e_i).

    The seed prints eq. 18 as ½ (T e_i) × e^i; with its own vect(a ⊗ b) = ½ b × a (docs/theory.md)
    and T = (T e_i) ⊗ e^i the factors come in the order tested here (the printed order gives
    −vect T).
    """
    T = data.draw(dual_tensors(shape))
    e = data.draw(dual_bases(shape))
    r_ = dk.dual.reciprocal_basis(*e)
    got = (r_[0].cross(T @ e[0]) + r_[1].cross(T @ e[1]) + r_[2].cross(T @ e[2])) * 0.5
    k = _basis_condition(e)
    r, d = _term_sizes([(r_[i], T @ e[i]) for i in range(3)])
    assert_dual_close(got, T.vect(), r * k, d * k, 1e-12, "eq. 18")


@over_shapes
@given(data=st.data())
def test_remark1_orthonormal_basis_is_its_own_reciprocal(shape, data):
    """A displacement's images of the standard basis form an orthonormal dual basis,
    which equals its reciprocal; a non-orthonormal one does not."""
    seed = data.draw(st.integers(0, 2**32 - 1))
    R = dk.Displacement.random(seed, shape, translation_scale=2.0)
    e = [R @ dk.DualVector(v) for v in np.eye(3)]
    r_ = dk.dual.reciprocal_basis(*e)
    for a, b in zip(e, r_, strict=True):
        assert a.allclose(b, rtol=0, atol=1e-12)
    skewed = [e[0] * 2.0, e[1], e[2]]
    r2 = dk.dual.reciprocal_basis(*skewed)
    assert not skewed[0].allclose(r2[0], rtol=0, atol=1e-3)


@over_shapes
@given(data=st.data())
def test_theorem6_exp_is_the_power_series_of_the_spin_tensor(shape, data):
    """exp(ψ̃) = Σ ψ̃ᵏ/k! (Theorem 6, eq. 25), summed with dual tensor products, equals the
    closed-form dual Rodrigues exponential, and is a proper orthogonal dual tensor."""
    seed = data.draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((*shape, 3))
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    alpha = rng.uniform(0.0, np.pi, shape)
    psi = dk.DualVector(alpha[..., None] * u, rng.uniform(-2, 2, (*shape, 3)))
    A = dk.dual.spin(psi)
    term = dk.DualTensor.identity(shape)
    total = term
    for k in range(1, 40):
        term = (term @ A) * (1.0 / k)
        total = total + term
    R = dk.Displacement.exp(psi)
    R_as_tensor = dk.DualTensor(R.real, R.dual)
    assert_dual_close(total, R_as_tensor, np.asarray(1.0), np.asarray(10.0), 1e-13, "series")
    RRt = R_as_tensor @ R_as_tensor.T
    assert_dual_close(RRt, dk.DualTensor.identity(shape), np.asarray(1.0), np.asarray(10.0),
                      1e-13, "R Rᵀ = I")
