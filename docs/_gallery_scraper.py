"""A sphinx-gallery image scraper for figures that never went through pyplot.

``dualkin.plot`` builds :class:`matplotlib.figure.Figure` objects with their own canvas
(no pyplot, no global state), which sphinx-gallery's matplotlib scraper cannot see.  This
scraper saves every Figure bound to a name in the example's namespace after each code
block, once.
"""

from __future__ import annotations

from typing import Any


def scrape(block: Any, block_vars: dict[str, Any], gallery_conf: dict[str, Any]) -> str:
    from matplotlib.figure import Figure
    from sphinx_gallery.scrapers import figure_rst

    seen: list[Any] = block_vars.setdefault("_dualkin_figures", [])
    paths = []
    for value in list(block_vars["example_globals"].values()):
        if isinstance(value, Figure) and not any(value is s for s in seen):
            seen.append(value)
            path = next(block_vars["image_path_iterator"])
            value.savefig(path, dpi=value.dpi)
            paths.append(path)
    return figure_rst(paths, gallery_conf["src_dir"])
