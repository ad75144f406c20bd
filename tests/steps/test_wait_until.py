"""The ``wait_until`` step kind on a scripted context: blocks until a sample or force column has
met its condition for ``for_s``, fails the trial at the timeout; and its validation."""

from __future__ import annotations

import math

import pytest
from pydantic import ValidationError

from softgrip_lab.core.errors import TrialFailed
from softgrip_lab.steps.fingers import RampStep
from softgrip_lab.steps.timing import WaitUntilStep
from softgrip_lab.testing.step_context import FakeStepContext


def test_wait_until_returns_on_the_first_tick_a_force_is_above_the_value() -> None:
    ctx = FakeStepContext(signals={"F_N": lambda t: 0.5 * t})
    assert ctx.run(WaitUntilStep(signal="F_N", above=1.0, timeout_s=10)) == 21
    assert ctx.now == pytest.approx(2.1)  # 1.05 N; at 2.0 s it is 1.0 N, not above 1.0


def test_wait_until_waits_for_the_condition_to_hold_for_s_without_a_break() -> None:
    # above 2 N at ticks 2-3, a dip at tick 4, then above again from tick 5 on
    force = [0.0, 1.0, 2.5, 2.5, 1.5, 2.5, 2.5, 2.5, 2.5, 2.5, 2.5]
    ctx = FakeStepContext(signals={"Fx_N": force})
    assert ctx.run(WaitUntilStep(signal="Fx_N", above=2.0, for_s=0.3, timeout_s=10)) == 8
    # held from tick 5 (0.5 s): 0.3 s later is tick 8; the first run (0.2 s .. 0.3 s) was cut


def test_wait_until_below_on_a_finger_column_reads_the_controller_output() -> None:
    ctx = FakeStepContext({"F1": lambda t: max(30.0 - 10.0 * t, 0.0)})
    assert ctx.run(WaitUntilStep(signal="F1_y_deg", below=5.0, timeout_s=10)) == 26
    assert ctx.bending("F1") == pytest.approx(4.0)  # 5.0 deg at 2.5 s is not below 5.0


def test_wait_until_watches_a_reference_a_ramp_drives() -> None:
    ctx = FakeStepContext()
    ctx.run(RampStep(finger="F2", slope_deg_s=4, to_deg=30, detect_contact=False))
    blocked = ctx.run(WaitUntilStep(signal="F2_ref_deg", above=10.0, timeout_s=10))
    assert blocked == 26  # 10.4 deg at 2.6 s (the output's reference at that tick)
    assert ctx.outputs("F2")[-1].ref_deg == pytest.approx(10.4)


def test_wait_until_returns_at_once_when_the_condition_already_holds() -> None:
    ctx = FakeStepContext(signals={"obj_disp_mm": 3.0})
    assert ctx.run(WaitUntilStep(signal="obj_disp_mm", above=1, timeout_s=1)) == 0


def test_wait_until_fails_at_its_timeout_with_the_condition_the_units_and_the_last_value() -> None:
    ctx = FakeStepContext(signals={"F_N": lambda t: 0.1 * t})
    step = WaitUntilStep(signal="F_N", above=2.0, for_s=0.5, timeout_s=3)
    with pytest.raises(TrialFailed) as err:
        ctx.run(step)
    assert ctx.now == pytest.approx(3.0)
    assert type(err.value) is TrialFailed
    assert str(err.value) == (
        "wait_until: F_N > 2 N did not hold for for_s = 0.5 s within timeout_s = 3 s "
        "(last value: 0.3 N)"
    )


def test_wait_until_never_holds_on_a_missing_value() -> None:
    ctx = FakeStepContext()  # no load cell scripted: F_N is NaN
    with pytest.raises(TrialFailed, match=r"F_N < 1 N did not hold within .* \(no value\)"):
        ctx.run(WaitUntilStep(signal="F_N", below=1.0, timeout_s=0.5))
    assert ctx.now == pytest.approx(0.5)


def test_wait_until_counts_time_on_the_t_s_column() -> None:
    ctx = FakeStepContext()
    ctx.idle(5)
    assert ctx.run(WaitUntilStep(signal="t_s", above=1.05, timeout_s=10)) == 6


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"above": 1, "below": 2}, "give exactly one of above, below (got above and below)"),
        ({}, "give exactly one of above, below (got neither)"),
        ({"above": 1, "for_s": 6}, "for_s = 6 s is longer than timeout_s = 5 s"),
        ({"signal": "F_n", "above": 1}, "unknown signal 'F_n'; did you mean 'F_N'?"),
        ({"signal": "F1_mode", "above": 1}, "signal 'F1_mode' is text (a mode name)"),
        ({"signal": "pressure", "above": 1}, "unknown signal 'pressure'; one of: t_s, step,"),
    ],
)
def test_wait_until_model_refuses(fields: dict, message: str) -> None:
    with pytest.raises(ValidationError, match=message.replace("(", r"\(").replace(")", r"\)")):
        WaitUntilStep.model_validate({"signal": "F_N", "timeout_s": 5, **fields})


def test_wait_until_holds_is_strict_and_never_true_on_nan() -> None:
    above = WaitUntilStep(signal="F_N", above=1.0, timeout_s=1)
    below = WaitUntilStep(signal="F_N", below=1.0, timeout_s=1)
    assert [above.holds(v) for v in (0.5, 1.0, 1.5, math.nan)] == [False, False, True, False]
    assert [below.holds(v) for v in (0.5, 1.0, 1.5, math.nan)] == [True, False, False, False]
