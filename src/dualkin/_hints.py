"""Messages that name parameters, in the library's words or in another caller's (the CLI's).

A message of an error or a warning that tells the user to change a parameter ("give
``robust=True``", "``rotation_sigma`` is in radians") is a :class:`Hinted` string: its text
is the library's (keywords as in a Python call), and it carries the parameters it names as
:class:`Hint` records, so that a caller that spells them differently (the command line:
``--robust``, ``--rotation-sigma`` in degrees) writes the same message in its own words with
:meth:`Hinted.spell`, with no rewriting of the text.

Examples
--------
>>> m = Hinted("look for outliers (", Hint("robust", "robust=True", value=True), ")")
>>> str(m)
'look for outliers (robust=True)'
>>> m.spell(lambda h: "--" + h.param)
'look for outliers (--robust)'
>>> (Hinted("calibrate: ") + m).spell(lambda h: "--" + h.param)
'calibrate: look for outliers (--robust)'
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

__all__ = ["Hint", "Hinted", "spelled"]


@dataclass(frozen=True)
class Hint:
    """A parameter named in a message.

    Attributes
    ----------
    param : str
        The keyword of the library call it refers to (``"robust"``, ``"rotation_sigma"``,
        ``"time_unit"``; ``"robot"``/``"camera"`` for the pose arguments).
    text : str
        How the library's message writes it (``"robust=True"``).
    value : object
        A suggested value, or None.
    unit : str or None
        The unit the library takes the parameter in (``"rad"``, ``"s"``), when the message
        is about it.
    form : str
        What the words say: ``"assign"`` (give this value), ``"name"`` (the parameter),
        ``"unit"`` (the parameter is in ``unit``), ``"inverted"`` (the poses of ``param``
        inverted; ``param`` ``"poses"``: robot and camera both), ``"conventions"`` (the
        pose conventions and the setup).
    """

    param: str
    text: str
    value: Any = None
    unit: str | None = None
    form: str = "assign"


class Hinted(str):
    """Text in the library's words that knows which of its words name parameters.

    Built from pieces: plain strings, :class:`Hint` records and other Hinted strings; it
    is the plain text of the library (a ``str``), and :meth:`spell` writes it again with
    each hint in another caller's words.  Joining with ``+`` or :meth:`join_all` keeps
    the hints.
    """

    template: str
    hints: tuple[Hint, ...]

    def __new__(cls, *parts: str | Hint) -> Hinted:
        pieces: list[str] = []
        hints: list[Hint] = []
        for p in parts:
            if isinstance(p, Hint):
                pieces.append("{}")
                hints.append(p)
            elif isinstance(p, Hinted):
                pieces.append(p.template)
                hints.extend(p.hints)
            else:
                pieces.append(str(p).replace("{", "{{").replace("}", "}}"))
        template = "".join(pieces)
        obj = super().__new__(cls, template.format(*(h.text for h in hints)))
        obj.template = template
        obj.hints = tuple(hints)
        return obj

    def spell(self, words: Callable[[Hint], str]) -> str:
        """The text with every hint written as ``words(hint)``."""
        return self.template.format(*(words(h) for h in self.hints))

    def __add__(self, other: str) -> Hinted:
        return Hinted(self, other)

    def __radd__(self, other: str) -> Hinted:
        return Hinted(other, self)

    @staticmethod
    def join_all(sep: str, items: Iterable[str]) -> Hinted:
        """``sep.join(items)`` keeping the hints of the items."""
        parts: list[str] = []
        for k, item in enumerate(items):
            if k:
                parts.append(sep)
            parts.append(item)
        return Hinted(*parts)


def spelled(text: Any, words: Callable[[Hint], str] | None) -> str:
    """``text`` with its hints in ``words`` (plain text as it is; ``words`` None: as it is)."""
    if words is not None and isinstance(text, Hinted):
        return text.spell(words)
    return str(text)
