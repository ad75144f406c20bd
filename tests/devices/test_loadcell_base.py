"""The streaming base's checks, driven by hand: a manual clock, samples published directly."""

from __future__ import annotations

import threading

import pytest

from softgrip_lab.core.errors import DeviceError
from softgrip_lab.core.interfaces import LoadCell
from softgrip_lab.devices.loadcell.codec import describe_oem_status
from softgrip_lab.devices.loadcell.streaming import StreamingLoadCell


class ManualClock:
    """A clock the test moves."""

    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


class Fed(StreamingLoadCell):
    """A load cell whose reader thread does nothing; the test publishes samples."""

    def __init__(self, clock: ManualClock, **kw: object) -> None:
        super().__init__(clock=clock, **kw)  # type: ignore[arg-type]
        self.released = False

    def _step(self) -> None:
        self._stop.wait(0.01)

    def _release(self) -> None:
        self.released = True


W = (1.0, -2.0, 3.0, 0.1, -0.2, 0.3)


@pytest.fixture
def clock() -> ManualClock:
    return ManualClock()


def test_newest_sample_with_its_receipt_time(clock: ManualClock) -> None:
    cell = Fed(clock)
    assert isinstance(cell, LoadCell)
    cell._publish(W, 0)
    clock.t += 0.01
    cell._publish((5.0, 0, 0, 0, 0, 0), 0)
    w = cell.read_wrench()
    assert (w.fx, w.t_s) == (5.0, pytest.approx(100.01))


def test_no_data_yet(clock: ManualClock) -> None:
    with pytest.raises(DeviceError, match=r"load cell: no data yet \(limit 50 ms\)"):
        Fed(clock).read_wrench()


def test_stale_reports_age_and_limit(clock: ManualClock) -> None:
    cell = Fed(clock)
    cell._publish(W, 0)
    clock.t += 0.049
    cell.read_wrench()
    clock.t += 0.071
    with pytest.raises(DeviceError) as err:
        cell.read_wrench()
    assert str(err.value) == "load cell: no data for 120 ms (stale; limit 50 ms)"


def test_stale_quotes_the_last_link_error(clock: ManualClock) -> None:
    cell = Fed(clock, max_age_s=0.2)
    cell._publish(W, 0)
    cell._link_failed("RDT receive from 10.0.0.1:49152: [Errno 111] Connection refused")
    clock.t += 0.5
    with pytest.raises(DeviceError, match=r"500 ms \(stale; limit 200 ms\); last link error: RDT"):
        cell.read_wrench()


def test_status_fault_named(clock: ManualClock) -> None:
    cell = Fed(clock, status_width=4, describe_status=describe_oem_status)
    cell._publish(W, 0x8020)
    with pytest.raises(DeviceError) as err:
        cell.read_wrench()
    assert str(err.value) == "load cell status 0x8020: supply voltage too low, any error"
    cell._publish(W, 0)  # the fault clears with the next healthy sample
    assert cell.read_wrench().fx == 1.0


def test_error_frames_reported_once(clock: ManualClock) -> None:
    cell = Fed(clock)
    cell._publish(W, 0)
    cell._error_frame("error frame id 0x20000004 data [00 08 00 00 00 00 00 00]")
    cell._error_frame("error frame id 0x20000004 data [00 10 00 00 00 00 00 00]")
    with pytest.raises(DeviceError, match=r"2 CAN error frame\(s\) since the last read .*10 00"):
        cell.read_wrench()
    assert cell.read_wrench().fx == 1.0
    assert cell.stats.error_frames == 2


def test_overload_beyond_rated_range(clock: ManualClock) -> None:
    cell = Fed(clock, ranges=(32.0, 32.0, 100.0, 2.5, 2.5, 2.5))
    cell._publish((0, 0, -120.5, 0, 0, 0), 0)
    with pytest.raises(DeviceError, match=r"overload: fz = -120.500 N beyond the rated \+/-100 N"):
        cell.read_wrench()
    cell._publish((0, 0, 0, 0, 0, 2.6), 0)
    with pytest.raises(DeviceError, match=r"tz = 2.600 N m"):
        cell.read_wrench()


def test_host_bias_averages_and_subtracts(clock: ManualClock) -> None:
    cell = Fed(clock)
    done = threading.Event()

    def feed() -> None:
        for k in range(4):
            cell._publish((1.0 + k, 0, 0, 0, 0, 2.0), 0)
        done.set()

    t = threading.Timer(0.05, feed)
    t.start()
    cell.bias(n_samples=4, timeout_s=2.0)
    done.wait(2.0)
    cell._publish((10.0, 0, 0, 0, 0, 2.0), 0)
    w = cell.read_wrench()
    assert (w.fx, w.tz) == (pytest.approx(10.0 - 2.5), pytest.approx(0.0))


def test_bias_timeout(clock: ManualClock) -> None:
    cell = Fed(clock)
    with pytest.raises(DeviceError, match="bias needs 8 samples, got 0"):
        cell.bias(n_samples=8, timeout_s=0.05)


def test_dead_reader_is_reported(clock: ManualClock) -> None:
    class Broken(Fed):
        def _step(self) -> None:
            raise RuntimeError("decoder bug")

    cell = Broken(clock)
    cell._publish(W, 0)
    cell._start("broken")
    assert not cell.wait_for_data(2.0, count=2)
    with pytest.raises(DeviceError, match="reader stopped: RuntimeError: decoder bug"):
        cell.read_wrench()


def test_close_stops_thread_and_releases_once(clock: ManualClock) -> None:
    cell = Fed(clock)
    cell._start("fed")
    cell.close()
    cell.close()
    assert cell.released and cell._thread is not None and not cell._thread.is_alive()
