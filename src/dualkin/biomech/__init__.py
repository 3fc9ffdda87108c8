"""Biomechanics: segment poses from marker clusters, finite and instantaneous helical axes,
mean axis, error models, the bootstrap of a trial's mean axis, and the built-in demo data.

Imports :mod:`dualkin.algebra`, :mod:`dualkin.kinematics`, :mod:`dualkin.estimate` and the private
helpers at the root; never :mod:`dualkin.io`, the plots or the CLI.
"""

from __future__ import annotations

from .axes import HelicalAxes, InstantaneousHelicalAxes
from .bootstrap import AxisUncertainty, inverse_variance_weights, mean_axis_uncertainty
from .error_model import fha_error, marker_spread
from .fha import MIN_ANGLE, finite_helical_axes
from .isa import instantaneous_helical_axes
from .mean_axis import MeanAxis, mean_axis
from .segments import RelativePoses, segment_poses
from .trial import AxesAnalysis, AxesOptions, analyse_axes

__all__ = [
    "MIN_ANGLE",
    "AxesAnalysis",
    "AxesOptions",
    "AxisUncertainty",
    "HelicalAxes",
    "InstantaneousHelicalAxes",
    "MeanAxis",
    "RelativePoses",
    "analyse_axes",
    "fha_error",
    "finite_helical_axes",
    "instantaneous_helical_axes",
    "inverse_variance_weights",
    "marker_spread",
    "mean_axis",
    "mean_axis_uncertainty",
    "segment_poses",
]
