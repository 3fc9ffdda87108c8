"""Checks of the hand-eye inputs: poses, counts, motion, noise levels."""

from __future__ import annotations

from typing import Any

import numpy as np

from ...errors import DegenerateMotionError
from ...kinematics.displacement import Displacement


def _as_rt(poses: Any, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(R (N, 3, 3), t (N, 3)) float64 from a Displacement batch or (N, 4, 4) array."""
    if isinstance(poses, Displacement):
        D = poses
    else:
        arr = np.asarray(poses, dtype=np.float64)
        if arr.ndim != 3 or arr.shape[1:] != (4, 4):
            raise ValueError(
                f"{name}: expected a Displacement batch of shape (N,) or an array of shape "
                f"(N, 4, 4), got an array of shape {arr.shape}"
            )
        D = Displacement.from_matrix(arr)
    if D.ndim != 1:
        raise ValueError(f"{name}: expected a batch of shape (N,), got {D.shape}")
    R = np.array(D.rotation, dtype=np.float64)
    t = np.array(D.translation, dtype=np.float64)
    bad = ~(np.isfinite(R).all(axis=(1, 2)) & np.isfinite(t).all(axis=1))
    if np.any(bad):
        idx = np.flatnonzero(bad)
        shown = ", ".join(str(i) for i in idx[:8]) + (" …" if len(idx) > 8 else "")
        raise ValueError(f"{name}: {len(idx)} station(s) hold NaN or inf poses (index {shown}); "
                         "drop those stations first")
    big = float(np.max(np.abs(t))) if t.size else 0.0
    if big > _MAX_TRANSLATION:
        raise ValueError(f"{name}: a translation of {big:.3g} is too large to calibrate in "
                         f"float64 (above {_MAX_TRANSLATION:.0e}; its squares and products "
                         "overflow); express the poses in a larger length unit")
    return R, t


#: Largest translation magnitude accepted (the solver squares and multiplies lengths).
_MAX_TRANSLATION = 1e100


#: Most stations (or motions) one call takes: the solver holds about 10 kB per station
#: (1 GB at this count, ~20 s); stations sampled from streams are strongly correlated, so
#: thinning them loses little (the block-dispersion bounds say what is left).
MAX_STATIONS = 100_000


def _require_count(n: int, where: str, what: str) -> None:
    if n > MAX_STATIONS:
        k = -(-n // MAX_STATIONS)
        raise ValueError(
            f"{where}: {n} {what} is more than the {MAX_STATIONS} one calibration takes "
            f"(about {n * 10 / 1e6:.1f} GB of working memory); thin them, e.g. keep one in "
            f"{k} (`--every {k}` in `dualkin handeye`)")


def _require_motion(R: np.ndarray, t: np.ndarray, where: str, what: str,
                    from_identity: bool = False) -> None:
    """Raise DegenerateMotionError when the poses (or motions) do not move at all."""
    R0 = np.eye(3) if from_identity else R[0]
    t0 = np.zeros(3) if from_identity else t[0]
    scale = max(1.0, float(np.max(np.abs(t))))
    turn = float(np.max(np.abs(R - R0)))
    shift = float(np.max(np.abs(t - t0)))
    if turn <= 1e-12 and shift <= 1e-12 * scale:
        how = "the identity" if from_identity else "the same"
        raise DegenerateMotionError(
            f"{where}: all {len(R)} {what} are {how} (no motion to rounding): nothing about X "
            f"can be determined; the robot must move between stations, rotating about at "
            f"least two different axes")


def _sigma_pair(value: Any, name: str) -> tuple[float, float] | None:
    """None, or (robot, camera) from a scalar or a pair; must be > 0 and finite."""
    if value is None:
        return None
    arr = np.asarray(value, dtype=np.float64)
    if arr.ndim == 0:
        arr = np.array([arr, arr])
    if arr.shape != (2,):
        raise ValueError(f"{name} must be a scalar or a (robot, camera) pair, got shape "
                         f"{arr.shape}")
    if not (np.isfinite(arr).all() and (arr > 0).all()):
        raise ValueError(f"{name} must be finite and > 0, got {arr.tolist()}")
    return float(arr[0]), float(arr[1])
