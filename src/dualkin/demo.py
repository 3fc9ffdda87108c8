"""Built-in demo data: the simulated elbow (an alias of :mod:`dualkin.biomech.demo`) and
simulated hand-eye stations (:mod:`dualkin.estimate.handeye.demo`)."""

from __future__ import annotations

from .biomech.demo import ARM_LABELS, FOREARM_LABELS, JointDemo, simulate_joint
from .estimate.handeye.demo import HandEyeData, simulate_hand_eye

__all__ = ["ARM_LABELS", "FOREARM_LABELS", "HandEyeData", "JointDemo", "simulate_hand_eye",
           "simulate_joint"]
