"""What every experiment figure shares: an off-screen pyplot, file names from case names, PNG + SVG twins."""

from __future__ import annotations

import re
from pathlib import Path

from .._atomic import atomic_open

#: Resolution of the PNGs the report shows (the SVG twins are vector).
DPI = 110


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (no display: the experiments run headless)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def slug(name: str) -> str:
    """File-name part of a case name: ``"UE-ADL ADL001 right"`` -> ``"ue_adl_adl001_right"``."""
    return re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_")


def save(figure, out: Path, stem: str, svg_text: bool = False) -> str:
    """Writes ``stem.png`` and its twin ``stem.svg`` into ``out``, closes ``figure``; returns the PNG's name.

    ``svg_text``: keep the SVG's text as text (smaller and searchable; for figures full of numbers).
    """
    plt = pyplot()
    with plt.rc_context({"svg.fonttype": "none"} if svg_text else {}):
        with atomic_open(Path(out) / f"{stem}.png", binary=True) as stream:
            figure.savefig(stream, format="png", dpi=DPI)
        # The twin keeps the layout the PNG's draw computed (positions are in figure units, the same at any
        # dpi): a constrained layout would otherwise be solved again, measuring every text once more.
        if figure.get_layout_engine() is not None:
            figure.set_layout_engine("none")
        with atomic_open(Path(out) / f"{stem}.svg", binary=True) as stream:
            figure.savefig(stream, format="svg")
    plt.close(figure)
    return f"{stem}.png"
