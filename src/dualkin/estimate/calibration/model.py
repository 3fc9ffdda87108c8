"""The error model of a serial chain in dual form: joint lines, base and tool perturbed.

The chain's pose in the measurement frame at station k is

    T_k = B · exp(q_k1 S_1) ⋯ exp(q_kn S_n) · N

with S_j the joint screws at q = 0 in the robot's base frame, B the base's pose in the
measurement frame and N the measured frame (the tool) at q = 0 in the base frame (the home
pose times the tool offset).  Each unknown is perturbed on the left:

* joint j (``model="lines"``): its line moves rigidly, S_j ← Ad(exp ηⱼ) S_j with ηⱼ a twist
  in the base frame; exp(q S') = exp(η) exp(q S) exp(−η), so the pose moves by
  δ = Ad_B (Ad_{P_{j−1}} − Ad_{P_j}) ηⱼ with P_j = exp(q₁S₁)⋯exp(q_jS_j).  Motions of the
  line along and about itself (the twists that commute with S_j: 2 for a revolute joint,
  4 for a prismatic one) change nothing and are left out, so a revolute joint has 4
  parameters and a prismatic one 2;
* joint j (``model="twists"``): S_j ← S_j + ΔS_j (6 parameters: also the pitch and the
  joint's gain), δ = Ad_B Ad_{P_{j−1}} J_l(q_j S_j) q_j ΔS_j;
* base: B ← exp(β) B, δ = β;
* tool: N ← exp(τ) N, δ = Ad_B Ad_{P_n} τ (a measured point: x ← x + τ_v).

δ is the left perturbation of T_k in the measurement frame (T ← exp(δ) T).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ... import _kernels as K
from ... import _se3
from ...algebra.vector import DualVector
from ...kinematics.displacement import Displacement
from ...kinematics.jacobians import left_jacobian


def adjoint(Q: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Ad of (Q, t) on (ω, v): [[Q, 0], [t̃Q, Q]], shape (..., 6, 6)."""
    out = np.zeros(Q.shape[:-2] + (6, 6))
    out[..., :3, :3] = Q
    out[..., 3:, 3:] = Q
    out[..., 3:, :3] = K.skew(np.asarray(t, dtype=float)) @ Q
    return out


@dataclass
class State:
    """The current estimate: screws (n, 6) in the base frame, base B, tool N (or point x)."""

    S: np.ndarray  # (n, 6) (ω, v)
    B: Displacement
    N: Displacement  # the measured frame at q = 0, in the base frame
    x: np.ndarray | None  # the measured point at q = 0 in the base frame (kind "position")
    G: Displacement  # (n,): S_j = Ad(G_j) S_j(nominal) (model "lines")

    def copy(self) -> State:
        return State(self.S.copy(), self.B, self.N, None if self.x is None else self.x.copy(),
                     self.G)


def products_flat(S: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """P_0 = I, P_j = exp(q₁S₁)⋯exp(q_jS_j) as flat arrays Q (n+1, N, 3, 3), ρ (n+1, N, 3).

    Every joint's exponentials in one batched call (the per-joint calls dominated the
    calibration's time at tens of stations), then the running products.
    """
    n, N = S.shape[0], q.shape[0]
    qt = q.T[:, :, None]
    EQ, Er = _se3.exp((S[:, None, :3] * qt).reshape(-1, 3), (S[:, None, 3:] * qt).reshape(-1, 3))
    EQ, Er = EQ.reshape(n, N, 3, 3), Er.reshape(n, N, 3)
    PQ = np.empty((n + 1, N, 3, 3))
    Pr = np.empty((n + 1, N, 3))
    PQ[0] = np.eye(3)
    Pr[0] = 0.0
    for j in range(n):
        PQ[j + 1], Pr[j + 1] = _se3.compose(PQ[j], Pr[j], EQ[j], Er[j])
    return PQ, Pr


def products(S: np.ndarray, q: np.ndarray) -> list[Displacement]:
    """P_0 = I, P_j = exp(q₁S₁)⋯exp(q_jS_j), each batch (N,)."""
    PQ, Pr = products_flat(S, q)
    return [Displacement._new(PQ[j], Pr[j]) for j in range(PQ.shape[0])]


def commuting_complements(S: np.ndarray, revolute: list[bool], L: float) -> list[np.ndarray]:
    """Per joint (S is (n, 6)): an orthonormal basis (6, m) of the perturbations that move its
    line, in the scaled metric; one batched SVD per joint kind.

    In the scaled coordinates (ω, v/L) the twists that commute with the screw — for a revolute
    joint the screw itself and (0, u), for a prismatic one (u, ·) and (0, ·) — are removed.
    """
    n = S.shape[0]
    out: list[np.ndarray] = [np.empty((6, 0))] * n
    rev = np.flatnonzero(revolute)
    pri = np.flatnonzero(~np.asarray(revolute, dtype=bool))
    groups = []
    if rev.size:
        w = S[rev, :3]
        nw = np.linalg.norm(w, axis=1)[:, None]
        u = w / nw
        C = np.zeros((rev.size, 6, 2))
        C[:, :3, 0] = u
        C[:, 3:, 0] = S[rev, 3:] / nw / L
        C[:, 3:, 1] = u
        groups.append((rev, C))
    if pri.size:
        u = S[pri, 3:] / np.linalg.norm(S[pri, 3:], axis=1)[:, None]
        C = np.zeros((pri.size, 6, 4))
        C[:, :3, 0] = u
        C[:, 3:, 1:] = np.eye(3)
        groups.append((pri, C))
    for idx, C in groups:
        Uc, sv, _ = np.linalg.svd(C, full_matrices=True)
        for k, j in enumerate(idx):
            out[j] = Uc[k][:, int(np.sum(sv[k] > 1e-12)):]
    return out


def pose_effects(state: State, q: np.ndarray, model: str, kinds: tuple[str, ...],
                 point: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, Displacement,
                                       Displacement]:
    """δ per parameter block: joints (n, N, 6, 6), base (N, 6, 6), tool (N, 6, 6 or 3).

    Returns the blocks, the predicted poses T_k (measurement frame) and B P_n (the last
    link's frame in the measurement frame).  For a point measurement the tool block maps
    τ_v (3) to the point's displacement (N, 3, 3).
    """
    PQ, Pr = products_flat(state.S, q)
    AdB = adjoint(state.B.rotation, state.B.translation)
    Ad = adjoint(PQ, Pr)  # (n + 1, N, 6, 6)
    if model == "lines":
        joints = AdB @ (Ad[:-1] - Ad[1:])
    else:
        joints = np.empty(Ad[1:].shape)
        for j in range(state.S.shape[0]):
            xi = DualVector(state.S[j, :3] * q[:, j, None], state.S[j, 3:] * q[:, j, None])
            Jl = left_jacobian(xi).as_block_matrix()
            joints[j] = AdB @ (Ad[j] @ Jl * q[:, j, None, None])
    base = np.broadcast_to(np.eye(6), (q.shape[0], 6, 6))
    BP = state.B @ Displacement._new(PQ[-1], Pr[-1])
    T = BP @ state.N
    if point:
        assert state.x is not None
        tool = BP.rotation  # x ← x + τ_v moves the point by R_{B P_n} τ_v
    else:
        tool = AdB @ Ad[-1]
    return joints, base, tool, T, BP


def point_rows(p: np.ndarray) -> np.ndarray:
    """d p / d δ for a point p moved by the left perturbation δ: [−p̃, I], (N, 3, 6)."""
    out = np.zeros(p.shape[:-1] + (3, 6))
    out[..., :, :3] = -K.skew(p)
    out[..., :, 3:] = np.eye(3)
    return out


def _stack_blocks(joints: np.ndarray, *rest: np.ndarray) -> np.ndarray:
    """(N, d, 6n + …): the joint blocks (n, N, d, 6) side by side, then the others (shared by
    the fit and the result's covariance, which would otherwise import each other)."""
    n, N, d = joints.shape[:3]
    return np.concatenate([joints.transpose(1, 2, 0, 3).reshape(N, d, 6 * n), *rest],
                          axis=-1)
