"""Hardware in the loop on this machine: the real valve-board and load-cell drivers talk over a
pty and loopback UDP to emulators of the devices, which the twin's physics feeds.

The bending still comes from the simulated rig; the valves' duties reach the twin only through
the emulated board (so the firmware's watchdog and vent really act on the fingers), and the load
cell's readings come back through the RDT protocol. The clock is real time.

Faults in the rig's schedule for the valves and the load cell are injected into the emulators
(the real drivers then meet them as they would on the bench); camera and arm faults go to the
simulated bending sensor and arm, as on the twin.
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from softgrip_lab.devices.loadcell.streaming import GAMMA_RANGE
from softgrip_lab.rig.assembly import RigHooks
from softgrip_lab.rig.fault_injection import FaultTarget
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.sim import fault_symptoms as sim_faults
from softgrip_lab.sim.world import SimWorld
from softgrip_lab.testing.loadcell.emulator_udp import NetFTUdpEmulator
from softgrip_lab.testing.valveboard.emulator import BoardEmulator

COUNTS = 1_000_000.0  # counts per N and per N m of the emulated Net F/T
# The emulated board is a thread of this process: its reply waits for the same CPUs and GIL
# as the driver, so a busy host delays it (D round trip on 2 cores at a load of 5: p99 17-40 ms,
# max 28-80 ms; bench/hil_reply_time.py), which a real board's firmware never does. The
# driver's 50 ms default stays for real hardware; the bench gives each try this much.
REPLY_TIMEOUT_MS = 500
_NO_LOAD = (0.0,) * 6


class BoardFaults:
    """Valve-board faults on the emulated board: the cable, its replies, its watchdog."""

    def __init__(self, board: BoardEmulator) -> None:
        self.board = board

    def start_fault(self, fault: str, finger: str | None) -> None:
        """Pull the cable, go silent, corrupt every reply, or trip the watchdog."""
        if fault == "disconnect":
            self.board.disconnect()
        elif fault == "timeout":
            self.board.go_silent()
        elif fault == "corrupt_reply":
            self.board.corrupt_next_n(1 << 30)
        else:
            self.board.trip_watchdog()

    def end_fault(self, fault: str) -> None:
        """Plug the cable back in, reply again, stop corrupting (a trip stays latched)."""
        if fault == "disconnect":
            self.board.restart()
        elif fault == "timeout":
            self.board.go_silent(False)
        elif fault == "corrupt_reply":
            self.board.corrupt_next_n(0)


class NetFTFaults:
    """Load-cell faults on the emulated Net F/T box."""

    def __init__(self, box: NetFTUdpEmulator) -> None:
        self.box = box

    def start_fault(self, fault: str, finger: str | None) -> None:
        """Stop streaming, send malformed packets, set the status word, or overload Fz."""
        if fault == "timeout":
            self.box.silent = True
        elif fault == "error_frame":  # UDP has no error frames: the datagrams arrive garbled
            self.box.malformed = True
        elif fault == "status_fault":
            self.box.status = sim_faults.LOADCELL_STATUS
        else:
            self.box.extra_load = (0.0, 0.0, sim_faults.OVERLOAD_FZ_N, 0.0, 0.0, 0.0)

    def end_fault(self, fault: str) -> None:
        """Back to a healthy box."""
        self.box.silent = self.box.malformed = False
        self.box.status, self.box.extra_load = 0, _NO_LOAD


class HilBench:
    """Emulated valve board and Net F/T, wired to the simulated world of each trial of a run
    that is handed the bench's :attr:`hooks`."""

    def __init__(self, watchdog_ms: int = 300, loadcell_max_age_s: float = 0.8) -> None:
        # 0.8 s, not a real rig's 0.25 s: the emulated Net F/T is a Python thread on a shared
        # host, whose first packet once came 307 ms after the stream start (the suite on 2 cores)
        self.world: SimWorld | None = None
        self.watchdog_ms = watchdog_ms
        self.loadcell_max_age_s = loadcell_max_age_s
        self._dir = Path(tempfile.mkdtemp(prefix="sglab-hil-"))
        # a stable name: a cable pulled and plugged back in keeps the port's address
        self.board = BoardEmulator.pty(self._dir / "valve-board", on_duty=self._duty)
        self.ft = NetFTUdpEmulator(
            counts_per_force=COUNTS,
            counts_per_torque=COUNTS,
            wrench_source=self._wrench,
            rate_hz=500.0,
        )
        self.hooks = RigHooks(world=(self.attach,), fault_resolvers=(self.fault_target,))
        """What a run on this bench hands the rig's assembly (``run_loaded(..., hooks=)``)."""

    def fault_target(self, role: str, spec: Mapping[str, Any]) -> FaultTarget | None:
        """The emulator behind a rig-file device entry, if it is one of this bench's."""
        if role == "valves" and spec.get("port") == self.board.url:
            return BoardFaults(self.board)
        host, port = self.ft.address
        if role == "loadcell" and (spec.get("host"), spec.get("port")) == (host, port):
            return NetFTFaults(self.ft)
        return None

    def attach(self, world: SimWorld) -> None:
        """Feed this trial's world from now on."""
        self.world = world

    def _duty(self, duties: dict[str, float]) -> None:
        if self.world is not None:
            self.world.set_duty(duties)

    def _wrench(self) -> tuple[float, ...]:
        if self.world is None:
            return (0.0,) * 6
        w = self.world.wrench()
        return (w.fx, w.fy, w.fz, w.tx, w.ty, w.tz)

    def rig(self, base: RigFile | None = None, Ts_s: float = 0.1) -> RigFile:
        """A real-time rig with the real drivers pointed at the emulators."""
        host, port = self.ft.address
        devices: dict[str, Any] = {
            "bending": {"driver": "sim"},
            "valves": {
                "driver": "board",
                "port": self.board.url,
                "watchdog_ms": self.watchdog_ms,
                "timeout_ms": REPLY_TIMEOUT_MS,
            },
            "loadcell": {
                "driver": "netft_udp",
                "host": host,
                "port": port,
                "counts_per_force": COUNTS,
                "counts_per_torque": COUNTS,
                "max_age_s": self.loadcell_max_age_s,
                "range_N": list(GAMMA_RANGE[:3]),
                "range_Nm": list(GAMMA_RANGE[3:]),
            },
            "arm": {"driver": "stub"},
        }
        data = (base or RigFile()).model_dump()
        data.update(name="hil", clock="realtime", Ts_s=Ts_s, devices=devices)
        return RigFile.model_validate(data)

    def close(self) -> None:
        """Stop the emulators (once; a second call does nothing)."""
        if getattr(self, "_closed", False):
            return
        self._closed = True
        self.board.close()
        self.ft.close()
        shutil.rmtree(self._dir, ignore_errors=True)
