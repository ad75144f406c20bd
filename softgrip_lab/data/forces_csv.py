"""``trials/NNN/forces.csv``: load-cell samples at the sensor's rate, formatted in bulk.

At 1 kHz a sweep writes a million rows per thousand simulated seconds, too many for one Python
``repr`` per value, so blocks of samples are formatted with numpy: every value with six fixed
decimals (1 us, 1 uN: below the resolution of any ATI sensor, and exact for a Net F/T's
1,000,000 counts per newton), built from lookup tables of three-digit chunks in which the
leading zeros and padding are NUL bytes, deleted in one ``bytes.translate``. Values that do not
fit (not finite, or 10^6 and more) fall back to ``repr`` for their block.
"""

from __future__ import annotations

from pathlib import Path
from typing import IO, Any

import numpy as np

from softgrip_lab.core.columns import FORCE_COLUMNS

BATCH_ROWS = 8192
"""Pending rows are formatted (into the file's buffer) once this many have gathered."""
_LIMIT = 999_999.9999995  # the largest magnitude six integer digits hold


def _word(text: bytes) -> int:
    return int.from_bytes(text, "little")


def _digits(i: int, strip: bool, keep_one: bool) -> bytes:
    """Three digits of ``i``; leading zeros as NUL when ``strip`` (one kept if ``keep_one``)."""
    s = f"{i:03d}".encode()
    if not strip:
        return s
    kept = s.lstrip(b"0") or (b"0" if keep_one else b"")
    return b"\0" * (3 - len(kept)) + kept


_R = range(1000)
# a value below 1000 in three uint32 words: [sign, 3 integer digits], ['.', 10^-1..10^-3],
# [10^-4..10^-6, ',' or newline]
_S0 = np.array(
    [_word(sign + _digits(i, True, True)) for sign in (b"\0", b"-") for i in _R], np.uint32
)
_S1 = np.array([_word(b"." + _digits(i, False, False)) for i in _R], np.uint32)
_S2 = np.array(
    [_word(_digits(i, False, False) + end) for end in (b",", b"\n") for i in _R], np.uint32
)
# any value below 10^6 in four: [sign, 10^5..10^3], [10^2..10^0, '.'], [10^-1..10^-3, pad],
# [10^-4..10^-6, ',' or newline]
_W0 = np.array(
    [_word(sign + _digits(i, True, False)) for sign in (b"\0", b"-") for i in _R], np.uint32
)
_W1 = np.array(
    [_word(_digits(i, not full, True) + b".") for full in (False, True) for i in _R], np.uint32
)
_W2 = np.array([_word(_digits(i, False, False) + b"\0") for i in _R], np.uint32)
_CHUNK_ROWS = 2048  # numpy's temporaries stay in the CPU cache: twice as fast as 32k rows
_SMALL = 999.9999995  # the largest magnitude three integer digits hold


def _fits(values: np.ndarray) -> bool:
    """True when every value fits the six-decimal format."""
    return float(np.abs(values).max()) <= _LIMIT  # NaN propagates to the max and fails


def as_stored(values: np.ndarray) -> np.ndarray:
    """The values as forces.csv gives them back when read (six decimals, no negative zero)."""
    if values.size == 0 or not _fits(values):
        return values
    return np.rint(values * 1e6) / 1e6 + 0.0  # q / 10^6 is the double nearest the decimal text


def format_block(values: np.ndarray, stored: np.ndarray | None = None) -> bytes:
    """CSV lines of a 2-D float array: every value with six decimals, a line per row; when
    ``stored`` (same shape) is given, it receives :func:`as_stored` of the values as well."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return b""
    largest = float(np.abs(values).max())  # NaN propagates to the max and fails the checks
    if not largest <= _LIMIT:
        if stored is not None:
            stored[...] = values
        return "".join(",".join(map(repr, row)) + "\n" for row in values.tolist()).encode()
    small = largest <= _SMALL  # every chunk then takes the shorter words
    return b"".join(
        _format_chunk(
            values[i : i + _CHUNK_ROWS],
            small,
            None if stored is None else stored[i : i + _CHUNK_ROWS],
        )
        for i in range(0, len(values), _CHUNK_ROWS)
    )


def _format_chunk(values: np.ndarray, small: bool, stored: np.ndarray | None) -> bytes:
    """:func:`format_block` of at most a few thousand rows that fit (``small``: all below
    1000 in magnitude)."""
    r = np.rint(values * 1e6)  # rint is symmetric: |r| is rint(|v| 10^6)
    if stored is not None:
        np.divide(r, 1e6, out=stored)
        stored += 0.0  # as_stored(): no negative zero
    negative = r < 0.0  # not a -0.0 (a value that rounds to zero has no sign)
    q: np.ndarray = np.abs(r, out=r).astype(np.int32 if small else np.int64)
    whole = q // 1_000_000  # numpy divides by a constant fast; its divmod is 2x slower
    frac = q - whole * 1_000_000
    f_hi = frac // 1000
    last = frac - f_hi * 1000
    last[:, -1] += 1000  # the last field of a row ends the line
    if small:
        words = np.empty((*values.shape, 3), np.uint32)
        words[..., 0] = _S0.take(whole + negative * 1000)
        words[..., 1] = _S1.take(f_hi)
        words[..., 2] = _S2.take(last)
    else:
        hi = whole // 1000
        words = np.empty((*values.shape, 4), np.uint32)
        words[..., 0] = _W0.take(hi + negative * 1000)
        words[..., 1] = _W1.take(whole - hi * 1000 + (hi > 0) * 1000)
        words[..., 2] = _W2.take(f_hi)
        words[..., 3] = _S2.take(last)
    return words.tobytes().translate(None, b"\0")


def force_rows(block: np.ndarray) -> np.ndarray:
    """Load-cell samples ``(n, 4)``: t_s, Fx, Fy, Fz -> the forces.csv rows, with ``F_N``."""
    block = np.asarray(block, dtype=float).reshape(-1, 4)
    return np.column_stack([block, np.hypot(block[:, 1], block[:, 2])])


def _rows_of(blocks: list[Any]) -> np.ndarray:
    """Queued blocks as forces.csv rows ``(N, 5)``; runs of blocks of a type with a ``rows``
    (the twin's deferred samples) are made into numbers together."""
    arrays: list[np.ndarray] = []
    run: list[Any] = []
    for block in blocks:
        lazy = getattr(type(block), "rows", None) is not None
        if run and not (lazy and type(block) is type(run[0])):
            arrays.append(type(run[0]).rows(run))
            run = []
        if lazy:
            run.append(block)
        else:
            arrays.append(force_rows(block))
    if run:
        arrays.append(type(run[0]).rows(run))
    return arrays[0] if len(arrays) == 1 else np.concatenate(arrays)


class ForceFile:
    """Streams one trial's forces.csv: blocks of samples in, formatted in batches."""

    def __init__(self, path: Path, buffering: int, keep: bool = False) -> None:
        # mode "x": a trial's data is never silently overwritten
        self._file: IO[bytes] = open(path, "xb", buffering=buffering)  # noqa: SIM115
        self._file.write((",".join(FORCE_COLUMNS) + "\n").encode())
        self._pending: list[np.ndarray] = []
        self._rows = 0
        self.samples = 0
        """Samples appended so far."""
        self._kept: list[np.ndarray] | None = [] if keep else None

    def append(self, block: Any) -> None:
        """Queue load-cell samples, ``(n, 4)`` as an array (t_s, Fx, Fy, Fz); formatted in
        batches."""
        if len(block) == 0:
            return
        self._pending.append(block)
        self._rows += len(block)
        self.samples += len(block)
        if self._rows >= BATCH_ROWS:
            self._format()

    def _format(self) -> None:
        if self._pending:
            rows = _rows_of(self._pending)
            self._pending, self._rows = [], 0
            if self._kept is None:
                self._file.write(format_block(rows, None))
            else:
                stored = np.empty_like(rows)
                self._file.write(format_block(rows, stored))
                self._kept.append(stored)

    def kept(self) -> np.ndarray:
        """Every row written so far, as reading the file gives them back (``keep`` only)."""
        if self._kept is None:
            raise RuntimeError("this forces.csv keeps no copy of its rows (keep=False)")
        self._format()
        return np.concatenate(self._kept) if self._kept else np.empty((0, len(FORCE_COLUMNS)))

    def flush(self) -> None:
        """Format what is pending and hand it to the OS."""
        self._format()
        self._file.flush()

    def close(self) -> None:
        """Flush and close (idempotent)."""
        if not self._file.closed:
            try:
                self._format()
            finally:
                self._file.close()
