"""The numba backend of chains: fused FK, FK + Jacobian and IK kernels equal the numpy path."""

from __future__ import annotations

import numpy as np
import pytest

import dualkin as dk
from robots import MIMIC, ROBOTS, SKEWED, random_q, robot_path

pytest.importorskip("numba", reason="the numba backend needs numba")


@pytest.fixture
def numba_backend():
    before = dk.get_backend()
    dk.set_backend("numba")
    yield
    dk.set_backend(before)


def _chains():
    yield dk.Chain.from_urdf(SKEWED, tip="tool")
    yield dk.Chain.from_urdf(MIMIC)
    yield dk.Chain.from_dh([[0, 0.3, 0.1, 1.0], [0.2, 0, 0.5, -0.4], [0, 0.1, 0, 0.3]],
                           kinds="RPR")


@pytest.mark.parametrize("k", range(3), ids=["skewed", "mimic", "dh"])
def test_kernels_equal_numpy(k, rng, batch_shape):
    chain = list(_chains())[k]
    q = random_q(chain, rng, batch_shape)
    dk.set_backend("numpy")
    T0 = chain.fk(q)
    J0 = [chain.jacobian(q, f) for f in ("spatial", "body", "hybrid")]
    dk.set_backend("numba")
    try:
        T1 = chain.fk(q)
        J1 = [chain.jacobian(q, f) for f in ("spatial", "body", "hybrid")]
    finally:
        dk.set_backend("numpy")
    assert T1.shape == batch_shape
    np.testing.assert_allclose(T1.as_matrix(), T0.as_matrix(), rtol=0, atol=1e-14)
    for a, b in zip(J0, J1, strict=True):
        assert b.shape == a.shape and b.frame == a.frame
        np.testing.assert_allclose(b.as_array(), a.as_array(), rtol=0, atol=1e-14)


@pytest.mark.parametrize("size", [0, 1, 63, 64, 65, 129, 300])
def test_batch_kernels_across_block_edges_equal_the_one_configuration_kernel(size, rng):
    """The batch kernels run blocks of configurations; every size around a block edge gives
    the per-configuration formula's bits (the numpy path's few-configuration route)."""
    from dualkin.kinematics import chain_fk

    for chain in _chains():
        q = random_q(chain, rng, (size,))
        want_Q = np.empty((size, 3, 3))
        want_p = np.empty((size, 3))
        want_J = {}
        for i in range(size):  # the plain-Python per-configuration formula
            Q, p = chain_fk.small_batch(chain, q[i:i + 1], None)
            want_Q[i], want_p[i] = Q[0], p[0]
        for f in ("spatial", "body", "hybrid"):
            cols = [chain_fk.small_batch(chain, q[i:i + 1], f) for i in range(size)]
            want_J[f] = (np.array([c[0][0] for c in cols]).reshape(size, chain.dof, 3),
                         np.array([c[1][0] for c in cols]).reshape(size, chain.dof, 3))
        dk.set_backend("numba")
        try:
            T = chain.fk(q)
            J = {f: chain.jacobian(q, f) for f in want_J}
        finally:
            dk.set_backend("numpy")
        np.testing.assert_array_equal(T.rotation, want_Q)
        np.testing.assert_array_equal(T.translation, want_p)
        for f, (w, v) in want_J.items():
            np.testing.assert_array_equal(J[f].real, w, err_msg=f)
            np.testing.assert_array_equal(J[f].dual, v, err_msg=f)


def test_numba_ik_solves_and_keeps_limits(rng, numba_backend):
    chain = dk.Chain.from_urdf(robot_path(ROBOTS[0][0]), base="panda_link0", tip="panda_hand_tcp")
    target = chain.fk(random_q(chain, rng, (200,)))
    sol = chain.ik(target, seed=7)
    assert sol.success.mean() >= 0.995
    lo, hi = chain.limits.T
    assert np.all((sol.q >= lo) & (sol.q <= hi))
    T = chain.fk(sol.q)
    err = np.linalg.norm(T.translation - target.translation, axis=-1)
    assert np.all(err[sol.success] <= 1e-4)
    far = dk.Displacement.from_rotation_translation(np.eye(3), [3.0, 0.0, 0.0])
    miss = chain.ik(far, seed=0)
    assert not miss.success and "not converged" in str(miss.reason)
    assert np.all((miss.q >= lo) & (miss.q <= hi))


def test_numba_ik_position_mask(rng, numba_backend):
    chain = dk.Chain.from_urdf(SKEWED, tip="tool")
    goal = chain.fk(random_q(chain, rng, (30,)))
    turned = dk.Displacement.from_rotation_translation(np.eye(3), goal.translation)
    sol = chain.ik(turned, mask="position", seed=2)
    assert sol.success.all()
    np.testing.assert_allclose(chain.fk(sol.q).translation, goal.translation, atol=1e-4)


def test_ik_solutions_are_polished_alike_on_both_backends(rng):
    """Past the tolerances, a few steps polish each solution (quadratic convergence near it):
    most errors end at rounding, none above the tolerances, and the numpy loop and the numba
    kernel take the same steps (same iteration counts, q alike)."""
    pytest.importorskip("numba", reason="the numba backend needs numba")
    chain = dk.Chain.from_urdf(robot_path(ROBOTS[0][0]), base="panda_link0", tip="panda_hand_tcp")
    target = chain.fk(random_q(chain, rng, (60,)))
    before = dk.get_backend()
    sols = {}
    try:
        for b in ("numpy", "numba"):
            dk.set_backend(b)
            sols[b] = chain.ik(target, seed=5)
    finally:
        dk.set_backend(before)
    a, c = sols["numpy"], sols["numba"]
    assert a.success.all() and c.success.all()
    np.testing.assert_array_equal(a.iterations, c.iterations)
    # (a 7-joint arm: rounding moves q along the self-motion, not the pose)
    np.testing.assert_allclose(a.q, c.q, atol=1e-6)
    for s in (a, c):
        assert np.median(s.position_error) < 1e-12 and np.median(s.rotation_error) < 1e-12
        assert np.mean(s.position_error < 1e-9) >= 0.9
