"""One trial of a study: read and analyse it exactly as ``dualkin axes`` does, and make its
row (a failure becomes an error row, never an exception)."""

from __future__ import annotations

import threading
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..biomech.trial import AxesOptions
from ..errors import DualkinError
from .inputs import Trial

__all__ = ["FRAME_NUMBERING", "StudyOptions", "error_line", "failure", "run_trial"]

#: How the frame options and columns of a study count frames, as stated in the table's
#: options (``frame_numbering``): the file's frame numbers.  Tables without it (dualkin 0.1
#: and later versions before this one) counted 0-based rows after ``start``; resume refuses
#: them.
FRAME_NUMBERING = "file"


@dataclass(frozen=True)
class StudyOptions:
    """The options shared by every trial of a study (picklable): the analysis, and how the
    files are read.

    Attributes
    ----------
    analysis : AxesOptions
        The options of :func:`~dualkin.biomech.trial.analyse_axes`; its ``reference_frame``
        (a row) is set per trial from ``reference_frame`` below.
    units : {"mm", "m"}
        Length units of the table (every file is converted).
    start, stop : int or None
        The first and the last frame of each recording used (both included), as numbered in
        the file (what Nexus and QTM show; None: the first, the last).
    plots : bool
        Draw each ok trial's figure.
    reference_frame : int or None
        The file's number of the frame the poses are relative to (None: the first frame
        used).
    strict : bool
        Refuse a file with fewer frames than it announces (``read_markers(strict=True)``).
    """

    analysis: AxesOptions
    units: str
    start: int | None
    stop: int | None
    plots: bool = False
    reference_frame: int | None = None
    strict: bool = False

    def meta(self, seed: int) -> dict[str, Any]:
        """The options as stated in (and compared against by resume) the table's metadata."""
        a = self.analysis
        return {
            "kind": a.kind, "mode": a.mode,
            "min_angle_deg": float(np.degrees(a.min_angle)), "max_step": a.max_step,
            "min_speed_deg_s": float(np.degrees(a.min_speed)),
            "smoothing_hz": a.smoothing, "reference_frame": self.reference_frame,
            "sigma": a.sigma, "robust": a.robust, "bootstrap": a.bootstrap,
            "seed": int(seed), "units": self.units, "start": self.start, "stop": self.stop,
            "frame_numbering": FRAME_NUMBERING,
            **({"strict": True} if self.strict else {}),  # (tables before it have no key)
        }


def _error_text(exc: object) -> str:
    """The first line of an error's message, as the command line prints it (control
    characters escaped, at most 1000 characters)."""
    from .._text import one_line, printable

    lines = str(exc).strip().splitlines()
    return printable(one_line(lines[0], 1000)) if lines else type(exc).__name__


def error_line(exc: BaseException) -> str:
    """The one line ``dualkin axes`` prints after ``dualkin: error: `` for ``exc`` (after
    ``dualkin: `` for an internal error)."""
    if isinstance(exc, (DualkinError, ValueError, OSError, ImportError)):
        return _error_text(exc)
    if isinstance(exc, MemoryError):
        return "out of memory"
    return f"internal error: {type(exc).__name__}: {_error_text(exc)}"


def _analyse(trial: Trial, opts: StudyOptions) -> tuple[Any, bytes | None]:
    """Read and analyse one trial exactly as ``dualkin axes`` does; the figure if asked."""
    from dataclasses import replace

    from .._text import printable
    from ..biomech.trial import analyse_axes, select_frames
    from ..io import read_markers

    data = read_markers(trial.file, units=opts.units, strict=opts.strict)
    data, row = select_frames(data, opts.start, opts.stop, opts.reference_frame)
    res = analyse_axes(data, trial.segment, trial.reference,
                       options=replace(opts.analysis, reference_frame=row), seed=trial.seed)
    png = None
    if opts.plots:
        from ..plot import axes_figure, figure_png

        ref = " ".join(trial.reference) if trial.reference else "the lab"
        png = figure_png(axes_figure(
            res.axes, res.rel, res.segment, res.reference, mean=res.mean, units=res.units,
            title=printable(f"{Path(trial.file).name}: {' '.join(trial.segment)} relative to "
                            f"{ref}")))
    return res, png


def _result_columns(res: Any, opts: StudyOptions) -> dict[str, Any]:
    """The row of an analysed trial (plain Python numbers)."""
    mean, unc, axes = res.mean, res.uncertainty, res.axes
    nan = float("nan")
    row: dict[str, Any] = {
        "frames": int(res.n_frames), "rate": float(res.rate),
        "first_frame": int(res.frame_number(0)),
        "last_frame": int(res.frame_number(res.n_frames - 1)),
        "reference_frame": int(res.frame_number(res.rel.reference_frame)),
        "valid_axes": res.n_valid,
        "axes_in_mean": 0 if mean is None else int(mean.n),
        "n_outliers": 0 if mean is None or mean.outliers is None
        else int(np.count_nonzero(mean.outliers)),
    }
    d = [nan] * 3 if mean is None else [float(v) for v in mean.direction]
    p = [nan] * 3 if mean is None else [float(v) for v in mean.point]
    err = np.degrees(np.asarray(axes.direction_error)[np.asarray(axes.valid)])
    err = err[np.isfinite(err)]
    row.update({
        "direction_x": d[0], "direction_y": d[1], "direction_z": d[2],
        "point_x": p[0], "point_y": p[1], "point_z": p[2],
        "angular_spread_deg": nan if mean is None else float(mean.angular_spread_deg),
        "distance_spread": nan if mean is None else float(mean.distance_spread),
        "pitch_median": float(res.pitch_median),
        "expected_error_deg": float(np.median(err)) if err.size else nan,
    })
    chk = res.noise_check
    row.update({
        "scatter_ratio": nan if chk is None else float(chk.scatter_ratio),
        "residual_ratio": nan if chk is None else float(chk.residual_ratio),
        "noise_warning": "" if chk is None or chk.message is None else chk.message,
    })
    if opts.analysis.bootstrap:
        row.update({
            "direction_rms_deg": nan if unc is None else float(unc.direction_rms_deg),
            "direction_95_deg": nan if unc is None else float(unc.direction_95_deg),
            "position_rms": nan if unc is None else float(unc.position_rms),
            "position_95": nan if unc is None else float(unc.position_95),
            "replicates": None if unc is None else int(unc.n),
            "noise_model": "" if unc is None else str(unc.noise),
            "marker_direction_rms_deg": nan if unc is None else float(
                unc.marker_direction_rms_deg),
            "marker_direction_95_deg": nan if unc is None else float(
                unc.marker_direction_95_deg),
            "marker_position_rms": nan if unc is None else float(unc.marker_position_rms),
            "marker_position_95": nan if unc is None else float(unc.marker_position_95),
        })
    notes = list(res.notes)
    if mean is None:
        notes.append("no valid axis: the rotation never reaches the minimum angle or speed")
    if res.uncertainty_note:
        notes.append(f"uncertainty not available: {res.uncertainty_note}")
    row["notes"] = "; ".join(notes)
    return row


def run_trial(trial: Trial, opts: StudyOptions) -> dict[str, Any]:
    """Analyse one trial; never raises (but KeyboardInterrupt): failures become error rows.

    Runs in the workers.  Warnings are recorded into the row's notes when the trial runs in the
    main thread of its process (in-process and process-pool runs); in a threaded worker (Dask)
    they are left to the worker's own handling, since recording them is not thread-safe.
    Numpy's floating-point ``RuntimeWarning`` s are left out, as ``dualkin axes`` leaves them
    out of its report (the values they concern are validated, or NaN).
    """
    t0 = time.perf_counter()
    record: dict[str, Any]
    caught: list[warnings.WarningMessage] = []
    try:
        if threading.current_thread() is threading.main_thread():
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                res, png = _analyse(trial, opts)
        else:
            res, png = _analyse(trial, opts)
        record = {"status": "ok", "error": "", **_result_columns(res, opts), "_png": png}
        caught = [w for w in caught if not issubclass(w.category, RuntimeWarning)]
        if caught:
            seen = dict.fromkeys(f"warning: {_error_text(w.message)}" for w in caught)
            record["notes"] = "; ".join(filter(None, [record["notes"], *seen]))
    except Exception as exc:
        record = {"status": "error", "error": error_line(exc)}
    record["elapsed_s"] = time.perf_counter() - t0
    return record


def failure(exc: BaseException, where: str) -> dict[str, Any]:
    """The row of a trial whose worker failed (the trial itself never ran to its end)."""
    return {"status": "error", "elapsed_s": float("nan"),
            "error": f"{where} failed: {type(exc).__name__}: "
            f"{_error_text(exc) if str(exc).strip() else 'no message'}"}
