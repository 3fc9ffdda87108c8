"""Dual vectors and lines (docs/theory.md, "Dual vectors and lines", seed eq. 3–4, Theorem 1).

Expected values come from plain numpy (``np.cross``, ``np.linalg.det``,
projections), never from the library's own kernels.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

import dualkin as dk
from strategies import (
    arrays,
    assert_close,
    assert_dual_close,
    dual_numbers,
    dual_vectors,
    lines,
    nonzero_arrays,
    over_shapes,
    positive_arrays,
    uniform_arrays,
)


def nrm(x):
    return np.linalg.norm(x, axis=-1)


def npdot(a, b):
    return np.einsum("...i,...i->...", a, b)


def absdot(a, b):
    return np.einsum("...i,...i->...", np.abs(a), np.abs(b))


def det3(a, b, c):
    return np.linalg.det(np.stack([a, b, c], axis=-1))


# -------------------------------------------------------------- products
@over_shapes
@given(data=st.data())
def test_dot_component_formula(shape, data):
    a = data.draw(dual_vectors(shape))
    b = data.draw(dual_vectors(shape))
    got = a.dot(b)
    assert isinstance(got, dk.DualNumber) and got.shape == shape
    assert_close(got.real, npdot(a.real, b.real), absdot(a.real, b.real), 1e-14, "a·b")
    assert_close(got.dual, npdot(a.real, b.dual) + npdot(a.dual, b.real),
                 absdot(a.real, b.dual) + absdot(a.dual, b.real), 1e-14, "a·b0 + a0·b")
    assert b.dot(a) == got  # symmetric, exactly


@over_shapes
@given(data=st.data())
def test_cross_component_formula(shape, data):
    a = data.draw(dual_vectors(shape))
    b = data.draw(dual_vectors(shape))
    got = a.cross(b)
    assert isinstance(got, dk.DualVector) and got.shape == shape
    rr = (nrm(a.real) * nrm(b.real))[..., None]
    rd = (nrm(a.real) * nrm(b.dual) + nrm(a.dual) * nrm(b.real))[..., None]
    assert_close(got.real, np.cross(a.real, b.real), rr, 1e-14, "a×b")
    assert_close(got.dual, np.cross(a.real, b.dual) + np.cross(a.dual, b.real), rd, 1e-14,
                 "a×b0 + a0×b")
    assert_dual_close(b.cross(a), -got, rr, rd, 1e-15, "anticommutative")
    # a×b is orthogonal to a and b (as dual numbers)
    for v in (a, b):
        o = got.dot(v)
        ref_r = rr[..., 0] * nrm(v.real)
        ref_d = rd[..., 0] * nrm(v.real) + rr[..., 0] * nrm(v.dual)
        assert_close(o.real, np.zeros(shape), ref_r, 1e-13, "(a×b)·v real")
        assert_close(o.dual, np.zeros(shape), ref_d, 1e-13, "(a×b)·v dual")


@over_shapes
@given(data=st.data())
def test_triple_product(shape, data):
    a, b, c = (data.draw(dual_vectors(shape)) for _ in range(3))
    got = dk.dual.triple(a, b, c)
    assert isinstance(got, dk.DualNumber) and got.shape == shape
    na, nb, nc = nrm(a.real), nrm(b.real), nrm(c.real)
    ma, mb, mc = nrm(a.dual), nrm(b.dual), nrm(c.dual)
    ref_r = na * nb * nc
    ref_d = ma * nb * nc + na * mb * nc + na * nb * mc
    want_d = det3(a.dual, b.real, c.real) + det3(a.real, b.dual, c.real) \
        + det3(a.real, b.real, c.dual)
    assert_close(got.real, det3(a.real, b.real, c.real), ref_r, 1e-13, "<a,b,c> real")
    assert_close(got.dual, want_d, ref_d, 1e-13, "<a,b,c> dual")
    # cyclic and antisymmetric
    assert_dual_close(dk.dual.triple(b, c, a), got, ref_r, ref_d, 1e-13, "cyclic")
    assert_dual_close(dk.dual.triple(b, a, c), -got, ref_r, ref_d, 1e-13, "antisymmetric")


@over_shapes
@given(data=st.data())
def test_add_sub_neg(shape, data):
    a = data.draw(dual_vectors(shape))
    b = data.draw(dual_vectors(shape))
    for got, r, d in [(a + b, a.real + b.real, a.dual + b.dual),
                      (a - b, a.real - b.real, a.dual - b.dual), (-a, -a.real, -a.dual)]:
        assert isinstance(got, dk.DualVector)
        assert np.array_equal(got.real, r) and np.array_equal(got.dual, d)


def test_vector_plus_scalar_is_type_error():
    v = dk.DualVector([1.0, 2.0, 3.0])
    with pytest.raises(TypeError):
        v + 1.0
    with pytest.raises(TypeError):
        v + dk.DualNumber(1.0)
    with pytest.raises(TypeError):
        v.dot(dk.DualNumber(1.0))
    with pytest.raises(TypeError):
        v * v


# --------------------------------------------------- scalar multiplication
@over_shapes
@given(data=st.data())
def test_products_with_dual_and_real_scalars(shape, data):
    v = data.draw(dual_vectors(shape))
    lam = data.draw(dual_numbers(shape, real=nonzero_arrays(shape)))
    x = data.draw(nonzero_arrays(shape))
    lr, ld = lam.real[..., None], lam.dual[..., None]
    want = dk.DualVector(lr * v.real, lr * v.dual + ld * v.real)
    ref_r = np.abs(lr) * np.abs(v.real)
    ref_d = np.abs(lr * v.dual) + np.abs(ld * v.real)
    for got in (v * lam, lam * v):
        assert_dual_close(got, want, ref_r, ref_d, 1e-15, "λ v")
    want_x = dk.DualVector(x[..., None] * v.real, x[..., None] * v.dual)
    for got in (v * x, x * v):
        assert_dual_close(got, want_x, np.abs(want_x.real), np.abs(want_x.dual), 1e-15, "x v")
    assert_dual_close(v * 2.5, dk.DualVector(2.5 * v.real, 2.5 * v.dual), np.abs(v.real),
                      np.abs(v.dual), 1e-15, "2.5 v")
    assert_dual_close(2.5 * v, v * 2.5, np.abs(v.real), np.abs(v.dual), 0.0, "2.5 v")
    # division: v/λ = v/λr + ε (v0 λr − v λd)/λr²
    q = v / lam
    want_q = dk.DualVector(v.real / lr, (v.dual * lr - v.real * ld) / lr**2)
    assert_dual_close(q, want_q, np.abs(v.real / lr), (ref_d / lr**2), 1e-14, "v/λ")
    assert_dual_close(v / x, v * (1.0 / x), np.abs(v.real / x[..., None]),
                      np.abs(v.dual / x[..., None]), 1e-15, "v/x")
    # (λ v)·w = λ (v·w)
    w = data.draw(dual_vectors(shape))
    s = (v * lam).dot(w)
    t = lam * v.dot(w)
    ref = absdot(v.real, w.real) * np.abs(lam.real)
    ref_d2 = (absdot(v.real, w.dual) + absdot(v.dual, w.real)) * np.abs(lam.real) \
        + absdot(v.real, w.real) * np.abs(lam.dual)
    assert_dual_close(s, t, ref, ref_d2, 1e-13, "(λv)·w")


def test_vector_divided_by_zero_divisor_raises():
    v = dk.DualVector(np.ones((2, 3)))
    with pytest.raises(dk.errors.ZeroDivisorError, match=r"\(1,\)"):
        v / dk.DualNumber([1.0, 0.0], 1.0)
    with pytest.raises(ZeroDivisionError):
        v / 0.0


# ------------------------------------------------------------- magnitude
@over_shapes
@given(data=st.data())
def test_norm_nonzero_real_part(shape, data):
    a = data.draw(dual_vectors(shape))
    n = a.norm()
    na = nrm(a.real)
    assert_close(n.real, na, na, 1e-15, "‖a‖")
    assert_close(n.dual, npdot(a.real, a.dual) / na, nrm(a.dual), 1e-14, "a·a0/‖a‖")
    # |a|·|a| = a·a (eq. 4)
    sq, dd = n * n, a.dot(a)
    assert_dual_close(sq, dd, na**2, na * nrm(a.dual), 1e-14, "|a|² = a·a")


@over_shapes
@given(data=st.data())
def test_norm_zero_real_part(shape, data):
    """Where Re a = 0: |a| = ε‖a0‖, and still |a|·|a| = a·a (= 0)."""
    a0 = data.draw(arrays((*shape, 3)))
    r = data.draw(arrays((*shape, 3)))
    mask = data.draw(uniform_arrays(shape, 0.0, 1.0)) < 0.5
    a = dk.DualVector(np.where(mask[..., None], 0.0, r), a0)
    n = a.norm()
    assert np.all(n.real[mask] == 0)
    assert_close(n.dual[mask], nrm(a0)[mask], nrm(a0)[mask], 1e-15, "ε‖a0‖")
    assert_dual_close(n * n, a.dot(a), nrm(a.real) ** 2, nrm(a.real) * nrm(a0) + 1e-300,
                      1e-14, "|a|² = a·a")
    # the non-zero entries follow the general formula
    nr = nrm(r)[~mask]
    assert_close(n.dual[~mask], npdot(r, a0)[~mask] / nr, nrm(a0)[~mask], 1e-14)


# ------------------------------------------------------------- Theorem 1
@over_shapes
@given(data=st.data())
def test_decompose_nonzero_real_part(shape, data):
    a = data.draw(dual_vectors(shape))
    lam, u = a.decompose()
    assert isinstance(lam, dk.DualNumber) and isinstance(u, dk.DualVector)
    na, ma = nrm(a.real), nrm(a.dual)
    # λ = ‖a‖ + ε a·a0/‖a‖
    assert_close(lam.real, na, na, 1e-15, "λ real")
    assert_close(lam.dual, npdot(a.real, a.dual) / na, ma, 1e-14, "λ dual")
    # u = a/‖a‖ + ε (a0 − (a0·â) â)/‖a‖  (= a×(a0×a)/‖a‖³ by BAC−CAB)
    ah = a.real / na[..., None]
    perp = a.dual - npdot(a.dual, ah)[..., None] * ah
    assert_close(u.real, ah, 1.0, 1e-15, "u real")
    assert_close(u.dual, perp / na[..., None], (ma / na)[..., None], 1e-14, "u dual")
    # a = λ u, u·u = 1 + ε 0
    assert_dual_close(u * lam, a, na[..., None], ma[..., None], 1e-14, "λ u = a")
    uu = u.dot(u)
    assert_close(uu.real, np.ones(shape), 1.0, 1e-15, "u·u real")
    assert_close(uu.dual, np.zeros(shape), ma / na, 1e-14, "u·u dual")
    assert np.all(u.is_unit())
    assert u == a.normalized()


@over_shapes
@given(data=st.data())
def test_decompose_zero_real_part(shape, data):
    a0 = data.draw(arrays((*shape, 3)))
    a = dk.DualVector(np.zeros((*shape, 3)), a0)
    lam, u = a.decompose()
    m = nrm(a0)
    assert np.all(lam.real == 0)
    assert_close(lam.dual, m, m, 1e-15, "λ = ε‖a0‖")
    assert_close(u.real, a0 / m[..., None], 1.0, 1e-15, "u = a0/‖a0‖")
    assert_dual_close(u * lam, a, 1.0, m[..., None], 1e-15, "λ u = a")
    uu = u.dot(u)
    assert_close(uu.real, np.ones(shape), 1.0, 1e-15, "u·u real")
    assert_close(uu.dual, np.zeros(shape), 1.0, 1e-15, "u·u dual")
    assert u == a.normalized()


def test_decompose_all_zero_gives_zero_label_and_nan_direction():
    lam, u = dk.DualVector(np.zeros(3), np.zeros(3)).decompose()
    assert lam == dk.DualNumber(0.0, 0.0)
    assert np.all(np.isnan(u.real))


@over_shapes
@given(data=st.data())
def test_decompose_recovers_label_and_line(shape, data):
    """For a labelled line a = λ l, decompose gives (λ, l) up to the common sign."""
    ln = data.draw(lines(shape))
    lam = data.draw(dual_numbers(shape, real=nonzero_arrays(shape)))
    a = ln.line * lam
    lam2, u = a.decompose()
    sign = np.sign(lam.real)
    s = dk.DualNumber(sign, 0.0)
    p = nrm(ln.point)
    assert_dual_close(lam2, lam * s, np.abs(lam.real), np.abs(lam.dual) + np.abs(lam.real) * p,
                      1e-13, "label")
    assert_dual_close(u, ln.line * s, 1.0, (p + np.abs(lam.dual / lam.real))[..., None], 1e-13,
                      "unit line")
    # the labelled line has the same closest point
    foot = ln.point - npdot(ln.point, ln.unit)[..., None] * ln.unit
    ratio = np.abs(lam.dual / lam.real)
    assert_close(a.line_point(), foot, (p + ratio)[..., None], 1e-13, "line_point of λ l")


# ---------------------------------------------------------------- lines
@over_shapes
@given(data=st.data())
def test_from_line(shape, data):
    ln = data.draw(lines(shape))
    line = dk.DualVector.from_line(ln.point, ln.direction)
    p = nrm(ln.point)[..., None]
    assert_close(line.real, ln.unit, 1.0, 1e-15, "direction")
    assert_close(line.dual, np.cross(ln.point, ln.unit), p, 1e-14, "moment p×u")
    uu = line.dot(line)
    assert_close(uu.real, np.ones(shape), 1.0, 1e-15, "u·u real")
    assert_close(uu.dual, np.zeros(shape), p[..., 0], 1e-14, "u·u dual (u·u0 = 0)")
    assert np.all(line.is_unit())
    assert_close(line.direction, ln.unit, 1.0, 1e-15, "direction property")
    # closest point to the origin = projection of the origin onto the line
    foot = ln.point - npdot(ln.point, ln.unit)[..., None] * ln.unit
    lp = line.line_point()
    assert_close(lp, foot, p, 1e-14, "line_point")
    assert_close(npdot(lp, ln.unit), np.zeros(shape), p[..., 0], 1e-14, "foot ⟂ u")


@over_shapes
@given(data=st.data())
def test_from_line_invariant_along_line_and_under_scaling(shape, data):
    ln = data.draw(lines(shape))
    t = data.draw(arrays(shape))
    c = data.draw(positive_arrays(shape, 1e-3, 1e3))
    base = dk.DualVector.from_line(ln.point, ln.direction)
    moved_pt = ln.point + t[..., None] * ln.direction
    ref = (nrm(ln.point) + np.abs(t) * nrm(ln.direction))[..., None]
    moved = dk.DualVector.from_line(moved_pt, ln.direction * c[..., None])
    assert_dual_close(moved, base, 1.0, ref, 1e-13, "moved point, scaled direction")
    flipped = dk.DualVector.from_line(ln.point, -ln.direction)
    assert_dual_close(flipped, -base, 1.0, ref, 1e-15, "reversed direction")


@pytest.mark.parametrize("bad", [np.zeros(3), np.array([np.inf, 0.0, 0.0])])
def test_from_line_zero_direction_raises(bad):
    d = np.ones((3, 1, 2, 3))
    d[2, 0, 1] = bad
    with pytest.raises(ValueError, match=r"\(2, 0, 1\)"):
        dk.DualVector.from_line(np.zeros(3), d)
    with pytest.raises(ValueError, match=r"\(\)"):
        dk.DualVector.from_line([1.0, 2.0, 3.0], bad)


def test_from_line_shape_errors():
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        dk.DualVector.from_line(np.zeros(2), np.ones(3))
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        dk.DualVector.from_line(np.zeros(3), np.ones((3, 2)))


def _skew_distance(p1, u1, p2, u2):
    n = np.cross(u1, u2)
    return npdot(p2 - p1, n) / nrm(n)


@over_shapes
@given(data=st.data())
def test_line_dual_angle_skew_lines(shape, data):
    l1, l2 = data.draw(lines(shape)), data.draw(lines(shape))
    s = nrm(np.cross(l1.unit, l2.unit))
    assume(np.all(s > 0.05))
    ang = dk.dual.line_dual_angle(l1.line, l2.line)
    assert isinstance(ang, dk.DualNumber) and ang.shape == shape
    theta = np.arctan2(s, npdot(l1.unit, l2.unit))
    d = _skew_distance(l1.point, l1.unit, l2.point, l2.unit)
    ref = (nrm(l1.point) + nrm(l2.point)) / s
    assert_close(ang.real, theta, 1.0, 1e-13, "θ")
    assert_close(ang.dual, d, ref, 1e-12, "signed common-normal distance")
    # u1·u2 = cos(θ + ε d) as dual numbers
    c = dk.dual.cos(ang)
    uu = l1.line.dot(l2.line)
    assert_dual_close(uu, c, 1.0, ref, 1e-12, "u1·u2 = cos θ̂")
    # u1×u2 = sin θ̂ n with n the common normal line: |u1×u2| = sin θ̂
    sn = l1.line.cross(l2.line).norm()
    assert_dual_close(sn, dk.dual.sin(ang), 1.0, ref, 1e-12, "|u1×u2| = sin θ̂")
    # symmetric; reversing one line gives π − θ − ε d
    assert_dual_close(dk.dual.line_dual_angle(l2.line, l1.line), ang, 1.0, ref, 1e-12, "symmetric")
    rev = dk.dual.line_dual_angle(l1.line, -l2.line)
    assert_dual_close(rev, dk.DualNumber(np.pi - theta, -d), 1.0, ref, 1e-12, "reversed")


@over_shapes
@given(data=st.data())
def test_line_dual_angle_accepts_labelled_lines(shape, data):
    l1, l2 = data.draw(lines(shape)), data.draw(lines(shape))
    assume(np.all(nrm(np.cross(l1.unit, l2.unit)) > 0.05))
    lam1 = data.draw(dual_numbers(shape, real=positive_arrays(shape)))
    lam2 = data.draw(dual_numbers(shape, real=positive_arrays(shape)))
    ref = (nrm(l1.point) + nrm(l2.point) + np.abs(lam1.dual / lam1.real)
           + np.abs(lam2.dual / lam2.real)) / nrm(np.cross(l1.unit, l2.unit))
    assert_dual_close(dk.dual.line_dual_angle(l1.line * lam1, l2.line * lam2),
                      dk.dual.line_dual_angle(l1.line, l2.line), 1.0, ref, 1e-11, "labels ignored")


@over_shapes
@given(data=st.data(), flip=st.booleans())
def test_line_dual_angle_parallel_lines(shape, data, flip):
    l1 = data.draw(lines(shape))
    p2 = data.draw(arrays((*shape, 3)))
    c = data.draw(positive_arrays(shape, 1e-2, 1e2))[..., None] * (-1.0 if flip else 1.0)
    l2 = dk.DualVector.from_line(p2, c * l1.direction)
    ang = dk.dual.line_dual_angle(l1.line, l2)
    dist = nrm(np.cross(p2 - l1.point, l1.unit))
    ref = nrm(l1.point) + nrm(p2)
    assert_close(ang.real, np.full(shape, np.pi if flip else 0.0), 1.0, 1e-7, "θ")
    assert_close(ang.dual, dist, ref, 1e-12, "parallel distance")
    assert np.all(ang.dual >= 0)


@over_shapes
@given(data=st.data())
def test_line_dual_angle_intersecting_lines(shape, data):
    q = data.draw(arrays((*shape, 3)))
    l1, l2 = data.draw(lines(shape)), data.draw(lines(shape))
    s = nrm(np.cross(l1.unit, l2.unit))
    assume(np.all(s > 0.05))
    t1, t2 = data.draw(arrays(shape)), data.draw(arrays(shape))
    a = dk.DualVector.from_line(q + t1[..., None] * l1.unit, l1.direction)
    b = dk.DualVector.from_line(q + t2[..., None] * l2.unit, l2.direction)
    ang = dk.dual.line_dual_angle(a, b)
    ref = (nrm(q) + np.abs(t1) + np.abs(t2)) / s
    assert_close(ang.real, np.arctan2(s, npdot(l1.unit, l2.unit)), 1.0, 1e-13, "θ")
    assert_close(ang.dual, np.zeros(shape), ref, 1e-12, "d = 0 for intersecting lines")


def test_line_dual_angle_examples():
    x_axis = dk.DualVector.from_line([0.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    y_high = dk.DualVector.from_line([5.0, -1.0, 2.0], [0.0, 3.0, 0.0])
    a = dk.dual.line_dual_angle(x_axis, y_high)
    assert np.isclose(a.real, np.pi / 2) and np.isclose(a.dual, 2.0)
    y_low = dk.DualVector.from_line([5.0, -1.0, -2.0], [0.0, 3.0, 0.0])
    assert np.isclose(dk.dual.line_dual_angle(x_axis, y_low).dual, -2.0)


# -------------------------------------------------- construction, dtype, state
def test_shape_errors_name_expected_shape():
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        dk.DualVector(np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        dk.DualVector(np.zeros(3), np.zeros(4))
    with pytest.raises(ValueError, match=r"\(\.\.\., 3\)"):
        dk.DualVector(1.0)
    with pytest.raises(ValueError):
        dk.DualVector(np.zeros((2, 3)), np.zeros((3, 3)))


def test_float32_vector_ops_stay_float32():
    f = np.float32
    a = dk.DualVector(np.ones((2, 3), f), np.full((2, 3), 0.5, f))
    b = dk.DualVector(np.arange(6, dtype=f).reshape(2, 3), np.ones((2, 3), f))
    lam = dk.DualNumber(np.ones(2, f), np.ones(2, f))
    for got in [a + b, a - b, -a, a.dot(b), a.cross(b), dk.dual.triple(a, b, a), a.norm(),
                a.normalized(), a * lam, a * 2, a * 2.0, a / lam, a.decompose()[0],
                dk.DualVector.from_line(np.zeros(3, f), np.ones(3, f)),
                dk.dual.line_dual_angle(a, b), a[0]]:
        assert got.dtype == f, got
    assert a.line_point().dtype == f and a.direction.dtype == f
    assert dk.DualVector([[1, 2, 3]]).dtype == np.float64


def test_vector_immutable_and_copied():
    r = np.array([1.0, 2.0, 3.0])
    a = dk.DualVector(r, r)
    r[0] = 99.0
    assert a.real[0] == 1.0 and a.dual[0] == 1.0
    with pytest.raises(AttributeError):
        a.real = r
    with pytest.raises(ValueError):
        a.real[0] = 5.0
    with pytest.raises(ValueError):
        a.dual[0] = 5.0
    line = dk.DualVector.from_line(r, r)
    r[:] = 0
    assert np.all(line.real != 0)


@given(data=st.data())
def test_vector_indexing_batch_axes(data):
    a = data.draw(dual_vectors((3, 1, 2)))
    for key in [1, (2, 0), (slice(None), 0), (Ellipsis, 1), np.array([2, 0]), (0, 0, 1)]:
        b = a[key]
        k = (*(key if isinstance(key, tuple) else (key,)), slice(None))
        assert np.array_equal(b.real, a.real[k]) and np.array_equal(b.dual, a.dual[k])
        assert b.real.shape[-1] == 3
    assert a[0, 0, 1].shape == ()
    with pytest.raises(IndexError):
        a[0, 0, 0, 0]
