"""The ``move_to`` step kind on a scripted context: a ramp either way that blocks until the
measured bending is within tolerance, and fails the trial at its timeout."""

from __future__ import annotations

import math

import numpy as np
import pytest

from softgrip_lab.control.settings import ControllerGains
from softgrip_lab.core.errors import TrialFailed
from softgrip_lab.steps.fingers import MoveToStep, RampStep, WaitForContactStep
from softgrip_lab.testing.step_context import FakeStepContext

# the duty gate at the valve bias: contact is then declared on the error threshold alone
ERROR_ONLY = ControllerGains(contact_duty_min_pct=20.0)


def refs(ctx: FakeStepContext, finger: str = "F1") -> np.ndarray:
    """The reference each tick's controller output tracked (deg)."""
    return np.asarray([o.ref_deg for o in ctx.outputs(finger)])


def test_move_to_rises_at_its_slope_and_returns_once_the_bending_is_within_tolerance() -> None:
    ctx = FakeStepContext({"F1": lambda t: min(5.0 * t, 30.0)})  # a finger that follows
    blocked = ctx.run(MoveToStep(finger="F1", bending_deg=30, slope_deg_s=5, timeout_s=10))
    # within 1 deg from y = 29 deg on: t = 5.8 s, the 58th tick after the start
    assert blocked == 58
    assert abs(ctx.bending("F1") - 30) <= 1 < abs(ctx.outputs("F1")[-2].y_deg - 30)
    t = np.asarray(ctx.times())
    np.testing.assert_allclose(refs(ctx)[1:], np.minimum(5.0 * t[1:], 30.0))
    assert ctx.finger("F2").mode == "idle"  # only the selected finger


def test_move_to_falls_from_the_measured_bending_toward_a_lower_target() -> None:
    ctx = FakeStepContext({"F1": lambda t: max(40.0 - 8.0 * t, 20.0)})
    blocked = ctx.run(MoveToStep(finger="F1", bending_deg=20, slope_deg_s=8, timeout_s=10))
    assert blocked == 24  # y = 20.8 deg at t = 2.4 s, the first tick within 1 deg of 20
    t = np.asarray(ctx.times())
    np.testing.assert_allclose(refs(ctx)[1:], np.maximum(40.0 - 8.0 * t[1:], 20.0))
    ctx.idle(30)
    assert refs(ctx)[-1] == 20.0  # the reference holds the target after the step
    assert ctx.finger("F1").mode == "tracking"


def test_move_to_falls_from_the_live_reference_of_a_held_ramp() -> None:
    ctx = FakeStepContext()
    ctx.run(RampStep(finger="F1", slope_deg_s=10, to_deg=40, detect_contact=False))
    ctx.idle(50)  # the reference holds 40 deg from 4 s on; the scripted bending stays at 0
    t0 = ctx.now
    with pytest.raises(TrialFailed):
        ctx.run(MoveToStep(finger="F1", bending_deg=10, slope_deg_s=10, timeout_s=1))
    t = np.asarray(ctx.times())
    after = t > t0
    np.testing.assert_allclose(refs(ctx)[after], np.maximum(40 - 10 * (t[after] - t0), 10))


def test_move_to_both_waits_for_the_slower_finger() -> None:
    ctx = FakeStepContext({"F1": lambda t: min(20 * t, 20.0), "F2": lambda t: min(5 * t, 20.0)})
    blocked = ctx.run(MoveToStep(finger="both", bending_deg=20, slope_deg_s=20, timeout_s=10))
    assert blocked == 38  # F1 is within 1 deg at 0.95 s, F2 only at 3.8 s (19 deg)
    assert ctx.finger("F1").mode == ctx.finger("F2").mode == "tracking"


def test_move_to_returns_at_once_when_the_finger_is_already_there() -> None:
    ctx = FakeStepContext({"F1": 12.4})
    step = MoveToStep(finger="F1", bending_deg=12, slope_deg_s=2, tolerance_deg=0.5, timeout_s=5)
    assert ctx.run(step) == 0
    assert ctx.finger("F1").mode == "tracking"  # the reference still goes to 12 deg


def test_move_to_never_arms_the_contact_detector() -> None:
    # a finger stopped at 0 deg: a ramp with detection would declare contact within a second
    ctx = FakeStepContext({"F1": 0.0})
    with pytest.raises(TrialFailed):
        ctx.run(MoveToStep(finger="F1", bending_deg=30, slope_deg_s=10, timeout_s=3))
    assert {s.mode for s in ctx.states("F1")[1:]} == {"tracking"}
    assert not any(o.contact for o in ctx.outputs("F1"))


def test_move_to_fails_at_its_timeout_with_the_finger_the_bending_and_the_target() -> None:
    ctx = FakeStepContext({"F1": lambda t: min(10 * t, 30.0), "F2": lambda t: min(2 * t, 3.0)})
    step = MoveToStep(finger="both", bending_deg=30, slope_deg_s=10, timeout_s=2)
    with pytest.raises(TrialFailed) as err:
        ctx.run(step)
    assert ctx.now == pytest.approx(2.0)  # failed on the tick the timeout ran out
    assert str(err.value) == (
        "move_to: F1 at 20.00 deg, F2 at 3.00 deg, not within tolerance_deg = 1 deg of "
        "bending_deg = 30 deg within timeout_s = 2 s"
    )
    assert type(err.value) is TrialFailed  # the trial fails (not a contact timeout)


def test_move_to_counts_a_missing_measurement_as_not_there() -> None:
    ctx = FakeStepContext({"F1": math.nan})
    with pytest.raises(TrialFailed, match="F1 with no bending measurement, not within"):
        ctx.run(MoveToStep(finger="F1", bending_deg=0, slope_deg_s=5, timeout_s=0.5))


def test_move_to_refuses_a_finger_in_force_mode() -> None:
    ctx = FakeStepContext({"F1": lambda t: min(4.0 * t, 10.0)}, gains=ERROR_ONLY)
    ctx.run(RampStep(finger="F1", slope_deg_s=4))
    ctx.run(WaitForContactStep(finger="F1", timeout_s=30, then_mu=1))
    assert ctx.finger("F1").mode == "force"
    with pytest.raises(TrialFailed, match=r"move_to: F1 is in contact \(force mode\); release"):
        ctx.run(MoveToStep(finger="F1", bending_deg=0, slope_deg_s=5, timeout_s=5))
    assert ctx.finger("F1").mode == "force"  # the hold is not silently dropped
