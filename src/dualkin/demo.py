"""Built-in demo data (the simulated elbow): an alias of :mod:`dualkin.biomech.demo`."""

from __future__ import annotations

from .biomech.demo import ARM_LABELS, FOREARM_LABELS, JointDemo, simulate_joint

__all__ = ["ARM_LABELS", "FOREARM_LABELS", "JointDemo", "simulate_joint"]
