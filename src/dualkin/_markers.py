"""Marker trajectories read from a motion-capture file: :class:`MarkerData`."""

from __future__ import annotations

import difflib
import fnmatch
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ._text import one_line, printable, unit_factor
from .errors import DataWarning, FrameRangeError, LabelNotFoundError

__all__ = ["MarkerData", "label_groups"]


def _short_name(label: str) -> str:
    """The part of ``label`` after its ``"Subject:"`` prefix (the label itself if none)."""
    return label.rsplit(":", 1)[-1]


def _unique_labels(labels: Sequence[str]) -> tuple[tuple[str, ...], list[str]]:
    """Strip labels, name empty ones ``"M001"``…, and suffix repeats ``"_2"``, ``"_3"``…

    Returns the labels and a description of each repeat renamed.
    """
    out: list[str] = []
    seen: set[str] = set()
    renamed: list[str] = []
    for i, raw in enumerate(labels):
        base = str(raw).strip() or f"M{i + 1:03d}"
        name, k = base, 1
        while name in seen:
            k += 1
            name = f"{base}_{k}"
        if k > 1:
            renamed.append(f"'{printable(base)}' (marker {i + 1}) -> '{printable(name)}'")
        seen.add(name)
        out.append(name)
    return tuple(out), renamed


_SIDE = re.compile(r"^([LR])(?=[A-Z0-9_])|^([lr])_")
_STEM = re.compile(r"^(.*?\D)[_ -]?\d+$")
_SUFFIX = re.compile(r"^.*[A-Z0-9][lr]$")


def _matches(labels: Sequence[str], pattern: str) -> list[str]:
    """The labels ``pattern`` selects, as :meth:`MarkerData.select` matches them."""
    return [lab for lab in labels
            if fnmatch.fnmatchcase(lab, pattern) or fnmatch.fnmatchcase(_short_name(lab), pattern)]


def label_groups(labels: Sequence[str]) -> list[tuple[str, str, tuple[str, ...]]]:
    """Group marker labels by their common prefixes, with the pattern that selects each group.

    Labels are grouped within their subject prefix (``"Subj:LASI"``; the patterns name the
    subject when the file has several) by side prefix (``L``/``R`` before a capital,
    ``l_``/``r_``), by the stem of numbered labels (``ArmR1``, ``ArmR2`` -> ``ArmR*``) or
    by a side suffix (``ASISl``, ``ASISr`` -> ``*l``, ``*r``); labels that share nothing
    are the last group of their subject, selected by ``"Subj:*"`` or by listing them
    (comma-separated).  Groups are in the order of their first label.

    Parameters
    ----------
    labels : sequence of str
        Marker labels (unique).

    Returns
    -------
    list of (str, str, tuple of str)
        ``(pattern, description, labels)`` per group: ``pattern`` selects exactly the
        group's labels (with :meth:`MarkerData.select`, or ``--segment`` on the command
        line); ``description`` is e.g. ``"prefix L"``, ``"no common prefix"``.

    Examples
    --------
    >>> for pat, what, labs in label_groups(["LASI", "RASI", "LKNE", "RKNE", "ArmR1",
    ...                                      "ArmR2", "CLAV"]):
    ...     print(pat, "|", what, "|", " ".join(labs))
    L* | prefix L | LASI LKNE
    R* | prefix R | RASI RKNE
    ArmR* | prefix ArmR | ArmR1 ArmR2
    CLAV | no common prefix | CLAV
    """
    labels = [str(lab) for lab in labels]
    subjects = {lab.rsplit(":", 1)[0] for lab in labels if ":" in lab}
    qualify = len(subjects) > 1 or (subjects and any(":" not in lab for lab in labels))
    keyed: dict[tuple[str, str], list[str]] = {}
    for lab in labels:
        subject = lab.rsplit(":", 1)[0] + ":" if ":" in lab else ""
        short = _short_name(lab)
        side = _SIDE.match(short)
        stem = _STEM.match(short)
        if side:
            key = (subject, side.group(1) or side.group(2) + "_")
        elif stem:
            key = (subject, stem.group(1))
        elif _SUFFIX.match(short):
            key = (subject, "*" + short[-1])
        else:
            key = (subject, "")
        keyed.setdefault(key, []).append(lab)
    groups: list[tuple[str, str, tuple[str, ...]]] = []
    loose: dict[str, list[str]] = {}
    for (subject, core), members in keyed.items():
        head = (subject if qualify else "") + core
        if core.startswith("*"):
            tails: tuple[str, ...] = ("",)
            what = f"suffix {core[1:]}" + (f" of {subject}" if qualify else "")
        else:
            tails = ("*", "[A-Z0-9_]*") if _SIDE.match(core + "A") else ("*", "[0-9]*")
            what = f"prefix {head}"
        exact = [head + t for t in tails if _matches(labels, head + t) == members]
        if core and len(members) >= 2 and exact:
            groups.append((exact[0], what, tuple(members)))
        else:
            loose.setdefault(subject, []).extend(members)
    for subject, members in loose.items():
        names = members if qualify else [_short_name(m) for m in members]
        pattern = subject + "*" if subject and _matches(labels, subject + "*") == members \
            else ",".join(names)
        what = f"prefix {subject}" if pattern == subject + "*" else "no common prefix"
        groups.append((pattern, what, tuple(members)))
    order = {lab: i for i, lab in enumerate(labels)}
    groups.sort(key=lambda g: (g[1] == "no common prefix", order[g[2][0]]))
    return groups


def _groups_text(labels: Sequence[str], limit: int = 6) -> str:
    """The label groups in a few words: ``LASI LKNE … (12, 'L*'), CLAV STRN``."""
    parts = []
    for pattern, what, members in label_groups(labels)[:limit]:
        shown = " ".join(printable(m) for m in members[:3]) + (" …" if len(members) > 3 else "")
        if what == "no common prefix":
            parts.append(shown)
        else:
            parts.append(f"{shown} ({len(members)} with {what}: '{printable(pattern)}')")
    return "; ".join(parts)


@dataclass(frozen=True, eq=False, repr=False)
class MarkerData:
    """Trajectories of labelled markers, as read from a C3D, TRC or Vicon CSV file.

    Instances are immutable: the arrays are read-only and every method returns a
    new object.

    Parameters
    ----------
    labels : sequence of str
        Marker names, in file order, e.g. ``"ArmR1"`` or ``"Derrick:RELB"``.  Labels
        are stripped; an empty label becomes ``"M001"`` (its 1-based position) and a
        repeated label gets a ``"_2"``, ``"_3"`` suffix, so labels are unique.
    points : array_like, shape (T, n, 3)
        Positions of the ``n`` markers in ``T`` frames, NaN where a marker is missing
        (all three coordinates NaN).  Stored as a read-only float64 copy.
    rate : float
        Sampling rate in Hz (> 0).
    units : str
        Length units of ``points``: ``"mm"`` or ``"m"`` (``"MM"``, ``"millimeters"``,
        ``"metres"`` are normalised).
    first_frame : int, default 0
        0-based index, in the original capture, of the first frame held here.  It is
        the C3D header's first frame minus one or, for TRC and Vicon CSV,
        the ``Frame`` number of the first data row minus one (those files count from 1).
    source : str, default ""
        Path of the file the data were read from ("" if built in memory).
    model_outputs : sequence of (str, str), default ()
        Points of the file that are not markers and were left out of ``points``:
        ``(label, kind)`` pairs in file order, ``kind`` one of ``"angle"``,
        ``"force"``, ``"moment"``, ``"power"``, ``"scalar"``, ``"reaction"`` (the C3D
        POINT:ANGLES… lists, e.g. Plug-in Gait joint angles).  Informative only.

    Attributes
    ----------
    times : ndarray, shape (T,)
        Time of each frame in seconds, ``(first_frame + arange(T)) / rate``; the first
        row of a TRC or Vicon CSV export (frame 1) is at 0 s, like the TRC ``Time`` column.
    n_frames, n_markers : int
        ``T`` and ``n``.

    Examples
    --------
    >>> import numpy as np
    >>> md = MarkerData(["S:A", "S:B"], np.zeros((4, 2, 3)), rate=100.0, units="MM")
    >>> md
    MarkerData(2 markers x 4 frames at 100 Hz in mm)
    >>> md.units, md.n_frames, md.n_markers, float(md.times[-1])
    ('mm', 4, 2, 0.03)
    >>> md.select("B").labels
    ('S:B',)
    >>> md.to_units("m").units
    'm'
    """

    labels: tuple[str, ...]
    points: np.ndarray
    rate: float
    units: str
    first_frame: int = 0
    source: str = field(default="")
    model_outputs: tuple[tuple[str, str], ...] = ()

    @classmethod
    def from_rows(cls, rows: Sequence[Sequence[float]], labels: Sequence[str], *, rate: float,
                  units: str, factor: float = 1.0, frame0: float | None = None,
                  source: str = "") -> MarkerData:
        """Build from text rows of 3n coordinates (the TRC and CSV readers' common tail).

        ``factor`` scales the coordinates (unit conversion); ``frame0`` is the
        1-based frame number of the first row (None: 0-based first frame 0).

        Examples
        --------
        >>> md = MarkerData.from_rows([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], ["A"], rate=10,
        ...                           units="mm", factor=10.0, frame0=5)  # cm in the file
        >>> md.units, md.first_frame, md.points[:, 0].tolist()
        ('mm', 4, [[10.0, 20.0, 30.0], [40.0, 50.0, 60.0]])
        """
        n = len(labels)
        points = np.array(rows, dtype=np.float64).reshape(len(rows), n, 3)
        if factor != 1.0:
            points *= factor
        first = int(frame0) - 1 if frame0 is not None and np.isfinite(frame0) else 0
        return cls(labels=tuple(labels), points=points, rate=rate, units=units,
                   first_frame=max(first, 0), source=source)

    def __post_init__(self) -> None:
        labels, renamed = _unique_labels(
            (self.labels,) if isinstance(self.labels, str) else tuple(self.labels)
        )
        if renamed:
            where = f"'{printable(self.source)}': " if self.source else ""
            warnings.warn(
                one_line(f"{where}repeated marker labels are renamed to keep labels unique: "
                         f"{', '.join(renamed[:5])}"
                         f"{f' and {len(renamed) - 5} more' if len(renamed) > 5 else ''}",
                         limit=600),
                DataWarning,
                stacklevel=3,
            )
        pts = np.array(self.points, dtype=np.float64, copy=True)
        if pts.ndim != 3 or pts.shape[2] != 3:
            raise ValueError(f"points must have shape (T, n, 3), got {pts.shape}")
        if pts.shape[1] != len(labels):
            raise ValueError(
                f"points hold {pts.shape[1]} markers but {len(labels)} labels were given"
            )
        # a marker is either fully present or missing: NaN in any coordinate -> all NaN
        pts[np.isnan(pts).any(axis=2)] = np.nan
        pts.setflags(write=False)
        rate = float(self.rate)
        if not (np.isfinite(rate) and rate > 0):
            raise ValueError(f"rate must be a positive number of Hz, got {self.rate!r}")
        canonical, factor = unit_factor(self.units)
        if factor != 1.0:
            raise ValueError(
                f"units {self.units!r} are not supported by MarkerData; use 'mm' or 'm'"
            )
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "rate", rate)
        object.__setattr__(self, "units", canonical)
        object.__setattr__(self, "first_frame", int(self.first_frame))
        object.__setattr__(self, "source", str(self.source))
        object.__setattr__(
            self, "model_outputs",
            tuple((str(lab), str(kind)) for lab, kind in self.model_outputs),
        )

    # ------------------------------------------------------------------ basics
    def __repr__(self) -> str:
        src = f" from '{printable(self.source)}'" if self.source else ""
        return (
            f"MarkerData({self.n_markers} markers x {self.n_frames} frames at "
            f"{self.rate:g} Hz in {self.units}{src})"
        )

    @property
    def n_frames(self) -> int:
        """Number of frames ``T``."""
        return int(self.points.shape[0])

    @property
    def n_markers(self) -> int:
        """Number of markers ``n``."""
        return int(self.points.shape[1])

    @property
    def times(self) -> np.ndarray:
        """Time of each frame in seconds, shape (T,): ``(first_frame + arange(T)) / rate``."""
        return (self.first_frame + np.arange(self.n_frames, dtype=np.float64)) / self.rate

    # ----------------------------------------------------------- frame numbers
    @property
    def frame_numbers(self) -> np.ndarray:
        """The file's number of each frame, shape (T,): ``first_frame + 1 + arange(T)``.

        These are the numbers Nexus and QTM show and that the ``dualkin`` options
        (``--start``, ``--stop``, ``--reference-frame``) and outputs (the ``frame``
        column, the report, the figures) use: the C3D header's first frame, or the
        ``Frame`` column of a TRC or Vicon CSV file, counting from 1.  Python
        functions (:meth:`frames`, ``reference_frame=`` of
        :func:`~dualkin.segment_poses` …) take row indices (0-based, in this object)
        instead; :meth:`rows_of_frames` converts.

        Examples
        --------
        >>> md = MarkerData(["A"], np.zeros((4, 1, 3)), 100.0, "mm", first_frame=99)
        >>> md.frame_numbers.tolist()
        [100, 101, 102, 103]
        """
        return self.first_frame + 1 + np.arange(self.n_frames, dtype=np.int64)

    def rows_of_frames(self, frames: Any) -> Any:
        """Row indices (0-based, in this object) of the file's frame numbers ``frames``.

        Parameters
        ----------
        frames : int or array_like of int
            Frame numbers as in :attr:`frame_numbers`.

        Returns
        -------
        int or ndarray of int
            ``frames - first_frame - 1``, an int for an int.

        Raises
        ------
        FrameRangeError
            A frame outside the frames held here; the message names the valid range.

        Examples
        --------
        >>> md = MarkerData(["A"], np.zeros((4, 1, 3)), 100.0, "mm", first_frame=99)
        >>> md.rows_of_frames(102), md.rows_of_frames([100, 103]).tolist()
        (2, [0, 3])
        >>> md.rows_of_frames(99)
        Traceback (most recent call last):
        ...
        dualkin.errors.FrameRangeError: frame 99 is outside the recording: frames 100 to 103
        """
        f = np.asarray(frames)
        if f.dtype.kind not in "iu" and not (f.dtype.kind == "f" and np.all(f == np.round(f))):
            raise TypeError(f"frame numbers must be integers, got {frames!r}")
        f = f.astype(np.int64)
        lo, hi = self.first_frame + 1, self.first_frame + self.n_frames
        bad = (f < lo) | (f > hi)
        if bad.any():
            first_bad = int(f[bad].reshape(-1)[0])
            span = f"frames {lo} to {hi}" if self.n_frames else "no frame"
            raise FrameRangeError(f"frame {first_bad} is outside the recording: {span}")
        rows = f - lo
        return int(rows) if rows.ndim == 0 else rows

    @property
    def duration(self) -> float:
        """Time spanned by the frames, ``(T - 1) / rate`` seconds (0 for fewer than 2)."""
        return max(self.n_frames - 1, 0) / self.rate

    # --------------------------------------------------------------- selection
    def select(self, patterns: str | Sequence[str], *, ignore_case: bool = False) -> MarkerData:
        """Keep the markers whose label matches any of ``patterns``.

        Parameters
        ----------
        patterns : str or sequence of str
            Each pattern is an exact label or an :mod:`fnmatch` glob (``"ForearmR*"``,
            ``"SWL:*"``, ``"Arm?1"``; case-sensitive), or several of them separated by
            commas (``"LASI,RASI,SACR"``; unless a label has that very name).  A
            pattern is matched against the whole label and against the part after a
            ``"Subject:"`` prefix, so ``"RELB"`` finds ``"Derrick:RELB"``.
        ignore_case : bool, default False
            Match ignoring case (``"rth*"`` finds ``"RTH1"``).

        Returns
        -------
        MarkerData
            Points of shape (T, k, 3) for the ``k`` matched markers, in file order
            (not pattern order), each marker once.

        Raises
        ------
        LabelNotFoundError
            If some pattern matches nothing; the one-line message lists every such
            pattern with the closest labels of the file, and the file's label groups
            with the pattern that selects each (:func:`label_groups`).

        Examples
        --------
        >>> import numpy as np
        >>> md = MarkerData(["ArmR1", "ArmR2", "ForearmR1"], np.zeros((1, 3, 3)), 100, "m")
        >>> md.select(["ForearmR*", "ArmR1"]).labels
        ('ArmR1', 'ForearmR1')
        >>> md.select("ArmR1,ForearmR1").labels
        ('ArmR1', 'ForearmR1')
        >>> md.select("ArmR3")
        Traceback (most recent call last):
        ...
        dualkin.errors.LabelNotFoundError: no marker label matches 'ArmR3' (closest: 'ArmR2', \
'ArmR1'); the data has 3 markers: ArmR1 ArmR2 (2 with prefix ArmR: 'ArmR*'); ForearmR1
        """
        given = [patterns] if isinstance(patterns, str) else [str(p) for p in patterns]
        labels = [lab.casefold() for lab in self.labels] if ignore_case else list(self.labels)
        pats: list[str] = []
        for pat in given:  # "LASI,RASI,SACR": a list, unless a label has that very name
            key = pat.casefold() if ignore_case else pat
            if "," in pat and not _matches(labels, key):
                pats.extend(part.strip() for part in pat.split(",") if part.strip())
            else:
                pats.append(pat)
        shorts = [_short_name(lab) for lab in labels]
        keep = np.zeros(self.n_markers, dtype=bool)
        missing: list[str] = []
        for pat in pats:
            key = pat.casefold() if ignore_case else pat
            hit = np.array(
                [
                    fnmatch.fnmatchcase(lab, key) or fnmatch.fnmatchcase(short, key)
                    for lab, short in zip(labels, shorts, strict=True)
                ],
                dtype=bool,
            ).reshape(self.n_markers)
            if not hit.any():
                missing.append(pat)
            keep |= hit
        if missing:
            raise LabelNotFoundError(self._not_found_message(missing))
        idx = np.flatnonzero(keep)
        return replace(
            self,
            labels=tuple(self.labels[i] for i in idx),
            points=self.points[:, idx, :],
        )

    def _not_found_message(self, missing: Sequence[str]) -> str:
        """One line naming the unmatched patterns and their closest labels."""
        by_short: dict[str, list[str]] = {}
        for lab in self.labels:
            by_short.setdefault(_short_name(lab), []).append(lab)
        parts = []
        for pat in missing:
            plain = pat.replace("*", "").replace("?", "")
            close = difflib.get_close_matches(pat, self.labels, n=3, cutoff=0.6)
            for short in difflib.get_close_matches(plain, list(by_short), n=3, cutoff=0.6):
                close.extend(lab for lab in by_short[short] if lab not in close)
            if plain != pat and plain:  # a glob: compare with label beginnings too
                heads: dict[str, list[str]] = {}
                for lab in self.labels:
                    for text in (lab, _short_name(lab)):
                        heads.setdefault(text[: len(plain)], []).append(lab)
                for head in difflib.get_close_matches(plain, list(heads), n=3, cutoff=0.6):
                    close.extend(lab for lab in heads[head] if lab not in close)
            if close:
                shown = ", ".join(f"'{printable(c)}'" for c in close[:3])
                parts.append(f"'{printable(pat)}' (closest: {shown})")
            else:
                parts.append(f"'{printable(pat)}' (no similar label)")
        word = "matches" if len(missing) == 1 else "match"
        where = f"'{printable(self.source)}'" if self.source else "the data"
        see = (f"; 'dualkin info {printable(self.source)}' lists them all" if self.source
               else "")
        return one_line(
            f"no marker label {word} {', '.join(parts)}; {where} has {self.n_markers} "
            f"markers: {_groups_text(self.labels)}{see}",
            limit=1000,
        )

    def frames(self, start: int | None = None, stop: int | None = None) -> MarkerData:
        """Keep frames ``start:stop`` (Python slice of the rows held here).

        Parameters
        ----------
        start, stop : int or None
            Row positions in this object (0 = its first frame, negative counts from
            the end), not the file's frame numbers (:meth:`rows_of_frames` converts
            those).

        Returns
        -------
        MarkerData
            Points of shape (stop - start, n, 3); ``first_frame`` is advanced by the
            rows skipped so that ``times`` stay the same.

        Examples
        --------
        >>> import numpy as np
        >>> md = MarkerData(["A"], np.zeros((10, 1, 3)), 10, "m", first_frame=5)
        >>> part = md.frames(2, 4)
        >>> part.n_frames, part.first_frame, part.times.tolist()
        (2, 7, [0.7, 0.8])
        """
        lo, hi, _ = slice(start, stop).indices(self.n_frames)
        hi = max(hi, lo)
        return replace(self, points=self.points[lo:hi], first_frame=self.first_frame + lo)

    # ------------------------------------------------------------------- units
    def to_units(self, units: str) -> MarkerData:
        """Express the points in ``units``.

        Parameters
        ----------
        units : str
            ``"mm"`` or ``"m"`` (or a spelling of them such as ``"millimeters"``).

        Returns
        -------
        MarkerData
            Points of shape (T, n, 3) scaled by 1000 or 1/1000 (``self`` if already
            in ``units``).

        Raises
        ------
        ValueError
            For other units.

        Examples
        --------
        >>> import numpy as np
        >>> md = MarkerData(["A"], np.full((1, 1, 3), 1500.0), rate=100, units="mm")
        >>> md.to_units("m").points[0, 0].tolist()
        [1.5, 1.5, 1.5]
        """
        target, factor = unit_factor(units)
        if factor != 1.0:
            raise ValueError(f"cannot convert to {units!r}; use 'mm' or 'm'")
        if target == self.units:
            return self
        scale = 1000.0 if target == "mm" else 1e-3
        return replace(self, points=self.points * scale, units=target)

    # -------------------------------------------------------------------- gaps
    def gap_counts(self) -> np.ndarray:
        """Number of frames in which each marker is missing (NaN).

        Returns
        -------
        ndarray of int64, shape (n,)
            One count per marker, in label order.

        Examples
        --------
        >>> import numpy as np
        >>> pts = np.zeros((5, 2, 3)); pts[1:4, 0] = np.nan
        >>> MarkerData(["A", "B"], pts, rate=100, units="mm").gap_counts()
        array([3, 0])
        """
        return np.isnan(self.points).any(axis=2).sum(axis=0).astype(np.int64)

    def summary(self) -> str:
        """Several lines describing the recording, for ``dualkin info``.

        Labels and the file name are shown with non-printable characters escaped
        (:func:`~dualkin.io.printable`).

        Returns
        -------
        str
            File, frames (``"T frames at R Hz"``, and the time they cover, T / R), rate, units
            and number of markers, the model outputs left out (if any), then the label
            groups (:func:`label_groups`), each headed by the pattern that selects it
            (``--segment 'L*'``; a comma-separated list for labels without a common
            prefix), with one line per marker: its number of missing frames and the
            percentage missing.

        Examples
        --------
        >>> import numpy as np
        >>> pts = np.zeros((4, 3, 3)); pts[1:3, 1] = np.nan
        >>> print(MarkerData(["LASI", "LPSI", "CLAV"], pts, 100, "mm",
        ...                  model_outputs=[("LKneeAngles", "angle")]).summary())
        file:     (in memory)
        frames:   4 frames at 100 Hz (0.04 s; first frame 0)
        rate:     100 Hz
        units:    mm
        markers:  3 (1 with gaps)
        outputs:  1 model output (angles) not used
          select a group with its pattern, or labels comma-separated ('LASI,RASI,SACR'):
          'L*' (prefix L; 2 markers):
            LASI  0 missing frames (0.0%)
            LPSI  2 missing frames (50.0%)
          'CLAV' (no common prefix; 1 marker):
            CLAV  0 missing frames (0.0%)
        """
        gaps = self.gap_counts()
        labels = [printable(lab) for lab in self.labels]
        width = max((len(lab) for lab in labels), default=0)
        digits = len(str(self.n_frames))
        word = "frame" if self.n_frames == 1 else "frames"
        lines = [
            f"file:     {printable(self.source) if self.source else '(in memory)'}",
            f"frames:   {self.n_frames} {word} at {self.rate:g} Hz "
            f"({self.n_frames / self.rate:.6g} s; first frame {self.first_frame})",
            f"rate:     {self.rate:g} Hz",
            f"units:    {self.units}",
            f"markers:  {self.n_markers} ({int((gaps > 0).sum())} with gaps)",
        ]
        if self.model_outputs:
            kinds: list[str] = []
            for _, kind in self.model_outputs:
                if kind not in kinds:
                    kinds.append(kind)
            k = len(self.model_outputs)
            lines.append(
                f"outputs:  {k} model output{'s' if k != 1 else ''} "
                f"({', '.join(kind + 's' for kind in kinds)}) not used"
            )
        subjects = sorted({lab.rsplit(":", 1)[0] for lab in self.labels if ":" in lab})
        if len(subjects) == 1 and all(":" in lab for lab in self.labels):
            lines.append(f"subject:  {printable(subjects[0])} (every label; "
                         f"'{printable(subjects[0])}:*' selects them all)")
        lines.append("  select a group with its pattern, or labels comma-separated "
                     "('LASI,RASI,SACR'):")
        index = {lab: i for i, lab in enumerate(self.labels)}
        for pattern, what, members in label_groups(self.labels):
            shown = printable(pattern)
            if what == "no common prefix" and len(shown) > 60:
                shown = ",".join(printable(m) for m in members[:2]) + ",…"
            k = len(members)
            lines.append(f"  '{shown}' ({what}; {k} marker{'s' if k != 1 else ''}):")
            for lab in members:
                i = index[lab]
                g = gaps[i]
                pct = 100.0 * g / self.n_frames if self.n_frames else 0.0
                lines.append(f"    {labels[i]:<{width}}  {g:>{digits}d} missing frames "
                             f"({pct:.1f}%)")
        return "\n".join(lines)
