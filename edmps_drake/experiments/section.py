"""What each experiment hands to the report: a :class:`Section` of measured text, figures and tables."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Section:
    """One part of ``DIR/index.html`` and of the printed summary.

    Attributes:
        key: short id, e.g. ``"tables"``, ``"region"`` (the HTML anchor).
        title: heading.
        text: paragraphs of measured facts (printed and shown).
        figures: image files, relative to the output folder (PNG; an SVG twin may sit beside it).
        tables: (caption, Markdown table) pairs.
        files: data files relative to the output folder (CSV, Parquet), linked from the page.
        seconds: wall time the experiment took.
    """

    key: str
    title: str
    text: list[str] = field(default_factory=list)
    figures: list[str] = field(default_factory=list)
    tables: list[tuple[str, str]] = field(default_factory=list)
    files: list[str] = field(default_factory=list)
    seconds: float = 0.0
