"""The time, operator and arm step kinds (wait, prompt, pull) on a scripted context."""

from __future__ import annotations

import math

import pytest

from softgrip_lab.core.errors import TrialFailed
from softgrip_lab.steps.fingers import RampStep
from softgrip_lab.steps.timing import PromptStep, PullStep, WaitStep
from softgrip_lab.testing.step_context import FakeArm, FakeStepContext, Move, ScriptedAnswer

TS = 0.1

# -- wait -----------------------------------------------------------------------------------


@pytest.mark.parametrize(("duration_s", "n_ticks"), [(3.0, 30), (0.25, 3), (0.001, 1)])
def test_wait_lasts_its_duration_rounded_up_to_whole_ticks(duration_s, n_ticks) -> None:
    ctx = FakeStepContext()
    assert ctx.run(WaitStep(duration_s=duration_s)) == n_ticks == math.ceil(duration_s / TS)


def test_wait_keeps_the_fingers_controllers_running() -> None:
    ctx = FakeStepContext({"F1": lambda t: 2.0 * t})
    ctx.run(RampStep(finger="F1", slope_deg_s=2, detect_contact=False))
    ctx.run(WaitStep(duration_s=1))
    assert [o.mode for o in ctx.outputs("F1")[1:]] == ["tracking"] * 10
    assert ctx.outputs("F1")[-1].ref_deg == pytest.approx(2.0)


# -- prompt ---------------------------------------------------------------------------------


def test_prompt_answered_at_once_takes_no_tick_and_logs_only_the_message() -> None:
    ctx = FakeStepContext()
    assert ctx.run(PromptStep(message="place the cylinder")) == 0
    assert ctx.prompts == ["place the cylinder"]
    assert ctx.events == [{"event": "prompt", "t_s": 0.0, "message": "place the cylinder"}]


def test_prompt_polls_once_per_tick_until_the_operator_answers() -> None:
    answer = ScriptedAnswer(after_ticks=7)
    ctx = FakeStepContext(simulated=False, answers=[answer])
    assert ctx.run(PromptStep(message="ok?")) == 7
    assert answer.polls == 8  # the first poll is in the tick the prompt started in
    (done,) = ctx.events_named("prompt_answered")
    assert done["waited_s"] == pytest.approx(7 * TS) and done["t_s"] == pytest.approx(0.7)


def test_prompt_times_out_with_the_documented_reason() -> None:
    ctx = FakeStepContext(simulated=False, answers=[ScriptedAnswer(after_ticks=None)])
    with pytest.raises(TrialFailed) as caught:
        ctx.run(PromptStep(message="ok?", timeout_s=1.5))
    assert str(caught.value) == (
        "prompt: no answer from the operator within timeout_s = 1.5 s to 'ok?'"
    )
    assert ctx.now == pytest.approx(1.5)
    assert ctx.events_named("prompt_answered") == []


def test_prompt_passes_on_what_the_operator_raised() -> None:
    refused = TrialFailed("the operator refused")
    ctx = FakeStepContext(simulated=False, answers=[ScriptedAnswer(2, error=refused)])
    with pytest.raises(TrialFailed, match="the operator refused"):
        ctx.run(PromptStep(message="ok?"))


# -- pull -----------------------------------------------------------------------------------


def test_pull_commands_the_move_and_blocks_until_the_arm_has_covered_it() -> None:
    ctx = FakeStepContext()
    ticks = ctx.run(PullStep(axis="-Y", speed_mm_s=50, distance_mm=30))
    assert ctx.arm.moves == [Move(0.0, "-Y", 50.0, 30.0)]
    assert ticks == math.ceil(30 / 50 / TS)
    assert ctx.arm.position_mm() == pytest.approx((0.0, -30.0, 0.0))
    assert ctx.arm.stops == [] and not ctx.arm.is_moving()


def test_pull_waits_for_a_move_the_arm_reports_a_tick_late() -> None:
    ctx = FakeStepContext(arm=FakeArm(lag_ticks=1))
    ticks = ctx.run(PullStep(axis="-Y", speed_mm_s=50, distance_mm=30))
    assert ticks == 1 + math.ceil(30 / 50 / TS)
    assert ctx.arm.position_mm()[1] == pytest.approx(-30.0)


@pytest.mark.parametrize(
    ("axis", "velocity"), [("+X", (20, 0, 0)), ("-Y", (0, -20, 0)), ("+Z", (0, 0, 20))]
)
def test_pull_moves_along_its_axis_at_its_speed(axis, velocity) -> None:
    ctx = FakeStepContext()
    run = PullStep(axis=axis, speed_mm_s=20, distance_mm=10).run(ctx)
    next(run)  # the first tick: the move is commanded
    assert ctx.arm.velocity_mm_s() == pytest.approx(velocity)
    ctx.idle(5)
    assert ctx.arm.position_mm() == pytest.approx(tuple(v / 2 for v in velocity))


def test_pull_stops_the_arm_and_fails_after_twice_the_nominal_time_plus_1_s() -> None:
    arm = FakeArm(stall_after_mm=12.0)
    ctx = FakeStepContext(arm=arm)
    with pytest.raises(TrialFailed) as caught:
        ctx.run(PullStep(axis="-Y", speed_mm_s=50, distance_mm=30))
    limit = 2 * 30 / 50 + 1.0
    assert str(caught.value) == f"pull: the arm did not finish its move within {limit:g} s"
    assert arm.stops == [pytest.approx(limit)] and arm.position_mm()[1] == pytest.approx(-12.0)


def test_pull_honours_its_own_timeout() -> None:
    ctx = FakeStepContext(arm=FakeArm(stall_after_mm=0.0))
    with pytest.raises(TrialFailed, match=r"within 0\.5 s"):
        ctx.run(PullStep(speed_mm_s=10, distance_mm=5, timeout_s=0.5))
    assert ctx.now == pytest.approx(0.5)
