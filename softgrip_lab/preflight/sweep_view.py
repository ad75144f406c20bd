"""The gates' view of a loaded protocol: each part's distinct resolutions validated once.

The design, limit, whole-trial and draw gates each walk the resolutions of the parts they
check (``loaded.variants(loc)``), several gates the same parts; and ``sglab run`` checks the
protocol when it loads it and again right before the run. Through one :class:`SweepView` every
part's resolutions are validated once for all of them: they depend only on the protocol.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field, fields
from typing import Any

from softgrip_lab.protocol.loader import LoadedProtocol

Loc = tuple[str | int, ...]


class _Replay:
    """An iterator's items, pulled once and replayed to every later reader."""

    def __init__(self, items: Iterator[tuple[dict[str, Any], Any]]) -> None:
        self._items = items
        self._seen: list[tuple[dict[str, Any], Any]] = []
        self._done = False

    def __iter__(self) -> Iterator[tuple[dict[str, Any], Any]]:
        i = 0
        while True:
            if i == len(self._seen):
                if self._done:
                    return
                item = next(self._items, None)
                if item is None:  # variants never yields None: the end
                    self._done = True
                    return
                self._seen.append(item)
            yield self._seen[i]
            i += 1


@dataclass
class SweepView(LoadedProtocol):
    """A loaded protocol whose parts' resolutions are validated once, however often asked
    (only as far as a gate reads them: a gate that stops at the first reads one)."""

    _variants: dict[Loc, _Replay] = field(default_factory=dict, repr=False, compare=False)

    def variants(self, loc: Loc) -> Iterator[tuple[dict[str, Any], Any]]:
        """As :meth:`LoadedProtocol.variants`, each resolution validated once."""
        replay = self._variants.get(loc)
        if replay is None:
            replay = self._variants[loc] = _Replay(super().variants(loc))
        return iter(replay)


def sweep_view(loaded: LoadedProtocol) -> SweepView:
    """The gates' view of ``loaded`` (itself when it is one already)."""
    if isinstance(loaded, SweepView):
        return loaded
    return SweepView(**{f.name: getattr(loaded, f.name) for f in fields(LoadedProtocol)})
