"""Dual numbers (docs/theory.md, "Dual numbers", seed eq. 1–2).

Every expected value is computed independently of the library: component
formulas in plain numpy, and derivatives by the complex-step method
(f′(x) = Im f(x + ih)/h, exact to rounding for analytic f).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import dualkin as dk
from dualkin.algebra.number import as_dual_number
from strategies import (
    BATCH_SHAPES,
    arrays,
    assert_close,
    assert_dual_close,
    dual_numbers,
    nonzero_arrays,
    over_shapes,
    positive_arrays,
    uniform_arrays,
)

H = 1e-30  # complex step


def cstep(f, x):
    """Complex-step derivative of an analytic f at real x."""
    return np.imag(f(x + 1j * H)) / H


def _abs(*xs):
    return [np.abs(x) for x in xs]


# ----------------------------------------------------------------- ring axioms
@over_shapes
@given(data=st.data())
def test_product_component_formula(shape, data):
    a = data.draw(dual_numbers(shape))
    b = data.draw(dual_numbers(shape))
    p = a * b
    ar, ad, br, bd = _abs(a.real, a.dual, b.real, b.dual)
    assert_close(p.real, a.real * b.real, ar * br, 1e-15, "a*b real")
    assert_close(p.dual, a.real * b.dual + a.dual * b.real, ar * bd + ad * br, 1e-15, "a*b dual")
    s = a + b
    assert_close(s.real, a.real + b.real, ar + br, 1e-15, "a+b real")
    assert_close(s.dual, a.dual + b.dual, ad + bd, 1e-15, "a+b dual")
    d = a - b
    assert_close(d.real, a.real - b.real, ar + br, 1e-15, "a-b real")
    assert_close(d.dual, a.dual - b.dual, ad + bd, 1e-15, "a-b dual")


@over_shapes
@given(data=st.data())
def test_ring_axioms(shape, data):
    a, b, c = (data.draw(dual_numbers(shape)) for _ in range(3))
    ar, ad, br, bd, cr, cd = _abs(a.real, a.dual, b.real, b.dual, c.real, c.dual)
    # commutativity (exact in IEEE arithmetic)
    assert a + b == b + a
    assert a * b == b * a
    # associativity
    assert_dual_close((a + b) + c, a + (b + c), ar + br + cr, ad + bd + cd, 1e-14, "(a+b)+c")
    assert_dual_close(
        (a * b) * c, a * (b * c), ar * br * cr,
        ad * br * cr + ar * bd * cr + ar * br * cd, 1e-14, "(ab)c",
    )
    # distributivity
    assert_dual_close(
        a * (b + c), a * b + a * c, ar * (br + cr), ad * (br + cr) + ar * (bd + cd), 1e-14,
        "a(b+c)",
    )
    # neutral elements and additive inverse
    zero, one = dk.DualNumber(0.0, 0.0), dk.DualNumber(1.0, 0.0)
    assert a + zero == a
    assert a * one == a
    assert a - a == dk.DualNumber(np.zeros(shape), np.zeros(shape))
    assert a + (-a) == dk.DualNumber(np.zeros(shape), np.zeros(shape))
    assert (-a).real.tolist() == (-a.real).tolist() and (-a).dual.tolist() == (-a.dual).tolist()


def test_epsilon_is_nilpotent():
    eps = dk.DualNumber(0.0, 1.0)
    assert eps * eps == dk.DualNumber(0.0, 0.0)
    a = dk.DualNumber(2.0, 0.0) + eps * 3.0
    assert a == dk.DualNumber(2.0, 3.0)


@over_shapes
@given(data=st.data())
def test_zero_divisors_annihilate_each_other(shape, data):
    """(ε a0)(ε b0) = 0: the product of two zero divisors is exactly zero."""
    a = dk.DualNumber(np.zeros(shape), data.draw(arrays(shape)))
    b = dk.DualNumber(np.zeros(shape), data.draw(arrays(shape)))
    p = a * b
    assert np.all(p.real == 0) and np.all(p.dual == 0)


@over_shapes
@given(data=st.data())
def test_real_operands(shape, data):
    """Real scalars and arrays act as x + ε 0, on either side."""
    a = data.draw(dual_numbers(shape))
    x = data.draw(nonzero_arrays(shape))
    xd = dk.DualNumber(x, np.zeros(shape))
    for got, want in [
        (a + x, a + xd), (x + a, xd + a), (a - x, a - xd), (x - a, xd - a),
        (a * x, a * xd), (x * a, xd * a), (a / x, a / xd),
        (a * 2.5, dk.DualNumber(2.5 * a.real, 2.5 * a.dual)),
        (2.5 * a, dk.DualNumber(2.5 * a.real, 2.5 * a.dual)),
        (a + 3, dk.DualNumber(a.real + 3.0, a.dual)),
    ]:
        assert isinstance(got, dk.DualNumber)
        assert_dual_close(got, want, np.abs(want.real) + 1e-300, np.abs(want.dual) + 1e-300,
                          1e-15)


@over_shapes
@given(data=st.data())
def test_conjugate(shape, data):
    a = data.draw(dual_numbers(shape))
    c = a.conjugate()
    assert np.array_equal(c.real, a.real) and np.array_equal(c.dual, -a.dual)
    p = a * c  # a² + ε 0
    assert_close(p.real, a.real**2, a.real**2, 1e-15)
    assert np.all(p.dual == 0)


# ------------------------------------------------------------ inverse, division
@over_shapes
@given(data=st.data())
def test_inverse(shape, data):
    a = data.draw(dual_numbers(shape, real=nonzero_arrays(shape)))
    inv = a.inv()
    assert_close(inv.real, 1.0 / a.real, 1.0 / np.abs(a.real), 1e-15, "1/a")
    assert_close(inv.dual, -a.dual / a.real**2, np.abs(a.dual) / a.real**2, 1e-15, "-a0/a²")
    one = a * inv
    assert_close(one.real, np.ones(shape), np.ones(shape), 1e-15, "a·a⁻¹ real")
    assert_close(one.dual, np.zeros(shape), np.abs(a.dual / a.real), 1e-15, "a·a⁻¹ dual")
    back = inv.inv()
    assert_dual_close(back, a, np.abs(a.real), np.abs(a.dual), 1e-14, "(a⁻¹)⁻¹")


@over_shapes
@given(data=st.data())
def test_division(shape, data):
    a = data.draw(dual_numbers(shape))
    b = data.draw(dual_numbers(shape, real=nonzero_arrays(shape)))
    q = a / b
    ar, ad, br, bd = _abs(a.real, a.dual, b.real, b.dual)
    # (a + ε a0)/(b + ε b0) = a/b + ε (a0 b − a b0)/b²
    assert_close(q.real, a.real / b.real, ar / br, 1e-15, "a/b real")
    assert_close(q.dual, (a.dual * b.real - a.real * b.dual) / b.real**2,
                 (ad * br + ar * bd) / br**2, 1e-14, "a/b dual")
    back = q * b
    assert_dual_close(back, a, ar, ad + ar * bd / br, 1e-14, "(a/b)·b")
    assert_dual_close(q, a * b.inv(), ar / br, (ad * br + ar * bd) / br**2, 1e-14, "a·b⁻¹")
    r = 1.0 / b
    assert_dual_close(r, b.inv(), 1 / br, bd / br**2, 1e-15, "1/b")


# ------------------------------------------------------------------- powers
@over_shapes
@given(data=st.data(), n=st.integers(0, 5))
def test_integer_power_is_repeated_product(shape, data, n):
    a = data.draw(dual_numbers(shape, real=nonzero_arrays(shape)))
    want = dk.DualNumber(np.ones(shape), np.zeros(shape))
    for _ in range(n):
        want = want * a
    ar, ad = _abs(a.real, a.dual)
    assert_dual_close(a**n, want, ar**n, n * ad * ar ** max(n - 1, 0), 1e-13, f"a**{n}")


@over_shapes
@given(data=st.data(), n=st.integers(1, 4))
def test_negative_integer_power_is_repeated_inverse(shape, data, n):
    a = data.draw(dual_numbers(shape, real=nonzero_arrays(shape)))
    inv = a.inv()
    want = inv
    for _ in range(n - 1):
        want = want * inv
    ar, ad = _abs(a.real, a.dual)
    assert_dual_close(a**-n, want, ar**-n, n * ad * ar ** (-n - 1), 1e-13, f"a**-{n}")


@over_shapes
@given(data=st.data(), p=st.floats(-3.0, 3.0).filter(lambda p: p == 0 or abs(p) > 1e-8))
def test_real_power_vs_derivative(shape, data, p):
    """a ** p = a^p + ε a0 p a^(p−1), checked by complex step of x ↦ x^p."""
    x = data.draw(positive_arrays(shape))
    a0 = data.draw(arrays(shape))
    got = dk.DualNumber(x, a0) ** p
    assert_close(got.real, x**p, x**p, 1e-14, "a**p real")
    want = a0 * cstep(lambda z: z**p, x)
    assert_close(got.dual, want, np.abs(want), 1e-12, "a**p dual")


@over_shapes
@given(data=st.data())
def test_special_powers(shape, data):
    a = data.draw(dual_numbers(shape, real=positive_arrays(shape)))
    ar, ad = _abs(a.real, a.dual)
    assert_dual_close(a**0.5, dk.dual.sqrt(a), np.sqrt(ar), ad / np.sqrt(ar), 1e-14, "a**0.5")
    assert_dual_close(a**-1, a.inv(), 1 / ar, ad / ar**2, 1e-14, "a**-1")
    assert_dual_close(a**1, a, ar, ad, 1e-15, "a**1")
    # exponent array of batch shape
    p = data.draw(uniform_arrays(shape, -2.0, 2.0))
    got = a**p
    want = a0p = a.dual * cstep(lambda z: z**p, a.real)
    assert_close(got.real, a.real**p, a.real**p, 1e-14, "a**p(array) real")
    assert_close(got.dual, want, np.abs(a0p), 1e-12, "a**p(array) dual")


def test_power_zero_exponent_at_zero_real_part():
    """Regression: p·a^(p−1) was 0·inf = NaN at a = 0, p = 0."""
    z = dk.DualNumber(0.0, 1.0) ** 0  # x^0 = 1 for every x: derivative 0
    assert z == dk.DualNumber(1.0, 0.0)


def test_power_at_zero_is_quiet_like_sqrt():
    """Regression: a**(p−1) was evaluated outside np.errstate (divide-by-zero warning)."""
    assert dk.dual.sqrt(dk.DualNumber(0.0, 0.0)) == dk.DualNumber(0.0, 0.0)
    with np.errstate(all="raise"):
        z = dk.DualNumber(0.0, 0.0) ** 0.5
    assert z == dk.DualNumber(0.0, 0.0)


# ------------------------------------------------------------ dual functions
# name -> (strategy of the real part for a shape, complex-analytic extension)
FUNCS = {
    "sin": (lambda s: arrays(s), np.sin),
    "cos": (lambda s: arrays(s), np.cos),
    "tan": (lambda s: uniform_arrays(s, -1.4, 1.4), np.tan),
    "arcsin": (lambda s: uniform_arrays(s, -0.99, 0.99), np.arcsin),
    "arccos": (lambda s: uniform_arrays(s, -0.99, 0.99), np.arccos),
    "arctan": (lambda s: arrays(s), np.arctan),
    "exp": (lambda s: uniform_arrays(s, -20.0, 20.0), np.exp),
    "log": (lambda s: positive_arrays(s), np.log),
    "sqrt": (lambda s: positive_arrays(s), np.sqrt),
}


@pytest.mark.parametrize("name", sorted(FUNCS))
@over_shapes
@given(data=st.data())
def test_dual_function_is_derivative(name, shape, data):
    """f(a + ε a0) = f(a) + ε a0 f′(a) with f′ by complex step."""
    domain, fc = FUNCS[name]
    x = data.draw(domain(shape))
    a0 = data.draw(arrays(shape))
    got = getattr(dk.dual, name)(dk.DualNumber(x, a0))
    assert isinstance(got, dk.DualNumber) and got.shape == shape
    fx = np.real(fc(x + 0j))
    assert_close(got.real, fx, np.abs(fx) + 1e-300, 1e-14, f"{name} real")
    want = a0 * cstep(fc, x)
    assert_close(got.dual, want, np.abs(want) + 1e-300, 1e-11, f"{name} dual")


@pytest.mark.parametrize("name", sorted(FUNCS))
def test_dual_function_of_real_array(name):
    """A real array is x + ε 0: dual part exactly zero."""
    x = np.array([0.25, 0.5])
    got = getattr(dk.dual, name)(x)
    assert isinstance(got, dk.DualNumber)
    assert np.all(got.dual == 0)
    assert np.allclose(got.real, getattr(np, name)(x))


@pytest.mark.parametrize("name, x", [("log", -1.0), ("sqrt", -1.0), ("arcsin", 2.0),
                                     ("arccos", -2.0), ("log", 0.0), ("sqrt", 0.0)])
def test_dual_function_outside_domain_with_zero_dual_part(name, x):
    """Outside the domain the real part is as numpy's, the dual part 0 when a0 = 0, quietly."""
    got = getattr(dk.dual, name)(dk.DualNumber(x, 0.0))
    with np.errstate(all="ignore"):
        want = getattr(np, name)(x)
    assert np.array_equal(got.real, want, equal_nan=True)
    assert got.dual == 0.0


def _atan2_partials(y, x):
    """∂/∂y and ∂/∂x of atan2 by complex step on a branch-free local form."""
    use_yx = np.abs(x) >= np.abs(y)
    # atan2 = arctan(y/x) + kπ where |x| >= |y| (x != 0), = kπ/2 − arctan(x/y) elsewhere
    dy = np.where(use_yx, cstep(lambda z: np.arctan(z / x), y),
                  cstep(lambda z: -np.arctan(x / z), y))
    dx = np.where(use_yx, cstep(lambda z: np.arctan(y / z), x),
                  cstep(lambda z: -np.arctan(z / y), x))
    return dy, dx


@over_shapes
@given(data=st.data())
def test_arctan2(shape, data):
    y = data.draw(dual_numbers(shape))
    x = data.draw(dual_numbers(shape))
    got = dk.dual.arctan2(y, x)
    assert_close(got.real, np.arctan2(y.real, x.real), np.pi, 1e-15, "atan2 real")
    dy, dx = _atan2_partials(y.real, x.real)
    want = y.dual * dy + x.dual * dx
    ref = np.abs(y.dual * dy) + np.abs(x.dual * dx)
    assert_close(got.dual, want, ref, 1e-12, "atan2 dual")
    # a real operand is y + ε 0
    r = dk.dual.arctan2(y, x.real)
    assert_close(r.dual, y.dual * dy, np.abs(y.dual * dy), 1e-12, "atan2(dual, real)")


@over_shapes
@given(data=st.data())
def test_arctan2_of_scaled_sin_cos(shape, data):
    """atan2(r sin θ, r cos θ) = θ for any dual θ in (−π, π) and dual r with Re r > 0."""
    th = data.draw(dual_numbers(shape, real=uniform_arrays(shape, -3.0, 3.0)))
    r = data.draw(dual_numbers(shape, real=positive_arrays(shape)))
    got = dk.dual.arctan2(r * dk.dual.sin(th), r * dk.dual.cos(th))
    ref = np.abs(th.dual) + np.abs(r.dual / r.real)
    assert_dual_close(got, th, np.pi, ref, 1e-12, "atan2(r sin θ, r cos θ)")


@over_shapes
@given(data=st.data())
def test_forward_mode_composition(shape, data):
    """A composite expression carries its derivative (chain, product and quotient rules)."""
    x = data.draw(positive_arrays(shape, 0.1, 10.0))
    a0 = data.draw(arrays(shape))

    def f(z, lib):
        return (lib.sin(z) * lib.exp(z / 3.0) / (1.0 + z**2) + lib.sqrt(z) * lib.log(z)
                - lib.arctan(z) * lib.cos(z) ** 3)

    got = f(dk.DualNumber(x, a0), dk.dual)
    fx = f(x, np)
    assert_close(got.real, fx, 10.0, 1e-13, "f real")
    want = a0 * cstep(lambda z: f(z, np), x)
    assert_close(got.dual, want, np.abs(a0) * 10.0, 1e-12, "f dual")


@pytest.mark.parametrize("name", sorted(FUNCS))
def test_numpy_ufunc_dispatch(name):
    a = dk.DualNumber(np.array([0.3, 0.6]), np.array([1.5, -2.0]))
    got = getattr(np, name)(a)
    assert isinstance(got, dk.DualNumber)
    assert got == getattr(dk.dual, name)(a)


def test_numpy_binary_ufunc_dispatch():
    y = dk.DualNumber(np.array([0.3, -0.6]), np.array([1.5, -2.0]))
    x = dk.DualNumber(np.array([-1.2, 0.4]), np.array([0.5, 3.0]))
    assert np.arctan2(y, x) == dk.dual.arctan2(y, x)
    arr = np.array([2.0, 4.0])
    xa = dk.DualNumber(arr, 0.0)
    for got, want in [
        (np.add(y, x), y + x), (np.subtract(y, x), y - x), (np.multiply(y, x), y * x),
        (np.divide(y, x), y / x), (np.negative(y), -y), (np.power(x, 3), x * x * x),
        (arr + y, xa + y), (arr - y, xa - y), (arr * y, xa * y), (arr / y, xa / y),
        (y + arr, y + xa), (y - arr, y - xa),
    ]:
        assert isinstance(got, dk.DualNumber)
        assert got.allclose(want, rtol=1e-15, atol=0.0)


# ----------------------------------------------------------------- zero divisors
@over_shapes
@given(data=st.data())
def test_is_zero_divisor(shape, data):
    a = data.draw(dual_numbers(shape))
    mask = data.draw(uniform_arrays(shape, 0.0, 1.0)) < 0.5
    z = dk.DualNumber(np.where(mask, 0.0, a.real), a.dual)
    zd = z.is_zero_divisor
    assert zd.shape == shape and zd.dtype == bool
    assert np.array_equal(zd, mask)


@pytest.mark.parametrize("shape", BATCH_SHAPES, ids=str)
def test_zero_divisor_raises_with_batch_index(shape):
    for idx in np.ndindex(*shape):
        r = np.full(shape, 2.0)
        r[idx] = 0.0
        a = dk.DualNumber(r, 1.0)
        ops = {
            "inv": lambda a=a: a.inv(),
            "dual / zd": lambda a=a: dk.DualNumber(1.0, 1.0) / a,
            "real / zd": lambda a=a: 1.0 / a,
            "zd / zd": lambda a=a: a / a,
            "vector / zd": lambda a=a: dk.DualVector([1.0, 2.0, 3.0]) / a,
        }
        for what, op in ops.items():
            with pytest.raises(dk.errors.ZeroDivisorError) as info:
                op()
            assert isinstance(info.value, ZeroDivisionError), what
            assert isinstance(info.value, dk.errors.DualkinError), what
            assert str(idx) in str(info.value), (what, str(info.value))


def test_zero_divisor_message_lists_several_indices():
    a = dk.DualNumber(np.array([0.0, 1.0, 0.0]), 1.0)
    with pytest.raises(ZeroDivisionError, match=r"\(0,\), \(2,\)"):
        a.inv()


def test_division_by_real_zero_raises():
    with pytest.raises(dk.errors.ZeroDivisorError, match=r"\(\)"):
        dk.DualNumber(1.0, 2.0) / 0.0


def test_zero_divisor_with_zero_dual_part_also_raises():
    with pytest.raises(dk.errors.ZeroDivisorError):
        dk.DualNumber(0.0, 0.0).inv()


# ------------------------------------------------------------------- dtypes
F32 = np.float32


def _f32(shape=(2,)):
    return dk.DualNumber(np.full(shape, 1.5, F32), np.full(shape, -0.5, F32))


@pytest.mark.parametrize("op", [
    "a + a", "a - a", "a * a", "a / a", "-a", "a.inv()", "a ** 2", "a ** 0.5", "a * 2",
    "2 * a", "a - 1", "1 - a", "a + np.float32(1)", "a.conjugate()", "abs(a)",
    "dk.dual.sin(a)", "dk.dual.cos(a)", "dk.dual.tan(a)", "dk.dual.exp(a)", "dk.dual.log(a)",
    "dk.dual.sqrt(a)", "dk.dual.arctan(a)", "dk.dual.arcsin(a / 2)", "dk.dual.arccos(a / 2)",
    "dk.dual.arctan2(a, a)", "np.sin(a)",
    "a[0]", "a.reshape(2, 1)",
])
def test_float32_stays_float32(op):
    a = _f32()
    assert a.dtype == F32
    got = eval(op, {"a": a, "dk": dk, "np": np})
    assert got.dtype == F32 and got.real.dtype == F32 and got.dual.dtype == F32, op


@pytest.mark.parametrize("op", ["a + 1.0", "1.0 + a", "a - 1.0", "2.0 - a", "a * 2.0",
                                "2.0 * a", "a / 2.0", "2.0 / a"])
def test_float32_with_python_float_stays_float32(op):
    """Python scalars do not promote (regression: _coerce once wrapped them in np.asarray)."""
    a = _f32()
    got = eval(op, {"a": a})
    assert got.dtype == F32, op


def test_float32_promotes_with_float64():
    a = _f32()
    b = dk.DualNumber(np.ones(2), np.ones(2))
    assert (a * b).dtype == np.float64
    assert (a + np.ones(2)).dtype == np.float64
    assert dk.DualNumber(np.ones(2, F32), np.ones(2)).dtype == np.float64
    assert dk.DualNumber(np.ones(2, F32), 0.0).dtype == F32
    assert _f32().astype(np.float64).dtype == np.float64


@pytest.mark.parametrize("real, dual", [
    ([1, 2], [3, 4]), (np.arange(3, dtype=np.int32), 0), (np.array([True, False]), 1),
    (np.ones(2, np.float16), 0.0), (np.ones(2, np.int64), np.ones(2, F32)), (3, 4),
])
def test_non_float32_becomes_float64(real, dual):
    a = dk.DualNumber(real, dual)
    assert a.dtype == np.float64 and a.real.dtype == np.float64 and a.dual.dtype == np.float64
    assert np.array_equal(a.real, np.asarray(real, dtype=np.float64))


def test_complex_and_object_input_rejected():
    with pytest.raises(TypeError):
        dk.DualNumber(np.array([1 + 2j]))
    with pytest.raises(TypeError):
        dk.DualNumber(np.array(["a"]))
    with pytest.raises(TypeError):
        dk.DualNumber(dk.DualNumber(1.0, 2.0))
    with pytest.raises(TypeError):
        float(dk.DualNumber(1.0, 2.0))
    with pytest.raises(TypeError):
        dk.DualNumber(1.0).astype(np.int64)


# ---------------------------------------------------------------- immutability
def test_immutable_attributes():
    a = dk.DualNumber([1.0, 2.0], [3.0, 4.0])
    for name in ("real", "dual", "_real", "shape", "foo"):
        with pytest.raises(AttributeError):
            setattr(a, name, np.zeros(2))
    with pytest.raises(AttributeError):
        del a.real
    with pytest.raises(TypeError):
        hash(a)


@pytest.mark.parametrize("make", [
    lambda: dk.DualNumber([1.0, 2.0], [3.0, 4.0]),
    lambda: dk.DualNumber([1.0, 2.0], 3.0),
    lambda: dk.DualNumber([1.0, 2.0], [3.0, 4.0]) * dk.DualNumber(2.0, 1.0),
    lambda: dk.dual.sin(np.array([1.0, 2.0])),
    lambda: dk.DualNumber(np.ones((2, 2)), 1.0)[0],
    lambda: dk.DualNumber(np.ones((2, 2)), 1.0).reshape(4),
    lambda: dk.DualNumber(np.ones(2), 1.0).broadcast_to((3, 2)),
])
def test_arrays_are_read_only(make):
    a = make()
    for arr in (a.real, a.dual):
        assert not arr.flags.writeable
        with pytest.raises(ValueError, match="read-only"):
            arr[...] = 0.0


def test_input_arrays_are_copied():
    r = np.array([1.0, 2.0])
    d = np.array([3.0, 4.0])
    a = dk.DualNumber(r, d)
    r[0] = 99.0
    d[:] = -1.0
    assert a == dk.DualNumber([1.0, 2.0], [3.0, 4.0])
    assert r.flags.writeable  # the caller's array is not frozen either


def test_as_dual_number_copies_its_input():
    """Regression: as_dual_number once returned a view of the caller's float64 array."""
    r = np.array([1.0, 2.0])
    a = as_dual_number(r)
    r[0] = 99.0
    assert a.real[0] == 1.0


# -------------------------------------------------------------------- indexing
@given(data=st.data())
def test_indexing_batch_axes(data):
    shape = (3, 1, 2)
    a = data.draw(dual_numbers(shape))
    mask = a.real > 0
    for key in [1, -1, (2, 0), (slice(None), 0), (Ellipsis, 1), slice(0, 3, 2),
                np.array([2, 0, 2]), (0, 0, 1), (None, 1), mask]:
        b = a[key]
        assert isinstance(b, dk.DualNumber)
        assert np.array_equal(b.real, a.real[key]) and np.array_equal(b.dual, a.dual[key])
        assert b.shape == a.real[key].shape
    assert len(a) == 3
    items = list(a)
    assert len(items) == 3 and all(x == a[i] for i, x in enumerate(items))


def test_indexing_errors():
    a = dk.DualNumber(np.ones((3, 1, 2)))
    with pytest.raises(IndexError):
        a[0, 0, 0, 0]
    with pytest.raises(IndexError):
        a[3]
    with pytest.raises(IndexError):
        dk.DualNumber(1.0)[0]
    with pytest.raises(TypeError):
        len(dk.DualNumber(1.0))
    with pytest.raises(TypeError):
        a[dk.DualNumber(0.0)]


# -------------------------------------------------------------- shape errors
def test_shape_mismatch_names_shapes():
    with pytest.raises(ValueError, match=r"\(3,\).*\(2,\)"):
        dk.DualNumber(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError):
        dk.DualNumber(np.zeros((3, 1, 2)), np.zeros((4,)))


def test_scalar_dual_part_broadcasts():
    a = dk.DualNumber(np.zeros((3, 1, 2)), 2.0)
    assert a.shape == (3, 1, 2) and a.dual.shape == (3, 1, 2) and np.all(a.dual == 2.0)
    b = dk.DualNumber(np.zeros((3, 1, 2)), np.ones((1, 2)))
    assert b.dual.shape == (3, 1, 2)
    assert a.size == 6 and a.ndim == 3


# ------------------------------------------- small behaviours (docstring examples)
@pytest.mark.parametrize(("name", "x"), [("log", -1.0), ("sqrt", -1.0), ("arcsin", 2.0),
                                         ("arccos", -2.0)])
def test_outside_the_domain_a_nonzero_dual_part_is_nan(name, x):
    got = getattr(dk.dual, name)(dk.DualNumber(x, 1.0))
    assert np.isnan(got.real) and np.isnan(got.dual)


# ------------------------------------------------- inf and subnormal inputs (issue 19)
def test_issue19_no_numpy_warning_on_inf_or_subnormal_inputs():
    """reciprocal_basis with inf entries: NaN for that element (documented), silently;
    division by a subnormal whose inverse overflows: our ZeroDivisorError; a quotient
    beyond the float range: ±inf, silently.  Never numpy's RuntimeWarning text."""
    import warnings

    from dualkin.algebra import DualNumber, DualVector
    from dualkin.algebra.tensor import reciprocal_basis
    from dualkin.errors import ZeroDivisorError

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = reciprocal_basis(DualVector([[np.inf, 0, 0], [1, 0, 0]]), DualVector([0, 1.0, 0]),
                             DualVector([0, 0, 1.0]))
        assert np.isnan(r[0].real[0]).all() and np.isnan(r[1].dual[0]).all()
        np.testing.assert_array_equal(r[0].real[1], [1.0, 0, 0])
        for tiny in (5e-324, 1e-310):
            with pytest.raises(ZeroDivisorError, match="so small that its inverse overflows"):
                DualNumber(1.0, 1.0) / DualNumber(tiny, 0.0)
            with pytest.raises(ZeroDivisorError):
                DualNumber(tiny, 1.0).inv()
            with pytest.raises(ZeroDivisorError):
                DualVector([1.0, 2, 3]) / tiny
        assert DualNumber(tiny, 0.0).is_zero_divisor
        q = DualNumber(1e300, 1.0) / DualNumber(1e-10, 1.0)
        assert q.real == np.inf and q.dual == -np.inf
        np.testing.assert_allclose((DualNumber(1.0, 0) / DualNumber(1e-300, 0)).real, 1e300)
