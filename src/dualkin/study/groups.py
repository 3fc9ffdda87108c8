"""The per-group summary of a study table: its rows grouped by a column, each group's mean
directions handed to :func:`dualkin.biomech.groups.group_summary` (the statistics live there)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from ..biomech.groups import GroupSummary, group_summary

__all__ = ["table_groups"]


def table_groups(records: Iterable[Mapping[str, Any]], by: str | None) -> tuple[GroupSummary, ...]:
    """One :class:`GroupSummary` per value of column ``by`` (in order of first appearance;
    None: one group of every record), from the ok rows' ``direction_x/y/z``.

    Examples
    --------
    >>> rows = [{"trial": "a", "subject": "S1", "status": "ok", "direction_x": 0.0,
    ...          "direction_y": 0.0, "direction_z": 1.0},
    ...         {"trial": "b", "subject": "S2", "status": "error", "direction_x": np.nan,
    ...          "direction_y": np.nan, "direction_z": np.nan}]
    >>> [(g.value, g.n_trials, g.n_ok, g.n_used) for g in table_groups(rows, "subject")]
    [('S1', 1, 1, 1), ('S2', 1, 0, 0)]
    """
    order: dict[Any, list[Mapping[str, Any]]] = {}
    for r in records:
        order.setdefault(None if by is None else r[by], []).append(r)
    out = []
    for value, rows in order.items():
        ok = [r for r in rows if r.get("status") == "ok"]
        dirs = np.array([[r.get(f"direction_{c}", np.nan) for c in "xyz"] for r in ok],
                        dtype=np.float64).reshape(-1, 3)
        names = [str(r.get("trial", r.get("file", ""))) for r in ok]
        out.append(group_summary(dirs, names, by=by, value=value, n_trials=len(rows),
                                 n_ok=len(ok)))
    return tuple(out)
