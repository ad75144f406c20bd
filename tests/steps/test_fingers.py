"""The finger step kinds (ramp, triangle, wait_for_contact, hold, release) on a scripted context."""

from __future__ import annotations

import numpy as np
import pytest

from softgrip_lab.control.settings import ControllerGains
from softgrip_lab.core.errors import ContactTimeout, TrialFailed
from softgrip_lab.steps.fingers import (
    HoldStep,
    RampStep,
    ReleaseStep,
    TriangleStep,
    WaitForContactStep,
)
from softgrip_lab.testing.step_context import FakeStepContext

TS = 0.1
E_TR = 3.88  # F1's contact threshold, the fake's default (the paper's)
# the duty gate at the valve bias: contact is then declared on the error threshold alone
ERROR_ONLY = ControllerGains(contact_duty_min_pct=20.0)


def ticks(ctx: FakeStepContext, n: int) -> np.ndarray:
    """Let ``n`` ticks pass and return the times of all ticks so far."""
    ctx.idle(n)
    return np.asarray(ctx.times())


def refs(ctx: FakeStepContext, finger: str = "F1") -> np.ndarray:
    """The reference each tick's controller output tracked (deg)."""
    return np.asarray([o.ref_deg for o in ctx.outputs(finger)])


def grasped(mu: float = 1.0, block_deg: float = 10.0) -> FakeStepContext:
    """A context where F1 has ramped onto an object at ``block_deg`` and is in contact."""
    ctx = FakeStepContext({"F1": lambda t: min(4.0 * t, block_deg)}, gains=ERROR_ONLY)
    ctx.run(RampStep(finger="F1", slope_deg_s=4))
    ctx.run(WaitForContactStep(finger="F1", timeout_s=30, then_mu=mu))
    return ctx


# -- ramp -----------------------------------------------------------------------------------


def test_ramp_rises_from_the_measured_bending_at_its_slope_and_holds_at_to_deg() -> None:
    ctx = FakeStepContext({"F1": 12.0})  # a finger that does not move: no contact detection
    step = RampStep(finger="F1", slope_deg_s=8, to_deg=40, detect_contact=False)
    assert ctx.run(step) == 0  # non-blocking
    t = ticks(ctx, 60)
    np.testing.assert_allclose(refs(ctx)[1:], np.minimum(12.0 + 8.0 * t[1:], 40.0))
    reached = t[refs(ctx) >= 40.0][0]
    assert reached == pytest.approx((40 - 12) / 8, abs=TS)
    assert ctx.finger("F1").reference.finished(reached)  # type: ignore[union-attr]
    assert ctx.finger("F2").mode == "idle"  # only the selected finger


def test_ramp_falls_from_the_live_reference_toward_a_lower_target() -> None:
    ctx = FakeStepContext()
    ctx.run(RampStep(finger="both", slope_deg_s=8, to_deg=40, detect_contact=False))
    ctx.idle(70)  # both fingers hold 40 deg from 5 s on
    t0 = ctx.now
    ctx.run(RampStep(finger="both", slope_deg_s=8, to_deg=20))
    t = ticks(ctx, 40)
    after = t > t0
    for f in ("F1", "F2"):
        np.testing.assert_allclose(refs(ctx, f)[after], np.maximum(40 - 8 * (t[after] - t0), 20))
        assert not ctx.finger(f).reference.rising(t0 + 1)  # type: ignore[union-attr]


def test_ramp_from_deg_overrides_the_start_point() -> None:
    ctx = FakeStepContext({"F1": 30.0})
    ctx.run(RampStep(finger="F1", slope_deg_s=2, from_deg=5, detect_contact=False))
    t = ticks(ctx, 10)
    np.testing.assert_allclose(refs(ctx)[1:], 5 + 2 * t[1:])


def test_ramp_falls_from_from_deg_to_a_lower_to_deg_at_the_same_slope() -> None:
    ctx = FakeStepContext({"F1": 0.0})  # stopped below the reference: a rising ramp would grasp
    ctx.run(RampStep(finger="F1", slope_deg_s=6, from_deg=50, to_deg=20))
    t = ticks(ctx, 80)
    np.testing.assert_allclose(refs(ctx)[1:], np.maximum(50 - 6 * t[1:], 20))
    assert ctx.finger("F1").mode == "tracking"  # a falling ramp never detects contact
    assert not any(o.contact for o in ctx.outputs("F1"))


def test_ramp_arms_contact_detection_unless_told_not_to() -> None:
    blocked = {"F1": 0.0}
    armed = FakeStepContext(blocked, gains=ERROR_ONLY)
    armed.run(RampStep(finger="F1", slope_deg_s=4))
    armed.idle(20)
    unarmed = FakeStepContext(blocked, gains=ERROR_ONLY)
    unarmed.run(RampStep(finger="F1", slope_deg_s=4, detect_contact=False))
    unarmed.idle(20)
    assert armed.finger("F1").in_contact and armed.finger("F1").mode == "force"
    assert not unarmed.finger("F1").in_contact and unarmed.finger("F1").mode == "tracking"


def test_ramp_refuses_a_finger_in_contact() -> None:
    ctx = grasped()
    with pytest.raises(TrialFailed, match=r"ramp: F1 is in contact \(force mode\); release it"):
        ctx.run(RampStep(finger="F1", slope_deg_s=1))


# -- triangle -------------------------------------------------------------------------------


def triangle(t: np.ndarray, base: float, amp: float, period: float, cycles: int) -> np.ndarray:
    """The triangle written out independently: up over the first half-period, down after."""
    phase = np.mod(t, period) / period
    value = base + amp * (1 - np.abs(2 * phase - 1))
    return np.where((t >= 0) & (t < cycles * period), value, base)


def test_triangle_blocks_for_delay_plus_its_cycles_and_follows_the_triangle() -> None:
    ctx = FakeStepContext({"F1": 0.0, "F2": 0.0}, gains=ERROR_ONLY)  # blocked: error grows
    step = TriangleStep(finger="both", amplitude_deg=30, period_s=4, cycles=2, delay_s=1)
    assert ctx.run(step) == round((1 + 4 * 2) / TS)
    t = np.asarray(ctx.times())
    for f in ("F1", "F2"):
        np.testing.assert_allclose(refs(ctx, f)[1:], triangle(t[1:] - 1, 0, 30, 4, 2), atol=1e-9)
        assert not ctx.finger(f).in_contact  # a triangle never detects contact


def test_triangle_without_wait_returns_at_once_and_keeps_running() -> None:
    ctx = FakeStepContext()
    step = TriangleStep(finger="F2", amplitude_deg=10, period_s=2, base_deg=5, wait=False)
    assert ctx.run(step) == 0
    t = ticks(ctx, 30)
    np.testing.assert_allclose(refs(ctx, "F2")[1:], triangle(t[1:], 5, 10, 2, 1), atol=1e-9)


def test_triangle_refuses_a_finger_in_contact() -> None:
    with pytest.raises(TrialFailed, match=r"triangle: F1 is in contact \(force mode\)"):
        grasped().run(TriangleStep(finger="F1", amplitude_deg=10, period_s=2))


# -- wait_for_contact -----------------------------------------------------------------------


def test_wait_for_contact_ends_on_the_first_tick_the_error_reaches_e_tr() -> None:
    ctx = FakeStepContext({"F1": lambda t: min(4.0 * t, 10.0)}, gains=ERROR_ONLY)
    ctx.run(RampStep(finger="F1", slope_deg_s=4))
    waited = ctx.run(WaitForContactStep(finger="F1", timeout_s=30, then_mu=2))
    t = np.arange(0, 30, TS)
    error = 4.0 * t - np.minimum(4.0 * t, 10.0)
    k_contact = int(np.argmax(error >= E_TR - 1e-9))
    assert waited == k_contact
    c = ctx.finger("F1")
    assert c.in_contact and c.t_con == pytest.approx(t[k_contact])
    assert c.y_con == pytest.approx(10.0) and c.e_des_deg == pytest.approx(2 * E_TR)


def test_wait_for_contact_waits_for_the_contact_duty_too() -> None:
    ctx = FakeStepContext({"F1": lambda t: min(4.0 * t, 10.0)})  # the paper's 30 % gate
    ctx.run(RampStep(finger="F1", slope_deg_s=4))
    ctx.run(WaitForContactStep(finger="F1", timeout_s=30))
    outs = ctx.outputs("F1")
    before = [o for o in outs if o.mode == "tracking" and o.error_deg >= E_TR]
    assert before and all(o.duty_pct < 30.0 for o in before)
    assert outs[-1].contact_now and outs[-1].duty_pct >= 30.0


def test_wait_for_contact_times_out_with_the_documented_reason() -> None:
    ctx = FakeStepContext({"F1": lambda t: 4.0 * t}, gains=ERROR_ONLY)  # free: tracks exactly
    ctx.run(RampStep(finger="F1", slope_deg_s=4))
    with pytest.raises(ContactTimeout) as caught:
        ctx.run(WaitForContactStep(finger="F1", timeout_s=2.5))
    assert str(caught.value) == "wait_for_contact: no contact on F1 within timeout_s = 2.5 s"
    assert ctx.now == pytest.approx(2.5)


def test_wait_for_contact_on_both_waits_for_the_last_and_names_the_missing_one() -> None:
    script = {"F1": lambda t: min(4.0 * t, 10.0), "F2": lambda t: 4.0 * t}
    ctx = FakeStepContext(script, gains=ERROR_ONLY)
    ctx.run(RampStep(finger="both", slope_deg_s=4))
    with pytest.raises(ContactTimeout, match=r"no contact on F2 within timeout_s = 8 s"):
        ctx.run(WaitForContactStep(finger="both", timeout_s=8))
    assert ctx.finger("F1").in_contact


def test_wait_for_contact_without_a_reference_fails_at_once() -> None:
    ctx = FakeStepContext()
    with pytest.raises(TrialFailed, match=r"F1 has no reference \(start a ramp first\)"):
        ctx.run(WaitForContactStep(finger="F1", timeout_s=5))
    assert ctx.now == 0.0


# -- hold -----------------------------------------------------------------------------------


def test_hold_moves_the_force_setpoint_and_lasts_its_duration_in_ticks() -> None:
    ctx = grasped(mu=1.0)
    assert ctx.run(HoldStep(finger="F1", mu=3, duration_s=2.5)) == round(2.5 / TS)
    c = ctx.finger("F1")
    assert c.mu == 3 and c.e_des_deg == pytest.approx(3 * E_TR)
    assert ctx.outputs("F1")[-1].ref_deg == pytest.approx(10.0 + 3 * E_TR)  # y_con + e_des
    (event,) = ctx.events_named("mu_set")
    assert event == {
        "event": "mu_set",
        "t_s": event["t_s"],
        "finger": "F1",
        "mu": 3.0,
        "e_des_deg": pytest.approx(3 * E_TR),
    }


def test_hold_without_a_duration_ends_in_its_tick() -> None:
    ctx = grasped()
    assert ctx.run(HoldStep(finger="F1", mu=0.5)) == 0


def test_hold_refuses_a_finger_not_in_contact() -> None:
    ctx = grasped()
    with pytest.raises(TrialFailed, match=r"hold: F2 is not in contact; wait_for_contact first"):
        ctx.run(HoldStep(finger="both", mu=1))


# -- release --------------------------------------------------------------------------------


def test_release_vents_the_selected_finger_to_idle_from_this_tick() -> None:
    ctx = grasped()
    ctx.run(RampStep(finger="F2", slope_deg_s=4))
    ctx.idle(5)
    assert ctx.run(ReleaseStep(finger="F1")) == 0
    (now,) = ctx.states("F1")[-1:]
    assert (now.mode, now.duty_pct, now.in_contact) == ("idle", 0.0, False)
    assert ctx.finger("F1").reference is None
    assert ctx.finger("F2").mode == "tracking"  # the other finger goes on
    ctx.idle(5)
    assert all(o.duty_pct == 0.0 and o.mode == "idle" for o in ctx.outputs("F1")[-5:])
