"""Old path of :mod:`dualkin.estimate.handeye.demo` (simulated hand-eye stations), kept for
one release; import from :mod:`dualkin.demo` or :mod:`dualkin.estimate.handeye.demo`."""

from __future__ import annotations

from .handeye.demo import HandEyeData, simulate_correlated_stream, simulate_hand_eye

__all__ = ["HandEyeData", "simulate_correlated_stream", "simulate_hand_eye"]
