"""The names the whole package shares: the two fingers, and "did you mean" for an unknown name."""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from typing import Literal, get_args

FingerName = Literal["F1", "F2"]
# Plain strings for iteration: the per-finger maps are keyed by str throughout.
FINGERS: tuple[str, ...] = get_args(FingerName)


def did_you_mean(name: str, choices: Iterable[str], cutoff: float = 0.6) -> str:
    """``"; did you mean 'x'?"`` for the closest of ``choices`` to ``name``, else ``""``."""
    found = difflib.get_close_matches(str(name), [str(c) for c in choices], n=1, cutoff=cutoff)
    return f"; did you mean '{found[0]}'?" if found else ""
