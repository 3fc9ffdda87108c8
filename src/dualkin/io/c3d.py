"""Reading marker trajectories from C3D files: a strict reader of dualkin's own, in numpy.

Why not a library: ezc3d 1.7 crashes (segfault), hangs or allocates gigabytes on
crafted or truncated files, refuses big-endian (MIPS) files and reads some files at
the wrong frame stride without a word; the ``c3d`` package reads the valid files
right but trusts every declared size.  This reader validates the 512-byte header and
the whole parameter section against the bytes present before it allocates anything
(every loop is bounded by the bytes, every pointer must move forward, every declared
size is checked), decides the frame count and the frame stride from what the file
size proves, and decodes the data block in one vectorised step (``np.frombuffer`` on
the validated slice).  See ``docs/file-formats.md``.

The layout, in short (16-bit words, byte order and float format set by the processor
type: 84 Intel little-endian IEEE, 85 DEC little-endian VAX floats, 86 MIPS
big-endian IEEE):

- header (block 1): byte 0 the parameter section's block, byte 1 ``0x50``; word 2 the
  number of points, word 3 the analog values per frame, words 4-5 the first and last
  frame, words 7-8 the point scale (float; negative: data stored as floats), word 9
  the data block, word 10 the analog samples per frame, words 11-12 the rate;
- parameter section: 4 bytes (byte 2 its number of blocks, byte 3 the processor type)
  then groups and parameters, each with a signed name length, a group id (negative for
  a group), the name, a 16-bit offset to the next item, and for a parameter its type
  (-1 char, 1 byte, 2 int16, 4 float), dimensions and values (first dimension fastest);
- data: per frame, for each point X, Y, Z and a fourth word (negative: invalid sample),
  then the analog values; int16 (times the scale) or floats.
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .._markers import MarkerData
from ..errors import DataFileError, DataWarning
from ._c3d_layout import _BLOCK, _layout
from ._common import (
    MAX_ABS_VALUE,
    PathLike,
    one_line,
    printable,
    read_bytes,
    show_path,
    unit_factor,
)

__all__ = ["MODEL_OUTPUT_KINDS", "read_c3d"]

_SIGNATURE = 0x50
_PROCESSORS = {84: "Intel", 85: "DEC", 86: "MIPS"}

#: POINT parameters that list model outputs (not markers), and the kind each names.
MODEL_OUTPUT_KINDS: dict[str, str] = {
    "ANGLES": "angle",
    "FORCES": "force",
    "MOMENTS": "moment",
    "POWERS": "power",
    "SCALARS": "scalar",
    "REACTIONS": "reaction",
}


def _dec_to_float(words: np.ndarray) -> np.ndarray:
    """VAX F-floats (as little-endian uint32 of the file's 4 bytes) -> float64, exactly.

    The first 16-bit word holds the sign (bit 15), the exponent (bits 14-7, bias 128)
    and the high fraction bits; the second the low 16 fraction bits; the value is
    ``(-1)**s * (0.5 + f / 2**24) * 2**(e - 128)``, 0 when e = 0 (NaN for the
    "reserved operand" s = 1, e = 0).
    """
    w = words.astype(np.uint32, copy=False)
    hi = w & 0xFFFF
    lo = w >> 16
    sign = (hi >> 15).astype(bool)
    exp = ((hi >> 7) & 0xFF).astype(np.int64)
    frac = (((hi & 0x7F) << 16) | lo).astype(np.float64)
    value = np.ldexp(0.5 + frac / 2.0**24, exp - 128)
    value = np.where(sign, -value, value)
    value = np.where(exp == 0, np.where(sign, np.nan, 0.0), value)
    return value


@dataclass(frozen=True)
class _Param:
    """One parameter: its type, dimensions and where its values lie in the file."""

    type: int
    dims: tuple[int, ...]
    offset: int
    count: int


class _Reader:
    """The validated structure of one C3D file held in memory (``buf``)."""

    def __init__(self, buf: bytes, path: PathLike) -> None:
        self.buf = buf
        self.size = len(buf)
        self.name = show_path(path)
        self.where = f"cannot read '{self.name}' as a C3D file"
        self.params: dict[str, _Param] = {}
        #: What was resolved while reading (said in one DataWarning at the end).
        self.notes: list[str] = []

    # ---------------------------------------------------------------- errors
    def fail(self, what: str) -> DataFileError:
        return DataFileError(one_line(f"{self.where}: {what}", limit=400))

    # ----------------------------------------------------------------- header
    def parse_header(self) -> None:
        buf = self.buf
        if self.size == 0:
            raise self.fail("the file is empty")
        if self.size < _BLOCK or buf[1] != _SIGNATURE:
            kind = "text" if b"\x00" not in buf[:_BLOCK] else "binary data"
            raise self.fail(
                f"no C3D header signature (it looks like {kind}, {self.size} bytes)"
            )
        block = buf[0]
        if block < 2:
            raise self.fail(f"the header puts the parameters in block {block} (must be >= 2)")
        self.param_offset = (block - 1) * _BLOCK
        if self.param_offset + 4 > self.size:
            raise self.fail(
                f"the file is truncated: its parameters should start at byte "
                f"{self.param_offset}, the file has {self.size} bytes"
            )
        proc = buf[self.param_offset + 3]
        if proc not in _PROCESSORS:
            raise self.fail(
                f"unknown processor type {proc} in the parameter section "
                "(expected 84 Intel, 85 DEC or 86 MIPS)"
            )
        self.processor = proc
        self.order = ">" if proc == 86 else "<"
        self.n_param_blocks = buf[self.param_offset + 2]
        words = np.frombuffer(buf, dtype=f"{self.order}u2", count=12)
        self.h_points = int(words[1])
        self.h_analog_total = int(words[2])
        self.h_first = int(words[3])
        self.h_last = int(words[4])
        self.h_data_block = int(words[8])
        self.h_analog_per_frame = int(words[9])
        self.h_scale = self.float_at(12)
        self.h_rate = self.float_at(20)

    def float_at(self, offset: int) -> float:
        return float(self.floats(offset, 1)[0])

    def floats(self, offset: int, count: int) -> np.ndarray:
        """``count`` floats of the file's format at ``offset`` (validated by the caller)."""
        if self.processor == 85:
            raw = np.frombuffer(self.buf, dtype="<u4", count=count, offset=offset)
            return _dec_to_float(raw)
        return np.frombuffer(self.buf, dtype=f"{self.order}f4", count=count,
                             offset=offset).astype(np.float64)

    # ------------------------------------------------------------- parameters
    def parse_parameters(self) -> None:
        """Walk the groups and parameters; every read is bounds-checked, pointers go forward.

        The chain is followed past the section's declared end (old writers put a wrong
        block count in the parameter header) as long as the bytes hold valid items,
        bounded by the data start; a parameter that does not change the numbers and whose
        declared size runs past its bounds keeps what fits.  Both are said in a
        :class:`~dualkin.errors.DataWarning`.
        """
        buf = self.buf
        start = self.param_offset
        declared_end = start + self.n_param_blocks * _BLOCK
        if self.n_param_blocks and declared_end > self.size:
            raise self.fail(
                f"the file is truncated: its parameter section should span "
                f"{self.n_param_blocks} blocks (to byte {declared_end}), the file has "
                f"{self.size} bytes"
            )
        data_offset = (self.h_data_block - 1) * _BLOCK
        if start + 4 < data_offset <= self.size and data_offset > declared_end:
            limit, limit_name = data_offset, f"the data start (byte {data_offset})"
        elif self.n_param_blocks:
            limit, limit_name = declared_end, f"the section's declared end (byte {declared_end})"
        else:
            limit, limit_name = self.size, f"the end of the file (byte {self.size})"
        soft_end = declared_end if self.n_param_blocks else limit
        groups: dict[int, str] = {}
        raw_params: list[tuple[int, str, _Param]] = []
        overflows: list[tuple[int, str, int, int, str]] = []
        malformed: list[tuple[int, str, str]] = []
        furthest = start + 4
        pos = start + 4
        while pos + 2 <= limit:
            beyond = pos >= soft_end  # past the declared end: stop at the first invalid item
            n_chars = int.from_bytes(buf[pos:pos + 1], "little", signed=True)
            group_id = int.from_bytes(buf[pos + 1:pos + 2], "little", signed=True)
            if n_chars == 0 or group_id == 0:
                break  # end of the parameter section
            name_len = abs(n_chars)
            body = pos + 2 + name_len
            if body + 2 > limit:
                if beyond:
                    break
                raise self.fail(f"the parameter section is cut inside an item at byte {pos} "
                                f"(by {limit_name})")
            name = bytes(buf[pos + 2:body]).decode("latin-1").strip().upper()
            step = int.from_bytes(buf[body:body + 2], self._endian, signed=True)
            next_pos = body + step if step else limit
            if step and next_pos <= pos:
                if beyond:
                    break
                raise self.fail(
                    f"the parameter section loops: the item '{printable(name)}' at byte "
                    f"{pos} points back to byte {next_pos}"
                )
            item_end = min(next_pos, limit)
            bound = (f"the next item (byte {next_pos})" if step and next_pos <= limit
                     else limit_name)
            p = body + 2
            if group_id < 0:
                groups.setdefault(-group_id, name)
                furthest = max(furthest, body + 2)
            else:
                ptype = int.from_bytes(buf[p:p + 1], "little", signed=True) \
                    if p + 1 <= item_end else 0
                ndims = buf[p + 1] if p + 2 <= item_end else 0
                flaw = ""
                if p + 2 > item_end or p + 2 + ndims > item_end:
                    flaw = f"is cut short (by {bound})"
                elif ptype not in (-1, 1, 2, 4):
                    flaw = f"has the unknown type {ptype}"
                if flaw:
                    if beyond:
                        break
                    malformed.append((group_id, name, f"parameter '{{}}' at byte {pos} {flaw}"))
                    if not step:
                        break
                    pos = next_pos
                    continue
                dims = tuple(buf[p + 2:p + 2 + ndims])
                count = math.prod(dims)
                data = p + 2 + ndims
                need = count * abs(ptype)
                if data + need > item_end:
                    if beyond:
                        break
                    fits = max(item_end - data, 0) // abs(ptype)
                    overflows.append((group_id, name, need, max(item_end - data, 0), bound))
                    count = fits
                furthest = max(furthest, data + count * abs(ptype))
                raw_params.append((group_id, name, _Param(ptype, dims, data, count)))
            if not step:
                break
            pos = next_pos
        for group_id, name, param in raw_params:
            group = groups.get(group_id)
            if group is not None:
                self.params.setdefault(f"{group}:{name}", param)
        self._check_overflows(overflows, groups)
        for group_id, name, flaw in malformed:  # the chain goes on past a damaged item
            key = f"{groups.get(group_id, '?')}:{name}"
            if _matters(key):
                raise self.fail(flaw.format(printable(key)))
            self.notes.append(f"{flaw.format(printable(key))}: it is skipped (it does not "
                              "change the numbers)")
        if self.n_param_blocks and furthest > declared_end:
            self.notes.append(
                f"its parameter section is declared as {self.n_param_blocks} blocks (to byte "
                f"{declared_end}) but its parameters run on to byte {furthest}; all of them "
                "are read (as ezc3d and the c3d package do)"
            )

    def _check_overflows(self, overflows: list[tuple[int, str, int, int, str]],
                         groups: dict[int, str]) -> None:
        """A parameter that sizes or labels the data must fit; any other keeps what fits."""
        for group_id, name, need, have, bound in overflows:
            group = groups.get(group_id, "?")
            key = f"{group}:{name}"
            if _matters(key):
                raise self.fail(
                    f"parameter '{printable(key)}' declares {need:,} bytes of values but only "
                    f"{have:,} bytes remain before {bound}"
                )
            self.notes.append(
                f"parameter '{printable(key)}' declares {need:,} bytes of values but only "
                f"{have:,} remain before {bound}; the {have:,} bytes that fit are kept (it "
                "does not change the numbers)"
            )

    @property
    def _endian(self) -> Literal["little", "big"]:
        return "big" if self.order == ">" else "little"

    # ---------------------------------------------------------- param values
    def numbers(self, key: str) -> np.ndarray | None:
        """The values of a numeric parameter as float64 (flat), None if absent or empty.

        int16 values are returned as read (signed); callers that expect counts take
        them modulo 2**16.
        """
        p = self.params.get(key)
        if p is None or p.count == 0 or p.type == -1:
            return None
        if p.type == 4:
            return self.floats(p.offset, p.count)
        if p.type == 2:
            return np.frombuffer(self.buf, dtype=f"{self.order}i2", count=p.count,
                                 offset=p.offset).astype(np.float64)
        return np.frombuffer(self.buf, dtype=np.int8, count=p.count,
                             offset=p.offset).astype(np.float64)

    def number(self, key: str) -> float | None:
        vals = self.numbers(key)
        return None if vals is None else float(vals[0])

    def count(self, key: str) -> int | None:
        """A non-negative count parameter (int16 read as unsigned; float truncated)."""
        p = self.params.get(key)
        value = self.number(key)
        if p is None or value is None or not math.isfinite(value):
            return None
        if p.type == 2:
            return int(value) % 65536
        return int(value) if value >= 0 else None

    def strings(self, key: str) -> list[str] | None:
        """A character parameter as a list of stripped strings (first dimension = width)."""
        p = self.params.get(key)
        if p is None or p.type != -1:
            return None
        raw = bytes(self.buf[p.offset:p.offset + p.count])
        if len(p.dims) <= 1:
            chunks = [raw]
        else:
            width = p.dims[0]
            chunks = [raw[i:i + width] for i in range(0, len(raw), width)] if width else []
        return [_decode(c) for c in chunks]


#: Parameters the values, the frame layout or the labels depend on (the others are
#: descriptive: a damaged one keeps what fits).
_NUMBER_PARAMS = frozenset({
    "POINT:USED", "POINT:SCALE", "POINT:RATE", "POINT:DATA_START", "POINT:FRAMES",
    "POINT:LONG_FRAMES", "POINT:UNITS", "ANALOG:USED", "ANALOG:RATE",
    "TRIAL:ACTUAL_START_FIELD", "TRIAL:ACTUAL_END_FIELD",
})


def _matters(key: str) -> bool:
    """Whether parameter ``key`` (``GROUP:NAME``) changes the numbers read."""
    group, _, name = key.partition(":")
    if key in _NUMBER_PARAMS:
        return True
    return group == "POINT" and (name.startswith("LABELS") or name in MODEL_OUTPUT_KINDS)


def _decode(raw: bytes) -> str:
    text = raw.rstrip(b" \x00")
    try:
        return text.decode("utf-8").strip()
    except UnicodeDecodeError:
        return text.decode("latin-1").strip()


def _labels(r: _Reader, n: int) -> list[str]:
    """POINT:LABELS, continued by LABELS2, LABELS3… (files with more than 255 points)."""
    labels = list(r.strings("POINT:LABELS") or [])
    k = 2
    while len(labels) < n and k < 1000:
        more = r.strings(f"POINT:LABELS{k}")
        if more is None:
            break
        labels.extend(more)
        k += 1
    labels = labels[:n]
    labels.extend("" for _ in range(n - len(labels)))  # unnamed -> "M0xx" in MarkerData
    return labels


def _short(label: str) -> str:
    return label.rsplit(":", 1)[-1].strip()


#: Point rates accepted (Hz): a rate outside is corrupt, not a recording.
_RATE_RANGE = (1e-3, 1e6)

#: Size of a human body's marker set (median bounding-box diagonal per frame, mm): what
#: tells a doll-sized or giant reading of int16 data from the right one.
_BODY_MM = (800.0, 2500.0)


def _rate(r: _Reader, n_frames: int) -> float:
    """The point rate: POINT:RATE and the header's, their disagreement resolved and said."""
    p_rate, h_rate = r.number("POINT:RATE"), r.h_rate
    lo, hi = _RATE_RANGE

    def usable(x: float | None) -> bool:
        return x is not None and math.isfinite(x) and lo <= x <= hi

    if usable(p_rate) and usable(h_rate):
        assert p_rate is not None
        if abs(p_rate - h_rate) <= 1e-4 * max(p_rate, h_rate):
            return p_rate
        a_rate, per = r.number("ANALOG:RATE"), r.h_analog_per_frame
        proven = [x for x in (p_rate, h_rate)
                  if a_rate is not None and per and math.isfinite(a_rate) and a_rate > 0
                  and abs(x * per - a_rate) <= 1e-3 * a_rate]
        if len(proven) == 1:
            rate = proven[0]
            why = f"ANALOG:RATE {a_rate:g} Hz at {per} analog samples per frame proves it"
        else:
            rate, why = p_rate, "the parameter, as the c3d package and ezc3d read it"
        other = h_rate if rate == p_rate else p_rate
        r.notes.append(
            f"the point rate: the header says {h_rate:g} Hz, POINT:RATE {p_rate:g} Hz; "
            f"reading {rate:g} Hz ({why}); the other would make the recording "
            f"{n_frames / other:.6g} s long instead of {n_frames / rate:.6g} s"
        )
        return rate
    if usable(p_rate):
        assert p_rate is not None
        return p_rate
    if usable(h_rate):
        if p_rate is not None:
            r.notes.append(f"POINT:RATE is {p_rate:g} Hz, not a usable rate; reading the "
                           f"header's {h_rate:g} Hz")
        return h_rate
    said = (f"POINT:RATE {p_rate:g} Hz, the header {h_rate:g} Hz" if p_rate is not None
            else f"the header says {h_rate:g} Hz")
    return _no_rate(r, said)


def _no_rate(r: _Reader, said: str) -> float:
    lo, hi = _RATE_RANGE
    raise r.fail(f"no usable point rate ({said}; a rate must lie in {lo:g} to {hi:g} Hz)")


def _int_scale(r: _Reader, ints: np.ndarray, invalid: np.ndarray, units: str) -> float:
    """The scale of int16 coordinates: POINT:SCALE and the header's scale, a disagreement
    resolved by which one makes a body-sized marker set (else POINT:SCALE) and said."""
    p_scale, h_scale = r.number("POINT:SCALE"), r.h_scale
    cands = [(s, src) for s, src in ((p_scale, "POINT:SCALE"), (h_scale, "the header"))
             if s is not None and math.isfinite(s) and s > 0]
    if not cands:
        shown = p_scale if p_scale is not None and p_scale > 0 else h_scale
        raise r.fail(f"the point scale is {shown:g} (int16 data need a positive scale)")
    (scale, src) = cands[0]
    if len(cands) == 1 or abs(cands[0][0] - cands[1][0]) <= 1e-6 * cands[0][0]:
        return float(scale)
    size = _marker_set_size(ints, invalid) * (1000.0 if units == "m" else 1.0)
    lo, hi = _BODY_MM
    sizes = [size * s for s, _ in cands]
    body = [lo <= x <= hi for x in sizes]
    k = 1 if body[1] and not body[0] else 0
    scale, src = cands[k]
    other, other_src = cands[1 - k]
    ratio = other / scale
    change = f"{ratio:.3g}× larger" if ratio > 1 else f"{1 / ratio:.3g}× smaller"
    if body[k] != body[1 - k]:
        why = (f"which makes the marker set {sizes[k] / 1000:.3g} m across, a body's size; "
               f"{other_src}'s would make it {sizes[1 - k] / 1000:.3g} m")
    else:
        why = ("as the c3d package and ezc3d read it; the size of the marker set does not "
               f"tell them apart ({sizes[0] / 1000:.3g} or {sizes[1] / 1000:.3g} m across)")
    r.notes.append(
        f"the point scale of its int16 data: the header says {h_scale:g}, POINT:SCALE "
        f"{p_scale:g}; reading with {src}'s ({why}); {other_src}'s would make every "
        f"coordinate {change}"
    )
    return float(scale)


def _guess_units(r: _Reader, unit_text: str, points: np.ndarray, invalid: np.ndarray) -> str:
    """Units that POINT:UNITS does not name: mm or m, as the size of the marker set says
    (a body is 0.8-2.5 m across); an error when the size fits neither."""
    with np.errstate(invalid="ignore"):
        size = _marker_set_size(np.nan_to_num(points, nan=0.0, posinf=0.0, neginf=0.0),
                                invalid | ~np.isfinite(points).all(axis=2))
    lo, hi = _BODY_MM
    for units, factor in (("mm", 1.0), ("m", 1000.0)):
        if lo <= size * factor <= hi:
            r.notes.append(
                f"unknown length units '{printable(unit_text)}' in POINT:UNITS; reading "
                f"{units}, as the marker set is {size:.3g} units across (a body's size in "
                f"{'millimetres' if units == 'mm' else 'metres'})"
            )
            return units
    raise r.fail(
        f"unknown length units '{printable(unit_text)}' in POINT:UNITS; expected 'mm' or "
        f"'m' (the marker set, {size:.3g} units across, does not tell which)"
    )


def _marker_set_size(ints: np.ndarray, invalid: np.ndarray) -> float:
    """Median over frames (with >= 3 valid markers) of the bounding-box diagonal, in the
    stored integer units; 0 if no frame has 3 valid markers."""
    x = ints.astype(np.float64)
    valid = ~invalid
    lo = np.where(valid[..., None], x, np.inf).min(axis=1)
    hi = np.where(valid[..., None], x, -np.inf).max(axis=1)
    ok = valid.sum(axis=1) >= 3
    if not ok.any():
        return 0.0
    return float(np.median(np.linalg.norm((hi - lo)[ok], axis=1)))


def read_c3d(path: PathLike, *, strict: bool = False) -> MarkerData:
    """Read the marker trajectories (POINT data) of a C3D file.

    dualkin's own strict reader (numpy only): Intel, DEC (VAX floats) and MIPS
    (big-endian) files, int16 or float storage.  Header and parameters are validated
    against the file size before anything is allocated; when the header, the
    parameters and the file size disagree on the frame count or the frame stride (the
    analog values stored between frames), the reading that the bytes prove is used;
    where the bytes cannot prove it (the point scale of int16 data, the rate), the
    plausible reading is taken.  Every such choice is said in a
    :class:`~dualkin.errors.DataWarning` naming the reading taken and the other one
    (``docs/file-formats.md`` lists them all).  A recording that holds fewer frames than
    it announces (an interrupted export) is read up to its last complete frame, with a
    DataWarning ("N of M announced frames are present"), unless ``strict``.  Samples
    that the file marks invalid (negative fourth word, the "residual") and non-finite
    coordinates are gaps (NaN).  Points listed by POINT:ANGLES, FORCES, MOMENTS, POWERS,
    SCALARS or REACTIONS are model outputs (joint angles, moments…), not markers: they
    are left out of ``points`` and listed in ``model_outputs``.  Analog data are not read.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.c3d`` file (any file name the operating system accepts).
    strict : bool, default False
        Refuse a file that holds fewer frames than its header and parameters announce,
        instead of reading its complete frames.

    Returns
    -------
    MarkerData
        ``points`` of shape (T, n, 3) for the ``n`` markers, in the file's units
        (POINT:UNITS, ``"mm"`` if the file does not say); ``rate`` from POINT:RATE (else
        the header); ``first_frame`` the header's first frame minus one; labels from
        POINT:LABELS (and LABELS2…); ``model_outputs`` the (label, kind) pairs left out.

    Raises
    ------
    DataFileError
        Missing or non-regular file; not a C3D (no signature); an unknown processor
        type; a parameter section that is cut short or loops; a parameter the numbers
        depend on (the POINT counts, scale, rate, labels; ANALOG:USED and RATE) that
        declares more than the bytes present; data that start past the end of the file; a
        truncated file with ``strict`` or no complete frame (the message says how many
        frames are complete);
        no markers; no usable rate; units that are not a known length unit and that the
        size of the marker set does not settle; a coordinate beyond ±1e9 (corrupt data).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from dualkin.io import MarkerData, write_c3d
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "trial.c3d"
    >>> write_c3d(path, MarkerData(["LASI", "RASI", "SACR"], np.ones((4, 3, 3)), 200, "mm"))
    >>> md = read_c3d(path)
    >>> md.labels, md.rate, md.points.shape
    (('LASI', 'RASI', 'SACR'), 200.0, (4, 3, 3))
    """
    buf = read_bytes(path)
    r = _Reader(buf, path)
    r.parse_header()
    r.parse_parameters()
    lay = _layout(r, strict)
    rate = _rate(r, lay.n_frames)

    unit_values = r.strings("POINT:UNITS")
    unit_text = unit_values[0] if unit_values else ""
    try:
        units, factor = unit_factor(unit_text or "mm")
        known = True
    except ValueError:  # decided by the size of the marker set, below
        units, factor, known = "mm", 1.0, False

    n, n_frames = lay.n_points, lay.n_frames
    labels = _labels(r, n)
    outputs: dict[str, str] = {}
    for key, kind in MODEL_OUTPUT_KINDS.items():
        for lab in r.strings(f"POINT:{key}") or []:
            if lab:
                outputs.setdefault(lab, kind)
                outputs.setdefault(_short(lab), kind)
    kinds = [outputs.get(lab.strip(), outputs.get(_short(lab))) if lab.strip() else None
             for lab in labels]
    keep = np.array([k is None for k in kinds], dtype=bool)
    model_outputs = tuple((lab.strip(), k) for lab, k in zip(labels, kinds, strict=True)
                          if k is not None)
    if not keep.any():
        raise r.fail(
            f"it holds no marker trajectories (its {n} points are all model outputs)"
        )
    per_frame = lay.stride // lay.word
    count = n_frames * per_frame
    if lay.word == 4:
        if r.processor == 85:
            raw = np.frombuffer(buf, dtype="<u4", count=count, offset=lay.data_offset)
            block = _dec_to_float(raw.reshape(n_frames, per_frame)[:, : 4 * n])
        else:
            raw = np.frombuffer(buf, dtype=f"{r.order}f4", count=count, offset=lay.data_offset)
            block = raw.reshape(n_frames, per_frame)[:, : 4 * n].astype(np.float64)
        block = block.reshape(n_frames, n, 4)
        points = block[..., :3]
        with np.errstate(invalid="ignore"):
            invalid = ~(block[..., 3] > -1.0)  # the fourth word, cast to int, is < 0 (or NaN)
    else:
        raw = np.frombuffer(buf, dtype=f"{r.order}i2", count=count, offset=lay.data_offset)
        block16 = raw.reshape(n_frames, per_frame)[:, : 4 * n].reshape(n_frames, n, 4)
        invalid = block16[..., 3] < 0
        scale = _int_scale(r, block16[:, keep, :3], invalid[:, keep], units)
        points = block16[..., :3] * scale
    invalid |= np.isnan(points).any(axis=2)  # (infinite values are refused below)
    points = np.array(points, dtype=np.float64)  # own, writable copy
    points[invalid] = np.nan

    points = points[:, keep]
    if not known:
        units = _guess_units(r, unit_text, points, invalid[:, keep])
    marker_labels = tuple(lab for lab, k in zip(labels, keep, strict=True) if k)
    with np.errstate(invalid="ignore"):
        huge = np.abs(points) > MAX_ABS_VALUE  # NaN compares False
    if huge.any():
        t, m, c = np.unravel_index(int(np.argmax(huge.ravel())), huge.shape)
        raise r.fail(
            f"frame {t + 1} of marker '{printable(marker_labels[m])}' holds the coordinate "
            f"{float(points[t, m, c]):g}; values beyond ±{MAX_ABS_VALUE:g} are refused "
            "as corrupt"
        )
    if factor != 1.0:
        points *= factor
    for note in r.notes:
        warnings.warn(f"'{r.name}': {note}", DataWarning, stacklevel=2)

    return MarkerData(
        labels=marker_labels,
        points=points,
        rate=rate,
        units=units,
        first_frame=max(r.h_first - 1, 0),
        source=os.fsdecode(path),
        model_outputs=model_outputs,
    )
