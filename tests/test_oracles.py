"""Accuracy of Displacement.log/exp against a 50-digit mpmath reference, and
agreement with scipy, modern_robotics and pytransform3d.

The reference (tests/mpref.py) builds each pose from known screw parameters in
mpmath, rounds it to float64, and computes the logarithm of the *rounded* pose
at 50 digits.  Bounds are max-abs errors ≤ 1e-14 · (1 + ‖ρ‖).

Run ``python tests/test_oracles.py`` to print the measured error of every case.
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import dualkin as dk
import mpref
from dualkin import _so3

#: The accuracy bound of the issue: max-abs error ≤ TOL · (1 + ‖ρ‖).
TOL = 1e-14
#: Agreement with the other libraries (they round differently; their own error
#: is a few ulp, never more than this on the cases they get right).
XTOL = 1e-13
EPS = np.finfo(np.float64).eps


@functools.lru_cache(maxsize=1)
def bank() -> tuple[mpref.Case, ...]:
    return tuple(mpref.edge_bank() + mpref.random_cases(30))


@functools.cache
def refs(name: str) -> list[mpref.RefLog]:
    c = case(name)
    return mpref.reference_logs(c.Q, c.rho)


def case(name: str) -> mpref.Case:
    return {c.name: c for c in bank()}[name]


NAMES = [c.name for c in bank()]


def dk_pose(c: mpref.Case) -> dk.Displacement:
    # batch of one: avoids depending on the unbatched constructors (see test_displacement)
    return dk.Displacement.from_matrix(c.matrix[None])[0]


def as6(psi: dk.DualVector) -> np.ndarray:
    return np.concatenate([psi.real, psi.dual], axis=-1)


def psi_error(got: np.ndarray, c: mpref.Case) -> float:
    """max-abs error of ψ against the nearest correct logarithm, relative to 1 + ‖ρ‖."""
    return min(float(np.max(np.abs(got - r.psi))) for r in refs(c.name)) / c.scale


def errors(c: mpref.Case) -> dict[str, float]:
    """The measured errors of one case (all relative to 1 + ‖ρ‖)."""
    R = dk_pose(c)
    psi = R.log()
    got = as6(psi)
    back = dk.Displacement.exp(psi).as_matrix()
    ref0 = refs(c.name)[0]
    exp_ref = dk.Displacement.exp(dk.DualVector(ref0.psi[:3], ref0.psi[3:])).as_matrix()
    w_rel = min(float(np.max(np.abs(got[:3] - r.psi[:3]))) / r.alpha if r.alpha > 0
                else float(np.max(np.abs(got[:3]))) for r in refs(c.name))
    return {
        "log": psi_error(got, c),
        "omega rel": w_rel,
        "exp(log)": float(np.max(np.abs(back - c.matrix))) / c.scale,
        "exp": float(np.max(np.abs(exp_ref - mpref.reference_exp(ref0.psi)))) / c.scale,
    }


# ------------------------------------------------------------ the reference itself
class TestReference:
    """mpref must reproduce what it was built from, by two independent formulas."""

    @pytest.mark.parametrize("name", NAMES)
    def test_recovers_screw_parameters(self, name: str) -> None:
        c = case(name)
        r = refs(name)[0]
        alpha = float(c.alpha_mp)
        assert abs(r.alpha - alpha) <= 4 * EPS * max(alpha, 1e-300) + 1e-300 or (
            alpha == 0 and r.alpha == 0
        ), (r.alpha, alpha)
        if alpha > 0:
            # direction to ~eps; sign free only at exactly π
            e = min(np.abs(r.u - c.axis).max(), np.abs(r.u + c.axis).max() if c.is_pi else 1.0)
            assert e <= 4 * EPS, (r.u, c.axis)
            if r.sign_free and np.abs(r.u + c.axis).max() <= 4 * EPS:
                assert abs(-r.d - c.d) <= TOL * c.scale
            else:
                assert abs(r.d - c.d) <= TOL * c.scale, (r.d, c.d)
        else:
            assert r.d == pytest.approx(abs(c.d), rel=4 * EPS)

    @pytest.mark.parametrize("name", NAMES)
    def test_two_formulas_agree(self, name: str) -> None:
        """α u + ε(d u + α u0) (Theorem 5) equals ω + ε V⁻¹ρ (docs/theory.md)."""
        c = case(name)
        alt = mpref.psi_via_v_inverse(c.Q, c.rho)
        assert np.max(np.abs(alt - refs(name)[0].psi)) <= 2 * EPS * c.scale

    @pytest.mark.parametrize("name", NAMES)
    def test_reference_exp_inverts_reference_log(self, name: str) -> None:
        c = case(name)
        for r in refs(name):
            T = mpref.reference_exp(r.psi)
            assert np.max(np.abs(T - c.matrix)) <= 4 * EPS * c.scale

    def test_pi_alternative_is_not_minus_psi(self) -> None:
        """At π with a slide, the second logarithm keeps d u: it is not −ψ."""
        c = case("alpha=pi/axis=rand1/offset")
        a, b = refs(c.name)
        assert np.allclose(b.psi[:3], -a.psi[:3])
        assert not np.allclose(b.psi[3:], -a.psi[3:])
        du = a.d * a.u
        assert np.allclose(a.psi[3:] + b.psi[3:], 2 * du, atol=1e-15)


# ------------------------------------------------------------------ dualkin vs mp
class TestAccuracy:
    @pytest.mark.parametrize("name", NAMES)
    def test_log(self, name: str) -> None:
        c = case(name)
        got = as6(dk_pose(c).log())
        assert np.all(np.isfinite(got))
        err = psi_error(got, c)
        assert err <= TOL, f"{name}: |ψ − ψ_ref|/(1+|ρ|) = {err:.3g}"

    @pytest.mark.parametrize("name", NAMES)
    def test_log_rotation_part_relative(self, name: str) -> None:
        """ω = αu to a few ulp *relative*: a tiny rotation must not be rounded away."""
        c = case(name)
        w = dk_pose(c).log().real
        best = min(float(np.max(np.abs(w - r.psi[:3]))) / max(r.alpha, 1e-300)
                   if r.alpha > 0 else float(np.max(np.abs(w))) for r in refs(name))
        assert best <= 16 * EPS, f"{name}: relative error of ω = {best:.3g}"

    @pytest.mark.parametrize("name", NAMES)
    def test_exp_of_log(self, name: str) -> None:
        c = case(name)
        back = dk.Displacement.exp(dk_pose(c).log()).as_matrix()
        assert np.all(np.isfinite(back))
        err = float(np.max(np.abs(back - c.matrix))) / c.scale
        assert err <= TOL, f"{name}: |exp(log R) − R|/(1+|ρ|) = {err:.3g}"

    @pytest.mark.parametrize("name", NAMES)
    def test_exp(self, name: str) -> None:
        """exp of the reference ψ against the 50-digit exp of the same float ψ."""
        c = case(name)
        for r in refs(name):
            got = dk.Displacement.exp(dk.DualVector(r.psi[:3], r.psi[3:])).as_matrix()
            err = float(np.max(np.abs(got - mpref.reference_exp(r.psi)))) / c.scale
            assert err <= TOL, f"{name}: |exp ψ − exp_ref ψ|/(1+|ρ|) = {err:.3g}"

    @pytest.mark.parametrize("name", NAMES)
    def test_screw_is_finite_and_matches(self, name: str) -> None:
        c = case(name)
        s = dk_pose(c).screw()
        r = refs(name)[0]
        assert np.isfinite(s.angle) and np.isfinite(s.slide)
        assert s.angle == pytest.approx(r.alpha, rel=16 * EPS, abs=1e-300)
        if r.alpha == 0 and not np.any(c.rho):
            assert np.all(np.isnan(s.direction)) and bool(s.is_identity)
            return
        assert np.all(np.isfinite(s.direction)) and np.all(np.isfinite(s.moment))
        assert np.linalg.norm(s.direction) == pytest.approx(1.0, abs=4 * EPS)
        if r.alpha == 0:
            assert bool(s.is_translation) and s.pitch == np.inf
        else:
            assert not bool(s.is_translation) and np.isfinite(s.pitch)

    @pytest.mark.parametrize("name", NAMES)
    def test_screw_parameters(self, name: str) -> None:
        """u to ~eps, d to 1e-14 (1 + |ρ|), u0 to 1e-14 (1 + |ρ|)/min(α, 1) (its condition)."""
        c = case(name)
        r0 = refs(name)[0]
        if r0.alpha == 0:
            return  # translations and the identity: TestSpecial in test_screw.py
        s = dk_pose(c).screw()
        errs = []
        for r in refs(name):
            u0 = mpref.to_float([(r.v_mp[i] - r.d_mp * r.u_mp[i]) / r.alpha_mp for i in range(3)])
            errs.append((float(np.max(np.abs(s.direction - r.u))),
                         abs(float(s.slide) - r.d) / c.scale,
                         float(np.max(np.abs(s.moment - u0))) * min(r.alpha, 1.0) / c.scale))
        e = min(errs)
        assert e[0] <= 16 * EPS, f"{name}: direction error {e[0]:.3g}"
        assert e[1] <= TOL, f"{name}: slide error {e[1]:.3g}"
        assert e[2] <= TOL, f"{name}: moment error {e[2]:.3g}"

    def test_whole_bank_as_one_batch_equals_per_case(self) -> None:
        """The branches (series, near-π pivots) are per element: mixing cases changes nothing."""
        T = np.stack([c.matrix for c in bank()])
        R = dk.Displacement.from_matrix(T)
        psi = R.log()
        back = dk.Displacement.exp(psi).as_matrix()
        for i, c in enumerate(bank()):
            one = dk_pose(c).log()
            np.testing.assert_array_equal(psi.real[i], one.real, err_msg=c.name)
            np.testing.assert_array_equal(psi.dual[i], one.dual, err_msg=c.name)
            np.testing.assert_array_equal(back[i], dk.Displacement.exp(one).as_matrix())


    def test_mixed_batch_emits_no_warning(self) -> None:
        """Regression: a tiny rotation next to one of ≥ π/2 made the near-π branch warn
        (inf · 0 on the elements it discards)."""
        import warnings

        R = dk.Displacement.exp(dk.DualVector([[0.0, 0.0, 1e-12], [0.0, 0.0, 2.0]]))
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            psi = R.log()
            R.screw()
        np.testing.assert_allclose(psi.real, [[0, 0, 1e-12], [0, 0, 2.0]], rtol=4 * EPS)


# ------------------------------------------------------------------- π sign rule
def _pi_matrix(u: np.ndarray) -> np.ndarray:
    """Q = 2uuᵀ − I, exactly symmetric in float64: vect Q = 0, both ±u are valid."""
    return 2.0 * np.outer(u, u) - np.eye(3)


class TestPiSignRule:
    """_so3.log_rotation: where ‖vect Q‖ is at rounding level, u's largest-|·| component is > 0."""

    @pytest.mark.parametrize("axis", [
        [1, 0, 0], [0, 1, 0], [0, 0, 1], [-1, 0, 0], [0, -1, 0], [0, 0, -1],
        [1, 1, 1], [-1, -1, -1], [0.3, -0.8, 0.52], [-0.61, 0.2, 0.77], [0.1, 0.2, -0.97],
    ], ids=str)
    def test_rule_on_exact_pi(self, axis: list[float]) -> None:
        u = np.asarray(axis, float) / np.linalg.norm(axis)
        u_, alpha, omega = _so3.log_rotation(_pi_matrix(u)[None])
        u_ = u_[0]
        assert alpha[0] == pytest.approx(np.pi, abs=4 * EPS)
        k = int(np.argmax(np.abs(u)))
        assert u_[k] > 0, u_
        # the axis itself is ±u, to rounding
        assert min(np.abs(u_ - u).max(), np.abs(u_ + u).max()) <= 8 * EPS
        np.testing.assert_allclose(omega[0], alpha[0] * u_, rtol=0, atol=4 * EPS)

    def test_tie_takes_first_component(self) -> None:
        u_, _, _ = _so3.log_rotation(_pi_matrix(np.ones(3) / np.sqrt(3))[None])
        assert np.all(u_[0] > 0)  # (1,1,1)/√3: every component is "largest"; the flip is to +

    @pytest.mark.parametrize("name", [c.name for c in bank() if c.is_pi])
    def test_rule_on_rounded_rodrigues(self, name: str) -> None:
        """The bank's exact-π poses (sin π = 0 in mpmath, then rounded)."""
        c = case(name)
        u_, _, _ = _so3.log_rotation(c.Q[None])
        s = np.linalg.norm([c.Q[2, 1] - c.Q[1, 2], c.Q[0, 2] - c.Q[2, 0], c.Q[1, 0] - c.Q[0, 1]])
        assert 0.5 * s <= _so3._PI_NOISE
        k = int(np.argmax(np.abs(c.axis)))
        assert u_[0][k] > 0
        # and Displacement.log/screw follow the same rule
        R = dk_pose(c)
        assert R.log().real[k] > 0 and R.screw().direction[k] > 0

    @pytest.mark.parametrize("delta", [1e-6, 1e-8, 1e-10, 1e-12])
    @pytest.mark.parametrize("axis", [[0.3, -0.8, 0.52], [0, 0, -1], [-1, -1, -1]], ids=str)
    def test_sign_follows_vect_above_noise(self, axis: list[float], delta: float) -> None:
        """Just below π the sign is that of vect Q (not the rule): u · vect Q > 0."""
        c = mpref.make_case("near-pi", axis, [0, 0, 0], mpref.mp.pi - mpref.mpf(delta), 0.0)
        Q = c.Q
        x = 0.5 * np.array([Q[2, 1] - Q[1, 2], Q[0, 2] - Q[2, 0], Q[1, 0] - Q[0, 1]])
        assert np.linalg.norm(x) > _so3._PI_NOISE
        u_, alpha, _ = _so3.log_rotation(Q[None])
        assert np.dot(u_[0], x) > 0
        np.testing.assert_allclose(u_[0], c.axis, atol=8 * EPS)
        assert alpha[0] == pytest.approx(float(mpref.mp.pi - mpref.mpf(delta)), abs=4 * EPS)

    def test_rule_is_deterministic_under_batching(self, rng: np.random.Generator) -> None:
        u = rng.standard_normal((50, 3))
        u /= np.linalg.norm(u, axis=-1, keepdims=True)
        Qs = np.stack([_pi_matrix(x) for x in u])
        got, _, _ = _so3.log_rotation(Qs)
        again, _, _ = _so3.log_rotation(np.stack([_pi_matrix(-x) for x in u]))
        np.testing.assert_array_equal(got, again)  # ±u give one Q, hence one answer
        k = np.argmax(np.abs(u), axis=-1)
        assert np.all(np.take_along_axis(got, k[:, None], axis=-1) > 0)


# -------------------------------------------------------------- other libraries
def _random_poses(n: int, seed: int, lo: float = 1e-3, hi: float = np.pi - 1e-3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        sc = 10.0 ** rng.uniform(-2, 2)
        c = mpref.make_case("r", rng.standard_normal(3), sc * rng.standard_normal(3),
                            float(rng.uniform(lo, hi)), sc * rng.standard_normal())
        out.append(c.matrix)
    return np.stack(out)


@functools.lru_cache(maxsize=1)
def poses() -> np.ndarray:
    return _random_poses(40, 7)


def _scale(T: np.ndarray) -> np.ndarray:
    return 1.0 + np.linalg.norm(T[..., :3, 3], axis=-1)


class TestScipy:

    @pytest.fixture(autouse=True)
    def _needs(self) -> None:
        pytest.importorskip("scipy.spatial.transform")
        import scipy.spatial.transform as st
        if not hasattr(st, "RigidTransform"):
            pytest.skip("scipy >= 1.16 (RigidTransform) is needed")

    def test_log_equals_as_exp_coords(self) -> None:
        from scipy.spatial.transform import RigidTransform

        T = poses()
        got = as6(dk.Displacement.from_matrix(T).log())
        want = RigidTransform.from_matrix(T).as_exp_coords()
        err = np.max(np.abs(got - want), axis=-1) / _scale(T)
        assert np.max(err) <= XTOL, np.max(err)

    @pytest.mark.parametrize("name", NAMES)
    def test_log_on_the_bank(self, name: str) -> None:
        """scipy is robust on the whole bank; at π it may pick the other logarithm."""
        from scipy.spatial.transform import RigidTransform

        c = case(name)
        sp = RigidTransform.from_matrix(c.matrix).as_exp_coords()
        assert psi_error(sp, c) <= XTOL  # scipy vs reference (sanity of the oracle)
        got = as6(dk_pose(c).log())
        if len(refs(name)) == 1:
            assert np.max(np.abs(got - sp)) <= XTOL * c.scale

    def test_exp_equals_from_exp_coords(self) -> None:
        from scipy.spatial.transform import RigidTransform

        rng = np.random.default_rng(3)
        w = rng.standard_normal((50, 3)) * rng.uniform(0, 3, (50, 1))
        v = rng.standard_normal((50, 3)) * 10.0 ** rng.uniform(-2, 2, (50, 1))
        got = dk.Displacement.exp(dk.DualVector(w, v)).as_matrix()
        want = RigidTransform.from_exp_coords(np.concatenate([w, v], -1)).as_matrix()
        assert np.max(np.abs(got - want) / _scale(want)[:, None, None]) <= XTOL

    @pytest.mark.parametrize("scalar_first", [True, False])
    def test_dual_quaternion(self, scalar_first: bool) -> None:
        from scipy.spatial.transform import RigidTransform

        T = poses()
        R = dk.Displacement.from_matrix(T)
        got = R.as_dual_quaternion(scalar_first=scalar_first)
        want = RigidTransform.from_matrix(T).as_dual_quat(scalar_first=scalar_first)
        sign = np.where(np.sum(got * want, axis=-1) < 0, -1.0, 1.0)[:, None]
        assert np.max(np.abs(got - sign * want) / _scale(T)[:, None]) <= XTOL
        # canonical sign w_r ≥ 0
        w = got[:, 0] if scalar_first else got[:, 3]
        assert np.all(w >= 0)
        # scipy's dual quaternion (either sign) reads back as the same pose
        for s in (1.0, -1.0):
            back = dk.Displacement.from_dual_quaternion(s * want, scalar_first=scalar_first)
            assert np.max(np.abs(back.as_matrix() - T) / _scale(T)[:, None, None]) <= XTOL
        # and scipy reads ours
        T2 = RigidTransform.from_dual_quat(got, scalar_first=scalar_first).as_matrix()
        assert np.max(np.abs(T2 - T) / _scale(T)[:, None, None]) <= XTOL

    def test_apply(self) -> None:
        from scipy.spatial.transform import RigidTransform

        T = poses()
        p = np.random.default_rng(5).standard_normal((len(T), 3))
        got = dk.Displacement.from_matrix(T).apply(p)
        want = RigidTransform.from_matrix(T).apply(p)
        assert np.max(np.abs(got - want) / (_scale(T) * (1 + np.linalg.norm(p, axis=-1)))[:, None]
                      ) <= XTOL


class TestModernRobotics:

    @pytest.fixture(autouse=True)
    def _needs(self) -> None:
        pytest.importorskip("modern_robotics")

    def test_log_equals_matrix_log6(self) -> None:
        """MatrixLog6 takes acos(½(trace − 1)): its angle error is ≈ eps/sin α, so the
        comparison allows XTOL/sin α; it also rounds α < 1e-6 to 0 (not compared)."""
        import modern_robotics as mr

        T = poses()
        R = dk.Displacement.from_matrix(T)
        got = as6(R.log())
        want = np.stack([mr.se3ToVec(mr.MatrixLog6(t)) for t in T])
        alpha, _ = R.magnitude()
        err = np.max(np.abs(got - want), axis=-1) / _scale(T)
        assert np.all(err <= XTOL / np.sin(alpha)), np.max(err * np.sin(alpha))

    def test_exp_equals_matrix_exp6(self) -> None:
        import modern_robotics as mr

        rng = np.random.default_rng(4)
        for _ in range(20):
            w = rng.standard_normal(3) * rng.uniform(0.01, 3)
            v = rng.standard_normal(3) * 10.0 ** rng.uniform(-2, 2)
            got = dk.Displacement.exp(dk.DualVector(w, v)).as_matrix()
            want = mr.MatrixExp6(mr.VecTose3(np.concatenate([w, v])))
            assert np.max(np.abs(got - want)) <= XTOL * (1 + np.linalg.norm(want[:3, 3]))

    def test_inverse_equals_trans_inv(self) -> None:
        import modern_robotics as mr

        T = poses()[:10]
        got = dk.Displacement.from_matrix(T).inv().as_matrix()
        for g, t in zip(got, T, strict=True):
            np.testing.assert_allclose(g, mr.TransInv(t), rtol=0, atol=XTOL * _scale(t))


class TestPytransform3d:

    @pytest.fixture(autouse=True)
    def _needs(self) -> None:
        pytest.importorskip("pytransform3d.transformations")

    def test_log_equals_exponential_coordinates(self) -> None:
        import pytransform3d.trajectories as ptr
        import pytransform3d.transformations as pt

        T = poses()
        got = as6(dk.Displacement.from_matrix(T).log())
        one = np.stack([pt.exponential_coordinates_from_transform(t) for t in T])
        batch = ptr.exponential_coordinates_from_transforms(T)
        for want in (one, batch):
            assert np.max(np.abs(got - want) / _scale(T)[:, None]) <= XTOL

    def test_exp_equals_transform_from_exponential_coordinates(self) -> None:
        import pytransform3d.trajectories as ptr

        rng = np.random.default_rng(6)
        w = rng.standard_normal((30, 3)) * rng.uniform(0.01, 3, (30, 1))
        v = rng.standard_normal((30, 3)) * 10.0 ** rng.uniform(-2, 2, (30, 1))
        got = dk.Displacement.exp(dk.DualVector(w, v)).as_matrix()
        want = ptr.transforms_from_exponential_coordinates(np.concatenate([w, v], -1))
        assert np.max(np.abs(got - want) / _scale(want)[:, None, None]) <= XTOL

    def test_dual_quaternion(self) -> None:
        """pytransform3d's layout is (w, x, y, z) real then dual: our scalar_first=True."""
        import pytransform3d.transformations as pt

        T = poses()
        R = dk.Displacement.from_matrix(T)
        for scalar_first in (True, False):
            got = R.as_dual_quaternion(scalar_first=scalar_first)
            if not scalar_first:  # back to (w, x, y, z) to compare
                got = np.concatenate([np.roll(got[:, :4], 1, -1), np.roll(got[:, 4:], 1, -1)], -1)
            for g, t in zip(got, T, strict=True):
                want = pt.dual_quaternion_from_transform(t)
                s = -1.0 if np.dot(g, want) < 0 else 1.0
                np.testing.assert_allclose(g, s * want, rtol=0, atol=XTOL * _scale(t))
        for t in T[:10]:
            dq = pt.dual_quaternion_from_transform(t)
            for s in (1.0, -1.0):
                back = dk.Displacement.from_dual_quaternion(s * dq[None])[0]
                np.testing.assert_allclose(back.as_matrix(), t, rtol=0, atol=XTOL * _scale(t))
            mine = dk.Displacement.from_matrix(t[None]).as_dual_quaternion()[0]
            np.testing.assert_allclose(pt.transform_from_dual_quaternion(mine), t, rtol=0,
                                       atol=XTOL * _scale(t))


# ------------------------------------------------------------------ the report
def main() -> None:
    rows = [(c.name, errors(c)) for c in bank()]
    groups: dict[str, dict[str, float]] = {}
    for name, e in rows:
        g = name.split("/axis")[0] if "/axis" in name else name.split("/")[0]
        acc = groups.setdefault(g, {k: 0.0 for k in e} | {"n": 0})
        for k, v in e.items():
            acc[k] = max(acc[k], v)
        acc["n"] += 1
    print(f"| {'case group':28s} | {'n':>3s} | {'log ψ':>9s} | {'exp(log R)−R':>12s} | "
          f"{'exp ψ':>9s} | {'ω rel. to α':>11s} |")
    print(f"|{'-' * 30}|{'-' * 5}|{'-' * 11}|{'-' * 14}|{'-' * 11}|{'-' * 13}|")
    for g, acc in groups.items():
        print(f"| {g:28s} | {acc['n']:3d} | {acc['log']:9.2e} | {acc['exp(log)']:12.2e} | "
              f"{acc['exp']:9.2e} | {acc['omega rel']:11.2e} |")
    print(f"max-abs errors relative to 1 + |ρ| (bound {TOL:g}); last column: |ω − ω_ref|/α")


if __name__ == "__main__":
    main()
