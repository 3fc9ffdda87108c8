"""The result of a chain calibration: the calibrated chain, its uncertainty, identifiability."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..._validate import freeze, frozen_getstate, frozen_setstate
from ...algebra.vector import DualVector
from ...kinematics.displacement import Displacement
from .model import adjoint, point_rows, pose_effects


@dataclass(frozen=True, eq=False)
class Observability:
    """Observability indices of the stations (singular values σᵢ of the scaled, noise-weighted
    identification Jacobian over the m identifiable combinations, L stations).

    O1 = (σ₁⋯σ_m)^{1/m}/√L (Borm & Menq), O2 = σ_min/σ_max (Driels & Pathre),
    O3 = σ_min (Nahvi & Hollerbach), O4 = σ_min²/σ_max (Nahvi & Hollerbach's noise
    amplification index), O5 = 1/Σ(1/σᵢ) (Sun & Hollerbach).  Larger is better for all.
    """

    O1: float
    O2: float
    O3: float
    O4: float
    O5: float
    singular_values: np.ndarray

    def __post_init__(self) -> None:
        freeze(self)


def observability(s: np.ndarray, stations: int) -> Observability:
    s = np.sort(np.asarray(s, dtype=float))[::-1]
    if s.size == 0:
        return Observability(0.0, 0.0, 0.0, 0.0, 0.0, s)
    o1 = float(np.exp(np.mean(np.log(s))) / np.sqrt(max(stations, 1)))
    return Observability(o1, float(s[-1] / s[0]), float(s[-1]), float(s[-1] ** 2 / s[0]),
                         float(1.0 / np.sum(1.0 / s)), s)


@dataclass(frozen=True, eq=False)
class Identifiability:
    """What the stations determine: the rank of the identification Jacobian and the rest.

    ``rank`` counts the independent combinations of the parameters the data determine;
    ``expected`` is what a model with joints as lines can determine at best
    (4r + 2p + 6 for poses, 4r + 2p + 3 for positions; r revolute, p prismatic joints:
    He, Zhao, Yang & Yang 2010).  The base is never separable from a common motion of every
    joint line and the tool: dualkin lets the base absorb it.
    """

    rank: int
    expected: int
    messages: tuple[str, ...]
    base_known: bool = False

    @property
    def complete(self) -> bool:
        """Whether every identifiable combination is determined."""
        return self.rank >= self.expected

    def describe(self) -> str:
        """The undetermined combinations in words."""
        lines = [f"rank {self.rank} of {self.expected} identifiable combinations"]
        if self.base_known:
            lines.append("the base pose was given (held fixed): every joint line is identified "
                         "in it")
        else:
            lines.append("the base pose is redundant with a common motion of every joint line "
                         "and the tool (6 combinations): the first joint's line keeps its "
                         "nominal place in the base frame and the base absorbs its error, with "
                         "the rotation about and the slide along that line")
        lines.append("joint offsets are redundant with the lines of the joints after them "
                     "(and the first joint's with the base rotation about its axis): they are "
                     "not separate parameters")
        lines += list(self.messages)
        return "\n".join(lines)

    @classmethod
    def from_null(cls, rank: int, expected: int, null: np.ndarray, names: Any, n: int,
                  point: bool, q: np.ndarray, base_known: bool = False,
                  extra: tuple[str, ...] = ()) -> Identifiability:
        msgs = list(extra)
        names = list(names)
        still = [names[j] for j in range(n) if np.ptp(q[:, j]) <= 1e-12]
        for nm in still:
            msgs.append(f"joint {nm} does not move in the data: its line is not identifiable "
                        "and predictions where it moves are not determined")
        if rank < expected:
            k = expected - rank
            share = np.zeros(n + 2)
            if null.size:
                nn = null / np.linalg.norm(null, axis=0, keepdims=True)
                for j in range(n):
                    share[j] = np.sum(nn[6 * j:6 * j + 6] ** 2)
                share[n] = np.sum(nn[6 * n:6 * n + 6] ** 2)
                share[n + 1] = np.sum(nn[6 * n + 6:] ** 2)
            involved = [names[j] for j in range(n) if share[j] > 0.05 * share.max()
                        and names[j] not in still]
            what = (", ".join(f"joint {x}" for x in involved) if involved else "the tool")
            if point and share[n + 1] > 0.05 * share.max():
                what += " and the tool point"
            msgs.append(f"the stations do not determine {k} combination(s) of the parameters "
                        f"(involving {what}): add stations that move those joints more, or "
                        "differently")
        return cls(rank, expected, tuple(msgs), base_known)


@dataclass(frozen=True, eq=False)
class CalibrationParameters:
    """The identified errors, each a left-perturbation twist (ω, v) in the measurement frame:
    line_true = Ad(exp ηⱼ) line_nominal for joint j, base_true = exp(β) base_nominal,
    tool_true = exp(τ) tool_nominal (the tool frame at q = 0)."""

    joints: DualVector
    base: DualVector
    tool: DualVector


class ChainCalibration:
    """The result of :func:`~dualkin.calibrate_chain`.

    Attributes
    ----------
    chain : Chain
        The calibrated chain (same joint names and limits), in the robot's base frame.
    base : Displacement
        The robot base's pose in the measurement frame (for ``kind="camera"``: the base in
        the target frame, the inverse of target2base).
    tool : Displacement
        The measured frame in the chain's tip frame (the given tool offset; for
        ``kind="camera"`` the camera, X = cam2gripper).
    parameters : CalibrationParameters
    covariance : ndarray, shape (6(n + 2), 6(n + 2))
        Joints, base, tool: each block the covariance of its left-perturbation twist
        (ω, v) in the measurement frame (zero along the directions the model leaves out:
        a line's motion along and about itself).  With estimated noise levels it is
        widened by the F/χ² quantile ratio of their degrees of freedom, so that 95 %
        regions keep their coverage with few stations.
    identifiable : Identifiability
    observability : Observability
    residuals : ndarray, shape (N, 6) or (N, 3)
        Per station: rotation residual log(R_meas R_modelᵀ) then translation (poses), or
        the position residual.
    inliers : ndarray of bool, shape (N,)
    rotation_sigma, translation_sigma : float
        The measurement noise used (given or estimated).
    """

    chain: Any
    base: Displacement
    tool: Displacement
    parameters: CalibrationParameters
    covariance: np.ndarray
    identifiable: Identifiability
    observability: Observability
    residuals: np.ndarray
    inliers: np.ndarray
    rotation_sigma: float
    translation_sigma: float
    iterations: int
    _cov_full: np.ndarray
    _state: Any
    _kind: str
    _model: str
    _point: bool
    _null: np.ndarray
    _p_t: Any
    __slots__ = tuple(__annotations__)

    @classmethod
    def _build(cls, *, chain: Any, robot: Any, state: Any, base: Displacement,
               tool: Displacement, cov_full: np.ndarray, identifiable: Identifiability,
               observability: Observability, residuals: np.ndarray, inliers: np.ndarray,
               rotation_sigma: float, translation_sigma: float, kind: str, point: bool,
               nominal_S: np.ndarray, nominal_N: Displacement, nominal_B: Displacement,
               iterations: int, null: np.ndarray, p_t: Any,
               model: str = "lines") -> ChainCalibration:
        obj = object.__new__(cls)
        n = state.S.shape[0]
        set_ = object.__setattr__
        AdB = adjoint(state.B.rotation, state.B.translation)
        size = 6 * (n + 2)
        # A line (or the tool) in the measurement frame is B · line: perturbed on the left by
        # the base's twist β plus its own twist carried to the measurement frame, Ad_B η.
        T = np.zeros((size, cov_full.shape[0]))
        eye6 = np.eye(6)
        for j in range(n):
            T[6 * j:6 * j + 6, 6 * j:6 * j + 6] = AdB
            T[6 * j:6 * j + 6, 6 * n:6 * n + 6] = eye6
        T[6 * n:6 * n + 6, 6 * n:6 * n + 6] = eye6
        if point:
            xb = state.B.apply(state.x)
            T[6 * n + 9:6 * n + 12, 6 * n + 6:6 * n + 9] = state.B.rotation
            T[6 * n + 9:6 * n + 12, 6 * n:6 * n + 6] = point_rows(xb[None])[0]
        else:
            T[6 * n + 6:, 6 * n + 6:] = AdB
            T[6 * n + 6:, 6 * n:6 * n + 6] = eye6
        cov = T @ cov_full @ T.T
        cov = 0.5 * (cov + cov.T)
        # identified errors
        eta = []
        for j in range(n):
            e = state.G[j].log()
            eta.append(AdB @ np.concatenate([e.real, e.dual]))
        eta_a = np.array(eta).reshape(n, 6)
        beta = (state.B @ nominal_B.inv()).log()
        if point:
            tau = np.concatenate([np.zeros(3), state.B.rotation @ (state.x - nominal_N.apply(
                p_t if p_t is not None else np.zeros(3)))])
        else:
            t6 = (state.N @ nominal_N.inv()).log()
            tau = AdB @ np.concatenate([t6.real, t6.dual])
        params = CalibrationParameters(DualVector(eta_a[:, :3], eta_a[:, 3:]), beta,
                                       DualVector(tau[:3], tau[3:]))
        for k, v in (("chain", chain), ("base", base), ("tool", tool), ("covariance", cov),
                     ("identifiable", identifiable), ("observability", observability),
                     ("residuals", residuals), ("inliers", inliers),
                     ("rotation_sigma", float(rotation_sigma)),
                     ("translation_sigma", float(translation_sigma)), ("parameters", params),
                     ("iterations", iterations), ("_cov_full", cov_full), ("_state", state),
                     ("_kind", kind), ("_model", model), ("_point", point), ("_null", null),
                     ("_p_t", p_t)):
            if isinstance(v, np.ndarray):
                v = np.array(v)
                v.setflags(write=False)
            set_(obj, k, v)
        return obj

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError("ChainCalibration is immutable")

    __getstate__ = frozen_getstate  # pickle and copy
    __setstate__ = frozen_setstate

    def __repr__(self) -> str:
        return (f"ChainCalibration({self._kind}, {int(self.inliers.sum())} of "
                f"{self.inliers.size} stations, rank {self.identifiable.rank}/"
                f"{self.identifiable.expected})")

    def fk(self, q: Any) -> Displacement:
        """The calibrated model's pose of the measured frame in the measurement frame.

        base @ Π exp(qⱼ Sⱼ) @ N with the identified screws, base and tool: the same as
        ``cal.base @ cal.chain.fk(q) @ cal.tool`` when :attr:`chain` exists (it is None
        for ``model="twists"`` screws with a pitch).  For ``kind="position"`` its
        translation is the measured point (the point :meth:`predict_error` is about).

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> S = dk.DualVector([[0, 0, 1], [0, 0, 1]], [[0, 0, 0], [0, -1, 0]])
        >>> arm = dk.Chain.from_screws(S, dk.Displacement.from_rotation_translation(
        ...     np.eye(3), [2, 0, 0]))
        >>> q = np.random.default_rng(1).uniform(-1, 1, (20, 2))
        >>> cal = dk.calibrate_chain(arm, q, arm.fk(q), rotation_sigma=1e-6,
        ...                          translation_sigma=1e-6)
        >>> bool(np.allclose(cal.fk(q).as_matrix(), arm.fk(q).as_matrix()))
        True
        """
        from .model import products

        qa = np.asarray(q, dtype=float)
        q2 = qa.reshape(-1, qa.shape[-1])
        st = self._state
        if self._point:  # N stays the nominal home; the point is x (in the base frame)
            assert st.x is not None
            N = Displacement.from_rotation_translation(st.N.rotation, st.x)
        else:
            N = st.N
        T = st.B @ products(st.S, q2)[-1] @ N
        return T.reshape(qa.shape[:-1])

    def predict_error(self, q_new: Any) -> np.ndarray:
        """Covariance (M, 3, 3) of the predicted tool position at new configurations.

        In the measurement frame, to first order, from :attr:`covariance`.  Where the
        prediction depends on a combination the stations did not determine, the whole
        3 × 3 block is ``inf`` (no precision is claimed).

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> S = dk.DualVector([[0, 0, 1], [0, 0, 1]], [[0, 0, 0], [0, -1, 0]])
        >>> arm = dk.Chain.from_screws(S, dk.Displacement.from_rotation_translation(
        ...     np.eye(3), [2, 0, 0]))
        >>> q = np.random.default_rng(1).uniform(-1, 1, (20, 2))
        >>> cal = dk.calibrate_chain(arm, q, arm.fk(q), rotation_sigma=1e-4,
        ...                          translation_sigma=1e-4)
        >>> cal.predict_error([[0.1, 0.2], [0.5, -0.4]]).shape
        (2, 3, 3)
        """
        q = np.asarray(q_new, dtype=float)
        single = q.ndim == 1
        q2 = q.reshape(-1, q.shape[-1])
        st = self._state
        joints, base, tool, T, BP = pose_effects(st, q2, self._model, (), self._point)
        from .model import _stack_blocks

        if self._point:
            rows = point_rows(BP.apply(st.x))
            Jp = _stack_blocks(rows @ joints, rows @ base, tool)
        else:
            rows = point_rows(T.translation)
            Jp = _stack_blocks(rows @ joints, rows @ base, rows @ tool)
        cov = Jp @ self._cov_full @ np.swapaxes(Jp, -1, -2)
        if self._null.size:
            nn = self._null / np.linalg.norm(self._null, axis=0, keepdims=True)
            lost = np.linalg.norm(Jp @ nn, axis=(-2, -1))
            scale = np.linalg.norm(Jp, axis=(-2, -1))
            bad = lost > 1e-6 * scale
            cov = np.where(bad[:, None, None], np.inf, cov)
        return cov[0] if single else cov

    def summary(self) -> str:
        """A short report: stations kept, residuals, identifiability, observability.

        Examples
        --------
        >>> import numpy as np, dualkin as dk
        >>> arm = dk.Chain.from_dh([[0, 0.3, 0, np.pi / 2], [0, 0, 0.4, 0], [0, 0, 0.3, 0]])
        >>> q = np.random.default_rng(0).uniform(-1.5, 1.5, (30, 3))
        >>> cal = dk.calibrate_chain(arm, q, arm.fk(q), rotation_sigma=1e-6,
        ...                          translation_sigma=1e-6)
        >>> print(cal.summary().splitlines()[0])
        chain calibration (pose): 30 of 30 stations
        """
        n_in = int(self.inliers.sum())
        res = self.residuals[self.inliers]
        lines = [f"chain calibration ({self._kind}): {n_in} of {self.inliers.size} stations"]
        if res.shape[1] == 6:
            rot = float(np.degrees(np.sqrt(np.mean(res[:, :3] ** 2))))
            lines.append(f"  residual RMS: rotation {rot:.4g} deg, translation "
                         f"{np.sqrt(np.mean(res[:, 3:] ** 2)):.4g}")
        else:
            lines.append(f"  residual RMS: {np.sqrt(np.mean(res**2)):.4g}")
        lines.append("  " + self.identifiable.describe().replace("\n", "\n  "))
        o = self.observability
        lines.append(f"  observability: O1 {o.O1:.4g}, O2 {o.O2:.3g}, O3 {o.O3:.4g}, "
                     f"O4 {o.O4:.4g}, O5 {o.O5:.4g}")
        return "\n".join(lines)
