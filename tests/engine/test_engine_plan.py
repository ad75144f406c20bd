"""`sglab plan`: rehearsals on the twin predict timelines, durations and failures."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from softgrip_lab.engine.plan import plan_protocol, twin_of
from softgrip_lab.engine.rigfile import RigDevices, load_rig, load_rig_text
from softgrip_lab.protocol.loader import load_protocol, load_protocol_text

ROOT = Path(__file__).resolve().parents[2]
LIGHT_TOUCH = (ROOT / "protocols" / "light_touch.yaml").read_text()


def _plan(text: str, rig=None):
    rig = rig or load_rig(ROOT / "protocols" / "rigs" / "sim.yaml")[0]
    return plan_protocol(load_protocol_text(text), rig)


def _contacts(text: str) -> dict[str, float]:
    plan = _plan(text)
    assert plan.points[0].status == "completed"
    return plan.points[0].contacts


def test_light_touch_timeline() -> None:
    plan = _plan(LIGHT_TOUCH)
    p = plan.points[0]
    assert p.status == "completed" and plan.failures == []
    assert 0 < p.contacts["F1"] < p.contacts["F2"]
    assert [s.label for s in p.steps][:3] == ["prompt", "ramp", "wait_for_contact"]
    wait = p.steps[3]
    assert wait.start_s == pytest.approx(p.contacts["F1"]) and wait.end_s - wait.start_s == pytest.approx(10)
    assert plan.total_s == pytest.approx(p.duration_s) and plan.prompts_per_trial == 1


def test_a_smaller_cylinder_is_touched_later() -> None:
    small = LIGHT_TOUCH.replace("radius_mm: 20", "radius_mm: 15")
    assert _contacts(small)["F1"] > _contacts(LIGHT_TOUCH)["F1"]


def test_a_cylinder_10_mm_towards_f2_is_touched_later_by_f1_and_sooner_by_f2() -> None:
    shifted = LIGHT_TOUCH.replace("x_mm: 0", "x_mm: -10")
    base, moved = _contacts(LIGHT_TOUCH), _contacts(shifted)
    # F2 ramps 10 s after F1's contact, so compare F2's time from its own ramp start
    assert moved["F1"] > base["F1"]
    assert moved["F2"] - moved["F1"] < base["F2"] - base["F1"]


def test_the_sweep_duration_counts_every_repeat() -> None:
    plan = plan_protocol(load_protocol(ROOT / "protocols" / "pullout_sweep.yaml"),
                         load_rig(ROOT / "protocols" / "rigs" / "sim.yaml")[0])
    assert len(plan.points) == 6 and plan.n_trials == 30
    assert plan.total_s == pytest.approx(5 * sum(p.duration_s for p in plan.points))


def test_a_rig_with_a_faster_tick_gives_its_own_timeline() -> None:
    fast = load_rig_text("Ts_s: 0.05\n", "fast.yaml")
    starts = [s.start_s for s in _plan(LIGHT_TOUCH, fast).points[0].steps]
    assert any(round(t / 0.05) % 2 for t in starts)  # some step starts between 0.1 s ticks


def test_a_hardware_rig_is_rehearsed_on_simulated_devices() -> None:
    hw = load_rig_text("clock: realtime\ndevices:\n  valves: {driver: board}\n", "lab.yaml")
    twin = twin_of(hw)
    assert twin.clock == "simulated" and twin.devices == RigDevices()
    assert twin.Ts_s == hw.Ts_s and twin.fingers == hw.fingers


def test_plan_cli_predicts_a_failure_and_exits_1(tmp_path: Path) -> None:
    path = tmp_path / "hurry.yaml"
    path.write_text(LIGHT_TOUCH.replace("timeout_s: 60", "timeout_s: 3", 1))
    result = subprocess.run([sys.executable, "-c", "from softgrip_lab.cli import main; main()",
                             "plan", str(path)], check=False, capture_output=True, text=True,
                            timeout=120,
                            cwd=tmp_path)
    assert result.returncode == 1, result.stderr
    assert "predicted failure: wait_for_contact: no contact on F1 within timeout_s = 3 s" in result.stdout
    assert "the twin predicts 1 of 1 points fail" in result.stdout
    assert not list(tmp_path.glob("reports"))  # a rehearsal writes no run directory
