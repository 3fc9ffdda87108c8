"""One trial's helical-axis analysis, end to end: what ``dualkin axes`` and ``dualkin batch`` run.

:func:`analyse_axes` takes marker trajectories (a :class:`~dualkin.io.MarkerData`, already read),
label patterns for the moving and the reference segment and the options of the analysis, and
returns an :class:`AxesAnalysis`: the relative poses, the per-frame axes, the mean axis, its
bootstrap uncertainty, and the notes a user must see.  Its :meth:`AxesAnalysis.summary`,
:meth:`AxesAnalysis.columns` and :meth:`AxesAnalysis.meta` are the text report, the per-frame
table and the metadata that the command line writes — the CLI itself does no maths.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any, Literal

import numpy as np

from .._text import printable, summary_repr
from ..errors import DegenerateMarkersError, LabelNotFoundError
from .axes import HelicalAxes, InstantaneousHelicalAxes
from .bootstrap import AxisUncertainty, inverse_variance_weights, mean_axis_uncertainty
from .error_model import NoiseCheck, noise_check, sigma_contradiction
from .fha import finite_helical_axes
from .isa import instantaneous_helical_axes
from .mean_axis import MeanAxis
from .segments import RESIDUAL_FACTOR, RelativePoses, segment_poses

__all__ = ["AxesAnalysis", "AxesOptions", "analyse_axes", "select_cluster", "select_frames"]


def _fmt_vec(v: Any, prec: int = 4) -> str:
    return "(" + ", ".join(f"{float(x):.{prec}f}" for x in np.asarray(v)) + ")"


def _take(data: Any, labels: Sequence[str]) -> Any:
    """The markers ``labels`` (exact labels of ``data``), in file order."""
    idx = [i for i, lab in enumerate(data.labels) if lab in set(labels)]
    return replace(data, labels=tuple(data.labels[i] for i in idx), points=data.points[:, idx])


def _select(data: Any, patterns: Sequence[str], role: str, notes: list[str] | None) -> Any:
    """``data.select(patterns)``; a pattern matching no label exactly is matched ignoring case."""
    try:
        return data.select(list(patterns))
    except LabelNotFoundError as exact_error:
        labels: list[str] = []
        folded: list[str] = []
        for pat in patterns:
            try:
                hits = data.select([pat]).labels
            except LabelNotFoundError:
                try:
                    hits = data.select([pat], ignore_case=True).labels
                except LabelNotFoundError:
                    raise exact_error from None
                folded.append(f"'{printable(pat)}' -> {', '.join(map(printable, hits))}")
            labels += [lab for lab in hits if lab not in labels]
        if notes is not None:
            notes.append(f"{role}: matched ignoring case (no exact match): {'; '.join(folded)}")
        return _take(data, labels)


def select_cluster(data: Any, patterns: Sequence[str], role: str,
                   notes: list[str] | None = None) -> Any:
    """The markers of ``patterns`` in ``data``, leaving out markers with no data in any frame.

    Parameters
    ----------
    data : MarkerData
    patterns : sequence of str
        Labels or glob patterns (see :meth:`MarkerData.select`).  Matching is
        case-sensitive; a pattern that matches no label exactly is matched ignoring
        case (``'rth*'`` finds ``RTH1``…), and a line in ``notes`` says so.
    role : str
        Name of the cluster in messages (e.g. ``"--segment"``).
    notes : list of str, optional
        Receives a line for markers left out and for patterns matched ignoring case.

    Raises
    ------
    LabelNotFoundError
        A pattern matches no label, even ignoring case.
    DegenerateMarkersError
        Fewer than 3 usable markers, or none with data.

    Examples
    --------
    >>> from dualkin.demo import simulate_joint
    >>> sel = select_cluster(simulate_joint(seed=0).markers, ["ArmR*"], "arm")
    >>> sel.labels
    ('ArmR1', 'ArmR2', 'ArmR3', 'ArmR4')
    >>> notes = []
    >>> select_cluster(simulate_joint(seed=0).markers, ["armr*"], "arm", notes).n_markers
    4
    >>> notes
    ["arm: matched ignoring case (no exact match): 'armr*' -> ArmR1, ArmR2, ArmR3, ArmR4"]
    """
    sel = _select(data, patterns, role, notes)
    present = ~np.isnan(sel.points).any(axis=-1)  # (T, n)
    shown = [printable(lab) for lab in sel.labels]
    if not present.any():
        raise DegenerateMarkersError(
            f"{role} markers {', '.join(shown)} have no data in any frame (all NaN)"
        )
    empty = [lab for lab, p in zip(sel.labels, present.any(axis=0), strict=True) if not p]
    empty_shown = [printable(lab) for lab in empty]
    if empty:
        sel = _take(sel, [lab for lab in sel.labels if lab not in empty])
        if notes is not None:
            notes.append(f"{role}: left out {', '.join(empty_shown)} (no data in any frame)")
    if sel.n_markers < 3:
        extra = f"; {', '.join(empty_shown)} have no data" if empty else ""
        raise DegenerateMarkersError(
            f"{role} {' '.join(map(printable, patterns))} gives {sel.n_markers} usable "
            f"marker(s) ({', '.join(map(printable, sel.labels))}{extra}); a rigid pose needs "
            "at least 3"
        )
    return sel


def select_frames(data: Any, start: int | None = None, stop: int | None = None,
                  reference_frame: int | None = None) -> tuple[Any, int]:
    """The frames ``start`` … ``stop`` of a recording, and the row of ``reference_frame``
    among them, all three given as the file's frame numbers: what ``dualkin axes`` and
    ``dualkin batch`` (and :func:`dualkin.study.batch_axes`) do with their frame options.

    Parameters
    ----------
    data : MarkerData
        The recording.
    start, stop : int, optional
        The first and the last frame used (both included), numbered as in the file
        (:attr:`MarkerData.frame_numbers`: row ``k`` is frame ``first_frame + 1 + k``, what
        Nexus and QTM show); default the first and the last frame.
    reference_frame : int, optional
        The file's number of the frame the poses are relative to; default the first frame
        used.

    Returns
    -------
    part : MarkerData
        The frames ``start`` … ``stop``.
    row : int
        The row of ``reference_frame`` in ``part`` (the ``reference_frame`` of
        :class:`AxesOptions`).

    Raises
    ------
    FrameRangeError
        ``start``, ``stop`` or ``reference_frame`` outside the recording (or the reference
        outside the frames selected); the one-line message names the option and the valid
        range.
    ValueError
        Fewer than 2 frames (in the file, or selected).

    Examples
    --------
    >>> from dualkin.io import MarkerData
    >>> md = MarkerData(["A"], np.zeros((10, 1, 3)), 100.0, "mm", first_frame=99)
    >>> part, row = select_frames(md, 102, 105, reference_frame=103)
    >>> part.frame_numbers.tolist(), row
    ([102, 103, 104, 105], 1)
    >>> select_frames(md, start=5)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    dualkin.errors.FrameRangeError: --start 5 is outside the recording: ... frames 100 to 109
    """
    from ..errors import FrameRangeError

    name = printable(data.source) if data.source else "(in memory)"
    if data.n_frames < 2:
        raise ValueError(f"'{name}': {data.n_frames} frame(s) selected; need at least 2")
    first, last = data.first_frame + 1, data.first_frame + data.n_frames
    for opt, value in (("--start", start), ("--stop", stop)):
        if value is not None and not first <= value <= last:
            raise FrameRangeError(f"{opt} {value} is outside the recording: '{name}' has "
                                  f"frames {first} to {last}")
    lo = 0 if start is None else data.rows_of_frames(start)
    hi = data.n_frames if stop is None else data.rows_of_frames(stop) + 1
    if hi - lo < 2:
        raise ValueError(f"--start {first + lo} --stop {first + hi - 1} select "
                         f"{max(hi - lo, 0)} frame(s); need at least 2")
    part = data.frames(lo, hi)
    if reference_frame is None:
        return part, 0
    try:
        return part, int(part.rows_of_frames(reference_frame))
    except FrameRangeError:
        where = ("the recording" if part.n_frames == data.n_frames
                 else "the frames selected by --start/--stop")
        raise FrameRangeError(f"--reference-frame {reference_frame} is outside {where}: "
                              f"frames {part.frame_numbers[0]} to "
                              f"{part.frame_numbers[-1]}") from None


@dataclass(frozen=True, eq=False)
class AxesAnalysis:
    """The result of :func:`analyse_axes` for one trial.

    Attributes
    ----------
    source : str
        Where the markers came from (file name, or ``"(in memory)"``).
    n_frames : int
        Frames analysed.
    rate : float
        Sampling rate, Hz.
    units : str
        Length units of every length in the results.
    kind : {"fha", "isa"}
        Finite or instantaneous helical axes.
    mode : str
        ``"reference"`` or ``"step"`` (fha only).
    segment, reference : MarkerData
        The selected clusters; ``reference`` is None for the laboratory.
    rel : RelativePoses
        The segment's poses in the reference segment's frame.
    axes : HelicalAxes or InstantaneousHelicalAxes
        One axis per frame.
    mean : MeanAxis or None
        The (inverse-variance weighted) mean axis of the valid axes; None when none is valid.
    uncertainty : AxisUncertainty or None
        Bootstrap uncertainty of the mean axis (None when not asked for or not available).
    uncertainty_note : str or None
        Why the uncertainty is not available, when it was asked for.
    robust : bool
        Whether outlying axes were left out of the mean.
    notes : tuple of str
        Lines the user must see (markers left out, patterns matched ignoring case,
        reference frame moved …).
    first_frame : int
        ``MarkerData.first_frame`` of the frames analysed (0-based index in the capture).
        The ``frame`` column, the report and the JSON ``meta`` number the frames as the
        file does (:attr:`MarkerData.frame_numbers`: row ``k`` is frame
        ``first_frame + 1 + k``, what Nexus and QTM show), and ``time`` is
        ``(frame - 1) / rate``.
    residual_factor : float
        Frames whose cluster fit residual exceeds this many times its median are
        flagged (:meth:`RelativePoses.residual_flag`, default :data:`RESIDUAL_FACTOR`).
    """

    __repr__ = summary_repr  # numpy-like summary, not every array in full

    source: str
    n_frames: int
    rate: float
    units: str
    kind: Literal["fha", "isa"]
    mode: str
    segment: Any
    reference: Any
    rel: RelativePoses
    axes: HelicalAxes | InstantaneousHelicalAxes
    mean: MeanAxis | None
    uncertainty: AxisUncertainty | None
    uncertainty_note: str | None
    robust: bool
    notes: tuple[str, ...] = field(default=())
    first_frame: int = 0
    residual_factor: float = RESIDUAL_FACTOR

    def frame_number(self, rows: Any) -> Any:
        """The file's frame numbers of rows (0-based) of the frames analysed:
        ``first_frame + 1 + rows``.

        Examples
        --------
        >>> from dualkin.demo import simulate_joint
        >>> md = simulate_joint(n_frames=50).markers.frames(10, None)   # rows 10… of the demo
        >>> res = analyse_axes(md, ["ForearmR*"], ["ArmR*"], bootstrap=0)
        >>> int(res.frame_number(0)), int(res.frame_number(res.rel.reference_frame))
        (11, 11)
        """
        return int(self.first_frame) + 1 + rows

    @property
    def n_valid(self) -> int:
        """Number of valid axes."""
        return int(np.count_nonzero(self.axes.valid))

    @property
    def residual_flag(self) -> np.ndarray:
        """Frames (T,) whose segment or reference fit residual exceeds ``residual_factor`` ×
        its median (:meth:`RelativePoses.residual_flag`)."""
        return self.rel.residual_flag(self.residual_factor)

    def _row_residual_flag(self) -> np.ndarray:
        """Per axis (row): either frame of the axis is flagged."""
        flag = self.residual_flag
        return flag[np.asarray(self.axes.end)] | flag[np.asarray(self.axes.start)]

    def residual_line(self) -> str:
        """The report's line on the cluster fit residuals and the flagged frames.

        Examples
        --------
        >>> from dualkin.demo import simulate_joint
        >>> res = analyse_axes(simulate_joint(seed=0).markers, ["ForearmR*"], ["ArmR*"],
        ...                    bootstrap=0)
        >>> res.residual_line()  # doctest: +ELLIPSIS
        'fit residual: median 0.8... mm (segment), 0.8... mm (reference); 0 frames above 5 x ...'
        """
        (ms, _), (mr, _) = self.rel.residual_threshold(self.residual_factor)
        u = self.units
        med = f"median {ms:.3g} {u} (segment)"
        if self.reference is not None:
            med += f", {mr:.3g} {u} (reference)"
        n = int(np.count_nonzero(self.residual_flag))
        return (f"fit residual: {med}; {n} frames above {self.residual_factor:g} x the median "
                "flagged (residual_flag: a marker displaced or swapped?)")

    @property
    def noise_check(self) -> NoiseCheck | None:
        """The axes' scatter and the fits' residuals against marker noise
        (:func:`~dualkin.biomech.error_model.noise_check`); None without a mean axis."""
        if self.mean is None:
            return None
        return noise_check(self.rel, self.axes, self.mean)

    def summary(self) -> str:
        """The text report of ``dualkin axes``: recording, clusters, counts, mean axis, errors.

        Examples
        --------
        >>> from dualkin.demo import simulate_joint
        >>> res = analyse_axes(simulate_joint(n_frames=120).markers, ["ForearmR*"], ["ArmR*"],
        ...                    min_angle=np.radians(10), bootstrap=0)
        >>> print(res.summary().splitlines()[1])
        segment:   ForearmR1, ForearmR2, ForearmR3, ForearmR4
        """
        axes, rel, units, isa = self.axes, self.rel, self.units, self.kind == "isa"
        what = "instantaneous screw axes" if isa else f"finite helical axes (mode {self.mode})"
        word = "frame" if self.n_frames == 1 else "frames"
        lines = [
            f"{printable(self.source)}: {self.n_frames} {word} at {self.rate:g} Hz, units {units}",
            f"segment:   {', '.join(map(printable, self.segment.labels))}",
            "reference: " + (", ".join(map(printable, self.reference.labels))
                             if self.reference is not None else "(laboratory)"),
            *self.notes,
            f"{what}: {self.n_valid} of {len(axes)} frames valid; "
            f"{int(np.count_nonzero(axes.gap))} frames with marker gaps (not filled); "
            f"{int(np.count_nonzero(~rel.valid))} frames without a pose",
            self.residual_line(),
        ]
        mean = self.mean
        if mean is None:
            lines.append("no valid axis: the rotation never reaches the minimum angle or speed "
                         "(try a smaller --min-angle / --min-speed)")
            return "\n".join(lines)
        lines += [
            "mean axis (coordinates of the reference segment at frame "
            f"{self.frame_number(rel.reference_frame)}, {units}):",
            f"  direction        {_fmt_vec(mean.direction)}",
            f"  point            {_fmt_vec(mean.point, 5 if units == 'm' else 2)} "
            "(waist of the axis bundle)",
            f"  angular spread   {mean.angular_spread_deg:.2f} deg (weighted RMS over {mean.n} "
            "axes)",
            f"  distance spread  {mean.distance_spread:.3g} {units} (RMS)",
        ]
        if self.robust:
            n_out = 0 if mean.outliers is None else int(np.count_nonzero(mean.outliers))
            lines.append(f"  outliers         {n_out} axes left out (beyond 3 robust standard "
                         "deviations)")
        valid = axes.valid
        if isinstance(axes, InstantaneousHelicalAxes):
            sp = np.degrees(axes.angular_speed[valid])
            lines.append(f"  angular speed    {np.median(sp):.1f} deg/s median, "
                         f"{np.max(sp):.1f} max")
        else:
            ang = np.degrees(axes.angle[valid])
            lines.append(f"  angle            {np.min(ang):.1f} to {np.max(ang):.1f} deg")
        pitch = self.pitch_median
        if np.isfinite(pitch):
            lines.append(f"  pitch            {pitch:.3g} {units}/rad (median)")
        err = np.degrees(axes.direction_error[valid])
        if np.isfinite(err).any():
            lines.append(f"  expected error   {np.nanmedian(err):.2f} deg per axis (median, "
                         f"marker noise {axes.sigma[0]:.2g}/{axes.sigma[1]:.2g} {units})")
        chk = self.noise_check
        unc = self.uncertainty
        if chk is not None and chk.message is not None:
            tail = ("; the uncertainty below includes the artefact the fit residuals show"
                    if unc is not None and unc.noise == "residual" else "")
            lines.append(f"  warning: {chk.message}{tail}")
        if unc is not None:
            if unc.noise == "residual":
                rs = unc.residual_sigma
                res = f"{rs[0]:.2g}" + (f"/{rs[1]:.2g}" if self.reference is not None else "")
                mk = f"{unc.sigma[0]:.2g}" + (f"/{unc.sigma[1]:.2g}" if self.reference is not None
                                             else "")
                lines.append(
                    f"  uncertainty      direction {unc.direction_rms_deg:.2f} deg RMS "
                    f"(95 %: {unc.direction_95_deg:.2f}), position {unc.position_rms:.3g} "
                    f"{units} RMS (95 %: {unc.position_95:.3g}); bootstrap of the fit residuals "
                    f"({res} {units} RMS per coordinate, their time structure kept), {unc.n} "
                    "replicates")
                lines.append(
                    f"  marker precision direction {unc.marker_direction_rms_deg:.2f} "
                    f"deg RMS (95 %: {unc.marker_direction_95_deg:.2f}), position "
                    f"{unc.marker_position_rms:.3g} {units} RMS (95 %: "
                    f"{unc.marker_position_95:.3g}): what the marker noise alone "
                    f"({mk} {units}) would allow")
            else:
                lines.append(
                    f"  uncertainty      direction {unc.direction_rms_deg:.2f} deg RMS "
                    f"(95 %: {unc.direction_95_deg:.2f}), position {unc.position_rms:.3g} "
                    f"{units} RMS (95 %: {unc.position_95:.3g}) from marker noise only; "
                    f"parametric bootstrap, {unc.n} replicates")
        elif self.uncertainty_note:
            lines.append(f"  uncertainty      not available ({self.uncertainty_note})")
        return "\n".join(lines)

    @property
    def pitch_median(self) -> float:
        """Median pitch of the valid axes with a finite pitch (NaN when there is none)."""
        p = np.asarray(self.axes.pitch)[self.axes.valid]
        p = p[np.isfinite(p)]
        return float(np.median(p)) if p.size else float("nan")

    def columns(self) -> dict[str, np.ndarray]:
        """The per-frame table: one entry per column, each of length K (one row per axis).

        Examples
        --------
        >>> from dualkin.demo import simulate_joint
        >>> res = analyse_axes(simulate_joint(n_frames=120).markers, ["ForearmR*"], ["ArmR*"],
        ...                    min_angle=np.radians(10), bootstrap=0)
        >>> cols = res.columns()
        >>> list(cols)[:5], len(cols["frame"])
        (['frame', 'start_frame', 'time', 'angle_deg', 'translation'], 120)
        """
        axes, mean = self.axes, self.mean
        d, p = axes.direction, axes.point
        cols: dict[str, np.ndarray] = {
            "frame": self.frame_number(np.asarray(axes.end)),
            "start_frame": self.frame_number(np.asarray(axes.start)),
            "time": np.asarray(axes.times),
        }
        if isinstance(axes, InstantaneousHelicalAxes):
            cols["angular_speed_deg_s"] = np.degrees(axes.angular_speed)
            cols["sliding_speed"] = np.asarray(axes.sliding_speed)
        else:
            cols["angle_deg"] = np.degrees(axes.angle)
            cols["translation"] = np.asarray(axes.translation)
        cols.update({
            "pitch": np.asarray(axes.pitch),
            "dir_x": d[:, 0], "dir_y": d[:, 1], "dir_z": d[:, 2],
            "point_x": p[:, 0], "point_y": p[:, 1], "point_z": p[:, 2],
            "dir_error_deg": np.degrees(axes.direction_error),
            "pos_error": np.asarray(axes.position_error),
            "valid": np.asarray(axes.valid),
        })
        if isinstance(axes, InstantaneousHelicalAxes):
            cols["slow"] = np.asarray(axes.slow)
        else:
            cols["small_angle"] = np.asarray(axes.small_angle)
        cols["gap"] = np.asarray(axes.gap)
        cols["outlier"] = (np.zeros(len(axes), dtype=bool)
                           if mean is None or mean.outliers is None
                           else np.asarray(mean.outliers))
        end = np.asarray(axes.end)
        cols["segment_rms"] = self.rel.segment_rms[end]
        ref_rms = self.rel.reference_rms
        if ref_rms is not None:
            cols["reference_rms"] = ref_rms[end]
        cols["residual_flag"] = self._row_residual_flag()
        return cols

    def meta(self) -> dict[str, Any]:
        """Metadata of the table (JSON-ready): source, units, clusters, mean axis, uncertainty.

        Examples
        --------
        >>> from dualkin.demo import simulate_joint
        >>> res = analyse_axes(simulate_joint(n_frames=120).markers, ["ForearmR*"], ["ArmR*"],
        ...                    min_angle=np.radians(10), bootstrap=0)
        >>> meta = res.meta()
        >>> meta["units"], meta["kind"], meta["reference"]
        ('mm', 'fha', ['ArmR1', 'ArmR2', 'ArmR3', 'ArmR4'])
        """
        meta: dict[str, Any] = {
            "source": self.source, "units": self.units, "kind": self.kind,
            "segment": list(self.segment.labels),
            "reference": list(self.reference.labels) if self.reference is not None else None,
            "first_frame": int(self.frame_number(0)),
            "reference_frame": int(self.frame_number(self.rel.reference_frame)),
        }
        (ms, ts), (mr, tr) = self.rel.residual_threshold(self.residual_factor)
        meta["fit_residual"] = {
            "factor": self.residual_factor,
            "segment_median": ms if np.isfinite(ms) else None,
            "segment_threshold": ts if np.isfinite(ts) else None,
            "reference_median": mr if np.isfinite(mr) else None,
            "reference_threshold": tr if np.isfinite(tr) else None,
            "flagged_frames": int(np.count_nonzero(self.residual_flag)),
        }
        mean, unc = self.mean, self.uncertainty
        if mean is not None:
            meta["mean_axis"] = {
                "direction": mean.direction.tolist(), "point": mean.point.tolist(),
                "angular_spread_deg": mean.angular_spread_deg,
                "distance_spread": mean.distance_spread, "n": mean.n,
                "robust": bool(self.robust),
                "uncertainty": None if unc is None else _uncertainty_meta(unc),
            }
            chk = self.noise_check
            if chk is not None:
                meta["noise_check"] = {
                    "scatter_ratio": _finite(chk.scatter_ratio),
                    "residual_ratio": _finite(chk.residual_ratio),
                    "factor": chk.factor, "warning": chk.message}
        return meta


@dataclass(frozen=True)
class AxesOptions:
    """The options of one trial's helical-axis analysis: what :func:`analyse_axes`, ``dualkin
    axes``, :func:`dualkin.study.batch_axes` and ``dualkin batch`` share (declared here only).

    Angles in radians, speeds in rad/s, lengths in the data's units.  Frozen and picklable (it
    travels to the workers of a batch).

    Attributes
    ----------
    kind : {"fha", "isa"}
        Finite helical axes (default) or instantaneous ones.
    mode : {"reference", "step"}
        fha: each frame relative to the reference frame, or frame pairs (as in
        :func:`~dualkin.finite_helical_axes`).
    min_angle : float
        fha: smallest rotation of a valid axis, rad (default 5 degrees).
    max_step : int or None
        fha, ``mode="step"``: largest frame step searched (None: no limit).
    min_speed : float
        isa: smallest angular speed of a valid axis, rad/s (default 30 deg/s).
    smoothing : float or None
        isa: cut-off frequency of the twist smoother, Hz (default 6; None or 0: none, stored
        as None).
    reference_frame : int
        The row (0-based, in the recording analysed; negative counts from the end) the poses
        are relative to — a row, not the file's frame number:
        :meth:`MarkerData.rows_of_frames` converts.  ``dualkin axes``, ``dualkin batch`` and
        :func:`dualkin.study.batch_axes` take the file's number and set this row per
        recording (:func:`select_frames`).
    sigma : float or None
        Marker noise per coordinate (None: estimated from the fits); it sets the per-axis
        errors, the weights and the marker-noise-only precision, not the headline
        uncertainty (which comes from the fit residuals).
    robust : bool
        Leave outlying axes out of the mean axis.
    bootstrap : int
        Replicates of the parametric bootstrap of the mean axis (0: none; default 20).
    residual_factor : float
        Frames whose cluster fit residual exceeds this many times its median are flagged (the
        ``residual_flag`` column; default 5).

    Raises
    ------
    ValueError
        ``kind`` or ``mode`` not one of the choices.

    Examples
    --------
    >>> opts = AxesOptions(kind="isa", smoothing=0)
    >>> opts.kind, opts.smoothing, opts.bootstrap
    ('isa', None, 20)
    >>> opts.replace(bootstrap=0).bootstrap
    0
    """

    kind: Literal["fha", "isa"] = "fha"
    mode: Literal["reference", "step"] = "reference"
    min_angle: float = float(np.radians(5.0))
    max_step: int | None = None
    min_speed: float = float(np.radians(30.0))
    smoothing: float | None = 6.0
    reference_frame: int = 0
    sigma: float | None = None
    robust: bool = False
    bootstrap: int = 20
    residual_factor: float = RESIDUAL_FACTOR

    def __post_init__(self) -> None:
        if self.kind not in ("fha", "isa"):
            raise ValueError(f"kind must be 'fha' or 'isa', got {self.kind!r}")
        if self.mode not in ("reference", "step"):
            raise ValueError(f"mode must be 'reference' or 'step', got {self.mode!r}")
        put = object.__setattr__
        put(self, "min_angle", float(self.min_angle))
        put(self, "min_speed", float(self.min_speed))
        put(self, "smoothing", float(self.smoothing) if self.smoothing else None)
        put(self, "reference_frame", int(self.reference_frame))
        put(self, "robust", bool(self.robust))
        put(self, "bootstrap", int(self.bootstrap))
        put(self, "residual_factor", float(self.residual_factor))

    def replace(self, **changes: Any) -> AxesOptions:
        """A copy with ``changes`` (field names of :class:`AxesOptions`).

        Raises
        ------
        TypeError
            A name that is not an option.
        """
        names = [f.name for f in fields(self)]
        bad = [k for k in changes if k not in names]
        if bad:
            raise TypeError(f"unknown analysis option {bad[0]!r}; the options are "
                            f"{', '.join(names)}")
        return replace(self, **changes)


def _finite(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _uncertainty_meta(unc: AxisUncertainty) -> dict[str, Any]:
    """The uncertainty of the JSON metadata: the headline bound and the marker-noise-only one."""
    out: dict[str, Any] = {
        "direction_rms_deg": unc.direction_rms_deg, "direction_95_deg": unc.direction_95_deg,
        "position_rms": unc.position_rms, "position_95": unc.position_95,
        "replicates": unc.n, "noise_model": unc.noise,
        "marker_noise": [unc.sigma[0], unc.sigma[1]],
    }
    if unc.noise == "residual":
        out.update({
            "residual_sigma": [unc.residual_sigma[0], unc.residual_sigma[1]],
            "marker_direction_rms_deg": unc.marker_direction_rms_deg,
            "marker_direction_95_deg": unc.marker_direction_95_deg,
            "marker_position_rms": unc.marker_position_rms,
            "marker_position_95": unc.marker_position_95,
        })
    return out


def analyse_axes(data: Any, segment: Sequence[str], reference: Sequence[str] | None = None, *,
                 options: AxesOptions | None = None, seed: int | None = 0,
                 progress: Any = None, **changes: Any) -> AxesAnalysis:
    """Helical axes of one trial: select the clusters, fit, compute axes, mean and uncertainty.

    Parameters
    ----------
    data : MarkerData
        The recording (at least 2 frames).
    segment, reference : sequence of str
        Label patterns of the moving and the reference cluster (``reference`` None: the lab).
    options : AxesOptions, optional
        The options of the analysis (default: ``AxesOptions()``).
    seed : int, optional
        Seed of the bootstrap.
    progress : callable, optional
        Called with a short message before each stage.
    **changes
        Fields of :class:`AxesOptions` that replace those of ``options``: ``kind`` ("fha" or
        "isa"), ``mode``, ``min_angle``, ``max_step`` (as in
        :func:`~dualkin.finite_helical_axes`, radians), ``min_speed``, ``smoothing`` (as in
        :func:`~dualkin.instantaneous_helical_axes`, rad/s and Hz), ``reference_frame`` (a
        row of ``data``, 0-based, not the file's frame number:
        ``data.rows_of_frames(number)`` converts; :func:`select_frames` selects frames by
        their numbers), ``sigma``, ``robust``, ``bootstrap`` (replicates, default 20; 0:
        none), ``residual_factor``.

    Returns
    -------
    AxesAnalysis

    Raises
    ------
    ValueError
        Among others: a ``sigma`` that contradicts the fits by more than 10× (above what
        their residuals to the reference template allow, or below the frame-to-frame noise:
        :func:`~dualkin.biomech.error_model.sigma_contradiction`), e.g. in other units.
    TypeError
        A keyword that is not an option.

    Examples
    --------
    >>> from dualkin.demo import simulate_joint
    >>> res = analyse_axes(simulate_joint(seed=0).markers, ["ForearmR*"], ["ArmR*"],
    ...                    min_angle=np.radians(10), bootstrap=0)
    >>> res.n_valid, res.mean is not None
    (480, True)
    >>> opts = AxesOptions(kind="isa", bootstrap=0)
    >>> analyse_axes(simulate_joint(seed=0).markers, ["ForearmR*"], ["ArmR*"],
    ...              options=opts).kind
    'isa'
    """
    opts = (options if options is not None else AxesOptions()).replace(**changes)
    kind, mode, sigma, robust = opts.kind, opts.mode, opts.sigma, opts.robust
    min_angle, max_step, min_speed = opts.min_angle, opts.max_step, opts.min_speed
    reference_frame, bootstrap = opts.reference_frame, opts.bootstrap
    say = progress if progress is not None else (lambda msg: None)
    if data.n_frames < 2:
        raise ValueError(f"{data.n_frames} frame(s) selected; need at least 2")
    notes: list[str] = []
    seg = select_cluster(data, segment, "--segment", notes)
    ref = select_cluster(data, reference, "--reference", notes) if reference else None
    if ref is not None and set(seg.labels) & set(ref.labels):
        shared = ", ".join(sorted(set(seg.labels) & set(ref.labels)))
        raise ValueError(f"--segment and --reference share markers: {shared}")
    say(f"fitting {data.n_frames} poses")
    rel = segment_poses(seg, ref, reference_frame=reference_frame)
    if sigma is not None:
        bad = sigma_contradiction(rel, sigma, str(data.units))
        if bad is not None:
            raise ValueError(bad)
    asked = int(reference_frame) % data.n_frames if -data.n_frames <= reference_frame < \
        data.n_frames else int(reference_frame)
    if rel.reference_frame != asked:
        ff = int(data.first_frame) + 1  # the file's number of row 0
        which = ("the next complete one" if rel.reference_frame > asked
                 else "the first complete one (none after it)")
        notes.append(f"reference frame: frame {ff + asked} has no complete marker set; using "
                     f"frame {ff + rel.reference_frame}, {which}")
    say("computing helical axes")
    smoothing = opts.smoothing
    axes: HelicalAxes | InstantaneousHelicalAxes
    if kind == "isa":
        axes = instantaneous_helical_axes(rel, times=data.times, smoothing=smoothing,
                                          min_speed=float(min_speed), sigma=sigma)
        kw: dict[str, Any] = {"smoothing": smoothing, "min_speed": float(min_speed)}
    else:
        axes = finite_helical_axes(rel, mode=mode, min_angle=float(min_angle),
                                   max_step=max_step, times=data.times, sigma=sigma)
        kw = {"mode": mode, "min_angle": float(min_angle), "max_step": max_step}
    mean = unc = note = None
    if np.any(axes.valid):
        mean = axes.mean(weights=inverse_variance_weights(axes), robust=robust)
        if bootstrap:
            say(f"bootstrap ({bootstrap} replicates)")
            try:
                unc = mean_axis_uncertainty(  # the fitted poses: no second fit of the data
                    rel, kind=kind, n_boot=bootstrap, sigma=sigma, times=data.times,
                    robust=robust, seed=seed,
                    markers=(seg.points, None if ref is None else ref.points), **kw)
            except ValueError as exc:
                note = str(exc)
    return AxesAnalysis(
        source=str(data.source or "(in memory)"), n_frames=int(data.n_frames),
        rate=float(data.rate), units=str(data.units), kind=kind, mode=mode, segment=seg,
        reference=ref, rel=rel, axes=axes, mean=mean, uncertainty=unc, uncertainty_note=note,
        robust=bool(robust), notes=tuple(notes), first_frame=int(data.first_frame),
        residual_factor=opts.residual_factor,
    )
