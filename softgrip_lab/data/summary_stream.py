"""``summary.csv`` while a run goes on: one line appended per finished trial, sorted at the end.

Rewriting the whole table after every trial costs O(N^2) for a long sweep; appending costs
O(N). Trials finish out of order with parallel workers, so the file is rewritten once, sorted by
trial and atomically, when the run ends; until then a reader (or ``sglab report`` of a killed
run) sorts it itself.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from softgrip_lab.data.atomic import write_text_atomic
from softgrip_lab.data.runlock import disk_full
from softgrip_lab.data.writer import summary_line, summary_text


class SummaryStream:
    """Appends summary rows to ``summary.csv`` as trials end; :meth:`finalize` sorts it."""

    def __init__(
        self, path: Path, columns: Sequence[str], rows: Sequence[Mapping[str, Any]] = ()
    ) -> None:
        self.path = Path(path)
        self.columns = list(columns)
        self.rows: dict[int, dict[str, Any]] = {int(r["trial"]): dict(r) for r in rows}
        # Start from the rows already known (a resumed run): anything else in the file was a
        # half-written line from the interrupted run.
        self._write_all()
        self._fh = open(self.path, "a", encoding="utf-8", newline="")  # noqa: SIM115

    def append(self, row: Mapping[str, Any]) -> None:
        """Record one finished trial's row and append it to the file at once."""
        line = summary_line(row, self.columns)
        self.rows[int(row["trial"])] = dict(row)
        try:
            self._fh.write(line)
            self._fh.flush()  # to the OS: a kill -9 keeps it (no fsync: thousands of trials)
        except OSError as exc:
            raise disk_full(exc, self.path, self.path.parent) from exc

    def sorted_rows(self) -> list[dict[str, Any]]:
        """Every row so far, by trial index."""
        return [self.rows[i] for i in sorted(self.rows)]

    def finalize(self) -> None:
        """Close the stream and rewrite the table sorted by trial, atomically."""
        if not self._fh.closed:
            self._fh.close()
        self._write_all()

    def _write_all(self) -> None:
        try:
            write_text_atomic(self.path, summary_text(self.sorted_rows(), self.columns))
        except OSError as exc:
            raise disk_full(exc, self.path, self.path.parent) from exc
