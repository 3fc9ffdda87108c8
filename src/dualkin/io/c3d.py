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
from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from .._markers import MarkerData
from ..errors import DataFileError, DataWarning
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

_BLOCK = 512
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
        """Walk the groups and parameters; every read is bounds-checked, pointers go forward."""
        buf = self.buf
        start = self.param_offset
        declared_end = start + self.n_param_blocks * _BLOCK
        if self.n_param_blocks and declared_end > self.size:
            raise self.fail(
                f"the file is truncated: its parameter section should span "
                f"{self.n_param_blocks} blocks (to byte {declared_end}), the file has "
                f"{self.size} bytes"
            )
        end = declared_end if self.n_param_blocks else self.size
        groups: dict[int, str] = {}
        raw_params: list[tuple[int, str, _Param]] = []
        pos = start + 4
        while pos + 2 <= end:
            n_chars = int.from_bytes(buf[pos:pos + 1], "little", signed=True)
            group_id = int.from_bytes(buf[pos + 1:pos + 2], "little", signed=True)
            if n_chars == 0 or group_id == 0:
                break  # end of the parameter section
            name_len = abs(n_chars)
            body = pos + 2 + name_len
            if body + 2 > end:
                raise self.fail(f"the parameter section is cut inside an item at byte {pos}")
            name = bytes(buf[pos + 2:body]).decode("latin-1").strip().upper()
            step = int.from_bytes(buf[body:body + 2], self._endian, signed=True)
            next_pos = body + step if step else end
            if step and next_pos <= pos:
                raise self.fail(
                    f"the parameter section loops: the item '{printable(name)}' at byte "
                    f"{pos} points back to byte {next_pos}"
                )
            item_end = min(next_pos, end)
            p = body + 2
            if group_id < 0:
                groups.setdefault(-group_id, name)
            else:
                if p + 2 > item_end:
                    raise self.fail(
                        f"parameter '{printable(name)}' at byte {pos} is cut short"
                    )
                ptype = int.from_bytes(buf[p:p + 1], "little", signed=True)
                ndims = buf[p + 1]
                if ptype not in (-1, 1, 2, 4):
                    raise self.fail(
                        f"parameter '{printable(name)}' at byte {pos} has the unknown "
                        f"type {ptype}"
                    )
                if p + 2 + ndims > item_end:
                    raise self.fail(
                        f"parameter '{printable(name)}' at byte {pos} is cut short"
                    )
                dims = tuple(buf[p + 2:p + 2 + ndims])
                count = math.prod(dims)
                data = p + 2 + ndims
                need = count * abs(ptype)
                if data + need > item_end:
                    shown = "x".join(str(d) for d in dims)
                    raise self.fail(
                        f"parameter '{printable(name)}' at byte {pos} declares {shown} "
                        f"values ({need:,} bytes) but only {max(item_end - data, 0):,} "
                        "bytes remain before the next item"
                    )
                raw_params.append((group_id, name, _Param(ptype, dims, data, count)))
            if not step:
                break
            pos = next_pos
        for group_id, name, param in raw_params:
            group = groups.get(group_id)
            if group is not None:
                self.params.setdefault(f"{group}:{name}", param)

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


def _decode(raw: bytes) -> str:
    text = raw.rstrip(b" \x00")
    try:
        return text.decode("utf-8").strip()
    except UnicodeDecodeError:
        return text.decode("latin-1").strip()


def _unique(values: Iterable[int | None]) -> list[int]:
    out: list[int] = []
    for v in values:
        if v is not None and v not in out:
            out.append(v)
    return out


@dataclass(frozen=True)
class _Layout:
    data_offset: int
    n_points: int
    word: int  # 4 (float storage) or 2 (int16)
    analog_total: int
    n_frames: int
    frames_source: str

    @property
    def stride(self) -> int:
        return self.word * (4 * self.n_points + self.analog_total)


def _layout(r: _Reader) -> _Layout:
    """Choose data start, points, storage, analog values per frame and frame count.

    Every candidate that the header or the parameters declare is tried, the file's own
    declaration first; the first combination whose frames fill the data section up to
    less than one block of padding is the one the bytes prove.
    """
    where_blocks = []
    for block in (r.h_data_block, r.count("POINT:DATA_START")):
        if block is not None and block >= 2:
            where_blocks.append(block)
    blocks = _unique(where_blocks)
    if not blocks:
        raise r.fail(f"the header puts the data in block {r.h_data_block} (must be >= 2)")
    after = [b for b in blocks if (b - 1) * _BLOCK >= r.param_offset + 4]
    if not after:
        raise r.fail(f"the data block {blocks[0]} lies before the parameter section")
    offsets = [(b - 1) * _BLOCK for b in after]
    if all(off > r.size for off in offsets):
        raise r.fail(
            f"the file is truncated: its data should start at byte {offsets[0]} "
            f"(block {blocks[0]}), the file has {r.size} bytes"
        )

    used = r.count("POINT:USED")
    points = _unique([used, r.h_points]) if used is not None else [r.h_points]
    if not any(points):
        raise r.fail("it holds no marker trajectories (POINT:USED = 0)")

    scale = r.number("POINT:SCALE")
    scales = [s for s in (scale, r.h_scale) if s is not None and math.isfinite(s)]
    words = _unique([4 if s < 0 else 2 for s in scales]) or [4]

    a_used = r.count("ANALOG:USED")
    p_rate = r.number("POINT:RATE") or r.h_rate
    a_rate = r.number("ANALOG:RATE")
    ratio = None
    if a_rate is not None and p_rate and math.isfinite(a_rate / p_rate) and a_rate > 0:
        ratio = round(a_rate / p_rate)
    analog = _unique([
        r.h_analog_total,
        None if a_used is None else a_used * r.h_analog_per_frame,
        None if a_used is None or ratio is None else a_used * ratio,
        0,
    ])

    frames: list[tuple[int, str]] = []
    header_count = r.h_last - r.h_first + 1 if r.h_last >= r.h_first else None
    saturated = r.h_last == 65535 or header_count is None
    if header_count is not None:
        frames.append((header_count, "the header"))
    for key in ("POINT:FRAMES", "POINT:LONG_FRAMES"):
        n = r.count(key)
        if n:
            frames.append((n, key))
    start_words = r.numbers("TRIAL:ACTUAL_START_FIELD")
    end_words = r.numbers("TRIAL:ACTUAL_END_FIELD")
    if (start_words is not None and end_words is not None and len(start_words) >= 2
            and len(end_words) >= 2 and r.params["TRIAL:ACTUAL_END_FIELD"].type == 2):
        first = int(start_words[0]) % 65536 + 65536 * (int(start_words[1]) % 65536)
        last = int(end_words[0]) % 65536 + 65536 * (int(end_words[1]) % 65536)
        if last >= first:
            frames.append((last - first + 1, "TRIAL:ACTUAL_END_FIELD"))
    frames = [(n, src) for n, src in frames if n > 0]
    if not frames and not saturated:
        raise r.fail(
            f"it holds no frames (the header's first frame is {r.h_first}, last {r.h_last})"
        )

    candidates = []
    for off in offsets:
        if off > r.size:
            continue
        avail = r.size - off
        for n_points in points:
            if n_points == 0:
                continue
            for word in words:
                for analog_total in analog:
                    stride = word * (4 * n_points + analog_total)
                    options = list(frames)
                    if saturated:  # 16-bit frame counts overflow in long recordings
                        options.append((avail // stride, "the file size"))
                    fitting: list[_Layout] = []
                    for n, src in options:
                        lay = _Layout(off, n_points, word, analog_total, n, src)
                        candidates.append(lay)
                        if n > 0 and 0 <= avail - n * stride < _BLOCK:
                            fitting.append(lay)
                    if fitting:
                        lay = _pick(r, fitting)
                        _warn_choice(r, lay, frames, header_count)
                        return lay

    # no reading fills the file: truncated, or bytes after the last frame
    primary = candidates[0] if candidates else None
    if primary is None or primary.n_frames <= 0:
        raise r.fail("it holds no frames")
    avail = r.size - primary.data_offset
    need = primary.n_frames * primary.stride
    if need > avail:
        complete = avail // primary.stride
        raise r.fail(
            f"the file is truncated: {primary.frames_source} announces "
            f"{primary.n_frames} frames, only {complete} are complete "
            f"({avail:,} of {need:,} data bytes present)"
        )
    warnings.warn(
        f"'{r.name}': {avail - need:,} bytes after the last of its "
        f"{primary.n_frames} frames are ignored",
        DataWarning,
        stacklevel=4,
    )
    return primary


def _pick(r: _Reader, fitting: list[_Layout]) -> _Layout:
    """Among frame counts that all fit the data (small frames: several fit in the padding of
    the last block), the smallest that holds every frame that is not all zero bytes."""
    if len(fitting) == 1 and fitting[0].frames_source != "the file size":
        return fitting[0]
    longest = max(fitting, key=lambda lay: lay.n_frames)
    needed = _drop_padding(r, longest).n_frames
    enough = [lay for lay in fitting if lay.n_frames >= needed]
    best = min(enough, key=lambda lay: lay.n_frames)
    if best.frames_source == "the file size":
        best = replace(best, n_frames=needed)
    return best


def _drop_padding(r: _Reader, lay: _Layout) -> _Layout:
    """A count taken from the size alone may include the zero padding of the last block."""
    frames_bytes = np.frombuffer(r.buf, dtype=np.uint8, count=lay.n_frames * lay.stride,
                                 offset=lay.data_offset).reshape(lay.n_frames, lay.stride)
    nonzero = np.flatnonzero(frames_bytes.any(axis=1))
    if not nonzero.size:
        raise r.fail("it holds no frames (the data section is all zeros)")
    return replace(lay, n_frames=int(nonzero[-1]) + 1)


def _warn_choice(r: _Reader, lay: _Layout, frames: list[tuple[int, str]],
                 header_count: int | None) -> None:
    """A DataWarning when the frame count read differs from what the file declares."""
    declared = [f"{src} says {n}" for n, src in frames if n != lay.n_frames]
    if lay.frames_source == "the file size" and not declared:
        declared = [f"the header's first frame is {r.h_first}, its last {r.h_last}"]
    if declared:
        agree = (f"{lay.frames_source} and the data size agree on"
                 if lay.frames_source != "the file size" else "the data size holds")
        warnings.warn(
            f"'{r.name}': the frame counts disagree ({', '.join(declared)}); reading "
            f"{lay.n_frames} frames, the count {agree}",
            DataWarning,
            stacklevel=5,
        )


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


def read_c3d(path: PathLike) -> MarkerData:
    """Read the marker trajectories (POINT data) of a C3D file.

    dualkin's own strict reader (numpy only): Intel, DEC (VAX floats) and MIPS
    (big-endian) files, int16 or float storage.  Header and parameters are validated
    against the file size before anything is allocated; when the header, the
    parameters and the file size disagree on the frame count or the frame stride (the
    analog values stored between frames), the reading that the bytes prove is used, with
    a :class:`~dualkin.errors.DataWarning` if a declared frame count was not.  Samples
    that the file marks invalid (negative fourth word, the "residual") and non-finite
    coordinates are gaps (NaN).  Points listed by POINT:ANGLES, FORCES, MOMENTS, POWERS,
    SCALARS or REACTIONS are model outputs (joint angles, moments…), not markers: they
    are left out of ``points`` and listed in ``model_outputs``.  Analog data are not read.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.c3d`` file (any file name the operating system accepts).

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
        type; a parameter section that is cut short, loops, or declares more values than
        the bytes present; data that start past the end of the file; a truncated file
        (the message says how many frames are complete); no markers; an unusable rate or
        units; a coordinate beyond ±1e9 (corrupt data).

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
    lay = _layout(r)

    rate = r.number("POINT:RATE")
    if rate is None or not (math.isfinite(rate) and rate > 0):
        rate = r.h_rate
    if not (math.isfinite(rate) and rate > 0):
        raise r.fail(f"the point rate is {rate:g} Hz")

    unit_values = r.strings("POINT:UNITS")
    unit_text = unit_values[0] if unit_values else ""
    try:
        units, factor = unit_factor(unit_text or "mm")
    except ValueError:
        raise r.fail(
            f"unknown length units '{printable(unit_text)}' in POINT:UNITS; "
            "expected 'mm' or 'm'"
        ) from None

    n, n_frames = lay.n_points, lay.n_frames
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
        scale = r.number("POINT:SCALE")
        if scale is None or not math.isfinite(scale) or scale < 0:
            scale = r.h_scale
        if not (math.isfinite(scale) and scale > 0):
            raise r.fail(f"the point scale is {scale:g} (int16 data need a positive scale)")
        raw = np.frombuffer(buf, dtype=f"{r.order}i2", count=count, offset=lay.data_offset)
        block16 = raw.reshape(n_frames, per_frame)[:, : 4 * n].reshape(n_frames, n, 4)
        points = block16[..., :3] * abs(scale)
        invalid = block16[..., 3] < 0
    invalid |= np.isnan(points).any(axis=2)  # (infinite values are refused below)
    points = np.array(points, dtype=np.float64)  # own, writable copy
    points[invalid] = np.nan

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
    points = points[:, keep]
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

    return MarkerData(
        labels=marker_labels,
        points=points,
        rate=rate,
        units=units,
        first_frame=max(r.h_first - 1, 0),
        source=os.fsdecode(path),
        model_outputs=model_outputs,
    )
