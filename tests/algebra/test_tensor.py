"""Dual bases and dual tensors (docs/theory.md, "Dual bases and tensors", Prop. 1, eq. 6–19, Thm 2).

Independent references are dual matrices as pairs ``(A, A0)`` in plain numpy:
product ``(AB, AB0 + A0B)``, inverse ``(A⁻¹, −A⁻¹A0A⁻¹)`` via ``np.linalg.inv``;
the reciprocal basis of ``E = [e1 e2 e3]`` is the rows of ``E⁻¹``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import dualkin as dk
from strategies import (
    arrays,
    assert_close,
    assert_dual_close,
    dual_bases,
    dual_numbers,
    dual_tensors,
    dual_vectors,
    invertible_dual_tensors,
    nonzero_arrays,
    over_shapes,
)


# ------------------------------------------------------ numpy dual matrices
def fro(m):
    return np.linalg.norm(m, axis=(-2, -1))


def nrm(v):
    return np.linalg.norm(v, axis=-1)


def dmul(a, b):
    return a[0] @ b[0], a[0] @ b[1] + a[1] @ b[0]


def dinv(a):
    ai = np.linalg.inv(a[0])
    return ai, -ai @ a[1] @ ai


def basis_matrix(e):
    """(E, E0) with the basis vectors as columns."""
    return np.stack([v.real for v in e], axis=-1), np.stack([v.dual for v in e], axis=-1)


def outer(a, b):
    return a[..., :, None] * b[..., None, :]


def vec_scale(v):
    return nrm(v.real), nrm(v.dual)


# --------------------------------------------------------------------- dyads
@over_shapes
@given(data=st.data())
def test_dyad_components(shape, data):
    a, b = data.draw(dual_vectors(shape)), data.draw(dual_vectors(shape))
    D = dk.dual.dyad(a, b)
    assert isinstance(D, dk.DualTensor) and D.shape == shape
    assert_close(D.real, outer(a.real, b.real), np.abs(outer(a.real, b.real)), 1e-15)
    want = outer(a.real, b.dual) + outer(a.dual, b.real)
    ref = np.abs(outer(a.real, b.dual)) + np.abs(outer(a.dual, b.real))
    assert_close(D.dual, want, ref, 1e-15)


@over_shapes
@given(data=st.data())
def test_dyad_rule(shape, data):
    """(a⊗b)v = (v·b)a and (a⊗b)(c⊗d) = (b·c) a⊗d."""
    a, b, c, d, v = (data.draw(dual_vectors(shape)) for _ in range(5))
    (na, ma), (nb, mb), (nc, mc), (nd, md), (nv, mv) = map(vec_scale, (a, b, c, d, v))
    lhs = dk.dual.dyad(a, b) @ v
    rhs = a * v.dot(b)
    rr = (na * nb * nv)[..., None]
    rd = (ma * nb * nv + na * mb * nv + na * nb * mv)[..., None]
    assert_dual_close(lhs, rhs, rr, rd, 1e-13, "(a⊗b)v")
    lhs2 = dk.dual.dyad(a, b) @ dk.dual.dyad(c, d)
    rhs2 = dk.dual.dyad(a, d) * b.dot(c)
    rr2 = (na * nb * nc * nd)[..., None, None]
    rd2 = ((ma * nb * nc * nd + na * mb * nc * nd + na * nb * mc * nd + na * nb * nc * md)
           [..., None, None])
    assert_dual_close(lhs2, rhs2, rr2, rd2, 1e-13, "(a⊗b)(c⊗d)")


@over_shapes
@given(data=st.data())
def test_dyad_transpose_vect_trace(shape, data):
    a, b = data.draw(dual_vectors(shape)), data.draw(dual_vectors(shape))
    (na, ma), (nb, mb) = vec_scale(a), vec_scale(b)
    D = dk.dual.dyad(a, b)
    assert D.T == dk.dual.dyad(b, a)  # exact: same products, transposed
    rr, rd = (na * nb)[..., None], (ma * nb + na * mb)[..., None]
    half = dk.DualNumber(0.5, 0.0)
    assert_dual_close(D.vect(), b.cross(a) * half, rr, rd, 1e-14, "vect(a⊗b) = ½ b×a")
    assert_dual_close(D.trace(), a.dot(b), rr[..., 0], rd[..., 0], 1e-14, "trace(a⊗b) = a·b")


# ---------------------------------------------------------------------- spin
@over_shapes
@given(data=st.data())
def test_spin(shape, data):
    a, b = data.draw(dual_vectors(shape)), data.draw(dual_vectors(shape))
    (na, ma), (nb, mb) = vec_scale(a), vec_scale(b)
    S = dk.dual.spin(a)
    got = S @ b
    want = dk.DualVector(np.cross(a.real, b.real),
                         np.cross(a.real, b.dual) + np.cross(a.dual, b.real))
    assert_dual_close(got, want, (na * nb)[..., None], (ma * nb + na * mb)[..., None], 1e-14,
                      "spin(a) b = a×b")
    assert S.vect() == a  # exact: ½((x) − (−x))
    assert S.T == -S
    assert S.trace() == dk.DualNumber(np.zeros(shape), np.zeros(shape))


# -------------------------------------------------- algebra of dual tensors
@over_shapes
@given(data=st.data())
def test_matmul_components(shape, data):
    T, S = data.draw(dual_tensors(shape)), data.draw(dual_tensors(shape))
    v = data.draw(dual_vectors(shape))
    P = T @ S
    want = dmul((T.real, T.dual), (S.real, S.dual))
    ref_r = np.abs(T.real) @ np.abs(S.real)
    ref_d = np.abs(T.real) @ np.abs(S.dual) + np.abs(T.dual) @ np.abs(S.real)
    assert_close(P.real, want[0], ref_r, 1e-14, "TS real")
    assert_close(P.dual, want[1], ref_d, 1e-14, "TS dual")
    w = T @ v
    assert isinstance(w, dk.DualVector) and w.shape == shape
    tv = (T.real @ v.real[..., None])[..., 0]
    tv0 = (T.real @ v.dual[..., None] + T.dual @ v.real[..., None])[..., 0]
    ref_v = (np.abs(T.real) @ np.abs(v.real)[..., None])[..., 0]
    ref_v0 = (np.abs(T.real) @ np.abs(v.dual)[..., None]
              + np.abs(T.dual) @ np.abs(v.real)[..., None])[..., 0]
    assert_close(w.real, tv, ref_v, 1e-14, "Tv real")
    assert_close(w.dual, tv0, ref_v0, 1e-14, "Tv dual")
    # transpose is the adjoint: (Tv)·u = v·(Tᵀu), and (TS)ᵀ = SᵀTᵀ
    u = data.draw(dual_vectors(shape))
    s_r = fro(np.abs(T.real)) * nrm(v.real) * nrm(u.real)
    s_d = (fro(T.dual) * nrm(v.real) * nrm(u.real) + fro(T.real) * nrm(v.dual) * nrm(u.real)
           + fro(T.real) * nrm(v.real) * nrm(u.dual))
    assert_dual_close(w.dot(u), v.dot(T.T @ u), s_r, s_d, 1e-13, "adjoint")
    assert_dual_close(P.T, S.T @ T.T, ref_r.swapaxes(-1, -2), ref_d.swapaxes(-1, -2), 1e-14,
                      "(TS)ᵀ")


@over_shapes
@given(data=st.data())
def test_scalar_products_and_linear_structure(shape, data):
    T, S = data.draw(dual_tensors(shape)), data.draw(dual_tensors(shape))
    lam = data.draw(dual_numbers(shape, real=nonzero_arrays(shape)))
    x = data.draw(nonzero_arrays(shape))
    lr, ld = lam.real[..., None, None], lam.dual[..., None, None]
    want = dk.DualTensor(lr * T.real, lr * T.dual + ld * T.real)
    ref_r, ref_d = np.abs(lr * T.real), np.abs(lr * T.dual) + np.abs(ld * T.real)
    for got in (T * lam, lam * T):
        assert_dual_close(got, want, ref_r, ref_d, 1e-15, "λ T")
    xr = x[..., None, None]
    for got in (T * x, x * T):
        assert_dual_close(got, dk.DualTensor(xr * T.real, xr * T.dual), np.abs(xr * T.real),
                          np.abs(xr * T.dual), 1e-15, "x T")
    q = T / lam
    want_q = dk.DualTensor(T.real / lr, (T.dual * lr - T.real * ld) / lr**2)
    assert_dual_close(q, want_q, np.abs(T.real / lr), ref_d / lr**2, 1e-14, "T/λ")
    assert (T + S).real.tolist() == (T.real + S.real).tolist()
    assert (T - S).dual.tolist() == (T.dual - S.dual).tolist()


@over_shapes
@given(data=st.data())
def test_sym_skew_vect(shape, data):
    T = data.draw(dual_tensors(shape))
    sy, sk = T.sym(), T.skew()
    ref_r, ref_d = np.abs(T.real) + np.abs(T.real.swapaxes(-1, -2)), \
        np.abs(T.dual) + np.abs(T.dual.swapaxes(-1, -2))
    assert_dual_close(sy + sk, T, ref_r, ref_d, 1e-15, "sym + skew = T")
    assert sy.T == sy
    assert sk.T == -sk
    assert_close(sy.real, 0.5 * (T.real + T.real.swapaxes(-1, -2)), ref_r, 1e-15)
    # skew T = spin(vect T); vect T = axial vector of the skew part
    assert_dual_close(dk.dual.spin(T.vect()), sk, ref_r, ref_d, 1e-15, "spin(vect T) = skew T")
    m = T.real
    want = 0.5 * np.stack([m[..., 2, 1] - m[..., 1, 2], m[..., 0, 2] - m[..., 2, 0],
                           m[..., 1, 0] - m[..., 0, 1]], axis=-1)
    assert_close(T.vect().real, want, fro(m)[..., None], 1e-15, "vect components")
    assert sy.vect() == dk.DualVector(np.zeros((*shape, 3)), np.zeros((*shape, 3)))


# ------------------------------------------------------- bases, Theorem 2
@over_shapes
@given(data=st.data())
def test_reciprocal_basis(shape, data):
    """e_i·e^j = δ_ij (real δ, dual 0), and e^i are the rows of E⁻¹."""
    e = data.draw(dual_bases(shape))
    r = dk.dual.reciprocal_basis(*e)
    E = basis_matrix(e)
    Ei = dinv(E)
    kE = fro(E[0]) * fro(Ei[0])
    kd = kE * fro(E[1]) * fro(Ei[0])
    for i in range(3):
        assert isinstance(r[i], dk.DualVector) and r[i].shape == shape
        assert_close(r[i].real, Ei[0][..., i, :], (fro(Ei[0]))[..., None], 1e-13, f"e^{i} real")
        assert_close(r[i].dual, Ei[1][..., i, :], (fro(Ei[0]) * kd)[..., None], 1e-13,
                     f"e^{i} dual")
        for j in range(3):
            g = e[i].dot(r[j])
            assert_close(g.real, np.full(shape, float(i == j)), kE, 1e-14, f"e_{i}·e^{j} real")
            assert_close(g.dual, np.zeros(shape), kd, 1e-14, f"e_{i}·e^{j} dual")


@over_shapes
@given(data=st.data())
def test_theorem2_tensor_from_basis_images(shape, data):
    """T = (T e_i) ⊗ e^i: from_basis_images with images T e_i gives T back."""
    T = data.draw(dual_tensors(shape))
    e = data.draw(dual_bases(shape))
    images = [T @ ei for ei in e]
    got = dk.DualTensor.from_basis_images(e, images)
    E = basis_matrix(e)
    kE = (fro(E[0]) * fro(np.linalg.inv(E[0])))[..., None, None]
    ref_r = fro(T.real)[..., None, None] * kE
    ref_d = (fro(T.dual)[..., None, None]
             + fro(T.real)[..., None, None] * kE * (fro(E[1]) / fro(E[0]))[..., None, None]) * kE
    assert_dual_close(got, T, ref_r, ref_d, 1e-12, "Σ (T e_i)⊗e^i = T")
    # the explicit sum of dyads, from the independently computed reciprocal rows
    Ei = dinv(E)
    recip = [dk.DualVector(Ei[0][..., i, :], Ei[1][..., i, :]) for i in range(3)]
    s = dk.dual.dyad(images[0], recip[0]) + dk.dual.dyad(images[1], recip[1]) \
        + dk.dual.dyad(images[2], recip[2])
    assert_dual_close(s, T, ref_r, ref_d, 1e-12, "dyad sum")


@over_shapes
@given(data=st.data())
def test_components_and_round_trip(shape, data):
    """Tⁱⱼ = e^i·(T e_j) = (E⁻¹ T E)ᵢⱼ, and from_components inverts components."""
    T = data.draw(dual_tensors(shape))
    e = data.draw(dual_bases(shape))
    C = T.components(e)
    assert isinstance(C, dk.DualTensor) and C.shape == shape
    E = basis_matrix(e)
    want = dmul(dmul(dinv(E), (T.real, T.dual)), E)
    kE = (fro(E[0]) * fro(np.linalg.inv(E[0])))[..., None, None]
    rel0 = (fro(E[1]) / fro(E[0]))[..., None, None]
    ref_r = fro(T.real)[..., None, None] * kE
    ref_d = (fro(T.dual)[..., None, None] + fro(T.real)[..., None, None] * kE * rel0) * kE
    assert_close(C.real, want[0], ref_r, 1e-12, "components real")
    assert_close(C.dual, want[1], ref_d, 1e-12, "components dual")
    back = dk.DualTensor.from_components(C, e)
    assert_dual_close(back, T, ref_r * kE, ref_d * kE, 1e-12, "from_components(components)")
    # in the standard basis the components are the matrix entries
    std = [dk.DualVector(v) for v in np.eye(3)]
    Cs = T.components(std)
    assert_dual_close(Cs, T, np.abs(T.real), np.abs(T.dual), 1e-15, "standard basis")


@over_shapes
@given(data=st.data())
def test_trace_in_any_basis(shape, data):
    """trace T = (T e_i)·e^i = trace of the components, for any dual basis."""
    T = data.draw(dual_tensors(shape))
    e = data.draw(dual_bases(shape))
    r = dk.dual.reciprocal_basis(*e)
    s = (T @ e[0]).dot(r[0]) + (T @ e[1]).dot(r[1]) + (T @ e[2]).dot(r[2])
    tr = T.trace()
    assert_close(tr.real, np.trace(T.real, axis1=-2, axis2=-1), fro(T.real), 1e-15)
    assert_close(tr.dual, np.trace(T.dual, axis1=-2, axis2=-1), fro(T.dual), 1e-15)
    E = basis_matrix(e)
    kE = fro(E[0]) * fro(np.linalg.inv(E[0]))
    ref_d = (fro(T.dual) + fro(T.real) * kE * fro(E[1]) / fro(E[0])) * kE
    assert_dual_close(s, tr, fro(T.real) * kE, ref_d, 1e-12, "(T e_i)·e^i")
    assert_dual_close(T.components(e).trace(), tr, fro(T.real) * kE, ref_d, 1e-12,
                      "trace of components")


# ------------------------------------------------------------ det and inv
@over_shapes
@given(data=st.data())
def test_det(shape, data):
    """det(A + ε A0) = det A + ε det A tr(A⁻¹A0) (Jacobi); det(TS) = det T det S."""
    T = data.draw(invertible_dual_tensors(shape))
    S = data.draw(invertible_dual_tensors(shape))
    d = T.det()
    assert isinstance(d, dk.DualNumber) and d.shape == shape
    dA = np.linalg.det(T.real)
    jac = dA * np.trace(np.linalg.solve(T.real, T.dual), axis1=-2, axis2=-1)
    ref_r = fro(T.real) ** 3
    ref_d = fro(T.real) ** 2 * fro(T.dual)
    assert_close(d.real, dA, ref_r, 1e-13, "det real")
    assert_close(d.dual, jac, ref_d, 1e-12, "det dual (Jacobi)")
    ds = S.det()
    p = (T @ S).det()
    want = d * ds
    ref_pr = ref_r * fro(S.real) ** 3
    ref_pd = ref_d * fro(S.real) ** 3 + ref_r * fro(S.real) ** 2 * fro(S.dual)
    assert_dual_close(p, want, ref_pr, ref_pd, 1e-12, "det(TS) = det T det S")
    # columns form a basis: det = ⟨c1, c2, c3⟩
    cols = [dk.DualVector(T.real[..., :, i], T.dual[..., :, i]) for i in range(3)]
    assert dk.dual.triple(*cols) == d


@over_shapes
@given(data=st.data())
def test_inverse(shape, data):
    T = data.draw(invertible_dual_tensors(shape))
    Ti = T.inv()
    want = dinv((T.real, T.dual))
    k = fro(T.real) * fro(want[0])
    ref_r = (fro(want[0]) * k)[..., None, None]
    ref_d = (fro(want[0]) ** 2 * fro(T.dual) * k)[..., None, None]
    assert_close(Ti.real, want[0], ref_r, 1e-13, "A⁻¹")
    assert_close(Ti.dual, want[1], ref_d, 1e-13, "−A⁻¹A0A⁻¹")
    eye = dk.DualTensor.identity(shape)
    rd = (fro(T.dual) * fro(want[0]) * k)[..., None, None]
    assert_dual_close(T @ Ti, eye, k[..., None, None], rd, 1e-13, "T T⁻¹ = I")
    assert_dual_close(Ti @ T, eye, k[..., None, None], rd, 1e-13, "T⁻¹ T = I")


@pytest.mark.parametrize("idx", [(0, 0, 0), (2, 0, 1)])
def test_inverse_of_singular_real_part_raises(rng, idx):
    A = rng.standard_normal((3, 1, 2, 3, 3))
    A[idx][2] = 0.3 * A[idx][0] - 1.7 * A[idx][1]  # rank 2 (to rounding)
    T = dk.DualTensor(A, rng.standard_normal((3, 1, 2, 3, 3)))
    with pytest.raises(dk.errors.ZeroDivisorError) as info:
        T.inv()
    assert isinstance(info.value, ZeroDivisionError)
    assert str(idx) in str(info.value)
    with pytest.raises(dk.errors.ZeroDivisorError, match=r"\(\)"):
        dk.DualTensor(np.diag([1.0, 2.0, 0.0]), np.eye(3)).inv()


def test_identity():
    eye = dk.DualTensor.identity((3, 1, 2))
    assert eye.shape == (3, 1, 2)
    v = dk.DualVector(np.arange(3.0), np.ones(3))
    w = eye @ v
    assert w.shape == (3, 1, 2)
    assert np.all(w.real == np.arange(3.0)) and np.all(w.dual == 1.0)
    assert dk.DualTensor.identity().inv() == dk.DualTensor.identity()
    assert dk.DualTensor.identity(4, dtype=np.float32).dtype == np.float32


# --------------------------------------------------------- degenerate bases
def _coplanar_basis(rng, idx, dual_only_differs):
    E = rng.standard_normal((3, 1, 2, 3, 3))
    E0 = rng.standard_normal((3, 1, 2, 3, 3))
    E[idx][:, 2] = 0.4 * E[idx][:, 0] - 2.5 * E[idx][:, 1]  # third column in the plane
    if dual_only_differs:
        E[idx][:, 2] = E[idx][:, 0]  # identical real parts, distinct dual parts
    return [dk.DualVector(E[..., :, i], E0[..., :, i]) for i in range(3)]


@pytest.mark.parametrize("idx", [(0, 0, 0), (1, 0, 1)])
@pytest.mark.parametrize("dual_only_differs", [False, True])
def test_degenerate_basis_raises(rng, idx, dual_only_differs):
    e = _coplanar_basis(rng, idx, dual_only_differs)
    T = dk.DualTensor(rng.standard_normal((3, 3)))
    calls = {
        "reciprocal_basis": lambda: dk.dual.reciprocal_basis(*e),
        "from_basis_images": lambda: dk.DualTensor.from_basis_images(e, e),
        "components": lambda: T.components(e),
        "from_components": lambda: dk.DualTensor.from_components(T, e),
    }
    for what, call in calls.items():
        with pytest.raises(dk.errors.DegenerateBasisError) as info:
            call()
        assert isinstance(info.value, ValueError), what
        assert str(idx) in str(info.value), (what, str(info.value))


def test_degenerate_basis_unbatched(rng):
    a = dk.DualVector([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    b = dk.DualVector([0.0, 1.0, 0.0], [0.0, 0.0, 1.0])
    c = dk.DualVector([1.0, 1.0, 0.0], [5.0, -3.0, 2.0])  # coplanar real parts
    with pytest.raises(dk.errors.DegenerateBasisError, match=r"\(\)"):
        dk.dual.reciprocal_basis(a, b, c)
    with pytest.raises(ValueError):
        dk.dual.reciprocal_basis(a, a, b)
    z = dk.DualVector([0.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="three"):
        dk.DualTensor.from_basis_images([a, b, z], [a, b])
    with pytest.raises(ValueError, match="three"):
        dk.DualTensor.from_components(dk.DualTensor(np.eye(3)), [a, b])


def test_from_basis_images_wrong_basis_length_is_value_error():
    """Regression: a two-vector basis raised TypeError from reciprocal_basis(*basis)."""
    a = dk.DualVector([1.0, 0.0, 0.0])
    b = dk.DualVector([0.0, 1.0, 0.0])
    with pytest.raises(ValueError, match="three"):
        dk.DualTensor.from_basis_images([a, b], [a, b])


# ----------------------------------------------------- construction, dtype, state
def test_tensor_shape_errors_name_expected_shape():
    with pytest.raises(ValueError, match=r"\(\.\.\., 3, 3\)"):
        dk.DualTensor(np.zeros(3))
    with pytest.raises(ValueError, match=r"\(\.\.\., 3, 3\)"):
        dk.DualTensor(np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"\(\.\.\., 3, 3\)"):
        dk.DualTensor(np.zeros((3, 3)), np.zeros((3,)))


def test_float32_tensor_ops_stay_float32():
    f = np.float32
    T = dk.DualTensor(np.eye(3, dtype=f) * 2, np.ones((3, 3), f))
    v = dk.DualVector(np.ones(3, f), np.ones(3, f))
    lam = dk.DualNumber(f(2), f(1))
    e = [dk.DualVector(x.astype(f)) for x in np.eye(3)]
    for got in [T @ T, T @ v, T * lam, T * 2, T * 2.0, T.T, T.sym(), T.skew(), T.vect(),
                T.trace(), T.det(), T.inv(), dk.dual.dyad(v, v), dk.dual.spin(v), T.components(e),
                dk.DualTensor.from_basis_images(e, e), *dk.dual.reciprocal_basis(*e)]:
        assert got.dtype == f, got
    assert dk.DualTensor(np.eye(3, dtype=np.int64)).dtype == np.float64


def test_tensor_immutable_and_copied():
    r = np.eye(3)
    T = dk.DualTensor(r, r)
    r[0, 0] = 5.0
    assert T.real[0, 0] == 1.0 and T.dual[0, 0] == 1.0
    with pytest.raises(ValueError):
        T.real[0, 0] = 2.0
    with pytest.raises(AttributeError):
        T.dual = r
    assert not T.T.real.flags.writeable


@given(data=st.data())
def test_tensor_indexing_batch_axes(data):
    T = data.draw(dual_tensors((3, 1, 2), real=arrays((3, 1, 2, 3, 3))))
    for key in [1, (2, 0), (slice(None), 0), (Ellipsis, 1), np.array([2, 0]), (0, 0, 1)]:
        S = T[key]
        k = (*(key if isinstance(key, tuple) else (key,)), slice(None), slice(None))
        assert np.array_equal(S.real, T.real[k]) and np.array_equal(S.dual, T.dual[k])
    with pytest.raises(IndexError):
        T[0, 0, 0, 0]


# ---------------------------------------------------- NaN and tolerances (issue 9)
def test_reciprocal_basis_nan_stays_per_element() -> None:
    """A NaN vector: that element's reciprocal basis is NaN (not tested, never valid-looking),
    the others are exact."""
    rng = np.random.default_rng(5)
    e = [dk.DualVector(rng.standard_normal((4, 3)), rng.standard_normal((4, 3)))
         for _ in range(3)]
    good = dk.dual.reciprocal_basis(*e)
    r1 = e[1].real.copy()
    r1[2, 0] = np.nan
    e_nan = [e[0], dk.DualVector(r1, e[1].dual), e[2]]
    got = dk.dual.reciprocal_basis(*e_nan)
    for g, ref in zip(got, good, strict=True):
        assert np.isnan(g.real[2]).all() and np.isnan(g.dual[2]).all()
        np.testing.assert_array_equal(g.real[[0, 1, 3]], ref.real[[0, 1, 3]])
        np.testing.assert_array_equal(g.dual[[0, 1, 3]], ref.dual[[0, 1, 3]])


@pytest.mark.parametrize("tol", [float("nan"), float("inf"), -1.0, 0.0])
def test_reciprocal_basis_refuses_a_bad_tolerance(tol: float) -> None:
    e = [dk.DualVector(v) for v in np.eye(3)]
    with pytest.raises(ValueError, match="reciprocal_basis: tol must be a finite number > 0"):
        dk.dual.reciprocal_basis(*e, tol=tol)
    with pytest.raises(ValueError, match="tol must be"):
        dk.DualTensor.from_basis_images(e, e, tol=tol)
    with pytest.raises(ValueError, match="tol must be"):
        dk.DualTensor.identity().components(e, tol=tol)


def test_inverse_refuses_a_bad_tolerance() -> None:
    A = dk.DualTensor(np.eye(3))
    assert A.inv(rtol=0.0).allclose(A)
    with pytest.raises(ValueError, match="rtol must be a finite number >= 0"):
        A.inv(rtol=float("nan"))
