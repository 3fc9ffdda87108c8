"""Text helpers shared by the data containers and the readers (private): units, messages,
printable labels."""

from __future__ import annotations

import os

__all__ = ["UNIT_ALIASES", "one_line", "printable", "unit_factor"]


#: Spellings of length units found in marker files, mapped to ``(canonical, factor)``:
#: multiplying a value by ``factor`` expresses it in ``canonical`` units.
UNIT_ALIASES: dict[str, tuple[str, float]] = {
    "mm": ("mm", 1.0),
    "millimeter": ("mm", 1.0),
    "millimeters": ("mm", 1.0),
    "millimetre": ("mm", 1.0),
    "millimetres": ("mm", 1.0),
    "m": ("m", 1.0),
    "meter": ("m", 1.0),
    "meters": ("m", 1.0),
    "metre": ("m", 1.0),
    "metres": ("m", 1.0),
    "cm": ("mm", 10.0),
    "centimeter": ("mm", 10.0),
    "centimeters": ("mm", 10.0),
    "centimetre": ("mm", 10.0),
    "centimetres": ("mm", 10.0),
}


def one_line(text: object, limit: int = 200) -> str:
    """Collapse whitespace (newlines included) of ``str(text)`` and cut it to ``limit`` chars.

    Parameters
    ----------
    text : object
        Anything; ``str(text)`` is used.
    limit : int
        Maximum length of the result.

    Returns
    -------
    str
        A single line.

    Examples
    --------
    >>> one_line("bad\\n  header:\\tline 3")
    'bad header: line 3'
    """
    raw = str(text)
    if len(raw) > 4 * limit + 16:  # never split a huge text (a 20 MB line) whole
        raw = raw[: 4 * limit + 16]
    s = " ".join(raw.split())
    return s if len(s) <= limit else s[: limit - 3] + "..."


def unit_factor(units: str) -> tuple[str, float]:
    """Normalise a unit spelling.

    Parameters
    ----------
    units : str
        E.g. ``"MM"``, ``"millimeters"``, ``"m"``, ``"cm"``.

    Returns
    -------
    canonical : str
        ``"mm"`` or ``"m"``.
    factor : float
        Multiply values by this to express them in ``canonical`` (10 for centimetres).

    Raises
    ------
    ValueError
        For a unit that is not a length in mm, cm or m.

    Examples
    --------
    >>> unit_factor(" Millimeters ")
    ('mm', 1.0)
    >>> unit_factor("cm")
    ('mm', 10.0)
    """
    key = str(units).strip().lower()
    try:
        return UNIT_ALIASES[key]
    except KeyError:
        raise ValueError(f"unknown length units {units!r}; expected 'mm' or 'm'") from None

def printable(text: object) -> str:
    r"""``str(text)`` with control and other non-printable characters escaped.

    Labels and file names come from files and may hold terminal escape sequences,
    newlines or undecodable bytes; this makes them safe to show on one line.  Tabs,
    newlines and other control characters become ``\t``, ``\n``, ``\x1b``…; bytes
    of a file name that are not valid in the file system encoding (kept by Python as
    lone surrogates) become ``\xNN``.  Printable text is returned unchanged.

    Parameters
    ----------
    text : object
        A label, a file name; ``str(text)`` (``os.fsdecode`` for ``bytes``) is used.

    Returns
    -------
    str
        Only printable characters.

    Examples
    --------
    >>> printable("RELB")
    'RELB'
    >>> printable("A\x1b[31mB\nC")
    'A\\x1b[31mB\\nC'
    >>> printable(b"caf\xe9.c3d")
    'caf\\xe9.c3d'
    """
    s = os.fsdecode(text) if isinstance(text, bytes) else str(text)
    if s.isprintable():
        return s
    out = []
    for ch in s:
        if ch.isprintable():
            out.append(ch)
        elif 0xDC80 <= ord(ch) <= 0xDCFF:  # an undecodable byte kept by surrogateescape
            out.append(f"\\x{ord(ch) - 0xDC00:02x}")
        else:
            out.append(ch.encode("unicode_escape", "backslashreplace").decode("ascii"))
    return "".join(out)


def summary_repr(obj: object) -> str:
    """A short ``repr`` of a frozen dataclass of per-frame arrays, summarised like numpy does.

    Arrays longer than a few items show their ends and shape
    (``array([0.1, 0.2, ..., 0.9], shape=(600,))``, or only shape and dtype when they have
    several axes); long strings and tuples are cut; other fields use their own ``repr``.

    Examples
    --------
    >>> from dataclasses import dataclass
    >>> import numpy as np
    >>> @dataclass(frozen=True)
    ... class Result:
    ...     angle: np.ndarray
    ...     point: np.ndarray
    ...     mode: str
    ...     __repr__ = summary_repr
    >>> Result(np.ones(600), np.zeros((600, 3)), "reference")
    Result(angle=array([1., 1., ..., 1., 1.], shape=(600,)),
           point=array(shape=(600, 3), dtype=float64), mode='reference')
    """
    from dataclasses import fields

    import numpy as np

    parts = []
    for f in fields(obj):  # type: ignore[arg-type]
        if not f.repr:
            continue
        v = getattr(obj, f.name)
        if isinstance(v, np.ndarray):
            if v.ndim == 1 and v.size > 6:
                body = np.array2string(v, threshold=4, edgeitems=2, precision=4,
                                       separator=", ")
                text = f"array({body}, shape={v.shape})"
            elif v.ndim > 1 and v.size > 6:
                text = f"array(shape={v.shape}, dtype={v.dtype})"
            else:
                text = np.array_repr(v, precision=4)
        elif isinstance(v, (tuple, list)) and len(v) > 6:
            text = f"<{type(v).__name__} of {len(v)} items>"
        else:
            text = repr(v)
            if len(text) > 200:
                text = text[:80] + " ... " + text[-20:]
        parts.append(f"{f.name}={text}")
    return f"{type(obj).__name__}({', '.join(parts)})"
