"""The report's content model: sections made of plain blocks, rendered by the HTML template and the PDF.

A report is a list of :class:`Section` objects; a section holds blocks: :class:`Para` (a
paragraph, a note or a warning), :class:`Table` (text cells under a title, an optional
pass / warn / fail column) and :class:`Figure` (a matplotlib figure and its caption, numbered
through the report). :class:`Requirement` is a row of the results summary that each section adds
to. Nothing here computes or draws: :mod:`swingdrive.report.build` and the ``sections_*``
modules fill the blocks, ``templates/report.html.j2`` and :mod:`swingdrive.report.pdf` render them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from swingdrive.report import figures as F
from swingdrive.report.names import num

STATUS_WORDS = {"pass": "PASS", "warn": "WARN", "fail": "FAIL", "info": "-"}


@dataclass
class Para:
    """A paragraph of plain text; ``kind`` is ``text``, ``note`` (an omission) or ``warning``."""

    text: str
    kind: str = "text"


@dataclass
class Table:
    """A table of text cells with a title above it.

    ``status_col`` is the index of a pass / warn / fail column (coloured); ``widths`` are relative
    column widths for the PDF; ``mono`` sets every cell in a monospaced font (listings of keys and
    values).
    """

    title: str
    headers: list
    rows: list
    status_col: int | None = None
    widths: list | None = None
    mono: bool = False

    def __post_init__(self):
        self.rows = [[_cell(c) for c in r] for r in self.rows]


@dataclass
class Figure:
    """A matplotlib figure with its caption (always below it, never on it).

    The figure is rendered to PNG (:data:`figures.FIGURE_DPI`) when the block is made and then closed,
    so a report holds PNG bytes, not a score of open figures (Matplotlib warns above 20 and keeps
    each one's memory until it is closed). The HTML and the PDF embed the same PNG.
    """

    fig: object
    caption: str
    number: int = 0
    _png: bytes | None = None

    def __post_init__(self):
        if self._png is None and self.fig is not None:
            import matplotlib.pyplot as plt

            self._png = F.png_bytes(self.fig, F.FIGURE_DPI)
            plt.close(self.fig)
            self.fig = None

    @property
    def png(self) -> bytes:
        """The figure as PNG, rendered once for the HTML and the PDF."""
        return self._png

    @property
    def data_uri(self) -> str:
        """The PNG of :attr:`png` as a base64 ``data:image/png`` URI, for embedding in the HTML report."""
        import base64

        return "data:image/png;base64," + base64.b64encode(self.png).decode("ascii")


@dataclass
class Section:
    """A part of the report: an anchor id, a title, blocks; ``note`` is set when the section is omitted."""

    id: str
    title: str
    blocks: list = field(default_factory=list)
    note: str | None = None
    appendix: bool = False

    @property
    def figures(self) -> list:
        """The section's :class:`Figure` blocks, in the order they appear."""
        return [b for b in self.blocks if isinstance(b, Figure)]


@dataclass
class Requirement:
    """A row of the results summary."""

    requirement: str
    limit: str
    value: str
    status: str  # pass | warn | fail | info


def _cell(c) -> str:
    if isinstance(c, str):
        return c
    return num(c)


def pretty(text: str) -> str:
    """Library text (ASCII for terminals) with the symbols a document uses: <= as ≤, mu as μ, beta0 as β0."""
    for a, b in (("<=", "≤"), (">=", "≥"), ("+-", "±"), ("mu = ", "μ = "), ("beta0", "β0")):
        text = text.replace(a, b)
    return text


def check_value(c) -> str:
    """A check's value with its unit; counts as integers."""
    if c.value is None or not math.isfinite(c.value):
        return "-"
    if c.unit == "" and float(c.value).is_integer():
        return str(int(c.value))
    return f"{num(c.value)} {c.unit}".strip()


def figure(fig, caption) -> Figure:
    """A :class:`Figure` of ``fig`` with its caption (numbered when the report is collected)."""
    return Figure(fig, caption)


def omitted(id_, title, note) -> Section:
    """A section left out of the report: its ``note`` says why (and is listed as omitted)."""
    return Section(id_, title, [Para(note, "note")], note=note)
