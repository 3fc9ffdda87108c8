"""The columns of a study table: name → (type, unit, description), and the metadata that
states them (units, frame, options, runs)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any

__all__ = [
    "COLUMNS",
    "FORMAT_NAME",
    "FRAME_TEXT",
    "coerce",
    "column_meta",
    "column_type",
    "table_meta",
]

FORMAT_NAME = "dualkin batch table"
#: 2: frames are the file's numbers (``options["frame_numbering"]``; were 0-based rows in 1).
FORMAT_VERSION = 2

_S, _I, _F = "str", "int", "float"
#: The output columns: name → (type, unit, description).  ``L`` stands for the length units of
#: the table (``meta["units"]``).  Manifest columns come after ``trial``; the uncertainty columns
#: only with a bootstrap, ``plot`` only with plots.
COLUMNS: Mapping[str, tuple[str, str, str]] = MappingProxyType({
    "file": (_S, "", "the recording, as given to the reader"),
    "trial": (_S, "", "the file's path relative to its input root (the directory or glob "
              "prefix it was found under, the manifest's folder, or its own folder); gives the "
              "trial's seed and plot name"),
    "segment": (_S, "", "label patterns of the moving segment (separated by spaces)"),
    "reference": (_S, "", "label patterns of the reference segment (empty: the laboratory)"),
    "status": (_S, "", '"ok" or "error"'),
    "error": (_S, "", "why the trial failed: the line dualkin axes prints after "
              "'dualkin: error: ' (empty when ok)"),
    "frames": (_I, "", "frames analysed"),
    "rate": (_F, "Hz", "sampling rate"),
    "first_frame": (_I, "", "the first frame analysed, as numbered in the file (what Nexus "
                    "and QTM show; start)"),
    "last_frame": (_I, "", "the last frame analysed, as numbered in the file (stop)"),
    "reference_frame": (_I, "", "the frame, as numbered in the file, at which the reference "
                        "segment's frame has the laboratory's coordinates"),
    "valid_axes": (_I, "", "frames with a valid axis"),
    "axes_in_mean": (_I, "", "axes averaged into the mean axis (valid_axes - n_outliers)"),
    "n_outliers": (_I, "", "axes left out of the mean as outliers (robust mean only)"),
    "direction_x": (_F, "", "unit direction of the trial's mean axis, x"),
    "direction_y": (_F, "", "unit direction of the trial's mean axis, y"),
    "direction_z": (_F, "", "unit direction of the trial's mean axis, z"),
    "point_x": (_F, "L", "point of the mean axis (waist of the axis bundle), x"),
    "point_y": (_F, "L", "point of the mean axis (waist of the axis bundle), y"),
    "point_z": (_F, "L", "point of the mean axis (waist of the axis bundle), z"),
    "angular_spread_deg": (_F, "deg", "weighted RMS angle between the axes and the mean axis"),
    "distance_spread": (_F, "L", "weighted RMS distance from the point to the axes"),
    "pitch_median": (_F, "L/rad", "median pitch of the valid axes"),
    "expected_error_deg": (_F, "deg", "median first-order direction error of one axis"),
    "direction_rms_deg": (_F, "deg", "bootstrap: RMS direction error of the mean axis"),
    "direction_95_deg": (_F, "deg", "bootstrap: 95 % bound of the direction error"),
    "position_rms": (_F, "L", "bootstrap: RMS position error of the mean axis"),
    "position_95": (_F, "L", "bootstrap: 95 % bound of the position error"),
    "replicates": (_I, "", "bootstrap replicates"),
    "noise_model": (_S, "", 'noise of the bootstrap behind the bounds above: "residual" (the '
                    "clusters' fit residuals with their time structure: the honest bound) or "
                    '"marker" (frame-to-frame marker noise only)'),
    "marker_direction_rms_deg": (_F, "deg", "marker noise only: RMS direction error of the mean "
                                 "axis (the precision the markers alone would allow)"),
    "marker_direction_95_deg": (_F, "deg", "marker noise only: 95 % bound of the direction"),
    "marker_position_rms": (_F, "L", "marker noise only: RMS position error of the mean axis"),
    "marker_position_95": (_F, "L", "marker noise only: 95 % bound of the position error"),
    "scatter_ratio": (_F, "", "RMS of (axis angle to the mean axis) / (its expected error from "
                      "marker noise): about 1 when marker noise explains the scatter"),
    "residual_ratio": (_F, "", "largest cluster fit residual / what marker noise gives"),
    "noise_warning": (_S, "", "the report's one-line warning when the data contradict the "
                      "marker-noise model (empty otherwise)"),
    "notes": (_S, "", "what the user must know (markers left out, reference frame moved, no "
              "valid axis, warnings — not recorded by threaded Dask workers), separated by '; '"),
    "plot": (_S, "", "the trial's figure (with plots)"),
    "seed": (_I, "", "bootstrap seed of the trial (dualkin axes --seed SEED reproduces the row)"),
    "run": (_I, "", "the batch run that computed the row: 1, then 2, 3 ... with resume"),
    "elapsed_s": (_F, "s", "time to read and analyse the trial (the one column that differs "
                  "between identical runs)"),
})
HEAD = ("file", "trial")
IDENTITY = ("segment", "reference", "status", "error")
RESULTS = ("frames", "rate", "first_frame", "last_frame", "reference_frame", "valid_axes",
            "axes_in_mean", "n_outliers",
            "direction_x", "direction_y", "direction_z", "point_x", "point_y", "point_z",
            "angular_spread_deg", "distance_spread", "pitch_median", "expected_error_deg",
            "scatter_ratio", "residual_ratio", "noise_warning")
UNCERTAINTY = ("direction_rms_deg", "direction_95_deg", "position_rms", "position_95",
               "replicates", "noise_model", "marker_direction_rms_deg",
               "marker_direction_95_deg", "marker_position_rms", "marker_position_95")
COMPUTED = (*RESULTS, *UNCERTAINTY, "notes", "status", "error", "elapsed_s", "run")

#: The coordinate frame, as stated in the metadata.
FRAME_TEXT = ("each trial's reference segment frame, with the laboratory's coordinates at the "
              "trial's reference_frame (the laboratory frame when there is no reference)")


def column_type(name: str) -> str:
    """The type of a column: "str", "int" or "float" (manifest columns are text)."""
    return COLUMNS.get(name, (_S,))[0]


def coerce(name: str, value: Any) -> Any:
    """A cell as its column's type: str, int or None, float (NaN for missing)."""
    kind = column_type(name)
    if kind == _F:
        if value is None or value == "":
            return float("nan")
        return float(value)
    if kind == _I:
        if value is None or value == "" or (isinstance(value, float) and math.isnan(value)):
            return None
        return int(value)
    return "" if value is None else str(value)


def column_meta(columns: Sequence[str], units: str) -> dict[str, dict[str, str]]:
    out = {}
    for c in columns:
        kind, unit, text = COLUMNS.get(c, (_S, "", "from the manifest"))
        unit = unit.replace("L", units)
        out[c] = {"type": kind, "unit": unit, "description": text}
    return out



def table_meta(columns: Sequence[str], options: dict[str, Any], runs: list[dict[str, Any]],
               units: str) -> dict[str, Any]:
    """The metadata of a study table: format, units, frame, columns, options, runs."""
    from .. import __version__

    return {
        "format": FORMAT_NAME, "format_version": FORMAT_VERSION, "dualkin": __version__,
        "units": units, "angles": "degrees", "frame": FRAME_TEXT,
        "columns": column_meta(columns, units), "options": options, "runs": runs,
    }
