"""Simulated hand-eye stations with a known answer (for examples, tests and benchmarks).

:func:`simulate_hand_eye` draws a camera–target geometry like a real calibration: the
camera looks at the target from 0.4–0.8 m, within a cone of about ±15° (one standard
deviation) of the target's normal, rolled by up to ±45°; the robot poses follow from
the loop.  Other motion sets (planar, small rotations, mostly pure translations) show
the degenerate cases.  Noise is added as in the text of the estimator: R ← exp(w̃)R,
t ← t + e on every robot and camera pose.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from ... import _so3
from ..._validate import freeze
from ...kinematics.displacement import Displacement

__all__ = ["HandEyeData", "simulate_correlated_stream", "simulate_hand_eye"]

Kind = Literal["general", "planar", "small", "translations"]


@dataclass(frozen=True, eq=False)
class HandEyeData:
    """Simulated stations and the truth (see :func:`simulate_hand_eye`).

    Attributes
    ----------
    robot, camera : Displacement, batch shape (N,)
        Noisy gripper2base and target2cam poses (the inputs of
        :func:`~dualkin.calibrate_hand_eye`).
    robot_true, camera_true : Displacement, batch shape (N,)
        The same without noise and outliers.
    X, Z : Displacement, batch shape ()
        The truth (eye-in-hand: cam2gripper and target2base; eye-to-hand: cam2base and
        target2gripper).
    outliers : ndarray of bool, shape (N,)
        Stations spoiled on purpose.
    setup : str
    """

    robot: Displacement
    camera: Displacement
    robot_true: Displacement
    camera_true: Displacement
    X: Displacement
    Z: Displacement
    outliers: np.ndarray
    setup: str

    def __post_init__(self) -> None:
        freeze(self)


def _rot(w: Any) -> np.ndarray:
    return _so3.exp_rotation(np.asarray(w, dtype=np.float64))[0]


def _random_rotation(rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    q = rng.normal(size=(4,) if n is None else (n, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return _so3.matrix_from_quat(q)


def _look_at(eye: np.ndarray, roll: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """target←camera rotations: camera z towards (about) the target origin, rolled."""
    aim = rng.normal(scale=0.02, size=eye.shape)
    z = aim - eye
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    up = np.array([0.0, 1.0, 0.0])
    x = np.cross(up, z)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    R = np.stack([x, y, z], axis=-1)
    return _rot(z * roll[:, None]) @ R


def simulate_hand_eye(n: int = 20, *, kind: Kind = "general",
                      setup: Literal["eye-in-hand", "eye-to-hand"] = "eye-in-hand",
                      rotation_sigma: float | tuple[float, float] = np.radians(0.5),
                      translation_sigma: float | tuple[float, float] = 1e-3,
                      outliers: float = 0.0, scale: float = 1.0,
                      spread: float = 0.25, distance: tuple[float, float] = (0.4, 0.8),
                      seed: int | np.random.Generator | None = 0) -> HandEyeData:
    """Stations of a hand-eye calibration with a known X and Z.

    Parameters
    ----------
    n : int
        Number of stations.
    kind : {"general", "planar", "small", "translations"}
        ``"general"``: the camera looks at the target from well-spread viewpoints.
        ``"planar"``: the gripper turns about the base's vertical only and moves in a
        horizontal plane (SCARA-like; the translation of X along the vertical is then
        undetermined).  ``"small"``: rotations between stations of at most 5°.
        ``"translations"``: three quarters of the stations are pure translations of
        one gripper orientation, the others rotated by 10–30°.
    setup : {"eye-in-hand", "eye-to-hand"}
        Which loop (see :func:`~dualkin.calibrate_hand_eye`).
    rotation_sigma, translation_sigma : float or (float, float)
        Noise per axis (rad, metres before ``scale``) on every robot and camera pose:
        one value for both, or a (robot, camera) pair.
    outliers : float
        Fraction of stations to spoil, in turn: the camera pose of another station,
        the robot translation off by 1–5 cm (a late robot pose), the camera rotation
        off by 2–5° (a mis-detected target).
    scale : float
        Length unit: 1 for metres, 1000 for millimetres.
    spread : float
        ``kind="general"`` only: how widely the viewpoints spread, as the standard
        deviation of each sideways component of the unit viewing direction before it is
        normalised (0.25 ≈ 14° of tilt; 0.5 ≈ 27°, 1.0 ≈ 45°).  Wider spreads give
        larger rotations between stations, which determine X better.
    distance : (float, float)
        ``kind="general"`` only: the camera's distance from the target is uniform in
        this range (metres before ``scale``).
    seed : int, Generator or None

    Returns
    -------
    HandEyeData

    Examples
    --------
    >>> from dualkin.demo import simulate_hand_eye
    >>> data = simulate_hand_eye(12, seed=1)
    >>> data.robot.shape, data.camera.shape, int(data.outliers.sum())
    ((12,), (12,), 0)
    >>> loop = data.robot_true @ data.X @ data.camera_true       # base←target at each station
    >>> bool(loop.allclose(data.Z.broadcast_to(12), atol=1e-12))
    True
    """
    if n < 1:
        raise ValueError(f"simulate_hand_eye: n must be >= 1, got {n}")
    if not (np.isfinite(spread) and spread >= 0):
        raise ValueError(f"simulate_hand_eye: spread must be finite and >= 0, got {spread}")
    if not (len(distance) == 2 and 0 < distance[0] <= distance[1] < np.inf):
        raise ValueError(f"simulate_hand_eye: distance must be (low, high) with "
                         f"0 < low <= high, got {distance}")
    if kind not in ("general", "planar", "small", "translations"):
        raise ValueError(f"simulate_hand_eye: unknown kind {kind!r}")
    if setup not in ("eye-in-hand", "eye-to-hand"):
        raise ValueError(f"simulate_hand_eye: unknown setup {setup!r}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    # the camera–target geometry: C_i = target2cam (cam←target)
    if kind == "general":
        d = rng.normal(size=(n, 3)) * np.array([spread, spread, 0.0]) + np.array([0.0, 0.0, 1.0])
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        eye = d * rng.uniform(distance[0], distance[1], n)[:, None]
        Rtc = _look_at(eye, rng.uniform(-np.pi / 4, np.pi / 4, n), rng)   # target←cam
        RC = np.swapaxes(Rtc, -1, -2)
        tC = -np.einsum("nij,nj->ni", RC, eye)
        RX, tX = _random_rotation(rng), rng.normal(scale=0.05, size=3) + [0.0, 0.0, 0.08]
        RZ, tZ = _random_rotation(rng), np.array([0.7, 0.1, -0.2]) + rng.normal(0, 0.05, 3)
        if setup == "eye-in-hand":       # G = Z C⁻¹ X⁻¹
            RG = RZ @ Rtc @ RX.T
            tG = np.einsum("ij,nj->ni", RZ, np.einsum("nij,j->ni", Rtc, -RX.T @ tX) + eye) + tZ
        else:                            # X = cam2base, Z = target2gripper: G = X C Z⁻¹
            RX, tX = _random_rotation(rng), np.array([0.0, 0.0, 1.2]) + rng.normal(0, 0.1, 3)
            RZ, tZ = _random_rotation(rng), rng.normal(scale=0.05, size=3)
            RXC = RX @ RC
            RG = RXC @ RZ.T
            tG = np.einsum("nij,j->ni", RXC, -RZ.T @ tZ) + np.einsum("ij,nj->ni", RX, tC) + tX
    else:
        if kind == "planar":
            ang = rng.uniform(-0.6 * np.pi, 0.6 * np.pi, n)
            RG = _rot(np.stack([np.zeros(n), np.zeros(n), ang], axis=1))
            tG = np.stack([rng.uniform(0.2, 0.6, n), rng.uniform(-0.3, 0.3, n),
                           np.full(n, 0.4)], axis=1)
            RX = _rot([np.pi, 0.0, 0.0]) @ _rot(rng.normal(scale=0.1, size=3))
            RZ = _rot([0.0, 0.0, rng.uniform(-np.pi, np.pi)])
            tX = rng.normal(scale=0.05, size=3) + [0.0, 0.0, 0.08]
            tZ = np.array([0.4, 0.0, 0.0]) + rng.normal(scale=0.05, size=3)
        elif kind == "small":
            w = rng.normal(size=(n, 3))
            w *= (rng.uniform(0.0, np.radians(5.0), n) / np.linalg.norm(w, axis=1))[:, None]
            RG = _rot(w) @ _random_rotation(rng)
            tG = np.array([0.4, 0.0, 0.5]) + rng.normal(scale=0.1, size=(n, 3))
            RX, tX = _random_rotation(rng), rng.normal(scale=0.05, size=3) + [0.0, 0.0, 0.08]
            RZ, tZ = _random_rotation(rng), np.array([0.7, 0.1, -0.2])
        else:  # translations
            RX, tX = _random_rotation(rng), rng.normal(scale=0.05, size=3) + [0.0, 0.0, 0.08]
            RZ, tZ = _random_rotation(rng), np.array([0.7, 0.1, -0.2])
            R0 = _random_rotation(rng)
            RG = np.repeat(R0[None], n, axis=0)
            k = max(4, n // 4)
            w = rng.normal(size=(k, 3))
            turn = rng.uniform(np.radians(10), np.radians(30), k)
            w *= (turn / np.linalg.norm(w, axis=1))[:, None]
            RG[:k] = _rot(w) @ RG[:k]
            tG = np.array([0.3, 0.0, 0.4]) + rng.normal(scale=0.1, size=(n, 3))
        if setup == "eye-in-hand":       # C = X⁻¹ G⁻¹ Z
            RGX = RG @ RX
            RC = np.swapaxes(RGX, -1, -2) @ RZ
            tC = np.einsum("nji,nj->ni", RGX, tZ - tG - np.einsum("nij,j->ni", RG, tX))
        else:                            # C = X⁻¹ G Z
            RX, tX = _random_rotation(rng), np.array([0.0, 0.0, 1.2])
            RZ, tZ = _random_rotation(rng), rng.normal(scale=0.05, size=3)
            RC = RX.T @ RG @ RZ
            tC = RX.T @ (np.einsum("nij,j->ni", RG, tZ) + tG - tX).T
            tC = tC.T
    robot_true = Displacement._new(np.ascontiguousarray(RG), tG * scale)
    camera_true = Displacement._new(np.ascontiguousarray(RC), tC * scale)
    # noise
    (srG, srC), (stG, stC) = (np.broadcast_to(np.asarray(v, dtype=float), (2,))
                              for v in (rotation_sigma, translation_sigma))
    RGn = _rot(rng.normal(scale=srG, size=(n, 3))) @ RG if srG else RG
    RCn = _rot(rng.normal(scale=srC, size=(n, 3))) @ RC if srC else RC
    tGn = tG + rng.normal(scale=stG, size=(n, 3)) if stG else tG
    tCn = tC + rng.normal(scale=stC, size=(n, 3)) if stC else tC
    RGn, RCn, tGn, tCn = (np.array(a, dtype=np.float64) for a in (RGn, RCn, tGn, tCn))
    bad = np.zeros(n, dtype=bool)
    m = round(outliers * n)
    if m:
        idx = rng.choice(n, m, replace=False)
        bad[idx] = True
        for q, i in enumerate(idx):
            if q % 3 == 0:
                j = (i + 1 + rng.integers(n - 1)) % n
                RCn[i], tCn[i] = RCn[j].copy(), tCn[j].copy()
            elif q % 3 == 1:
                u = rng.normal(size=3)
                tGn[i] = tGn[i] + u / np.linalg.norm(u) * rng.uniform(0.01, 0.05)
            else:
                u = rng.normal(size=3)
                RCn[i] = _rot(u / np.linalg.norm(u) * np.radians(rng.uniform(2, 5))) @ RCn[i]
    return HandEyeData(
        robot=Displacement._new(RGn, tGn * scale),
        camera=Displacement._new(RCn, tCn * scale),
        robot_true=robot_true, camera_true=camera_true,
        X=Displacement._new(np.ascontiguousarray(RX), np.asarray(tX, dtype=float) * scale),
        Z=Displacement._new(np.ascontiguousarray(RZ), np.asarray(tZ, dtype=float) * scale),
        outliers=bad, setup=setup)


def simulate_correlated_stream(seed: int = 0, m: int = 200, rho: float = 0.97
                               ) -> tuple[Displacement, Displacement, Displacement]:
    """A continuous eye-in-hand sweep of m stations with time-correlated camera errors.

    The camera errors follow an AR(1) process along the sequence (correlation ρ per station;
    0.3° / 2 mm marginal) plus white noise (robot 0.05° / 0.2 mm, camera 0.1° / 0.5 mm):
    what the stations of an aligned stream look like, where the analytic covariance of
    independent stations is too optimistic.

    Returns
    -------
    X, robot, camera : Displacement
        The true cam2gripper, and the robot (gripper2base) and camera (target2cam) poses,
        batch shape (m,).

    Examples
    --------
    >>> X, robot, camera = simulate_correlated_stream(seed=1, m=50)
    >>> robot.shape, camera.shape
    ((50,), (50,))
    """
    from ...algebra.vector import DualVector

    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 20.0, m)
    ph = rng.uniform(0.0, 2 * np.pi, 3)
    w = 0.7 * np.stack([np.sin(t + ph[0]), np.sin(1.3 * t + ph[1]), np.sin(0.7 * t + ph[2])], 1)
    v = np.stack([0.5 + 0.1 * np.sin(0.9 * t), 0.1 * np.cos(1.1 * t),
                  0.3 + 0.05 * np.sin(0.5 * t)], 1)
    zero = np.zeros((m, 3))
    G = Displacement.from_rotation_translation(Displacement.exp(DualVector(w, zero)).rotation, v)
    X = Displacement.exp(DualVector([0.3, -0.2, 0.5], [0.02, -0.05, 0.08]))
    Z = Displacement.exp(DualVector([0.0, 0.1, 1.2], [0.8, 0.1, -0.2]))
    C = X.inv() @ G.inv() @ Z
    e = np.zeros((m, 6))
    e[0] = rng.normal(size=6)
    for i in range(1, m):
        e[i] = rho * e[i - 1] + np.sqrt(1 - rho ** 2) * rng.normal(size=6)
    e[:, :3] *= np.radians(0.3)
    e[:, 3:] *= 0.002
    drift = Displacement.from_rotation_translation(
        Displacement.exp(DualVector(e[:, :3], zero)).rotation, e[:, 3:])

    def white(sr: float, st: float) -> Displacement:
        return Displacement.exp(DualVector(rng.normal(scale=sr, size=(m, 3)),
                                           rng.normal(scale=st, size=(m, 3))))

    return X, white(np.radians(0.05), 2e-4) @ G, white(np.radians(0.1), 5e-4) @ drift @ C
