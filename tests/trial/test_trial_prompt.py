"""An operator prompt on a real-time rig never freezes the control loop.

The rig: the twin's simulated devices on the real-time clock (what `sglab plan` rehearses, at
wall-clock pace). No assertion rests on how fast the machine is: tick counts, sample rows, and
lateness compared with a run without a prompt, under the same load, with wide margins.
"""

from __future__ import annotations

import _thread
import io
import json
import os
import threading
import time
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from softgrip_lab.core.errors import ConfigError, RunInterrupted, TrialFailed
from softgrip_lab.devices.driver_registry import register_driver
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import load_rig_text
from softgrip_lab.run.runner import run_loaded, run_protocol
from softgrip_lab.sim.drivers import SimValves
from softgrip_lab.trial.operator import TerminalOperator

VALVES: list[_Valves] = []


class _Valves(SimValves):
    """Simulated valves that remember whether the last thing they were told was to vent."""

    def __init__(self, world: Any) -> None:
        super().__init__(world)
        self.last = ""
        self.duties = 0  # duty commands so far: one per tick of a finger under control
        VALVES.append(self)

    def set_duty(self, duty_pct) -> None:  # type: ignore[override]
        super().set_duty(duty_pct)
        self.last = "duty"
        self.duties += 1

    def vent(self) -> None:
        super().vent()
        self.last = "vent"


@register_driver("valves", "test_prompt_valves")
def _valves(spec: dict, env: Any) -> _Valves:
    return _Valves(env.world())


RIG_TEXT = "name: rt\nclock: realtime\ndevices:\n  valves: {driver: test_prompt_valves}\n"
RT = load_rig_text(RIG_TEXT, "rt.yaml")

RAMP = "  - kind: ramp\n    finger: F1\n    slope_deg_s: 4\n    detect_contact: false\n"


@pytest.fixture(autouse=True)
def _clear():
    VALVES.clear()
    never = threading.Event()
    yield never
    never.set()  # an operator still blocked on it returns (its thread ends)


def _trial(run_dir: Path) -> tuple[pd.DataFrame, list[dict]]:
    d = run_dir / "trials" / "000"
    events = [json.loads(line) for line in (d / "events.jsonl").read_text().splitlines()]
    return pd.read_csv(d / "samples.csv"), events


def _run(text: str, out: Path, operator=None):
    return run_loaded(
        load_protocol_text(text, "p.yaml"), RT, "rt.yaml", out, seed=0, operator=operator
    )


@pytest.mark.realtime
def test_every_tick_runs_on_time_while_a_prompt_waits(tmp_path) -> None:
    wait = 1.5
    head = "name: ask\nsteps:\n" + RAMP + "  - kind: wait\n    duration_s: 0.3\n"
    tail = "  - kind: wait\n    duration_s: 0.3\n"
    asked: list[str] = []

    ticks = round(wait / RT.Ts_s)

    def operator(message: str) -> None:
        asked.append(message)
        # the operator answers once the loop has sent 15 more duty commands (however slow the
        # machine); the old loop sent none while it waited, so this gave up after 60 s
        valves, give_up = VALVES[-1], time.monotonic() + 60
        start = valves.duties
        while valves.duties < start + ticks and time.monotonic() < give_up:
            time.sleep(0.005)

    base = _run(head + f"  - kind: wait\n    duration_s: {wait}\n" + tail, tmp_path / "base")
    run = _run(head + "  - kind: prompt\n    message: Ready?\n" + tail, tmp_path / "ask", operator)
    assert base.status == run.status == "completed", run.manifest.reason
    assert asked == ["Ready?"]
    s, events = _trial(run.dir)
    during = s[s["step"] == 2]
    # samples keep coming while the operator thinks: one per tick (the old loop wrote none)
    assert len(during) >= ticks
    assert during["t_s"].diff().dropna().round(9).eq(RT.Ts_s).all()
    # ... and the controller keeps tracking its rising ramp
    assert during["F1_ref_deg"].iloc[-1] > during["F1_ref_deg"].iloc[0] + 2
    assert during["F1_duty_pct"].nunique() > 1
    answered = next(e for e in events if e["event"] == "prompt_answered")
    assert answered["waited_s"] >= (ticks - 1) * RT.Ts_s  # real-time ticks are never early
    # lateness as without a prompt (the old loop woke 1.5 s late, then ran 15 ticks back to back)
    t, t0 = run.manifest.timing, base.manifest.timing
    assert t["missed_deadlines"] <= t0["missed_deadlines"] + 3, (t, t0)
    assert t["max_lateness_ms"] <= t0["max_lateness_ms"] + 750, (t, t0)
    assert VALVES[-1].last == "vent"


@pytest.mark.realtime
def test_limits_act_while_a_prompt_waits(tmp_path, _clear) -> None:
    text = (
        "name: limit\nlimits: {max_bending_deg: 12}\nsteps:\n"
        "  - kind: ramp\n    finger: F1\n    slope_deg_s: 10\n    detect_contact: false\n"
        "  - kind: prompt\n    message: Watch F1\n  - kind: wait\n    duration_s: 1\n"
    )
    t0 = time.monotonic()
    run = _run(text, tmp_path / "run", lambda message: _clear.wait(20))
    assert time.monotonic() - t0 < 15  # not after the operator's 20 s
    s, events = _trial(run.dir)
    end = events[-1]
    assert (end["event"], end["status"]) == ("trial_end", "aborted")
    assert "limits.max_bending_deg" in end["reason"]
    assert s["step"].iloc[-1] == 1  # it struck during the prompt
    assert VALVES[-1].last == "vent"


@pytest.mark.realtime
def test_contact_is_detected_while_a_prompt_waits_and_its_timeout_fails_the_trial(
    tmp_path, _clear
) -> None:
    text = (
        "name: touch\nobject: {radius_mm: 20, x_mm: 0, y_mm: 150}\nsteps:\n"
        "  - kind: ramp\n    finger: F1\n    slope_deg_s: 8\n"
        "  - kind: prompt\n    message: Nobody here\n    timeout_s: 4\n"
    )
    run = _run(text, tmp_path / "run", lambda message: _clear.wait(20))
    assert run.status == "failed"
    s, events = _trial(run.dir)
    contact = next(e for e in events if e["event"] == "contact")
    assert contact["finger"] == "F1" and 0 < contact["t_s"] < 4
    assert set(s[s["t_s"] > contact["t_s"]]["F1_mode"]) == {"force"}
    end = events[-1]
    assert (end["event"], end["status"]) == ("trial_end", "failed")
    assert end["reason"] == (
        "prompt: no answer from the operator within timeout_s = 4 s to 'Nobody here'"
    )
    assert end["t_s"] == pytest.approx(4.0)
    assert VALVES[-1].last == "vent"


@pytest.mark.realtime
def test_ctrl_c_while_a_prompt_waits_vents_and_is_recorded_as_an_interrupt(tmp_path, _clear):
    def operator(message: str) -> None:
        time.sleep(0.5)
        _thread.interrupt_main()  # the operator presses Ctrl-C instead of Enter
        _clear.wait(20)

    text = "name: stop\nsteps:\n" + RAMP + "  - kind: prompt\n    message: Go?\n"
    with pytest.raises(RunInterrupted):
        _run(text, tmp_path / "run", operator)
    _, events = _trial(tmp_path / "run")
    end = events[-1]
    assert (end["event"], end["status"]) == ("trial_end", "aborted")
    assert end["reason"] == "interrupted by the operator (Ctrl-C)"
    assert VALVES[-1].last == "vent"


def test_a_real_rig_refuses_prompts_without_an_operator_before_anything_moves(tmp_path) -> None:
    text = "name: ask\nsteps:\n" + RAMP + "  - kind: prompt\n    message: Ready?\n"
    with pytest.raises(
        ConfigError,
        match=r"steps\[1\] \(prompt\) waits for the operator, "
        r"and rig 'rt'.*no operator",
    ):
        _run(text, tmp_path / "run")
    assert not (tmp_path / "run").exists() and not VALVES


@pytest.mark.realtime
def test_run_protocol_takes_an_operator(tmp_path) -> None:
    rig = tmp_path / "rt.yaml"
    rig.write_text(RIG_TEXT)
    path = tmp_path / "ask.yaml"
    path.write_text(
        "name: ask\nsteps:\n  - kind: prompt\n    message: Ready?\n"
        "  - kind: wait\n    duration_s: 0.2\n"
    )
    asked: list[str] = []
    run = run_protocol(path, rig=rig, out=tmp_path / "run", operator=asked.append)
    assert run.status == "completed" and asked == ["Ready?"]


def test_the_terminal_operator_takes_typed_ahead_lines_in_order_and_fails_at_end_of_input():
    r, w = os.pipe()
    with os.fdopen(r) as stdin, open(os.devnull, "w") as out:
        op = TerminalOperator(stdin, out)
        os.write(w, b"\n\n")
        op("one")
        op("two")  # both lines were there before the prompts
        os.close(w)
        with pytest.raises(TrialFailed, match="stdin is closed"):
            op("three")


def test_a_prompt_that_timed_out_gives_its_turn_to_the_next() -> None:
    r, w = os.pipe()
    out = io.StringIO()
    with os.fdopen(r) as stdin:
        op = TerminalOperator(stdin, out)
        stale = threading.Thread(target=op, args=("timed out",))
        stale.start()
        while "timed out" not in out.getvalue():  # it is waiting for its line
            time.sleep(0.01)
        answered = threading.Event()
        fresh = threading.Thread(target=lambda: (op("next"), answered.set()))
        fresh.start()
        stale.join(timeout=10)
        assert not stale.is_alive() and not answered.is_set()  # superseded, no line used
        os.write(w, b"\n")
        fresh.join(timeout=10)
        assert answered.is_set()
        os.close(w)
        # the end of input reaches the reader before the read end closes (no read on a closed fd)
        with pytest.raises(TrialFailed, match="stdin is closed"):
            op("last")


@pytest.mark.subprocess
def test_sglab_run_with_no_stdin_refuses_a_prompting_protocol_on_a_real_rig(
    tmp_path, run_sglab
) -> None:
    rig = tmp_path / "rt.yaml"
    rig.write_text("name: rt\nclock: realtime\n")
    path = tmp_path / "ask.yaml"
    path.write_text("name: ask\nsteps:\n  - kind: prompt\n    message: Ready?\n")
    proc = run_sglab("run", path, "--rig", rig, "--out", tmp_path / "run", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert "steps[0] (prompt)" in proc.stderr and "no operator" in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "run").exists()
