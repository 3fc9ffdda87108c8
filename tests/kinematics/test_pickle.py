"""The frozen kinematics objects (chains, screws, interpolators, jets, calibrations) and frame
graphs survive pickle (every protocol: multiprocessing, Dask), copy and deepcopy: equal
results, still frozen, arrays still read-only; an infinite joint value or rotation angle is
NaN on every path (the per-configuration formula raised math's domain error)."""

from __future__ import annotations

import copy
import pickle
import warnings

import numpy as np
import pytest

import dualkin as dk
from robots import MIMIC, SKEWED, random_q

XI = dk.DualVector([0.0, 0.0, 1.0], [0.1, 0.0, 0.3])
T5 = np.linspace(0.0, 1.0, 5)


def _roundtrips(obj):
    yield from (pickle.loads(pickle.dumps(obj, protocol=p))
                for p in range(pickle.HIGHEST_PROTOCOL + 1))
    yield copy.copy(obj)
    yield copy.deepcopy(obj)


@pytest.mark.parametrize("source", [SKEWED, MIMIC], ids=["skewed", "mimic"])
def test_chain_roundtrips(source, rng):
    tip = "tool" if source is SKEWED else "tip"
    chain = dk.Chain.from_urdf(source, base="base", tip=tip)
    q = random_q(chain, rng, (6,))
    chain.fk(q[:2])  # fill the caches before copying
    _ = chain.screws
    for other in _roundtrips(chain):
        assert other.joint_names == chain.joint_names and other.link_names == chain.link_names
        np.testing.assert_array_equal(other.fk(q).as_matrix(), chain.fk(q).as_matrix())
        np.testing.assert_array_equal(other.fk(q[0]).as_matrix(), chain.fk(q[0]).as_matrix())
        np.testing.assert_array_equal(other.jacobian(q, "body").as_array(),
                                      chain.jacobian(q, "body").as_array())
        assert other.screws.allclose(chain.screws)
        assert not other.limits.flags.writeable
        with pytest.raises(AttributeError, match="immutable"):
            other.name = "x"  # type: ignore[misc]
        sol = other.ik(chain.fk(q[:2]), seed=0)
        np.testing.assert_array_equal(sol.q, chain.ik(chain.fk(q[:2]), seed=0).q)


def test_screw_objects_roundtrip():
    keys = dk.Displacement.exp(XI * T5)
    interp = dk.ScrewInterpolator(T5, keys, kind="cubic")
    screw = dk.Displacement.exp(XI).screw()
    jet = dk.MotionJet.from_twists(dk.Displacement.identity(), [XI, XI * 0.5])
    for other in _roundtrips(interp):
        assert other(0.3).allclose(interp(0.3)) and other.kind == interp.kind
    for other in _roundtrips(screw):
        assert float(other.angle) == float(screw.angle)
        assert float(other.pitch) == float(screw.pitch)
        assert not other.direction.flags.writeable
    for other in _roundtrips(jet):
        np.testing.assert_array_equal(other.point_derivative([1.0, 0.0, 0.0], 2),
                                      jet.point_derivative([1.0, 0.0, 0.0], 2))


def test_calibration_roundtrips(rng):
    arm = dk.Chain.from_dh([[0, 0.3, 0, np.pi / 2], [0, 0, 0.4, 0], [0, 0, 0.3, 0]])
    real = dk.Chain.from_dh([[0, 0.3, 0, np.pi / 2 + 0.002], [0.001, 0, 0.401, 0],
                             [0, 0.0005, 0.3, 0]])
    qs = rng.uniform(-1.5, 1.5, (30, 3))
    cal = dk.calibrate_chain(arm, qs, real.fk(qs), rotation_sigma=1e-6, translation_sigma=1e-6)
    for other in _roundtrips(cal):
        np.testing.assert_array_equal(other.chain.fk(qs).as_matrix(), cal.chain.fk(qs).as_matrix())
        assert other.identifiable.rank == cal.identifiable.rank


def test_frame_graph_roundtrips():
    g = dk.FrameGraph()
    g.add("world", "base", dk.Displacement.exp(XI), covariance=np.eye(6) * 1e-4)
    g.add("base", "tool", (T5, dk.Displacement.exp(XI * T5)))
    g.add("lab", "camera", dk.Displacement.identity())  # a second tree
    for other in _roundtrips(g):
        if other is g:
            continue
        T, C = other.get("tool", "world", times=[0.2, 0.7], covariance=True)
        T0, C0 = g.get("tool", "world", times=[0.2, 0.7], covariance=True)
        assert T.allclose(T0) and np.allclose(C, C0)
        assert other.path("world", "tool") == ["world", "base", "tool"]
        with pytest.raises(dk.kinematics.FrameGraphError, match="not connected"):
            other.get("world", "camera")
    h = pickle.loads(pickle.dumps(g))
    h.add("tool", "camera", dk.Displacement.identity())  # joins the trees of the copy only
    assert h.path("world", "lab") == ["world", "base", "tool", "camera", "lab"]
    with pytest.raises(dk.kinematics.FrameGraphError, match="not connected"):
        g.get("world", "lab")
    with pytest.raises(dk.kinematics.FrameGraphError, match="already connected"):
        h.add("lab", "world", dk.Displacement.identity())
    # a static edge's inverse is made when first walked backwards, in a copy too
    A = dk.Displacement.exp(XI)
    k = dk.FrameGraph()
    k.add("a", "b", A)
    k2 = pickle.loads(pickle.dumps(k))
    assert k2.get("b", "a").allclose(A.inv(), atol=1e-15)
    assert copy.deepcopy(k).get("b", "a").allclose(A.inv(), atol=1e-15)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("n", [1, 2, 7, 70])
def test_infinite_joint_values_are_nan_on_every_path(backend, n):
    if backend == "numba":
        pytest.importorskip("numba", reason="the numba backend needs numba")
    chain = dk.Chain.from_urdf(SKEWED, base="base", tip="tool")
    q = np.full((n, chain.dof), 0.1)
    q[0, 0] = np.inf
    before = dk.get_backend()
    dk.set_backend(backend)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", RuntimeWarning)  # no numpy warning text either
            T = chain.fk(q)
            J = chain.jacobian(q, "hybrid")
            single = chain.fk(q[0])
            m = chain.manipulability(q)
            sv = J.singular_values()
            with pytest.raises(ValueError, match="non-finite entries"):
                chain.singularity(q)
    finally:
        dk.set_backend(before)
    assert np.isnan(T.translation[0]).all() and np.isnan(single.translation).all()
    assert np.isnan(J.as_array()[0]).any()
    assert np.isnan(m[0]) and np.isnan(sv[0]).all()
    if n > 1:
        assert np.isfinite(sv[1:]).all() and np.isfinite(m[1:]).all()
    if n > 1:  # the other configurations are untouched
        np.testing.assert_allclose(T[1:].as_matrix(), chain.fk(q[1:]).as_matrix(), atol=1e-15)


def test_infinite_angle_exp_is_nan_like_batches():
    w = np.zeros((3, 3))
    w[0, 0] = np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        one = dk.Displacement.exp(dk.DualVector(w[0], np.zeros(3)))
        few = dk.Displacement.exp(dk.DualVector(w, np.zeros((3, 3))))
    assert np.isnan(one.rotation).all() and np.isnan(few.rotation[0]).all()
    np.testing.assert_array_equal(few.rotation[1], np.eye(3))
