"""The streaming load-cell base: a reader thread keeps the newest sample; ``read_wrench`` checks it.

The Gamma streams far faster than the control tick, so the tick never waits on the sensor: a
daemon thread receives and decodes, and keeps the newest sample (with the time it arrived)
under a lock. ``read_wrench`` returns that sample after checking, in order: the reader is alive,
no CAN error frame arrived since the last read, the sample is fresh (``max_age_s``), the status
word is zero, and no axis exceeds the rated range. Each failed check raises
:class:`~softgrip_lab.core.errors.DeviceError` with a message naming the cause (and the sensor's
address or CAN channel, :attr:`StreamingLoadCell.source`).

Arrival times are taken on ``time.monotonic`` (or the ``clock`` given), never on the engine's
trial clock: that one restarts at 0 when the trial starts, which would make a sample from the
device setup look fresh. :meth:`StreamingLoadCell.drain_samples` hands every sample received
since the previous call to forces.csv, its time converted to the trial clock.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from softgrip_lab.core.errors import DeviceError
from softgrip_lab.core.interfaces import Wrench
from softgrip_lab.devices.loadcell.codec import Six, describe_netft_status

ZERO: Six = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
AXES = ("fx", "fy", "fz", "tx", "ty", "tz")
Range6 = tuple[float | None, float | None, float | None, float | None, float | None, float | None]
NO_RANGE: Range6 = (None, None, None, None, None, None)
GAMMA_RANGE: Range6 = (32.0, 32.0, 100.0, 2.5, 2.5, 2.5)
"""Rated range (N, N m) of the paper's ATI Gamma, taking its SI-32-2.5 calibration (the paper
names no calibration; this is the Gamma's smallest range)."""


QUEUE_SAMPLES = 1 << 16
"""Samples kept for :meth:`StreamingLoadCell.drain_samples` (about 9 s at 7 kHz); older ones
are dropped when nobody drains them (a device check, a driver used on its own)."""


def stale_message(age_s: float, max_age_s: float, why: str = "", source: str = "") -> str:
    """The error text of a sample older than ``max_age_s`` (from ``source``, when named)."""
    where = f" from {source}" if source else ""
    return (
        f"load cell: no data for {age_s * 1e3:.0f} ms "
        f"(stale; limit {max_age_s * 1e3:.0f} ms){where}{why}"
    )


def status_message(
    status: int, width: int = 8, describe: Callable[[int], str] = describe_netft_status
) -> str:
    """The error text of a non-zero status word."""
    return f"load cell status 0x{status:0{width}x}: {describe(status)}"


def error_frames_message(new: int, last: str, total: int) -> str:
    """The error text of CAN error frames seen since the previous read."""
    return f"load cell: {new} CAN error frame(s) since the last read (last: {last}; {total} in all)"


def check_range(values: Sequence[float], ranges: Range6) -> None:
    """Raise :class:`DeviceError` for the first axis beyond its rated range."""
    for axis, value, limit in zip(AXES, values, ranges, strict=True):
        if limit is not None and abs(value) > limit:
            unit = "N" if axis.startswith("f") else "N m"
            raise DeviceError(
                f"load cell overload: {axis} = {value:.3f} {unit} beyond the "
                f"rated +/-{limit:g} {unit}"
            )


@dataclass
class LinkStats:
    """Counters of the reader: samples kept, frames rejected, CAN error frames, lost packets."""

    samples: int = 0
    rejected: int = 0
    error_frames: int = 0
    lost: int = 0
    last_rejected: str = ""


@dataclass(frozen=True, slots=True)
class _Sample:
    values: Six
    status: int
    t_s: float


class _Collector:
    """Raw samples gathered for a host-side bias."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.rows: list[Six] = []
        self.done = threading.Event()

    def add(self, values: Six) -> None:
        """Take one more sample (extra ones are ignored)."""
        if len(self.rows) < self.n:
            self.rows.append(values)
        if len(self.rows) >= self.n:
            self.done.set()

    def mean(self) -> Six:
        """The per-axis average of the samples taken."""
        k = len(self.rows)
        return tuple(sum(r[i] for r in self.rows) / k for i in range(6))  # type: ignore[return-value]


class StreamingLoadCell:
    """A :class:`~softgrip_lab.core.interfaces.LoadCell` fed by a background reader thread.

    Subclasses implement ``_step`` (receive and decode for a short while, calling ``_publish``),
    and may override ``_stop_stream`` (tell the sensor to stop), ``_release`` (close the link)
    and ``bias``.
    """

    source = ""
    """The sensor's address or CAN channel, named in the messages about its data."""

    def __init__(
        self,
        *,
        max_age_s: float = 0.05,
        ranges: Range6 = NO_RANGE,
        clock: Callable[[], float] | None = None,
        trial_clock: Callable[[], float] | None = None,
        status_width: int = 8,
        describe_status: Callable[[int], str] = describe_netft_status,
    ) -> None:
        self.max_age_s = max_age_s
        self.stats = LinkStats()
        self._ranges = ranges
        self._clock = clock or time.monotonic
        self._trial_clock = trial_clock
        self._queue: deque[tuple[float, Six]] = deque(maxlen=QUEUE_SAMPLES)
        self._status_width = status_width
        self._describe_status = describe_status
        self._lock = threading.Lock()
        self._fresh = threading.Condition(self._lock)
        self._stop = threading.Event()
        self._sample: _Sample | None = None
        self._offset: Six = ZERO
        self._collector: _Collector | None = None
        self._fatal: str | None = None
        self._link_error: str | None = None
        self._new_error_frames = 0
        self._last_error_frame = ""
        self._rejected_since = 0
        self._thread: threading.Thread | None = None
        self._closed = False

    # --- reader side --------------------------------------------------------------------------

    def _start(self, name: str) -> None:
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                self._step()
        except Exception as exc:  # noqa: BLE001 - a dead reader must not go unnoticed
            with self._fresh:
                self._fatal = f"{type(exc).__name__}: {exc}"
                self._fresh.notify_all()

    def _step(self) -> None:
        """Receive and decode for at most a few tens of milliseconds."""
        raise NotImplementedError

    def _publish(self, values: Six, status: int) -> None:
        """Keep ``values`` (N, N m, unbiased) as the newest sample, stamped now."""
        with self._fresh:
            self._sample = _Sample(values, status, self._clock())
            self._queue.append((self._sample.t_s, values))
            self._link_error = None
            self._rejected_since = 0
            self.stats.samples += 1
            if self._collector is not None:
                self._collector.add(values)
            self._fresh.notify_all()

    def _reject(self, reason: str) -> None:
        """Count a frame or packet that failed to decode (the reader carries on)."""
        with self._lock:
            self.stats.rejected += 1
            self._rejected_since += 1
            self.stats.last_rejected = reason

    def _error_frame(self, description: str) -> None:
        """Record a CAN error frame; the next ``read_wrench`` reports it."""
        with self._lock:
            self.stats.error_frames += 1
            self._new_error_frames += 1
            self._last_error_frame = description

    def _link_failed(self, message: str) -> None:
        """Record a transient link error; a stale-data report quotes it."""
        with self._lock:
            self._link_error = message

    # --- caller side --------------------------------------------------------------------------

    def wait_for_data(self, timeout_s: float, count: int = 1) -> bool:
        """Wait until ``count`` samples arrived since the start (or the reader died)."""
        with self._fresh:
            return (
                self._fresh.wait_for(
                    lambda: self.stats.samples >= count or self._fatal is not None, timeout_s
                )
                and self._fatal is None
            )

    def _settle(self, command: str, timeout_s: float, settle_s: float = 0.02) -> None:
        """After a device command: let samples in flight pass, then wait for two fresh ones.

        The sensors do not acknowledge a bias, so this is a best effort: a sample measured
        before the command can still arrive later if the link or the sensor lags.
        """
        time.sleep(settle_s)
        if not self.wait_for_data(timeout_s, count=self.stats.samples + 2):
            raise DeviceError(
                f"load cell: no data within {timeout_s:g} s after the {command} "
                f"command{self._from()}{self._why()}"
            )

    def read_wrench(self) -> Wrench:
        """The newest wrench (N, N m), timed on the trial clock when one was given; raises
        :class:`DeviceError` when it cannot be trusted."""
        with self._lock:
            sample = self._checked_sample()
            offset = self._offset
        fx, fy, fz, tx, ty, tz = (v - o for v, o in zip(sample.values, offset, strict=True))
        # checked after the bias: the raw gauge zero offset is not load, the bias removes it
        check_range((fx, fy, fz, tx, ty, tz), self._ranges)
        return Wrench(fx, fy, fz, tx, ty, tz, t_s=sample.t_s + self._trial_shift())

    def _trial_shift(self) -> float:
        """Trial clock minus the arrival clock, now (0 without a trial clock)."""
        return self._trial_clock() - self._clock() if self._trial_clock else 0.0

    def _checked_sample(self) -> _Sample:
        """The newest sample, after the liveness, error-frame, age and status checks (locked)."""
        if self._fatal is not None:
            raise DeviceError(f"load cell: reader stopped: {self._fatal}")
        if self._new_error_frames:
            n, self._new_error_frames = self._new_error_frames, 0
            raise DeviceError(
                error_frames_message(n, self._last_error_frame, self.stats.error_frames)
            )
        sample = self._sample
        limit_ms = self.max_age_s * 1e3
        if sample is None:
            raise DeviceError(
                f"load cell: no data yet (limit {limit_ms:.0f} ms){self._from()}{self._why()}"
            )
        age = self._clock() - sample.t_s
        if age > self.max_age_s:
            raise DeviceError(stale_message(age, self.max_age_s, self._why(), self.source))
        if sample.status:
            raise DeviceError(
                status_message(sample.status, self._status_width, self._describe_status)
            )
        return sample

    def drain_samples(self) -> np.ndarray:
        """Every sample received since the previous call, ``(n, 4)``: time (s, on the trial
        clock when one was given) and Fx, Fy, Fz (N, biased as :meth:`read_wrench`)."""
        with self._lock:
            taken = list(self._queue)
            self._queue.clear()
            offset = self._offset
            shift = self._trial_shift()
        if not taken:
            return np.empty((0, 4))
        block = np.array([(t, v[0], v[1], v[2]) for t, v in taken])
        block -= (-shift, *offset[:3])
        return block

    def _from(self) -> str:
        return f" from {self.source}" if self.source else ""

    def _why(self) -> str:
        if self._fatal is not None:
            return f"; reader stopped: {self._fatal}"
        why = f"; last link error: {self._link_error}" if self._link_error else ""
        if self._rejected_since:  # frames did arrive, but none decoded: say why
            why += (
                f"; {self._rejected_since} frame(s) rejected since the last sample "
                f"(last: {self.stats.last_rejected})"
            )
        return why

    def bias(self, n_samples: int = 32, timeout_s: float = 1.0) -> None:
        """Zero the readings at the present load: average ``n_samples`` and subtract (host-side)."""
        collector = _Collector(n_samples)
        with self._lock:
            self._collector = collector
        try:
            if not collector.done.wait(timeout_s):
                raise DeviceError(
                    f"load cell: bias needs {n_samples} samples, got "
                    f"{len(collector.rows)} in {timeout_s:g} s{self._why()}"
                )
        finally:
            with self._lock:
                self._collector = None
        offset = collector.mean()
        with self._lock:
            self._offset = offset

    def close(self) -> None:
        """Stop the stream and the reader thread, then release the link (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        try:
            self._stop_stream()
        finally:
            if self._thread is not None:
                self._thread.join(timeout=2.0)
            self._release()

    def _stop_stream(self) -> None:
        """Tell the sensor to stop sending (default: nothing to tell)."""

    def _release(self) -> None:
        """Close the socket or bus (default: nothing to close)."""
