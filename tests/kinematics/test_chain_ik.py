"""Inverse kinematics: success rates with the defaults on random reachable in-limit targets,
verdicts checked independently (never a success flag on a miss, never outside the limits),
unreachable targets, masks, singular targets, bad input."""

from __future__ import annotations

import time

import numpy as np
import pytest

import dualkin as dk
from robots import MIMIC, ROBOTS, SKEWED, random_q, robot_path


def _angle(E):
    """Rotation angle by atan2 (arccos of the trace loses ~1e-8 near 0)."""
    s = 0.5 * np.stack([E[..., 2, 1] - E[..., 1, 2], E[..., 0, 2] - E[..., 2, 0],
                        E[..., 1, 0] - E[..., 0, 1]], axis=-1)
    return np.arctan2(np.linalg.norm(s, axis=-1), (np.trace(E, axis1=-2, axis2=-1) - 1) / 2)


def _check_verdict(chain, target, sol, position_tol=1e-4, rotation_tol=1e-3):
    lo, hi = chain.limits[:, 0], chain.limits[:, 1]
    assert np.all((sol.q >= lo) & (sol.q <= hi)), "a solution outside the limits"
    T = chain.fk(sol.q)
    pos = np.linalg.norm(T.translation - target.translation, axis=-1)
    ang = _angle(target.rotation @ np.swapaxes(T.rotation, -1, -2))
    np.testing.assert_allclose(sol.position_error, pos, atol=1e-12)
    np.testing.assert_allclose(sol.rotation_error, ang, atol=1e-12)
    assert not np.any(sol.success & ((pos > position_tol) | (ang > rotation_tol + 1e-9)))
    assert np.all(sol.reason[sol.success] == "converged")
    assert np.all(sol.reason[~sol.success] != "converged")


CASES = [(r[0], r[1], r[2]) for r in ROBOTS[:4]]


@pytest.mark.parametrize(("rel", "base", "tip"), CASES, ids=[c[0].split("/")[-1] for c in CASES])
def test_random_reachable_targets_are_solved(rel, base, tip, rng):
    chain = dk.Chain.from_urdf(robot_path(rel), base=base, tip=tip)
    target = chain.fk(random_q(chain, rng, (100,)))
    sol = chain.ik(target, seed=3)
    _check_verdict(chain, target, sol)
    assert sol.success.mean() >= 0.995, sol.summary()
    assert sol.q.shape == (100, chain.dof) and sol.iterations.min() >= 1


@pytest.mark.parametrize("text", [SKEWED, MIMIC], ids=["skewed", "mimic"])
def test_synthetic_chains_are_solved(text, rng):
    chain = dk.Chain.from_urdf(text, tip="tool" if text is SKEWED else None)
    target = chain.fk(random_q(chain, rng, (40,)))
    sol = chain.ik(target, seed=1)  # fewer than 6 joints: the poses came from fk
    assert sol.success.mean() >= 0.95, sol.summary()
    lo, hi = chain.limits[:, 0], chain.limits[:, 1]
    assert np.all((sol.q >= lo) & (sol.q <= hi))


def test_batch_shapes_and_q0(rng):
    chain = dk.Chain.from_urdf(robot_path(ROBOTS[1][0]), base="base_link", tip="tool0")
    q = random_q(chain, rng, (2, 3))
    target = chain.fk(q)
    sol = chain.ik(target, q0=q + 0.05, seed=0, restarts=0)
    assert sol.q.shape == (2, 3, 6) and sol.success.shape == (2, 3)
    assert sol.success.all() and np.all(sol.attempts == 1)
    one = chain.ik(target[0, 0], seed=0)
    assert one.q.shape == (6,) and one.success.shape == ()
    tight = chain.ik(target, q0=q + 0.05, position_tol=1e-12, rotation_tol=1e-12, seed=0)
    _check_verdict(chain, target, tight, 1e-12, 1e-12)
    assert tight.success.mean() > 0.8


def test_unreachable_targets_fail_within_limits_no_worse_than_sampling(rng):
    chain = dk.Chain.from_urdf(robot_path(ROBOTS[0][0]), base="panda_link0", tip="panda_hand_tcp")
    reach = chain.fk(random_q(chain, rng, (3,)))
    far = dk.Displacement.from_rotation_translation(reach.rotation,
                                                    reach.translation * 5 + [0, 0, 2])
    t0 = time.process_time()
    sol = chain.ik(far, seed=2)
    assert time.process_time() - t0 < 10.0
    _check_verdict(chain, far, sol)
    assert not sol.success.any()
    assert all("not converged" in r for r in sol.reason)
    # no worse than the best of 1000 random in-limit configurations (the LM cost)
    samples = chain.fk(random_q(chain, rng, (1000,)))
    for i in range(3):
        dp = np.linalg.norm(samples.translation - far.translation[i], axis=-1)
        ang = _angle(far.rotation[i] @ np.swapaxes(samples.rotation, -1, -2))
        best = np.min(dp**2 + ang**2)
        assert sol.position_error[i] ** 2 + sol.rotation_error[i] ** 2 <= best * 1.001


def test_position_only_mask(rng):
    chain = dk.Chain.from_urdf(robot_path(ROBOTS[1][0]), base="base_link", tip="tool0")
    goal = chain.fk(random_q(chain, rng, (20,)))
    turned = dk.Displacement.from_rotation_translation(np.eye(3), goal.translation)
    sol = chain.ik(turned, mask="position", seed=4)
    assert sol.success.all()
    np.testing.assert_array_equal(sol.rotation_error, 0.0)  # not asked for
    np.testing.assert_allclose(chain.fk(sol.q).translation, goal.translation, atol=1e-4)


def test_near_singular_targets_converge_or_say_why():
    chain = dk.Chain.from_urdf(robot_path(ROBOTS[1][0]), base="base_link", tip="tool0")
    for q in ([0.3, -1.0, 1.2, 0.4, 0.0, 0.7], [0.3, -1.0, 1e-6, 0.4, 1.0, 0.7]):
        target = chain.fk(np.array(q))
        sol = chain.ik(target, seed=5)
        assert sol.success or "not converged" in str(sol.reason)
        assert sol.success  # both are reachable: LM with restarts gets there


def test_non_finite_targets_and_bad_arguments(rng):
    chain = dk.Chain.from_dh([[0, 0, 1, 0], [0, 0, 1, 0]], limits=[[-3, 3], [-3, 3]])
    T = chain.fk(np.array([[0.1, 0.2], [np.nan, 0.0]]))
    sol = chain.ik(T, mask=[0, 0, 1, 1, 1, 0], seed=0)
    assert sol.success.tolist() == [True, False]
    assert sol.reason[1] == "target has non-finite entries"
    with pytest.raises(ValueError, match="position_tol"):
        chain.ik(T[0], position_tol=float("nan"))
    with pytest.raises(dk.errors.ChainError, match="mask"):
        chain.ik(T[0], mask="orientation")
    with pytest.raises(dk.errors.ChainError, match="q0"):
        chain.ik(T[0], q0=np.zeros(3))
    q0 = np.zeros((2, chain.dof))
    q0[1, -1] = np.nan
    with pytest.raises(dk.errors.ChainError, match=r"q0 must be finite, got nan at index \(1, "):
        chain.ik(T, q0=q0)  # (was accepted, and the start clipped into the limits as NaN)
    with pytest.raises(TypeError, match=r"target must be a Displacement .* got list"):
        chain.ik([T[0], T[0]])  # (was numpy's "setting an array element with a sequence")
    assert "1 of 2 targets converged" in sol.summary()


def test_random_starts_lie_within_one_sided_limits():
    """A joint limited on one side only ([5, inf], [-inf, -5]) gets its random starts beside
    the finite limit, never outside it; IK then solves within the limits."""
    from dualkin.kinematics.ik import _sampling_box

    limits = np.array([[5.0, np.inf], [-np.inf, -5.0], [-np.inf, np.inf], [-1.0, 2.0]])
    lo, hi = _sampling_box(limits)
    assert np.all(lo <= hi)
    assert np.all((lo >= limits[:, 0]) & (hi <= limits[:, 1]))
    np.testing.assert_allclose(hi - lo, [2 * np.pi, 2 * np.pi, 2 * np.pi, 3.0])
    arm = dk.Chain.from_dh([[0, 0, 1, 0], [0, 0, 1, 0]], limits=[[5.0, np.inf], [-np.inf, -5.0]])
    q = np.array([[5.5, -5.8], [9.0, -6.1]])
    sol = arm.ik(arm.fk(q), seed=3, mask=[0, 0, 1, 1, 1, 0])
    assert sol.success.all()
    assert np.all(sol.q[:, 0] >= 5.0) and np.all(sol.q[:, 1] <= -5.0)
