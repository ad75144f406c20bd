"""The report's text pages: title, tables (stats, sensitivity, failed trials), messages.

Like :mod:`softgrip_lab.report.figures`, each function returns matplotlib figures made without
pyplot; the caller saves them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import pandas as pd

from softgrip_lab.report.figures import A4_PORTRAIT, fmt_number, new_figure, wrap_text

_TABLE_FONT = 7.5
_LINE_IN = _TABLE_FONT * 1.45 / 72  # table line height (inches)
_CHAR_IN = _TABLE_FONT * 0.602 / 72  # DejaVu Sans Mono advance (inches)


# -- text pages: title, stats table, failed trials ---------------------------------------------


def _table_layout(
    columns: Sequence[str], rows: Sequence[Sequence[str]], width_chars: int, wrap: Sequence[str]
) -> list[int]:
    """Column widths (chars): natural widths; the ``wrap`` columns share what is left."""
    natural = [max([len(str(c))] + [len(str(r[i])) for r in rows]) for i, c in enumerate(columns)]
    fixed = sum(w + 2 for c, w in zip(columns, natural) if c not in wrap)
    flexible = [i for i, c in enumerate(columns) if c in wrap]
    if flexible:
        share = max(12, (width_chars - fixed) // len(flexible) - 2)
        for i in flexible:
            natural[i] = min(natural[i], share)
    return natural


class TextPage:
    """A text page on which lines are placed top-down (inches from the top)."""

    def __init__(self, title: str) -> None:
        self.fig = new_figure(A4_PORTRAIT, layout=None)
        self.width_in, self.height_in = A4_PORTRAIT
        self.margin = 0.6
        self.y = self.margin
        self.text(title, size=14, weight="bold")
        self.y += 0.08

    @property
    def left(self) -> float:
        """Room left on the page (inches)."""
        return self.height_in - self.margin - self.y

    def text(
        self,
        s: str,
        size: float = 9.5,
        weight: str = "normal",
        color: str = "black",
        x: float | None = None,
        family: str = "sans-serif",
        advance: bool = True,
    ) -> None:
        """One line of text at the current height."""
        self.fig.text(
            (x if x is not None else self.margin) / self.width_in,
            1 - self.y / self.height_in,
            s,
            fontsize=size,
            fontweight=weight,
            color=color,
            va="top",
            ha="left",
            family=family,
        )
        if advance:
            self.y += size * 1.45 / 72

    def rule(self, weight: float = 0.6) -> None:
        """A horizontal line across the text width."""
        y = 1 - (self.y + 0.02) / self.height_in
        from matplotlib.lines import Line2D

        self.fig.add_artist(
            Line2D(
                [self.margin / self.width_in, 1 - self.margin / self.width_in],
                [y, y],
                color="0.3",
                lw=weight,
            )
        )
        self.y += 0.05


def _table(
    page: TextPage,
    columns: Sequence[str],
    cells: Sequence[Sequence[str]],
    widths: Sequence[int],
    numeric: Sequence[bool],
    start: int,
) -> int:
    """Draw rows from ``start`` while they fit; returns the index of the first row not drawn."""

    def line(values: Sequence[str], weight: str = "normal") -> None:
        # Monospace: one text per printed line, columns padded to their widths.
        wrapped = [wrap_text(v, w) for v, w in zip(values, widths)]
        for k in range(max(len(w) for w in wrapped)):
            parts = []
            for w, lines, right in zip(widths, wrapped, numeric):
                s = lines[k] if k < len(lines) else ""
                parts.append(s.rjust(w) if right else s.ljust(w))
            page.text(
                "  ".join(parts).rstrip(),
                size=_TABLE_FONT,
                weight=weight,
                family="monospace",
                advance=False,
            )
            page.y += _LINE_IN

    line(columns, "bold")
    page.rule()
    i = start
    while i < len(cells):
        need = max(len(wrap_text(v, w)) for v, w in zip(cells[i], widths)) * _LINE_IN
        if need > page.left:
            break
        line(cells[i])
        i += 1
    page.rule()
    return i


def table_pages(
    title: str,
    frame: pd.DataFrame,
    first: TextPage | None = None,
    wrap: Sequence[str] = ("reason",),
    empty: str = "(none)",
) -> list[Any]:
    """``frame`` as a table on as many pages as it needs (continuing on ``first`` if given)."""
    columns = [str(c) for c in frame.columns]
    cells = [[fmt_number(v) for v in row] for row in frame.itertuples(index=False, name=None)]
    numeric = [pd.api.types.is_numeric_dtype(frame[c]) for c in frame.columns]
    width_chars = int((A4_PORTRAIT[0] - 1.2) / _CHAR_IN)
    widths = _table_layout(columns, cells, width_chars, wrap)
    page = first or TextPage(title)
    pages = [page]
    if not cells:
        page.text(empty, color="0.3")
        return [p.fig for p in pages]
    i = 0
    while True:
        if page.left < 4 * _LINE_IN:
            page = TextPage(f"{title} (continued)")
            pages.append(page)
        i = _table(page, columns, cells, widths, numeric, i)
        if i >= len(cells):
            return [p.fig for p in pages]
        page = TextPage(f"{title} (continued)")
        pages.append(page)


def title_pages(
    name: str,
    description: str,
    info: Sequence[tuple[str, str]],
    stats: pd.DataFrame,
    notes: Sequence[str],
) -> list[Any]:
    """Title page: protocol, run metadata, what is missing, then the stats table."""
    page = TextPage(f"softgrip-lab report: {name}")
    for line in wrap_text(" ".join(description.split()), 105) if description.strip() else []:
        page.text(line, size=9, color="0.2")
    page.y += 0.1
    key_w = max((len(k) for k, _ in info), default=8) * 0.075 + 0.3
    for key, value in info:
        lines = wrap_text(value, 80)
        page.text(key, size=9, weight="bold", advance=False)
        for line in lines:
            page.text(
                line,
                size=9,
                x=page.margin + key_w,
                family="monospace" if key == "protocol sha256" else "sans-serif",
            )
    if notes:
        page.y += 0.12
        page.text("What is missing or incomplete", size=10, weight="bold")
        for note in notes:
            for k, line in enumerate(wrap_text(note, 110)):
                page.text(("• " if k == 0 else "   ") + line, size=8.5, color="#a03000")
    page.y += 0.15
    page.text(
        "Statistics per sweep point (completed trials; std with ddof = 1)", size=10, weight="bold"
    )
    return table_pages(
        "Statistics per sweep point",
        stats,
        first=page,
        wrap=(),
        empty="(no measures: the protocol names none, or no trial has data)",
    )


def failed_pages(frame: pd.DataFrame, n_never_started: int = 0) -> list[Any]:
    """Failed or aborted trials with their reasons; 'all trials completed' if none."""
    page = TextPage("Failed or aborted trials")
    if frame.empty:
        page.text(
            "All trials completed." if n_never_started == 0 else "Every trial that ran completed.",
            size=10,
        )
        if n_never_started:
            page.text(f"{n_never_started} trial(s) never started.", size=10, color="#a03000")
        return [page.fig]
    if n_never_started:
        page.text(f"{n_never_started} further trial(s) never started.", size=9, color="#a03000")
    page.y += 0.05
    return table_pages("Failed or aborted trials", frame, first=page, wrap=("reason",))


def message_figure(title: str, lines: Sequence[str]) -> Any:
    """A page saying why a figure is missing."""
    page = TextPage(title)
    for line in lines:
        for w in wrap_text(line, 100):
            page.text(w, size=10, color="0.25")
    return page.fig
