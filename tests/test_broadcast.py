"""Batch broadcasting: every public operation, batched, equals the per-element Python loop.

For each operation and each pair of batch shapes the operands are drawn with
those shapes, the batched result is computed once, and every element of it is
compared with the operation applied to the (unbatched) operands picked out by
numpy's broadcasting rule (implemented independently in
``strategies.element_index``).  Incompatible batch shapes must raise ValueError.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import dualkin as dk
from strategies import (
    arrays,
    assert_close,
    dual_numbers,
    dual_tensors,
    dual_vectors,
    element_index,
    invertible_dual_tensors,
    lines,
    nonzero_arrays,
    positive_arrays,
    uniform_arrays,
)

# The loops are slow-ish; a fraction of the profile's examples is plenty for a
# structural property (the values themselves are tested in the other files).
FEW = settings(max_examples=max(4, settings.default.max_examples // 8))


# ------------------------------------------------------------- operand kinds
@st.composite
def _basis_vector(draw: Any, shape: tuple[int, ...], i: int) -> dk.DualVector:
    """e_i = scale (unit_i + perturbation ≤ 0.35): any mix of shapes is a good basis."""
    s = draw(st.sampled_from([1e-2, 1.0, 1e2]))
    noise = draw(uniform_arrays((*shape, 3), -0.2, 0.2))
    return dk.DualVector(s * (np.eye(3)[i] + noise), draw(arrays((*shape, 3))))


KINDS: dict[str, Callable[[tuple[int, ...]], Any]] = {
    "num": lambda s: dual_numbers(s),
    "num_nz": lambda s: dual_numbers(s, real=nonzero_arrays(s)),
    "num_pos": lambda s: dual_numbers(s, real=positive_arrays(s)),
    "num_unit": lambda s: dual_numbers(s, real=uniform_arrays(s, -0.9, 0.9)),
    "arr": lambda s: nonzero_arrays(s),
    "expo": lambda s: uniform_arrays(s, -2.0, 2.0),
    "vec": lambda s: dual_vectors(s),
    "line": lambda s: lines(s).map(lambda ln: ln.line),
    "pt": lambda s: arrays((*s, 3)),
    "dir": lambda s: nonzero_arrays((*s, 3)),
    "ten": lambda s: dual_tensors(s),
    "ten_inv": lambda s: invertible_dual_tensors(s),
    "e1": lambda s: _basis_vector(s, 0),
    "e2": lambda s: _basis_vector(s, 1),
    "e3": lambda s: _basis_vector(s, 2),
}


def _ten_from_parts(T, e1, e2, e3):
    return dk.DualTensor.from_components(T, [e1, e2, e3])


# name -> (function, operand kinds)
OPS: dict[str, tuple[Callable[..., Any], tuple[str, ...]]] = {
    # dual numbers
    "num + num": (lambda a, b: a + b, ("num", "num")),
    "num - num": (lambda a, b: a - b, ("num", "num")),
    "num * num": (lambda a, b: a * b, ("num", "num")),
    "num / num": (lambda a, b: a / b, ("num", "num_nz")),
    "num + arr": (lambda a, x: a + x, ("num", "arr")),
    "arr - num": (lambda x, a: x - a, ("arr", "num")),
    "arr * num": (lambda x, a: x * a, ("arr", "num")),
    "arr / num": (lambda x, a: x / a, ("arr", "num_nz")),
    "num ** arr": (lambda a, p: a**p, ("num_pos", "expo")),
    "arctan2": (dk.dual.arctan2, ("num", "num")),
    "np.arctan2": (np.arctan2, ("num", "num")),
    # dual vectors
    "vec + vec": (lambda a, b: a + b, ("vec", "vec")),
    "vec - vec": (lambda a, b: a - b, ("vec", "vec")),
    "dot": (lambda a, b: a.dot(b), ("vec", "vec")),
    "cross": (lambda a, b: a.cross(b), ("vec", "vec")),
    "vec * num": (lambda v, a: v * a, ("vec", "num")),
    "num * vec": (lambda a, v: a * v, ("num", "vec")),
    "vec * arr": (lambda v, x: v * x, ("vec", "arr")),
    "vec / num": (lambda v, a: v / a, ("vec", "num_nz")),
    "triple": (dk.dual.triple, ("vec", "vec", "vec")),
    "line_dual_angle": (dk.dual.line_dual_angle, ("line", "line")),
    "from_line": (dk.DualVector.from_line, ("pt", "dir")),
    # dual tensors
    "ten + ten": (lambda a, b: a + b, ("ten", "ten")),
    "ten - ten": (lambda a, b: a - b, ("ten", "ten")),
    "ten @ ten": (lambda a, b: a @ b, ("ten", "ten")),
    "ten @ vec": (lambda a, v: a @ v, ("ten", "vec")),
    "ten * num": (lambda t, a: t * a, ("ten", "num")),
    "num * ten": (lambda a, t: a * t, ("num", "ten")),
    "ten * arr": (lambda t, x: t * x, ("ten", "arr")),
    "ten / num": (lambda t, a: t / a, ("ten", "num_nz")),
    "dyad": (dk.dual.dyad, ("vec", "vec")),
    "reciprocal_basis": (dk.dual.reciprocal_basis, ("e1", "e2", "e3")),
    "from_basis_images": (lambda e1, e2, e3, f1, f2, f3: dk.DualTensor.from_basis_images(
        [e1, e2, e3], [f1, f2, f3]), ("e1", "e2", "e3", "vec", "vec", "vec")),
    "components": (lambda T, e1, e2, e3: T.components([e1, e2, e3]), ("ten", "e1", "e2", "e3")),
    "from_components": (_ten_from_parts, ("ten", "e1", "e2", "e3")),
}

UNARY: dict[str, tuple[Callable[[Any], Any], str]] = {
    **{f"dk.dual.{n}": (getattr(dk.dual, n), "num") for n in ("sin", "cos", "tan", "arctan")},
    "dk.dual.exp": (dk.dual.exp, "num_unit"),
    "dk.dual.arcsin": (dk.dual.arcsin, "num_unit"),
    "dk.dual.arccos": (dk.dual.arccos, "num_unit"),
    "dk.dual.log": (dk.dual.log, "num_pos"),
    "dk.dual.sqrt": (dk.dual.sqrt, "num_pos"),
    "np.sin": (np.sin, "num"),
    "num.inv": (lambda a: a.inv(), "num_nz"),
    "num.conjugate": (lambda a: a.conjugate(), "num"),
    "abs(num)": (abs, "num"),
    "-num": (lambda a: -a, "num"),
    "num ** 3": (lambda a: a**3, "num"),
    "is_zero_divisor": (lambda a: a.is_zero_divisor, "num"),
    "norm": (lambda v: v.norm(), "vec"),
    "decompose": (lambda v: v.decompose(), "vec"),
    "normalized": (lambda v: v.normalized(), "vec"),
    "line_point": (lambda v: v.line_point(), "vec"),
    "direction": (lambda v: v.direction, "vec"),
    "is_unit": (lambda v: v.is_unit(), "line"),
    "-vec": (lambda v: -v, "vec"),
    "spin": (dk.dual.spin, "vec"),
    "ten.T": (lambda t: t.T, "ten"),
    "sym": (lambda t: t.sym(), "ten"),
    "skew": (lambda t: t.skew(), "ten"),
    "vect": (lambda t: t.vect(), "ten"),
    "trace": (lambda t: t.trace(), "ten"),
    "det": (lambda t: t.det(), "ten"),
    "ten.inv": (lambda t: t.inv(), "ten_inv"),
}

# (shape of the first operand, shape of the others)
SHAPE_PAIRS = [
    ((3, 1, 2), (2,)),
    ((3, 1, 2), (1, 2)),
    ((2,), (3, 1, 2)),
    ((3, 1, 2), ()),
    ((), (3, 1, 2)),
    ((3, 1, 2), (4, 1)),  # broadcasts to (3, 4, 2)
    ((1,), (3, 1, 2)),
]
BAD_PAIRS = [((3, 1, 2), (4,)), ((3, 1, 2), (2, 1, 1)), ((2,), (3,))]


def _shapes_for(n: int, first: tuple[int, ...], other: tuple[int, ...]) -> list[tuple[int, ...]]:
    """Alternate the two shapes over the operands, so every operand meets both."""
    return [first if k % 2 == 0 else other for k in range(n)]


def _element(obj: Any, shape: tuple[int, ...], idx: tuple[int, ...]) -> Any:
    ei = element_index(shape, idx)
    if isinstance(obj, dk.DualNumber | dk.DualVector | dk.DualTensor):
        return obj[ei] if ei else obj
    return obj[ei]


def _parts(x: Any) -> list[np.ndarray]:
    if isinstance(x, tuple):
        return [p for item in x for p in _parts(item)]
    if isinstance(x, dk.DualNumber | dk.DualVector | dk.DualTensor):
        return [x.real, x.dual]
    return [np.asarray(x)]


def _check_against_loop(f: Callable[..., Any], args: list[Any],
                        shapes: list[tuple[int, ...]], rtol: float = 1e-12) -> None:
    out_shape = np.broadcast_shapes(*shapes)
    batched = f(*args)
    bparts = _parts(batched)
    for p in bparts:
        assert p.shape[: len(out_shape)] == out_shape, (p.shape, out_shape)
    scales = [np.max(np.abs(p), initial=0.0) if p.dtype != bool else 0.0 for p in bparts]
    for idx in np.ndindex(*out_shape):
        one = f(*(_element(a, s, idx) for a, s in zip(args, shapes, strict=True)))
        oparts = _parts(one)
        assert len(oparts) == len(bparts)
        for bp, op, sc in zip(bparts, oparts, scales, strict=True):
            if bp.dtype == bool:
                assert np.array_equal(bp[idx], op), idx
            else:
                assert_close(bp[idx], op, sc, rtol, f"element {idx}")


@pytest.mark.parametrize("shapes", SHAPE_PAIRS, ids=str)
@pytest.mark.parametrize("name", list(OPS))
@FEW
@given(data=st.data())
def test_broadcast_equals_loop(name, shapes, data):
    f, kinds = OPS[name]
    shp = _shapes_for(len(kinds), *shapes)
    args = [data.draw(KINDS[k](s), label=f"{k}{s}") for k, s in zip(kinds, shp, strict=True)]
    _check_against_loop(f, args, shp)


@pytest.mark.parametrize("shape", [(3, 1, 2), (4,), (1,)], ids=str)
@pytest.mark.parametrize("name", list(UNARY))
@FEW
@given(data=st.data())
def test_unary_batched_equals_loop(name, shape, data):
    f, kind = UNARY[name]
    a = data.draw(KINDS[kind](shape))
    _check_against_loop(f, [a], [shape])


@pytest.mark.parametrize("shapes", BAD_PAIRS, ids=str)
@pytest.mark.parametrize("name", list(OPS))
def test_incompatible_batch_shapes_raise(name, shapes, rng):
    f, kinds = OPS[name]
    shp = _shapes_for(len(kinds), *shapes)
    # operands of the right kinds; their values do not matter here
    args = [_deterministic(k, s, rng) for k, s in zip(kinds, shp, strict=True)]
    with pytest.raises(ValueError):
        f(*args)


def _deterministic(kind: str, shape: tuple[int, ...], rng: np.random.Generator) -> Any:
    """An operand of ``kind`` without Hypothesis (for the error tests)."""
    n = rng.standard_normal
    nz = rng.uniform(0.5, 2.0, shape)
    basis = {"e1": 0, "e2": 1, "e3": 2}
    if kind in basis:
        return dk.DualVector(np.eye(3)[basis[kind]] + 0.1 * n((*shape, 3)), n((*shape, 3)))
    return {
        "num": lambda: dk.DualNumber(n(shape), n(shape)),
        "num_nz": lambda: dk.DualNumber(nz, n(shape)),
        "num_pos": lambda: dk.DualNumber(nz, n(shape)),
        "arr": lambda: nz,
        "expo": lambda: nz,
        "vec": lambda: dk.DualVector(n((*shape, 3)), n((*shape, 3))),
        "line": lambda: dk.DualVector.from_line(n((*shape, 3)), n((*shape, 3))),
        "pt": lambda: n((*shape, 3)),
        "dir": lambda: n((*shape, 3)),
        "ten": lambda: dk.DualTensor(n((*shape, 3, 3)), n((*shape, 3, 3))),
    }[kind]()


def test_mismatch_message_and_exact_example():
    a = dk.DualNumber(np.ones((3, 1, 2)), 1.0)
    with pytest.raises(ValueError):
        a + dk.DualNumber(np.ones(4), 1.0)
    # (3, 1, 2) with (4, 1) is *compatible*: it broadcasts to (3, 4, 2)
    b = dk.DualNumber(np.ones((4, 1)), 2.0)
    assert (a * b).shape == (3, 4, 2)
    v = dk.DualVector(np.ones((3, 1, 2, 3)))
    with pytest.raises(ValueError):
        v.dot(dk.DualVector(np.ones((4, 3))))
    with pytest.raises(ValueError):
        v * dk.DualNumber(np.ones(4))


# ------------------------------------------- small behaviours (docstring examples)
def test_broadcast_to_accepts_an_int():
    assert dk.DualVector([1.0, 2.0, 3.0]).broadcast_to(4).shape == (4,)
    assert dk.DualNumber(1.0, 2.0).broadcast_to((2, 3)).shape == (2, 3)
    R = dk.Displacement.from_rotation_translation(np.eye(3), [1.0, 2.0, 3.0]).broadcast_to(3)
    assert isinstance(R, dk.Displacement) and R.shape == (3,)
    assert np.array_equal(R.translation[2], [1.0, 2.0, 3.0])
