"""ValveBoard against the emulated board, over a pty and over socket://: every fault named.

Timing is only ever waited on (polling with a deadline), never slept and then asserted; the one
lower bound checked (a slow boot) cannot be met early by construction.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

serial = pytest.importorskip("serial", reason="the valve board driver needs pyserial")

from softgrip_lab.core.errors import ConfigError, DeviceError
from softgrip_lab.devices.valveboard.driver import ValveBoard
from softgrip_lab.devices.valveboard.protocol import frame
from softgrip_lab.testing.valveboard.emulator import BoardEmulator
from softgrip_lab.testing.waiting import wait_until

REPO = Path(__file__).resolve().parents[2]
ZERO = {"F1": 0.0, "F2": 0.0}
MakeEmulator = Callable[..., BoardEmulator]
OpenBoard = Callable[..., ValveBoard]


@pytest.fixture(params=["pty", "socket"])
def make_emulator(request, tmp_path) -> Iterator[MakeEmulator]:
    """Start emulators on the parametrized transport (a pty behind a stable symlink, or TCP)."""
    made: list[BoardEmulator] = []

    def make(**kw) -> BoardEmulator:
        if request.param == "pty":
            emu = BoardEmulator.pty(link=tmp_path / f"ttyVALVES{len(made)}", **kw)
        else:
            emu = BoardEmulator.tcp(**kw)
        made.append(emu)
        return emu

    yield make
    for emu in made:
        emu.close()


@pytest.fixture
def emulator(make_emulator) -> BoardEmulator:
    return make_emulator()


@pytest.fixture
def open_board() -> Iterator[OpenBoard]:
    """Open drivers (200 ms reply timeout: a loaded CI machine is slow) and close them after."""
    boards: list[ValveBoard] = []

    def open_(url: str, **kw) -> ValveBoard:
        kw.setdefault("timeout_s", 0.2)
        board = ValveBoard(url, **kw)
        boards.append(board)
        return board

    yield open_
    for board in boards:
        with contextlib.suppress(DeviceError):
            board.close()


@pytest.fixture
def board(emulator, open_board) -> ValveBoard:
    return open_board(emulator.url)


# --- the happy path ------------------------------------------------------------------------


def test_set_duty_reaches_the_board_and_its_callback(make_emulator, open_board):
    seen: list[dict[str, float]] = []
    emulator = make_emulator(on_duty=seen.append)
    board = open_board(emulator.url)
    board.set_duty({"F1": 35.5, "F2": 12.0})
    assert emulator.duties() == {"F1": 35.5, "F2": 12.0}
    assert seen[-1] == {"F1": 35.5, "F2": 12.0}
    board.set_duty({"F2": 3.04})
    assert emulator.duties() == {"F1": 35.5, "F2": 3.0}


def test_status_reports_duties_watchdog_and_firmware(emulator, board):
    board.set_duty({"F1": 20.0})
    st = board.status()
    assert (st.duty, st.watchdog, st.watchdog_ms, st.firmware) == (
        {"F1": 20.0, "F2": 0.0},
        "armed",
        300,
        "1.0",
    )
    assert (board.firmware, board.board_channels) == ("1.0", ("F1", "F2"))


def test_connecting_sets_the_watchdog_period_and_vents(make_emulator, open_board):
    emulator = make_emulator()
    open_board(emulator.url, watchdog_ms=500, heartbeat_s=0.1)
    assert emulator.watchdog_ms == 500
    assert [line.split()[0] for line in emulator.received()[:2]] == ["W", "V"]
    assert emulator.events()[:3] == ["host connected", "boot", "ready"]


def test_set_duty_clamps_like_the_simulated_valves_and_checks_channels(emulator, board):
    board.set_duty({"F1": 150.0, "F2": -3.0})
    assert emulator.duties() == {"F1": 100.0, "F2": 0.0}
    n = len(emulator.received())
    with pytest.raises(ConfigError, match="unknown channel 'F3'"):
        board.set_duty({"F3": 1.0})
    with pytest.raises(ConfigError, match="finite"):
        board.set_duty({"F1": math.nan})
    board.set_duty({})
    assert len(emulator.received()) == n  # nothing went out


def test_vent_is_idempotent(emulator, board):
    board.set_duty({"F1": 50.0, "F2": 50.0})
    board.vent()
    board.vent()
    assert emulator.duties() == ZERO


def test_close_vents_stops_the_heartbeat_and_is_idempotent(emulator, board):
    board.set_duty({"F1": 50.0})
    board.close()
    assert emulator.duties() == ZERO
    assert emulator.received()[-1].startswith("V ")
    n = len(emulator.received())
    board.close()
    with pytest.raises(DeviceError, match="closed"):
        board.set_duty({"F1": 1.0})
    wait_until(lambda: emulator.watchdog == "idle", 1.0, what="the board to stay vented")
    assert len(emulator.received()) == n


# --- noise and corruption ------------------------------------------------------------------


def test_garbage_lines_between_replies_are_skipped(emulator, board):
    before = board.stats.garbage
    emulator.inject_garbage()
    emulator.inject_garbage(b"\x00\xff\xfe binary noise\n")
    board.set_duty({"F1": 10.0})
    emulator.inject_garbage(b"more noise without a checksum\r\n")
    assert board.status().duty["F1"] == 10.0
    wait_until(lambda: board.stats.garbage >= before + 3, 2.0, what="three garbage lines")


def test_stale_replies_are_skipped(emulator, board):
    emulator.inject_garbage(frame("OK 60000"))  # a valid reply to a seq nobody waits for
    board.set_duty({"F1": 10.0})
    wait_until(lambda: board.stats.stale >= 1, 2.0, what="the stale reply")
    assert emulator.duties()["F1"] == 10.0


def test_a_corrupted_reply_is_resent_and_succeeds(emulator, board):
    board.pause_heartbeat()  # exact traffic: nothing but our command
    resends, corrupt = board.stats.resends, board.stats.corrupt
    emulator.corrupt_next_reply()
    board.set_duty({"F1": 42.0})
    assert emulator.duties()["F1"] == 42.0
    assert (board.stats.resends, board.stats.corrupt) == (resends + 1, corrupt + 1)


def test_err_crc_from_the_board_makes_the_driver_resend(emulator, board):
    board.pause_heartbeat()
    emulator.corrupt_next_command()
    board.set_duty({"F2": 7.5})
    assert emulator.duties()["F2"] == 7.5
    mangled, resent = emulator.received()[-2:]
    assert mangled.startswith("E ") and resent.startswith("D ")
    assert mangled.split()[1] == resent.split()[1]  # the same seq


def test_persistent_corruption_raises_after_the_retries(emulator, open_board):
    board = open_board(emulator.url, retries=2)
    board.pause_heartbeat()
    emulator.corrupt_next_n(1000)
    with pytest.raises(DeviceError, match=r"no valid reply to D \d+ in 3 tries of 200 ms: 3 corr"):
        board.set_duty({"F1": 30.0})
    emulator.corrupt_next_n(0)
    board.vent()  # the link itself is fine
    assert emulator.duties() == ZERO


def test_a_silent_board_raises_within_the_timeout(emulator, open_board):
    board = open_board(emulator.url, timeout_s=0.05, retries=3)
    board.pause_heartbeat()
    emulator.go_silent()
    t0 = time.monotonic()
    with pytest.raises(DeviceError, match=r"no reply to D \d+ within 50 ms \(4 tries\)"):
        board.set_duty({"F1": 30.0})
    assert time.monotonic() - t0 < 4 * 0.05 + 1.0
    emulator.go_silent(False)
    board.vent()


# --- boot ------------------------------------------------------------------------------------


def test_the_ready_wait_honours_a_slow_boot(make_emulator, open_board):
    emulator = make_emulator(ready_delay_s=0.8)
    t0 = time.monotonic()
    board = open_board(emulator.url, ready_timeout_s=5.0)
    assert time.monotonic() - t0 >= 0.8  # READY cannot come earlier: it waited for it
    assert board.firmware == "1.0"
    assert not any(line.startswith("S ") for line in emulator.received())  # no probe needed


def test_no_ready_line_times_out_with_a_clear_message(emulator, open_board):
    emulator.set_ready_delay(math.inf)
    with pytest.raises(
        DeviceError,
        match=r"no READY line within 0\.3 s of opening the port "
        r"and no answer to a status query",
    ):
        open_board(emulator.url, ready_timeout_s=0.3, timeout_s=0.05)


def test_closing_and_reopening_at_once_resets_the_board_again(emulator, open_board):
    first = open_board(emulator.url)
    first.set_duty({"F1": 10.0})
    first.close()
    second = open_board(emulator.url, ready_timeout_s=10.0)
    assert emulator.boots == 2  # like the DTR auto-reset of a real Arduino
    assert not any(line.startswith("S ") for line in emulator.received())  # READY, no probe
    second.set_duty({"F2": 20.0})
    assert emulator.duties() == {"F1": 0.0, "F2": 20.0}


def test_a_board_that_does_not_reset_on_open_is_probed(make_emulator, open_board):
    emulator = make_emulator(resets_on_open=False)
    board = open_board(emulator.url, ready_timeout_s=0.2)
    assert board.firmware == "1.0"
    assert emulator.received()[0].startswith("S ")
    board.set_duty({"F1": 5.0})
    assert emulator.duties()["F1"] == 5.0


def test_a_board_reset_mid_run_is_reported_and_recovered(emulator, board):
    board.pause_heartbeat()
    board.set_duty({"F1": 60.0})
    emulator.reset()  # a brown-out: READY arrives unasked
    assert emulator.duties() == ZERO
    with pytest.raises(DeviceError, match="the board reset"):
        board.set_duty({"F1": 61.0})
    board.ensure_connected()
    board.set_duty({"F1": 62.0})
    assert emulator.duties()["F1"] == 62.0


def test_the_configured_channels_must_exist_on_the_board(make_emulator, open_board):
    emulator = make_emulator(channels=("A", "B"))
    with pytest.raises(DeviceError, match="the board has channels A,B; F1,F2 missing"):
        open_board(emulator.url)
    board = open_board(emulator.url, channels=("B",))
    board.set_duty({"B": 12.5})
    assert emulator.duties() == {"A": 0.0, "B": 12.5}


def test_loop_url_opens_but_never_becomes_ready():
    with pytest.raises(DeviceError, match=r"loop://: no READY line within 0\.1 s"):
        ValveBoard("loop://", ready_timeout_s=0.1, timeout_s=0.02)


def test_a_missing_port_is_a_device_error_from_pyserials(tmp_path):
    with pytest.raises(DeviceError, match="cannot open the port") as info:
        ValveBoard(str(tmp_path / "ttyNONE"))
    assert isinstance(info.value.__cause__, serial.SerialException)


def test_a_malformed_url_is_a_config_error():
    with pytest.raises(ConfigError, match="nosuch://x"):
        ValveBoard("nosuch://x")


# --- link loss and reconnecting --------------------------------------------------------------


def test_a_disconnect_mid_run_attempts_a_vent_then_raises(emulator, board):
    board.set_duty({"F1": 50.0})
    board.pause_heartbeat()  # so that our call, not the heartbeat, finds the broken link
    vents = board.stats.vent_attempts
    emulator.disconnect()
    with pytest.raises(DeviceError, match=r"link lost during D \d+: .*vent attempt failed") as info:
        board.set_duty({"F1": 55.0})
    assert isinstance(info.value.__cause__, serial.SerialException)
    assert board.stats.vent_attempts == vents + 1
    with pytest.raises(DeviceError, match="ensure_connected"):
        board.set_duty({"F1": 55.0})
    with pytest.raises(DeviceError, match="cannot vent.*watchdog vents within 300 ms"):
        board.vent()
    board.close()  # nothing left to vent through: no second error


def test_a_disconnect_while_idle_is_found_by_the_heartbeat(emulator, board):
    board.set_duty({"F1": 50.0})
    emulator.disconnect()
    wait_until(lambda: board.heartbeat_error is not None, 2.0, what="the heartbeat to fail")
    assert "link lost during H" in str(board.heartbeat_error)
    with pytest.raises(DeviceError, match="link lost"):
        board.set_duty({"F1": 55.0})


def test_reconnect_backs_off_until_the_board_is_back(emulator, open_board):
    delays: list[float] = []

    def sleep(s: float) -> None:
        delays.append(s)
        if len(delays) == 2:
            emulator.restart()

    board = open_board(emulator.url, sleep=sleep)
    board.set_duty({"F1": 50.0})
    board.pause_heartbeat()
    emulator.disconnect()
    with pytest.raises(DeviceError):
        board.set_duty({"F1": 50.0})
    board.resume_heartbeat()
    board.ensure_connected()
    assert delays == [0.1, 0.2]
    assert (board.stats.reconnects, emulator.boots) == (1, 2)
    board.set_duty({"F2": 25.0})
    assert emulator.duties() == {"F1": 0.0, "F2": 25.0}


def test_reconnect_gives_up_after_its_budget(emulator, open_board):
    delays: list[float] = []
    board = open_board(emulator.url, sleep=delays.append, reconnect_max_s=1.0)
    emulator.disconnect()
    with pytest.raises(DeviceError, match="gave up reconnecting after 3 attempts over 0.7 s"):
        board.reconnect()
    assert delays == [0.1, 0.2, 0.4]


# --- the watchdog ----------------------------------------------------------------------------


def _last(emulator: BoardEmulator, kind: str, text: str) -> float:
    return max(t for t, k, s in emulator.history() if k == kind and s.startswith(text))


def test_the_watchdog_vents_when_the_host_goes_quiet(emulator, board):
    board.set_duty({"F1": 40.0, "F2": 20.0})
    board.pause_heartbeat()
    wait_until(lambda: emulator.duties() == ZERO, 0.3 + 1.5, what="the watchdog to vent")
    assert emulator.watchdog == "tripped"
    quiet = _last(emulator, "event", "watchdog tripped") - _last(emulator, "rx", "")
    assert quiet >= 0.3
    with pytest.raises(DeviceError, match="watchdog tripped"):
        board.set_duty({"F1": 40.0})
    board.vent()  # re-arms
    board.resume_heartbeat()
    board.set_duty({"F1": 40.0})
    assert emulator.duties()["F1"] == 40.0


def test_the_heartbeat_keeps_the_watchdog_fed_for_many_periods(emulator, board):
    board.set_duty({"F1": 40.0})
    beats = board.stats.heartbeats
    end = time.monotonic() + 4 * 0.3
    while time.monotonic() < end:
        assert emulator.watchdog == "armed"
        time.sleep(0.01)
    assert emulator.duties()["F1"] == 40.0
    assert board.stats.heartbeats - beats >= 5


def test_ensure_connected_re_arms_a_tripped_watchdog(emulator, board):
    board.set_duty({"F1": 40.0})
    board.pause_heartbeat()
    wait_until(lambda: emulator.watchdog == "tripped", 2.0, what="the watchdog to trip")
    board.resume_heartbeat()
    board.ensure_connected()
    assert emulator.watchdog == "idle"
    board.set_duty({"F1": 41.0})
    assert emulator.duties()["F1"] == 41.0


CHILD = """
import sys, time
from softgrip_lab.devices.valveboard.driver import ValveBoard
board = ValveBoard(sys.argv[1], timeout_s=0.2)
board.set_duty({"F1": 40.0})
time.sleep(120)
"""


def test_a_killed_host_leaves_the_board_to_its_watchdog(emulator):
    path = os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")])
    env = {**os.environ, "PYTHONPATH": path}
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, emulator.url],
        cwd=REPO,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        wait_until(
            lambda: emulator.duties()["F1"] == 40.0 or proc.poll() is not None,
            30.0,
            what="the host process to inflate F1",
        )
        assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        wait_until(lambda: emulator.duties() == ZERO, 0.3 + 1.5, what="the watchdog to vent")
        assert "watchdog tripped" in emulator.events()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        if proc.stderr:
            proc.stderr.close()
