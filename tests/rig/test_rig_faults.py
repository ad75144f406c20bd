"""Injected faults, end to end: every fault kind on the twin, the valve-board and load-cell faults
on the real drivers against their emulators (real-time clock), the schedule and ``--fault``.

What each fault must give: the valves vented in the tick the fault is seen (the twin's physics
stops there with every duty at 0), the trial ``aborted`` with a reason naming the device, the
symptom and the trial time, the samples up to the fault on disk, and the sweep going on or
stopping by ``on_failure``; a vent that cannot be confirmed stops the run (VentFailed).
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import pytest

from softgrip_lab.core.errors import ConfigError, ValidationFailed, VentFailed
from softgrip_lab.devices.driver_registry import register_driver
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.assembly import NO_HOOKS, RigHooks, build_rig
from softgrip_lab.rig.fault_schedule import FAULT_KINDS, parse_fault_spec, with_faults
from softgrip_lab.rig.rigfile import RigFile, load_rig_text
from softgrip_lab.run.runner import Run, run_loaded
from softgrip_lab.sim.world import SimWorld

TS = 0.1
AT_S = 1.0
PROTOCOL = """
name: faulty
on_failure: {policy}
sweep: {{repeats: 3}}
steps:
  - {{kind: ramp, finger: F1, slope_deg_s: 8}}
  - {{kind: pull, axis: -Y, speed_mm_s: 50, distance_mm: 150}}
  - {{kind: wait, duration_s: 1}}
"""


@dataclass(frozen=True)
class Expect:
    """How a fault injected at AT_S shows: when it is seen, what the reason says, the last row."""

    seen_s: float  # trial time of the tick that ends the trial
    text: str  # the device's own words in the reason
    last_row_s: float  # the last samples.csv row (faults raised while reading: the tick before)
    vent_confirmed: bool = True  # False: the run stops with VentFailed


EXPECT = {
    ("camera", "markers_lost"): Expect(
        2.0, "F1: no bending measurement for 11 consecutive ticks", 2.0
    ),
    ("camera", "frames_stalled"): Expect(
        2.3, "F1: no bending measurement for 11 consecutive ticks", 2.3
    ),
    ("valves", "disconnect"): Expect(1.0, "link lost during D", 0.9, vent_confirmed=False),
    ("valves", "timeout"): Expect(
        1.0, "no reply to D within 50 ms (4 tries)", 0.9, vent_confirmed=False
    ),
    ("valves", "corrupt_reply"): Expect(
        1.0, "no valid reply to D in 4 tries", 0.9, vent_confirmed=False
    ),
    ("valves", "watchdog_trip"): Expect(1.0, "the board's watchdog tripped", 0.9),
    ("loadcell", "timeout"): Expect(1.1, "load cell: no data for 100 ms (stale; limit 50 ms)", 1.0),
    ("loadcell", "error_frame"): Expect(1.0, "load cell: 1 CAN error frame(s)", 0.9),
    ("loadcell", "status_fault"): Expect(1.0, "load cell status 0x80000000", 0.9),
    ("loadcell", "overload"): Expect(1.0, "load cell overload: fz = 1", 0.9),
    ("arm", "fault"): Expect(1.0, "the arm stopped on a fault (reflex) and refuses moves", 1.0),
    ("arm", "unexpected_stop"): Expect(
        1.0, "unexpected stop: the move ended after 50.0 of 150 mm", 1.0
    ),
}
KINDS = [pytest.param(d, f, id=f"{d}-{f}") for d, kinds in FAULT_KINDS.items() for f in kinds]
LABEL = {
    "valves": "devices.valves (sim)",
    "loadcell": "devices.loadcell (sim)",
    "arm": "devices.arm (stub)",
}


def test_every_fault_kind_has_an_expectation() -> None:
    assert set(EXPECT) == {(d, f) for d, kinds in FAULT_KINDS.items() for f in kinds}


@pytest.fixture
def worlds() -> Iterator[list[SimWorld]]:
    """The twin's world of every trial, in order (the public world hook)."""
    seen: list[SimWorld] = []
    yield seen


def _events(trial_dir: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (trial_dir / "events.jsonl").read_text().splitlines()]


def _run(
    tmp_path: Path, device: str, fault: str, policy: str, worlds: list[SimWorld] | None = None
) -> Run:
    rig = with_faults(RigFile(), [f"{device}:{fault}@{AT_S}"])
    hooks = RigHooks(world=(worlds.append,)) if worlds is not None else NO_HOOKS
    text = load_protocol_text(PROTOCOL.format(policy=policy))
    return run_loaded(text, rig, "sim", tmp_path / "run", seed=0, hooks=hooks)


def _check_trial(trial_dir: Path, world: SimWorld, device: str, fault: str) -> None:
    """One faulted trial: aborted with a located reason, vented at once, samples kept."""
    exp = EXPECT[(device, fault)]
    events = _events(trial_dir)
    start = next(e for e in events if e["event"] == "fault")
    assert (start["t_s"], start["device"], start["fault"], start["state"]) == (
        AT_S,
        device,
        fault,
        "start",
    )
    end = events[-1]
    assert end["event"] == "trial_end" and end["status"] == "aborted"
    assert end["t_s"] == pytest.approx(exp.seen_s)
    assert exp.text in end["reason"]
    if fault == "overload":  # Fz = the twin's load + 150 N, against the Gamma's 100 N rating
        assert re.search(r"fz = 1[45]\d\.\d{3} N beyond the rated \+/-100 N", end["reason"])
    assert f"at t = {exp.seen_s:.2f} s" in end["reason"]
    if device in LABEL:
        assert LABEL[device] in end["reason"]
    # the twin's physics stopped in the tick the fault was seen
    assert world.t_s == pytest.approx(exp.seen_s)
    vented = all(d == 0.0 for d in world.duty().values())
    assert vented == (fault != "disconnect")  # a pulled cable: only the firmware can vent
    samples = pd.read_csv(trial_dir / "samples.csv")
    assert samples["t_s"].iloc[-1] == pytest.approx(exp.last_row_s)
    assert list(samples["t_s"]) == pytest.approx([k * TS for k in range(len(samples))])
    assert (samples["F1_duty_pct"] > 20).any()  # the valves were open before the fault


@pytest.mark.parametrize(("device", "fault"), KINDS)
def test_fault(device: str, fault: str, tmp_path: Path, worlds: list[SimWorld]) -> None:
    """on_failure: continue -> every trial aborted and vented; a vent failure stops the run."""
    exp = EXPECT[(device, fault)]
    if not exp.vent_confirmed:
        with pytest.raises(VentFailed, match="venting the valves failed"):
            _run(tmp_path, device, fault, "continue", worlds)
        manifest = json.loads((tmp_path / "run" / "manifest.json").read_text())
        assert manifest["status"] == "failed" and "VentFailed" in manifest["reason"]
        assert not (tmp_path / "run" / "trials" / "001").exists()  # stopped whatever the policy
        _check_trial(tmp_path / "run" / "trials" / "000", worlds[0], device, fault)
        assert (
            "; then venting the valves failed"
            in _events(tmp_path / "run" / "trials" / "000")[-1]["reason"]
        )
        return
    run = _run(tmp_path, device, fault, "continue", worlds)
    assert list(run.summary["status"]) == ["aborted"] * 3
    assert run.manifest.status == "failed"
    assert run.manifest.reason == "3 of 3 trials did not complete"
    for i, world in enumerate(worlds):
        _check_trial(run.dir / "trials" / f"{i:03d}", world, device, fault)


@pytest.mark.parametrize(("device", "fault"), KINDS)
def test_on_failure_stop(device: str, fault: str, tmp_path: Path) -> None:
    """on_failure: stop -> the first aborted trial ends the sweep (a vent failure always does)."""
    if not EXPECT[(device, fault)].vent_confirmed:
        with pytest.raises(VentFailed):
            _run(tmp_path, device, fault, "stop")
        assert not (tmp_path / "run" / "trials" / "001").exists()
        return
    run = _run(tmp_path, device, fault, "stop")
    assert list(run.summary["status"]) == ["aborted"]
    assert run.manifest.status == "failed"
    assert run.manifest.reason.startswith("stopped after trial 0 aborted (on_failure: stop)")
    assert run.manifest.reason.endswith("; 2 trials not run")
    assert not (run.dir / "trials" / "001").exists()


def test_markers_lost_of_one_finger_holds_its_duty_and_spares_the_other(tmp_path: Path) -> None:
    rig = with_faults(RigFile(), ["camera:markers_lost@1,finger=F2,duration=0.5"])
    run = run_loaded(
        load_protocol_text(PROTOCOL.format(policy="continue")), rig, "sim", tmp_path / "run", seed=0
    )
    assert list(run.summary["status"]) == ["completed"] * 3  # 5 ticks < max_dropout_ticks
    samples = pd.read_csv(run.dir / "trials" / "000" / "samples.csv")
    gap = samples[(samples["t_s"] >= 0.95) & (samples["t_s"] < 1.45)]
    assert len(gap) == 5 and gap["F2_y_deg"].isna().all() and gap["F1_y_deg"].notna().all()
    ends = [e for e in _events(run.dir / "trials" / "000") if e["event"] == "fault"]
    assert [(e["t_s"], e["state"], e["finger"]) for e in ends] == [
        (1.0, "start", "F2"),
        (1.5, "end", "F2"),
    ]
    assert _events(run.dir / "trials" / "000")[-1]["dropouts"] == {"F2": 5}


def test_same_seed_same_faults_identical_samples(tmp_path: Path) -> None:
    rig = with_faults(RigFile(), ["loadcell:overload@1.5"])
    text = load_protocol_text(PROTOCOL.format(policy="continue"))
    a = run_loaded(text, rig, "sim", tmp_path / "a", seed=4)
    b = run_loaded(text, rig, "sim", tmp_path / "b", seed=4)
    for i in range(3):
        rel = Path("trials") / f"{i:03d}" / "samples.csv"
        assert (a.dir / rel).read_bytes() == (b.dir / rel).read_bytes()


# --- the schedule: which trials, which devices ---------------------------------------------


def test_a_fault_names_its_trials(tmp_path: Path) -> None:
    rig = with_faults(RigFile(), ["valves:watchdog_trip@1,trials=1+3"])
    opened = {t: build_rig(rig, None, seed=0, trial=t) for t in (None, 0, 1, 3)}
    try:
        assert {t: r.faults is not None for t, r in opened.items()} == {
            None: False,
            0: False,
            1: True,
            3: True,
        }
    finally:
        for r in opened.values():
            r.close()


class PlainValves:
    """Valves of a lab's own driver: no fault injection in it."""

    closed = 0

    def __init__(self, world: SimWorld) -> None:
        self.world = world

    def set_duty(self, duty_pct: dict[str, float]) -> None:
        self.world.set_duty(duty_pct)

    def vent(self) -> None:
        self.world.set_duty({"F1": 0.0, "F2": 0.0})

    def close(self) -> None:
        PlainValves.closed += 1


@register_driver("valves", "test_plain")
def _plain(spec: dict[str, Any], env: Any) -> PlainValves:
    return PlainValves(env.world())


def test_a_device_that_cannot_take_the_fault_is_refused_and_nothing_stays_open() -> None:
    rig = load_rig_text(
        "devices: {valves: {driver: test_plain}}\n"
        "faults: [{device: valves, fault: timeout, at_s: 1}]\n",
        "lab.yaml",
    )
    PlainValves.closed = 0
    with pytest.raises(
        ConfigError,
        match=re.escape(
            "faults[0] (valves: timeout): devices.valves (driver 'test_plain') cannot take "
            "injected faults"
        ),
    ):
        build_rig(rig, None, seed=0)
    assert PlainValves.closed == 1


def test_rig_file_faults_are_validated_with_positions() -> None:
    text = (
        "faults:\n"
        "  - {device: loadcel, fault: timeout, at_s: 1}\n"
        "  - {device: valves, fault: disconect, at_s: 1}\n"
        "  - {device: camera, fault: frames_stalled, at_s: 2, finger: F1}\n"
        "  - {device: arm, fault: fault, at_s: -2}\n"
    )
    with pytest.raises(ValidationFailed) as info:
        load_rig_text(text, "lab.yaml")
    assert str(info.value).splitlines() == [
        "lab.yaml:2:14: faults[0]: unknown device 'loadcel'; did you mean 'loadcell'?",
        (
            "lab.yaml:3:29: faults[1] (valves): fault 'disconect' is not one of disconnect, "
            "timeout, corrupt_reply, watchdog_trip; did you mean 'disconnect'?"
        ),
        (
            "lab.yaml:4:5: faults[2] (camera): finger applies to markers_lost only (a stalled "
            "frame stalls both fingers)"
        ),
        "lab.yaml:5:39: faults[3] (arm): at_s = -2 is below the minimum of 0 s",
    ]


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        ("loadcell:status_fault@2.5", {"device": "loadcell", "fault": "status_fault", "at_s": 2.5}),
        ("valves:disconnect@1.0,trials=3", {"device": "valves", "at_s": 1.0, "trials": [3]}),
        (
            "camera:markers_lost@0,finger=F2,duration=0.5,trials=0-2+5",
            {"finger": "F2", "duration_s": 0.5, "trials": [0, 1, 2, 5]},
        ),
    ],
)
def test_fault_specs_parse_into_the_rig_file_models(spec: str, expected: dict[str, Any]) -> None:
    dumped = parse_fault_spec(spec).model_dump()
    assert {k: dumped[k] for k in expected} == expected


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (
            "loadcel:timeout@1",
            "--fault 'loadcel:timeout@1': unknown device 'loadcel'; did you mean 'loadcell'?",
        ),
        ("valves:disconect@1", "unknown valves fault 'disconect'; did you mean 'disconnect'?"),
        ("valves:timeout", "expected DEVICE:FAULT@AT_S"),
        ("valves:timeout@soon", "at_s = 'soon' is not a number of seconds"),
        ("valves:timeout@-1", "at_s = -1 is below the minimum of 0 s"),
        ("valves:timeout@1,duration=0", "duration_s = 0 must be above 0 s"),
        ("valves:timeout@1,duraton=2", "unknown option 'duraton=2'; did you mean 'duration'?"),
        ("valves:timeout@1,trials=x", "trials = 'x': expected N, N+M or N-M"),
        ("camera:frames_stalled@1,finger=F1", "finger applies to markers_lost only"),
    ],
)
def test_bad_fault_specs_are_located_config_errors(spec: str, message: str) -> None:
    with pytest.raises(ConfigError, match=re.escape(message)):
        parse_fault_spec(spec)


# --- hardware in the loop: the real drivers against faulty emulators, real-time clock ---------

HIL_PROTOCOL = """
name: hil_faulty
sweep: {repeats: 2}
steps:
  - {kind: ramp, finger: F1, slope_deg_s: 8}
  - {kind: wait, duration_s: 1.5}
"""
HIL_AT_S = 0.5
#: The emulated board's watchdog: a whole-machine stall (a load of 5 on 2 cores) silences the
#: host for a few hundred ms now and then, which would trip a real rig's 300 ms before the
#: injected fault; these tests are about each fault's handling, not about the watchdog period.
HIL_WATCHDOG_MS = 2000
#: The bench's Net F/T staleness limit (HilBench's default, 0.8 s) still ends the silent-box
#: trial (at 0.5 + 0.8 s, within its 1.5 s wait) with the stale-data reason these tests check.
HIL_EXPECT = {  # the real driver's words, and whether the host's vent is confirmed
    ("valves", "disconnect"): ("link lost during", False),
    ("valves", "timeout"): ("no reply to D", False),
    ("valves", "corrupt_reply"): ("no valid reply to D", False),
    ("valves", "watchdog_trip"): (
        f"the board's watchdog tripped (no command for {HIL_WATCHDOG_MS} ms)",
        True,
    ),
    ("loadcell", "timeout"): ("load cell: no data for", True),
    ("loadcell", "error_frame"): (
        "rejected since the last sample (last: RDT packet of 35 bytes",
        True,
    ),
    ("loadcell", "status_fault"): ("load cell status 0x80000000", True),
    ("loadcell", "overload"): ("beyond the rated +/-100 N", True),
}
HIL_LABEL = {
    "valves": "devices.valves (board) at t = ",
    "loadcell": "devices.loadcell (netft_udp) at t = ",
}


@pytest.fixture
def bench() -> Iterator[Any]:
    from softgrip_lab.testing.hil import HilBench

    b = HilBench(watchdog_ms=HIL_WATCHDOG_MS)
    yield b
    b.close()


def _commands(bench: Any) -> list[tuple[str, int]]:
    """(letter, seq) of every command the emulated board received, in order."""
    return [(line.split()[0], int(line.split()[1])) for line in bench.board.received()]


def _wait_vented(bench: Any, timeout_s: float = 10.0) -> None:
    import time

    deadline = time.monotonic() + timeout_s  # a poll: the firmware watchdog acts within 2 s
    while any(bench.board.duties().values()) and time.monotonic() < deadline:
        time.sleep(0.02)


def _run_to_the_fault(
    bench: Any, device: str, fault: str, folder: Path, attempts: int = 3
) -> tuple[Any, Path, VentFailed | None]:
    """Run the faulty protocol until the fault was injected: a trial that a host stall ended
    before HIL_AT_S (the scenario never happened) is run again, on a fresh bench."""
    from softgrip_lab.testing.hil import HilBench

    for attempt in range(attempts):
        run_dir, raised = folder / f"run{attempt}", None
        rig = with_faults(bench.rig(), [f"{device}:{fault}@{HIL_AT_S}"])
        try:
            text = load_protocol_text(HIL_PROTOCOL)
            run_loaded(text, rig, "hil", run_dir, seed=0, hooks=bench.hooks)
        except VentFailed as exc:
            raised = exc
        events = _events(run_dir / "trials" / "000")
        if any(e["event"] == "fault" for e in events):
            return bench, run_dir, raised
        bench.close()
        bench = HilBench(watchdog_ms=HIL_WATCHDOG_MS)
    pytest.fail(f"the fault was never injected in {attempts} runs: {events[-1]}")


@pytest.mark.parametrize(
    ("device", "fault"), [pytest.param(d, f, id=f"{d}-{f}") for d, f in HIL_EXPECT]
)
@pytest.mark.realtime
def test_fault_on_hil(device: str, fault: str, bench: Any, tmp_path: Path) -> None:
    """On hardware the default policy stops the sweep at the first aborted trial."""
    text, confirmed = HIL_EXPECT[(device, fault)]
    used, run_dir, raised = _run_to_the_fault(bench, device, fault, tmp_path)
    try:
        _check_fault_on_hil(used, device, fault, run_dir, raised, text, confirmed)
    finally:
        used.close()  # a fresh bench of a second run (the fixture closes its own, once)


def _check_fault_on_hil(
    bench: Any,
    device: str,
    fault: str,
    run_dir: Path,
    raised: VentFailed | None,
    text: str,
    confirmed: bool,
) -> None:
    manifest = json.loads((run_dir / "manifest.json").read_text())
    if confirmed:
        assert raised is None and manifest["status"] == "failed", manifest["reason"]
        assert manifest["reason"].startswith("stopped after trial 0 aborted (on_failure: stop)")
    else:
        assert raised is not None and "venting the valves failed" in str(raised), manifest
    assert not (run_dir / "trials" / "001").exists()
    events = _events(run_dir / "trials" / "000")
    start = next(e for e in events if e["event"] == "fault")
    assert (start["t_s"], start["device"], start["fault"]) == (HIL_AT_S, device, fault)
    end = events[-1]
    assert end["status"] == "aborted" and end["t_s"] >= HIL_AT_S
    assert text in end["reason"] and HIL_LABEL[device] in end["reason"]
    assert re.search(r"at t = \d+\.\d\d s: ", end["reason"])
    rows = len(pd.read_csv(run_dir / "trials" / "000" / "samples.csv"))
    assert rows >= round(HIL_AT_S / TS)  # every tick before the fault is on disk
    _wait_vented(bench)
    assert bench.board.duties() == {"F1": 0.0, "F2": 0.0}
    commands = _commands(bench)
    duties = {seq for letter, seq in commands if letter == "D"}
    if fault == "disconnect":  # no vent can reach the board: its watchdog vented it
        assert bench.board.watchdog == "tripped"
        return
    # vented in the tick the fault was seen: no duty command after the fault, then V
    assert len(duties) == rows + (device == "valves")
    last_d = max(i for i, (letter, _) in enumerate(commands) if letter == "D")
    assert next(letter for letter, _ in commands[last_d + 1 :] if letter != "H") == "V"


@pytest.mark.realtime
def test_on_hil_the_sweep_goes_on_with_continue_and_each_trial_meets_the_fault(
    bench: Any, tmp_path: Path
) -> None:
    rig = with_faults(bench.rig(), ["valves:watchdog_trip@0.5"])
    text = HIL_PROTOCOL.replace("name: hil_faulty", "name: hil_faulty\non_failure: continue")
    run = run_loaded(
        load_protocol_text(text), rig, "hil", tmp_path / "run", seed=0, hooks=bench.hooks
    )
    assert list(run.summary["status"]) == ["aborted", "aborted"]
    assert bench.board.events().count("watchdog tripped") == 2
    assert bench.board.duties() == {"F1": 0.0, "F2": 0.0}


# --- sglab run --fault ----------------------------------------------------------------------

REPO = Path(__file__).resolve().parents[2]
LIGHT_TOUCH = str(REPO / "protocols" / "light_touch.yaml")


@pytest.fixture
def sglab_run() -> Iterator[Any]:
    """``sglab run ARGS`` in this process (click's runner), its signal handlers put back after."""
    import signal

    from click.testing import CliRunner

    from softgrip_lab.cli import cli

    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    yield lambda *args: CliRunner().invoke(cli, ["run", *map(str, args)])
    for s, handler in saved.items():
        signal.signal(s, handler)


def test_cli_fault_aborts_the_trial_and_exits_1(sglab_run: Any, tmp_path: Path) -> None:
    result = sglab_run(
        LIGHT_TOUCH,
        "--fault",
        "loadcell:status_fault@2.5",
        "--out",
        tmp_path / "run",
        "--no-report",
    )
    assert result.exit_code == 1, result.output
    assert result.stdout.splitlines()[-1] == str(tmp_path / "run")
    assert (
        "trial 0 (no sweep): aborted: device error: devices.loadcell (sim) at t = 2.50 s: "
        "load cell status 0x80000000"
    ) in result.stderr
    assert "Traceback" not in result.output


def test_cli_vent_failure_is_loud_and_exits_3(sglab_run: Any, tmp_path: Path) -> None:
    result = sglab_run(
        LIGHT_TOUCH, "--fault", "valves:timeout@1", "--out", tmp_path / "run", "--no-report"
    )
    assert result.exit_code == 3
    assert result.stderr.startswith(
        "sglab: DANGER: venting the valves failed: valve board "
        "(simulated): no reply to V within 50 ms (4 tries)"
    )
    assert "The fingers may still be pressurised: close the air supply." in result.stderr


def test_cli_bad_fault_spec_exits_2_before_anything_runs(sglab_run: Any, tmp_path: Path) -> None:
    result = sglab_run(LIGHT_TOUCH, "--fault", "loadcel:timeout@1", "--out", tmp_path / "run")
    assert result.exit_code == 2
    assert result.stderr == (
        "sglab: --fault 'loadcel:timeout@1': unknown device 'loadcel'; did you mean 'loadcell'?\n"
    )
    assert not (tmp_path / "run").exists()
