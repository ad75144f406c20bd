"""Every exit path of a trial vents the valves: success, failure, driver crash, Ctrl-C.

The faults come from test drivers registered through the public driver registry (the same way a
lab's own driver plugs in), wrapping the simulated devices.
"""

from __future__ import annotations

import json
from typing import Any

import pytest

from softgrip_lab.core.errors import DeviceError, RunInterrupted, VentFailed
from softgrip_lab.devices.driver_registry import register_driver
from softgrip_lab.rig.rigfile import load_rig_text
from softgrip_lab.sim.drivers import SimBending, SimValves

BOARDS: list[RecordingValves] = []


class RecordingValves(SimValves):
    """Simulated valves that remember every command (what the board would have been told)."""

    def __init__(self, world: Any, fail_vent: bool = False) -> None:
        super().__init__(world)
        self.fail_vent = fail_vent
        self.world = world
        self.commands: list[str] = []
        BOARDS.append(self)

    def set_duty(self, duty_pct) -> None:  # type: ignore[override]
        super().set_duty(duty_pct)
        self.commands.append("duty")

    def vent(self) -> None:
        if self.fail_vent:
            raise OSError("serial port gone")
        super().vent()
        self.commands.append("vent")
        assert all(d == 0.0 for d in self.world.duty().values())


def vented_trials() -> int:
    """How many trials' boards were vented after their last duty command."""
    return sum(1 for b in BOARDS if b.commands and b.commands[-1] == "vent")


class FaultyBending(SimBending):
    """Simulated bending that raises ``exc`` on the n-th read."""

    def __init__(self, world: Any, after: int, exc: BaseException) -> None:
        super().__init__(world)
        self.left, self.exc = after, exc

    def read_bending(self):  # type: ignore[override]
        self.left -= 1
        if self.left < 0:
            raise self.exc
        return super().read_bending()


@register_driver("valves", "test_recording")
def _valves(spec: dict, env: Any) -> RecordingValves:
    return RecordingValves(env.world(), fail_vent=spec.get("fail_vent", False))


@register_driver("bending", "test_faulty")
def _bending(spec: dict, env: Any) -> FaultyBending:
    exc = {
        "device": DeviceError("camera unplugged"),
        "interrupt": KeyboardInterrupt(),
        "bug": ValueError("frame has no markers"),
    }[spec["fault"]]
    return FaultyBending(env.world(), spec["after"], exc)


def rig(fault: str | None = None, after: int = 50, fail_vent: bool = False):
    bending = (
        f"{{driver: test_faulty, fault: {fault}, after: {after}}}" if fault else "{driver: sim}"
    )
    return load_rig_text(
        f"devices:\n  bending: {bending}\n"
        f"  valves: {{driver: test_recording, fail_vent: {str(fail_vent).lower()}}}\n",
        "test-rig.yaml",
    )


PROTOCOL = """
name: grasp
parameters: {mu: 1}
sweep: {grid: {mu: [1, 2]}}
object: {radius_mm: 20, x_mm: 0, y_mm: 150}
steps:
  - kind: ramp
    finger: F1
    slope_deg_s: 4
  - kind: wait_for_contact
    finger: F1
    timeout_s: 30
    then_mu: ${mu}
  - kind: wait
    duration_s: 2
"""


@pytest.fixture(autouse=True)
def _clear() -> None:
    BOARDS.clear()


def _last_event(run_dir, i: int) -> dict:
    lines = (run_dir / "trials" / f"{i:03d}" / "events.jsonl").read_text().splitlines()
    return json.loads(lines[-1])


def test_a_completed_trial_vents(run_text) -> None:
    run = run_text(PROTOCOL, rig())
    assert list(run.summary["status"]) == ["completed", "completed"]
    assert len(BOARDS) == 2 and vented_trials() == 2


def test_a_driver_crash_aborts_the_trial_vents_and_the_sweep_goes_on(run_text) -> None:
    run = run_text(PROTOCOL, rig("device", after=40))
    assert list(run.summary["status"]) == ["aborted", "aborted"]
    assert "camera unplugged" in run.summary["reason"][0]
    assert len(BOARDS) == 2 and vented_trials() == 2
    samples = (run.dir / "trials" / "000" / "samples.csv").read_text().splitlines()
    assert len(samples) == 1 + 40  # header + every tick before the crash: nothing lost
    assert _last_event(run.dir, 0)["status"] == "aborted"


def test_ctrl_c_vents_marks_the_run_aborted_and_keeps_the_data(run_text, tmp_path) -> None:
    with pytest.raises(RunInterrupted):
        run_text(PROTOCOL, rig("interrupt", after=30))
    assert len(BOARDS) == 1 and vented_trials() == 1
    run_dir = tmp_path / "run0"
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["status"] == "aborted" and "interrupted" in manifest["reason"]
    assert len((run_dir / "trials" / "000" / "samples.csv").read_text().splitlines()) == 31
    assert not (run_dir / "trials" / "001").exists()
    end = _last_event(run_dir, 0)
    assert (end["event"], end["status"]) == ("trial_end", "aborted")
    assert "interrupted" in end["reason"]


def test_an_exception_in_a_step_fails_its_trial_located_vents_and_the_sweep_goes_on(
    run_text, monkeypatch
) -> None:
    from softgrip_lab.steps.timing import WaitStep

    def broken(self, ctx):
        yield
        raise RuntimeError("a bug in the step")

    monkeypatch.setattr(WaitStep, "run", broken)
    run = run_text(PROTOCOL, rig())
    assert list(run.summary["status"]) == ["failed", "failed"]
    reason = "steps[2] (wait): RuntimeError: a bug in the step"
    assert list(run.summary["reason"]) == [reason, reason]
    assert len(BOARDS) == 2 and vented_trials() == 2
    end = _last_event(run.dir, 0)
    assert (end["event"], end["status"], end["reason"]) == ("trial_end", "failed", reason)


def test_an_unexpected_exception_outside_the_steps_is_recorded_as_what_it_was(run_text) -> None:
    run = run_text(PROTOCOL, rig("bug", after=30))
    assert list(run.summary["status"]) == ["failed", "failed"]
    assert run.summary["reason"][0] == "ValueError: frame has no markers"  # not "interrupted"
    assert len(BOARDS) == 2 and vented_trials() == 2
    assert _last_event(run.dir, 1)["reason"] == "ValueError: frame has no markers"


def test_a_failed_vent_stops_the_run_loudly(run_text, tmp_path) -> None:
    with pytest.raises(VentFailed, match="serial port gone"):
        run_text(PROTOCOL, rig(fail_vent=True))
    manifest = json.loads((tmp_path / "run0" / "manifest.json").read_text())
    assert manifest["status"] == "failed" and "VentFailed" in manifest["reason"]
    assert not (tmp_path / "run0" / "trials" / "001").exists()


class GappyBending(SimBending):
    """Simulated bending whose F1 markers vanish for ``gap`` ticks from tick ``start`` on."""

    def __init__(self, world: Any, start: int, gap: int) -> None:
        super().__init__(world)
        self.k, self.start, self.gap = 0, start, gap

    def read_bending(self):  # type: ignore[override]
        values = dict(super().read_bending())
        if self.start <= self.k < self.start + self.gap:
            values["F1"] = None
        self.k += 1
        return values


@register_driver("bending", "test_gappy")
def _gappy(spec: dict, env: Any) -> GappyBending:
    return GappyBending(env.world(), spec["start"], spec["gap"])


def _gappy_rig(gap: int):
    return load_rig_text(
        f"devices:\n  bending: {{driver: test_gappy, start: 20, gap: {gap}}}\n"
        "  valves: {driver: test_recording}\n"
        "limits: {max_dropout_ticks: 5}\n",
        "gappy.yaml",
    )


def test_short_dropouts_hold_the_duty_and_are_counted(run_text) -> None:
    run = run_text(PROTOCOL, _gappy_rig(gap=5))
    assert list(run.summary["status"]) == ["completed", "completed"]
    assert _last_event(run.dir, 0)["dropouts"] == {"F1": 5}


def test_too_many_consecutive_dropouts_abort_the_trial_vented(run_text) -> None:
    run = run_text(PROTOCOL, _gappy_rig(gap=6))
    assert run.summary["status"][0] == "aborted"
    assert "F1: no bending measurement for 6 consecutive ticks" in run.summary["reason"][0]
    assert "max_dropout_ticks = 5" in run.summary["reason"][0]
    assert len(BOARDS) == 2 and vented_trials() == 2


def test_emergency_vent_vents_every_open_rig() -> None:
    from softgrip_lab.rig.assembly import ACTIVE_RIGS, build_rig, emergency_vent

    opened = build_rig(rig(), None, seed=0)
    try:
        opened.valves.set_duty({"F1": 60.0, "F2": 40.0})
        assert opened in ACTIVE_RIGS
        assert emergency_vent() == []
        assert BOARDS[-1].commands[-1] == "vent"
    finally:
        opened.close()
    assert opened not in ACTIVE_RIGS


SECOND_CTRL_C = """
import os, signal, sys
from softgrip_lab.core import interrupts
from softgrip_lab.rig.assembly import build_rig
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.core.errors import RunInterrupted
interrupts.install()
rig = build_rig(RigFile(), None, 0)
rig.valves.set_duty({"F1": 70.0, "F2": 70.0})
try:
    os.kill(os.getpid(), signal.SIGINT)
except RunInterrupted as exc:
    print("first:", exc, flush=True)
os.kill(os.getpid(), signal.SIGINT)
print("not reached")
"""


@pytest.mark.subprocess
def test_a_second_ctrl_c_vents_and_exits_at_once() -> None:
    import subprocess
    import sys

    result = subprocess.run(
        [sys.executable, "-c", SECOND_CTRL_C],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 130
    assert "first: interrupted by the operator (Ctrl-C)" in result.stdout
    assert "not reached" not in result.stdout
    assert "second interrupt: valves vented, exiting now" in result.stderr
