"""How a C3D file's frames lie in its data section (private to :mod:`dualkin.io.c3d`).

The header and the parameters each declare the data start, the number of points, the
storage (int16 or float), the analog values stored between frames and the frame count;
:func:`_layout` tries every combination they declare, the file's own declaration first,
and takes the one the file size proves.  Each declaration the bytes overrule is added to
the reader's ``notes`` (said as a DataWarning by :func:`~dualkin.io.read_c3d`).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .c3d import _Reader

_BLOCK = 512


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


def _layout(r: _Reader, strict: bool = False) -> _Layout:
    """Choose data start, points, storage, analog values per frame and frame count.

    Every candidate that the header or the parameters declare is tried, the file's own
    declaration first; the first combination whose frames fill the data section up to
    less than one block of padding is the one the bytes prove.  A declaration that the
    bytes overrule is said in ``r.notes``.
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
    if (a_rate is not None and p_rate and math.isfinite(p_rate) and math.isfinite(a_rate)
            and a_rate > 0 and math.isfinite(a_rate / p_rate)):
        ratio = round(a_rate / p_rate)
    declared_analog = _unique([
        r.h_analog_total,
        None if a_used is None else a_used * r.h_analog_per_frame,
        None if a_used is None or ratio is None else a_used * ratio,
    ])
    analog = _unique([*declared_analog, 0])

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
                        _note_layout(r, lay, used, scale)
                        return lay

    # no reading fills the file: truncated, or bytes after the last frame
    primary = candidates[0] if candidates else None
    if primary is None or primary.n_frames <= 0:
        raise r.fail("it holds no frames")
    avail = r.size - primary.data_offset
    need = primary.n_frames * primary.stride
    if need > avail:
        return _incomplete(r, primary, candidates, frames, declared_analog, strict)
    tail = np.frombuffer(r.buf, dtype=np.uint8, offset=primary.data_offset + need)
    if tail.any():
        r.notes.append(
            f"{avail - need:,} bytes after the last of its {primary.n_frames} frames are "
            "ignored"
        )
    _note_layout(r, primary, used, scale)
    return primary


def _incomplete(r: _Reader, primary: _Layout, candidates: list[_Layout],
                frames: list[tuple[int, str]], declared_analog: list[int],
                strict: bool) -> _Layout:
    """Every declared frame count is more than the data hold (an interrupted export): the
    complete frames are read (all-zero frames at the end are block padding), with a note;
    refused when ``strict`` or when the frame size itself is not settled."""
    avail = r.size - primary.data_offset
    need = primary.n_frames * primary.stride
    complete = avail // primary.stride
    announced = sorted({n for n, _ in frames}, reverse=True)
    said = ", ".join(f"{src} {n}" for n, src in frames) or f"{primary.n_frames}"
    refuse = (f"the file is truncated: {primary.frames_source} announces "
              f"{primary.n_frames} frames, only {complete} are complete "
              f"({avail:,} of {need:,} data bytes present)")
    if complete == 0:
        raise r.fail(refuse)
    sizes = _unique(
        [c.stride for c in candidates if c.data_offset == primary.data_offset
         and (c.analog_total in declared_analog or not declared_analog)]
    )
    if len(sizes) > 1:
        raise r.fail(
            f"{refuse}, and the frame size is not settled ({' or '.join(map(str, sizes))} "
            "bytes, as the header and the parameters disagree)"
        )
    lay = _drop_padding(r, replace(primary, n_frames=complete))
    if strict:
        raise r.fail(
            f"the file is truncated: {primary.frames_source} announces {primary.n_frames} "
            f"frames, only {lay.n_frames} are complete ({avail:,} of {need:,} data bytes "
            "present; strict reading)"
        )
    partial = avail - complete * primary.stride
    cut = (f"; the file ends {partial:,} bytes into frame {complete + 1}"
           if partial and np.frombuffer(r.buf, dtype=np.uint8,
                                        offset=r.size - partial).any() else "")
    r.notes.append(
        f"{lay.n_frames} of {announced[0]} announced frames are present ({said}); the "
        f"complete frames are read{cut} (an interrupted recording? strict=True or --strict "
        "refuses it)"
    )
    return lay


def _note_layout(r: _Reader, lay: _Layout, used: int | None, scale: float | None) -> None:
    """Say each declaration about the frame layout that the bytes overruled."""
    ds = r.count("POINT:DATA_START")
    block = lay.data_offset // _BLOCK + 1
    if ds is not None and ds != r.h_data_block:
        wrong = "POINT:DATA_START" if block == r.h_data_block else "the header"
        r.notes.append(
            f"the data start: the header says block {r.h_data_block}, POINT:DATA_START "
            f"{ds}; the data are read from block {block}, where the bytes fit ({wrong} "
            "is wrong)"
        )
    if used is not None and used != r.h_points:
        r.notes.append(
            f"the point count: the header says {r.h_points}, POINT:USED {used}; the file "
            f"size proves {lay.n_points}"
        )
    kinds = {4: "float", 2: "int16"}
    h_word = 4 if r.h_scale < 0 else 2
    if scale is not None and math.isfinite(scale) and (4 if scale < 0 else 2) != h_word:
        r.notes.append(
            f"the storage: the header's scale ({r.h_scale:g}) says {kinds[h_word]}, "
            f"POINT:SCALE ({scale:g}) {kinds[4 if scale < 0 else 2]}; the file size proves "
            f"{kinds[lay.word]}"
        )
    if lay.analog_total != r.h_analog_total:
        r.notes.append(
            f"the analog values between frames: the header says {r.h_analog_total} per "
            f"frame; the file size proves {lay.analog_total}"
        )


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
    """A note when the frame count read differs from what the file declares."""
    declared = [f"{src} says {n}" for n, src in frames if n != lay.n_frames]
    if lay.frames_source == "the file size" and not declared:
        declared = [f"the header's first frame is {r.h_first}, its last {r.h_last}"]
    if declared:
        agree = (f"{lay.frames_source} and the data size agree on"
                 if lay.frames_source != "the file size" else "the data size holds")
        r.notes.append(
            f"the frame counts disagree ({', '.join(declared)}); reading "
            f"{lay.n_frames} frames, the count {agree}"
        )
