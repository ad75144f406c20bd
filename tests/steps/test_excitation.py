"""The identification step kind (prbs) on a scripted context."""

from __future__ import annotations

import numpy as np
import pytest

from softgrip_lab.control.arx import prbs
from softgrip_lab.steps.excitation import PrbsStep
from softgrip_lab.testing.step_context import FakeStepContext

TS = 0.1


def duties(ctx: FakeStepContext, finger: str, n: int) -> np.ndarray:
    """The open-loop duty the step left commanded on each of its first ``n`` ticks (%)."""
    states = ctx.states(finger)[:n]
    assert all(s.mode == "open" for s in states)
    return np.asarray([s.duty_pct for s in states])


def runs(seq: np.ndarray) -> np.ndarray:
    """Lengths of the runs of equal values in ``seq``."""
    edges = np.flatnonzero(np.diff(seq)) + 1
    return np.diff(np.concatenate(([0], edges, [seq.size])))


def test_prbs_drives_each_tick_open_loop_for_its_duration_then_vents() -> None:
    ctx = FakeStepContext()
    step = PrbsStep(finger="F1", levels_pct=[30, 50, 70], bit_s=0.5, duration_s=20, seed=3)
    assert ctx.run(step) == 200  # one command per tick of the 20 s
    u = duties(ctx, "F1", 200)
    assert set(np.unique(u)) <= {30.0, 50.0, 70.0} and len(np.unique(u)) == 3
    # levels are held a whole number of 5-tick bits: every run but the truncated last one
    lengths = runs(u)
    assert (lengths[:-1] % 5 == 0).all() and lengths.min() >= 1
    np.testing.assert_array_equal(u, prbs(200, 5, [30, 50, 70], 3))
    assert ctx.finger("F1").mode == "idle" and ctx.finger("F1").duty_pct == 0.0
    assert ctx.finger("F2").mode == "idle"  # never touched


def test_prbs_on_both_fingers_gives_f2_the_next_seed() -> None:
    ctx = FakeStepContext()
    ctx.run(PrbsStep(finger="both", duration_s=30, seed=7))
    n, bit = 300, round(0.3 / TS)
    f1, f2 = duties(ctx, "F1", n), duties(ctx, "F2", n)
    np.testing.assert_array_equal(f1, prbs(n, bit, [30, 70], 7))
    np.testing.assert_array_equal(f2, prbs(n, bit, [30, 70], 8))
    assert not np.array_equal(f1, f2)


def test_prbs_is_reproducible_by_seed_and_changes_with_it() -> None:
    def sequence(seed: int) -> np.ndarray:
        ctx = FakeStepContext()
        ctx.run(PrbsStep(finger="F1", duration_s=10, seed=seed))
        return duties(ctx, "F1", 100)

    np.testing.assert_array_equal(sequence(1), sequence(1))
    assert not np.array_equal(sequence(1), sequence(2))


def test_prbs_logs_what_it_sends() -> None:
    ctx = FakeStepContext(Ts_s=0.05)
    ctx.run(PrbsStep(finger="F2", levels_pct=[40, 60], bit_s=0.2, duration_s=3))
    (event,) = ctx.events_named("prbs")
    assert event == {
        "event": "prbs",
        "t_s": 0.0,
        "fingers": ["F2"],
        "levels_pct": [40.0, 60.0],
        "bit_samples": 4,
        "n": 60,
    }


def test_prbs_duty_mean_sits_between_the_levels() -> None:
    ctx = FakeStepContext()
    ctx.run(PrbsStep(finger="F1", levels_pct=[30, 70], bit_s=0.1, duration_s=200))
    u = duties(ctx, "F1", 2000)
    # 2000 fair draws of two levels: the share of the high level is 0.5 within 4 sigma
    assert np.mean(u == 70.0) == pytest.approx(0.5, abs=4 * 0.5 / np.sqrt(2000))
