"""The noise model: station loops Z = G X C, their Jacobians and noise components.

Rotation noise R ← exp(w̃)R and translation noise t ← t + e on every robot and camera pose,
propagated through each loop with the lever arms; the station covariance is
Σᵢ = Σ_k var_k T_kᵢ over the four components (robot rotation, robot translation, camera
rotation, camera translation).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ... import _kernels as K
from ... import _so3
from .inputs import _sigma_pair

#: The one cut-off of "not determined": a direction whose eigenvalue, relative to the largest,
#: is at most this — of the unit-free information matrix of (X, Z) (the Gauss–Newton steps,
#: the covariances, the directions reported as carrying no information), of the scatter of
#: the rotation axes (the closed form's planar branch), of the closed forms' least-squares
#: problems — counts as not determined by the motions.
DEGENERACY_TOL = 1e-10

#: χ² quantiles of 6 degrees of freedom (one station loop).
_CHI2_6_95 = 12.591587243743977
_CHI2_6_999 = 22.457744484825323


@dataclass
class _Problem:
    """Stations of the loop model Z = G X C with their unit noise blocks.

    ``tied``: Z ≡ X (the AX = XB problem, 6 unknowns).  The robot-side and
    camera-side noise of each station is described by 6×6 covariances in (w, e)
    coordinates (R ← exp(w̃)R, t ← t + e) of the poses G and C as they enter
    the loop; ``G_map`` (N, 6, 6) maps the user's robot-pose noise to that of G
    (identity, or the inversion's Jacobian for eye-to-hand), same for ``C_map``.
    """

    RG: np.ndarray
    tG: np.ndarray
    RC: np.ndarray
    tC: np.ndarray
    G_map: np.ndarray
    C_map: np.ndarray
    tied: bool = False

    @property
    def n(self) -> int:
        return len(self.RG)

    @property
    def n_par(self) -> int:
        return 6 if self.tied else 12


def _inversion_map(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(N, 6, 6) Jacobian of (w, e) noise of a pose (R, t) onto that of its inverse."""
    Ri = R.mT
    L = np.zeros((len(R), 6, 6))
    L[:, :3, :3] = -Ri
    L[:, 3:, :3] = -Ri @ K.skew(t)
    L[:, 3:, 3:] = -Ri
    return L


def _loop(p: _Problem, RX: np.ndarray, tX: np.ndarray, RZ: np.ndarray, tZ: np.ndarray
          ) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Residuals r (N, 6) = (log(G X C Z_R⁻¹), translation of G X C − t_Z) in the Z parent frame."""
    RGX = p.RG @ RX
    M = RGX @ p.RC @ RZ.T
    rR = _so3.log_rotation(M)[2]
    q = K.matvec(RX, p.tC) + tX            # target (C's origin) in the X parent frame
    lever = K.matvec(p.RG, q)               # from the gripper origin, in the base frame
    rt = lever + p.tG - tZ
    return np.concatenate([rR, rt], axis=1), {"M": M, "RGX": RGX, "q": q, "lever": lever,
                                               "rR": rR, "Jl": _so3.left_jacobian_inv(rR)}


def _jacobian(p: _Problem, aux: dict[str, np.ndarray], tZ: np.ndarray) -> np.ndarray:
    """∂r/∂(ξ_X, ξ_Z) (N, 6, 12) for left perturbations X ← exp(ξ_X) X, Z ← exp(ξ_Z) Z."""
    n = p.n
    Jl = aux["Jl"]
    J = np.zeros((n, 6, 12))
    J[:, :3, 0:3] = Jl @ p.RG
    J[:, :3, 6:9] = -Jl @ aux["M"]
    J[:, 3:, 0:3] = -p.RG @ K.skew(aux["q"])
    J[:, 3:, 3:6] = p.RG
    J[:, 3:, 6:9] = K.skew(np.broadcast_to(tZ, (n, 3)))
    J[:, 3:, 9:12] = -np.eye(3)
    if p.tied:
        return J[:, :, :6] + J[:, :, 6:]
    return J


def _noise_jacobians(p: _Problem, aux: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """∂r/∂(robot-pose noise) and ∂r/∂(camera-pose noise), each (N, 6, 6), (w, e) order."""
    n = p.n
    Jl = aux["Jl"]
    Jg = np.zeros((n, 6, 6))
    Jg[:, :3, :3] = Jl
    Jg[:, 3:, :3] = -K.skew(aux["lever"])
    Jg[:, 3:, 3:] = np.eye(3)
    Jc = np.zeros((n, 6, 6))
    Jc[:, :3, :3] = Jl @ aux["RGX"]
    Jc[:, 3:, 3:] = aux["RGX"]
    return Jg @ p.G_map, Jc @ p.C_map


def _components(p: _Problem, aux: dict[str, np.ndarray]) -> np.ndarray:
    """Station covariances of unit variances (4, N, 6, 6): robot rotation, robot translation,
    camera rotation, camera translation."""
    Jg, Jc = _noise_jacobians(p, aux)
    out = np.empty((4, p.n, 6, 6))
    out[0] = Jg[:, :, :3] @ Jg[:, :, :3].mT
    out[1] = Jg[:, :, 3:] @ Jg[:, :, 3:].mT
    out[2] = Jc[:, :, :3] @ Jc[:, :, :3].mT
    out[3] = Jc[:, :, 3:] @ Jc[:, :, 3:].mT
    return out


def _scales(p: _Problem, RX: np.ndarray, tX: np.ndarray) -> tuple[float, np.ndarray]:
    """A length L of the set-up and D = diag(1, L) per block: ξ = D ξ̃ makes ξ̃ unit-free."""
    L = float(np.sqrt(np.mean(np.einsum("ni,ni->n", p.tC, p.tC))))
    if not np.isfinite(L) or L <= 0:
        L = float(np.sqrt(np.mean(np.einsum("ni,ni->n", p.tG, p.tG))))
    if not np.isfinite(L) or L <= 0:
        L = 1.0
    d = np.array([1.0, 1.0, 1.0, L, L, L] * (1 if p.tied else 2))
    return L, d


def _initial_variances(p: _Problem, RX: np.ndarray, tX: np.ndarray, RZ: np.ndarray,
                       tZ: np.ndarray, var: np.ndarray, estimate: np.ndarray,
                       groups: list[list[int]]) -> np.ndarray:
    """A start for the variance groups to be estimated: rotation noise from the rotation
    residuals, translation noise 0.2 × rotation noise × the set-up's length L (only
    the ratio matters to the first Gauss–Newton run; Helmert's equations then fix both)."""
    r, _ = _loop(p, RX, tX, RZ, tZ)
    L, _ = _scales(p, RX, tX)
    var = np.array(var, dtype=np.float64)
    rot_est = [k for gi in range(len(groups)) if estimate[gi] for k in groups[gi] if k in (0, 2)]
    tra_est = [k for gi in range(len(groups)) if estimate[gi] for k in groups[gi] if k in (1, 3)]
    if rot_est:
        if tra_est:
            s_r = max(float(np.mean(np.einsum("ni,ni->n", r[:, :3], r[:, :3]))) / 6.0, 1e-24)
        else:
            s_r = 25.0 * max(var[1], var[3]) / (L * L)
        var[rot_est] = s_r
    if tra_est:
        var[tra_est] = 0.04 * max(var[0], var[2]) * L * L
    return var


def _floors(L: float) -> np.ndarray:
    """Smallest variance of each component: robot rotation, robot translation, camera
    rotation, camera translation (rad², length²; L the set-up's length)."""
    return np.array([1e-24, 1e-24 * L * L, 1e-24, 1e-24 * L * L])


#: The estimated variance groups (indices into robot rotation, robot translation, camera
#: rotation, camera translation).  The rotation noise of robot and camera is estimated
#: separately: a robot rotation error swings the target about the gripper (the lever
#: arm shows in the loops' translations) and a camera rotation error does not, so the
#: loops tell them apart, and real robots are usually far more precise than the camera.
#: The translation noise of robot and camera enters every loop alike (an isotropic
#: offset) and cannot be told apart: one value for both.
_GROUPS = [[0], [2], [1, 3]]


def _component_mask(estimate: np.ndarray) -> np.ndarray:
    """(4,) bool: which variance components belong to an estimated group."""
    mask = np.zeros(4, dtype=bool)
    for gi, g in enumerate(_GROUPS):
        mask[g] = bool(estimate[gi])
    return mask


def _noise_setup(rotation_sigma: Any, translation_sigma: Any
                 ) -> tuple[np.ndarray, np.ndarray]:
    rs = _sigma_pair(rotation_sigma, "rotation_sigma")
    ts = _sigma_pair(translation_sigma, "translation_sigma")
    var = np.ones(4)
    if rs is not None:
        var[0], var[2] = rs[0] ** 2, rs[1] ** 2
    if ts is not None:
        var[1], var[3] = ts[0] ** 2, ts[1] ** 2
    return var, np.array([rs is None, rs is None, ts is None])


def _identity_maps(n: int) -> np.ndarray:
    return np.broadcast_to(np.eye(6), (n, 6, 6))
