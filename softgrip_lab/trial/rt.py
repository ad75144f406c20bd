"""Keeping Python's pauses out of a real-time tick loop.

The cyclic garbage collector stops every thread while it runs; a full collection over the
objects numpy, pandas and pydantic leave behind takes tens of milliseconds, several control
periods at Ts = 10 ms. During a real-time trial the automatic collector is off: everything
alive at the start is frozen out of its reach, and the youngest generation is collected in the
slack after a tick's work (well under a millisecond), so memory stays bounded.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager

#: Collect the youngest generation only with at least this much of the period left (s).
_MIN_SLACK_S = 0.002


@contextmanager
def quiet_gc() -> Iterator[None]:
    """Automatic GC off and the current heap frozen for the block; restored afterwards."""
    was_enabled = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.unfreeze()
        if was_enabled:
            gc.enable()


def collect_in_slack(slack_s: float) -> None:
    """Collect the youngest generation if the tick left enough time before its deadline."""
    if slack_s >= _MIN_SLACK_S and gc.get_count()[0] > 0:
        gc.collect(0)
