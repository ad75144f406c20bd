"""The sweep's points as independent blocks: each grid parameter, the zip, the listed points.

A sweep is the product of its blocks. A grid parameter is a block of one name; ``zip:`` is one
block whose row k holds the k-th value of every zipped list; ``points:`` is one block whose rows
are the listed points. The order of the points is the product's, the last block fastest: the
grid outermost (its parameters in declaration order, the last fastest, as before zip and points
existed), then the zip, then the listed points innermost. A check over the names a part of the
protocol references takes the distinct projections of the real points (:meth:`combos`), never
a product of the names' values: zipped values are not crossed.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Literal

Kind = Literal["grid", "zip", "points"]


def _key(row: Sequence[Any]) -> tuple:
    """A row's identity: ``1``, ``1.0`` and ``true`` stay distinct (as in ``points.distinct``)."""
    return tuple((type(v), v) for v in row)


@dataclass(frozen=True)
class Block:
    """Names varied together and their rows (one tuple of values per row)."""

    kind: Kind
    names: tuple[str, ...]
    rows: tuple[tuple[Any, ...], ...]

    def project(self, names: Sequence[str]) -> list[tuple[Any, ...]]:
        """The distinct rows restricted to ``names`` (a subset of the block's), in row order."""
        if tuple(names) == self.names and len(names) == 1:  # a grid parameter: the common case
            return list({(type(r[0]), r[0]): r for r in self.rows}.values())  # as distinct()
        at = [self.names.index(n) for n in names]
        seen: dict[tuple, tuple[Any, ...]] = {}
        for row in self.rows:
            cut = tuple([row[i] for i in at])
            seen.setdefault(_key(cut), cut)
        return list(seen.values())


@dataclass(frozen=True)
class SweepSpace:
    """Every sweep point, as the product of :class:`Block` s (none: one empty point)."""

    blocks: tuple[Block, ...] = ()

    @classmethod
    def of_grid(cls, grid: Mapping[str, Sequence[Any]]) -> SweepSpace:
        """A grid-only space: one block per name."""
        return cls(tuple(Block("grid", (n,), tuple((v,) for v in vs)) for n, vs in grid.items()))

    @cached_property
    def names(self) -> tuple[str, ...]:
        """Every swept name, in point order: grid, zip, points."""
        return tuple(n for b in self.blocks for n in b.names)

    def __len__(self) -> int:
        return math.prod(len(b.rows) for b in self.blocks)

    @cached_property
    def columns(self) -> dict[str, list[Any]]:
        """Each name's values row by row (a grid parameter's values; a zipped list; a listed
        parameter's value at each listed point)."""
        return {n: [r[i] for r in b.rows] for b in self.blocks for i, n in enumerate(b.names)}

    def points(self) -> Iterator[dict[str, Any]]:
        """Every point, in order (see the module docstring)."""
        for rows in itertools.product(*(b.rows for b in self.blocks)):
            yield {n: v for b, row in zip(self.blocks, rows) for n, v in zip(b.names, row)}

    def combos(self, refs: Sequence[str]) -> Iterator[dict[str, Any]]:
        """Every distinct combination of the values ``refs`` take at the sweep's points, keyed
        in the order of ``refs``; one ``{}`` when none is swept."""
        wanted = set(refs)
        parts = [
            (names, b.project(names))
            for b in self.blocks
            if (names := [n for n in b.names if n in wanted])
        ]
        order = [n for names, _ in parts for n in names]
        if order == [n for n in refs if n in wanted and n in order]:  # already in refs' order
            for rows in itertools.product(*(p[1] for p in parts)):
                yield dict(zip(order, itertools.chain.from_iterable(rows)))
            return
        for rows in itertools.product(*(p[1] for p in parts)):
            found = dict(zip(order, itertools.chain.from_iterable(rows)))
            yield {n: found[n] for n in refs if n in found}

    def linked(self, one: Collection[str], other: Collection[str]) -> tuple[str, ...]:
        """The names of ``one`` and ``other`` whose values are tied together at the points:
        those of every block that both touch (for a grid, the names both hold)."""
        both = [b for b in self.blocks if set(b.names) & set(one) and set(b.names) & set(other)]
        return tuple(n for b in both for n in b.names if n in one or n in other)

    def without(self, pinned: Collection[str]) -> SweepSpace:
        """The space with the ``pinned`` names taken out (a grid block of a pinned name goes;
        a zip or points block keeps its rows without them, one empty row when none is left)."""
        kept = []
        for b in self.blocks:
            names = tuple(n for n in b.names if n not in pinned)
            if names == b.names:
                kept.append(b)
            elif names and b.kind != "grid":
                at = [b.names.index(n) for n in names]
                kept.append(Block(b.kind, names, tuple(tuple(r[i] for i in at) for r in b.rows)))
        return SweepSpace(tuple(kept))

    def section(self, kind: Kind) -> Any:
        """The blocks of ``kind`` as a protocol writes them (for protocol.yaml): the grid as
        ``{name: values}``, the zip as ``{name: list}``, the points as a list of mappings."""
        blocks = [b for b in self.blocks if b.kind == kind]
        if kind == "points":
            return [dict(zip(b.names, r)) for b in blocks for r in b.rows]
        return {n: self.columns[n] for b in blocks for n in b.names}


def as_space(grid: SweepSpace | Mapping[str, Sequence[Any]]) -> SweepSpace:
    """``grid`` itself, or a grid-only space of ``{name: values}``."""
    return grid if isinstance(grid, SweepSpace) else SweepSpace.of_grid(grid)
