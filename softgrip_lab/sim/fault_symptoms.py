"""What the simulated devices show under an injected fault: the real drivers' symptoms and texts.

Each text follows the message the real driver gives for the same fault (``devices/valveboard``,
``devices/loadcell/base.py``, ``devices/franka.py``), so an injected fault reads the same in a
run's data whether the twin or an emulator behind a real driver showed it.
"""

from __future__ import annotations

from softgrip_lab.devices.loadcell.streaming import error_frames_message

VALVE_BOARD = "valve board (simulated)"
WATCHDOG_MS = 300  # the firmware's default watchdog period (valve_board.ino)
TIMEOUT_MS, TRIES = 50, 4  # the driver's reply timeout and tries (one send, three resends)
CAMERA_MAX_AGE_S = 0.2  # the camera driver's default max_age_s: an older frame is stale
LOADCELL_MAX_AGE_S = 0.05  # the load-cell drivers' default max_age_s
LOADCELL_STATUS = 0x8000_0000  # a Net F/T status word with its top bit set
OVERLOAD_FZ_N = 150.0  # added to Fz: beyond the Gamma's rated 100 N
ERROR_FRAME = "error frame id 0x20000004 data [00 08 00 00 00 00 00 00]"  # a CAN controller error
ARM_FAULT = "arm (simulated): the arm stopped on a fault (reflex) and refuses moves"


def valve_board_error(fault: str, letter: str) -> str:
    """The driver's error for command ``letter`` (D, V) on a board showing ``fault``."""
    if fault == "disconnect" and letter == "V":
        return (
            f"{VALVE_BOARD}: cannot vent: link lost (cable pulled); the board's watchdog "
            f"vents within {WATCHDOG_MS} ms of the last command"
        )
    if fault == "disconnect":
        return (
            f"{VALVE_BOARD}: link lost during {letter}: cable pulled; vent attempt failed; "
            f"the board's watchdog vents within {WATCHDOG_MS} ms"
        )
    if fault == "timeout":
        return f"{VALVE_BOARD}: no reply to {letter} within {TIMEOUT_MS} ms ({TRIES} tries)"
    if fault == "corrupt_reply":
        return (
            f"{VALVE_BOARD}: no valid reply to {letter} in {TRIES} tries of {TIMEOUT_MS} ms: "
            f"{TRIES} corrupt"
        )
    return (
        f"{VALVE_BOARD}: the board's watchdog tripped (no command for {WATCHDOG_MS} ms) and "
        "vented; vent() re-arms it"
    )


def error_frame_error(total: int) -> str:
    """The CAN drivers' error for one new error frame (``total`` so far)."""
    return error_frames_message(1, ERROR_FRAME, total)
