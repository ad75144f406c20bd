"""An in-memory trial writer: same interface as the streaming one, for rehearsals (sglab plan)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from softgrip_lab.core.columns import FORCE_COLUMNS
from softgrip_lab.data.forces_csv import force_rows


class MemoryTrialWriter:
    """Keeps one trial's samples and events in memory instead of writing them."""

    def __init__(self, columns: Sequence[str]) -> None:
        self.columns = tuple(columns)
        self.rows: list[list[Any]] = []
        self.events: list[dict[str, Any]] = []
        self._forces: list[np.ndarray] = []

    def append_forces(self, block: np.ndarray) -> None:
        """Keep load-cell samples ``(n, 4)``: t_s, Fx, Fy, Fz."""
        self._forces.append(np.asarray(block, dtype=float))

    def append(self, row: Sequence[Any]) -> None:
        """Keep one sample row."""
        self.rows.append(list(row))

    def event(self, kind: str, t_s: float, /, **data: Any) -> None:
        """Keep one event, shaped like a line of events.jsonl."""
        self.events.append({"t_s": t_s, "event": kind, **data})

    def samples(self) -> pd.DataFrame:
        """The kept samples as a DataFrame with the samples.csv columns."""
        return pd.DataFrame(self.rows, columns=list(self.columns))

    def forces(self) -> pd.DataFrame:
        """The kept load-cell samples as a DataFrame with the forces.csv columns."""
        block = np.concatenate(self._forces) if self._forces else np.empty((0, 4))
        return pd.DataFrame(
            np.round(force_rows(block), 6), columns=list(FORCE_COLUMNS)
        )  # as written

    def close(self) -> None:
        """Nothing to release."""
