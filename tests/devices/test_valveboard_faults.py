"""The valve-board emulator's injected faults, and the twin's valves showing them in the driver's
words (so a run's reason reads the same on the twin and behind the real driver)."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("serial", reason="the valve board driver needs pyserial")

from softgrip_lab.core.errors import DeviceError
from softgrip_lab.devices.valveboard.driver import ValveBoard
from softgrip_lab.sim.drivers import SimValves
from softgrip_lab.sim.params import SimParams
from softgrip_lab.sim.world import Scene, SimWorld
from softgrip_lab.testing.hil import BoardFaults
from softgrip_lab.testing.valveboard.emulator import BoardEmulator

OPEN = {"F1": 40.0, "F2": 30.0}
ZERO = {"F1": 0.0, "F2": 0.0}


@pytest.fixture
def emulator(tmp_path: Path) -> Iterator[BoardEmulator]:
    emu = BoardEmulator.pty(link=tmp_path / "ttyVALVES")
    yield emu
    emu.close()


@pytest.fixture
def board(emulator: BoardEmulator) -> Iterator[ValveBoard]:
    # the driver's defaults (50 ms, 3 resends): the texts the twin copies quote them
    b = ValveBoard(emulator.url)
    yield b
    try:
        b.close()
    except DeviceError:
        pass


def _sim_valves() -> SimValves:
    return SimValves(SimWorld(SimParams(), Scene(present=False), 0.1, seed=0))


def _words(message: str) -> str:
    """The message without who said it and without sequence numbers."""
    text = re.sub(r"^valve board (on \S+|\(simulated\)): ", "", message)
    return re.sub(r"\b([DHV]) \d+\b", r"\1", text)


def test_trip_watchdog_vents_an_open_board_and_the_driver_says_so(emulator, board) -> None:
    board.set_duty(OPEN)
    emulator.trip_watchdog()
    assert emulator.watchdog == "tripped" and emulator.duties() == ZERO
    with pytest.raises(DeviceError, match="watchdog tripped") as info:
        board.set_duty(OPEN)
    board.vent()  # re-arms
    assert emulator.watchdog == "idle"
    board.set_duty(OPEN)
    assert emulator.duties() == OPEN
    sim = _sim_valves()
    sim.set_duty(OPEN)
    sim.start_fault("watchdog_trip", None)
    with pytest.raises(DeviceError) as sim_info:
        sim.set_duty(OPEN)
    assert _words(str(sim_info.value)) == _words(str(info.value))


def test_trip_watchdog_leaves_a_vented_board_alone(emulator, board) -> None:
    emulator.trip_watchdog()
    assert emulator.watchdog == "idle"
    board.set_duty(OPEN)
    assert emulator.duties() == OPEN


@pytest.mark.parametrize("fault", ["timeout", "corrupt_reply"])
def test_lost_replies_the_board_still_obeys_and_the_twin_says_the_same(
    fault: str, emulator, board
) -> None:
    target = BoardFaults(emulator)
    board.pause_heartbeat()  # so that the vent, not a heartbeat, meets the fault first
    board.set_duty(OPEN)
    target.start_fault(fault, None)
    with pytest.raises(DeviceError) as info:
        board.vent()
    assert emulator.duties() == ZERO  # executed, just never confirmed
    target.end_fault(fault)
    board.set_duty(OPEN)  # replies are back: the same connection carries on
    assert emulator.duties() == OPEN
    sim = _sim_valves()
    sim.set_duty(OPEN)
    sim.start_fault(fault, None)
    with pytest.raises(DeviceError) as sim_info:
        sim.vent()
    assert _words(str(sim_info.value)) == _words(str(info.value))


def test_a_pulled_cable_plugged_back_keeps_the_port_name(emulator, board) -> None:
    target = BoardFaults(emulator)
    url = emulator.url
    board.pause_heartbeat()  # so that the duty command, not a heartbeat, finds the cut
    target.start_fault("disconnect", None)
    with pytest.raises(DeviceError, match="link lost during") as info:
        board.set_duty(OPEN)
    target.end_fault("disconnect")
    assert emulator.url == url
    again = ValveBoard(url)  # the next trial's driver opens the same name
    try:
        again.set_duty(OPEN)
        assert emulator.duties() == OPEN
    finally:
        again.close()
    sim = _sim_valves()
    sim.start_fault("disconnect", None)
    with pytest.raises(DeviceError) as sim_info:
        sim.set_duty(OPEN)
    for words in (
        "link lost during D",
        "vent attempt failed; the board's watchdog vents within 300 ms",
    ):
        assert words in _words(str(info.value)) and words in _words(str(sim_info.value))
