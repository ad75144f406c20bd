"""The free fingers follow their ARX recursions exactly, through the dead zone (F1: the paper's)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import lfilter

from softgrip_lab.core.clock import SimClock
from softgrip_lab.sim.drivers import SimBending, SimValves
from softgrip_lab.sim.params import F2_PLANT, SimParams
from softgrip_lab.sim.world import Scene, build_sim_world

A = [1.0, -0.7655, 0.03624]
B = [0.0, 0.04074, 0.3601]
A2 = [1.0, F2_PLANT["a1"], F2_PLANT["a2"]]
B2 = [0.0, F2_PLANT["b1"], F2_PLANT["b2"]]
TS = 0.1


def quiet_params() -> SimParams:
    """Default twin with every noise and jitter off."""
    return SimParams.model_validate(
        {
            "fingers": {"F1": {"bending_noise_deg": 0.0}, "F2": {"bending_noise_deg": 0.0}},
            "force_noise_N": 0.0,
            "stiffness_jitter_sigma": 0.0,
        }
    )


def drive(duties: dict[str, np.ndarray], scene: Scene | None = None) -> dict[str, np.ndarray]:
    """Run the engine's tick order (read, command, sleep) and return the bending read per tick."""
    clock = SimClock()
    world = build_sim_world(quiet_params(), scene or Scene(present=False), TS, 0, clock)
    bending, valves = SimBending(world), SimValves(world)
    n = len(next(iter(duties.values())))
    out = {f: np.empty(n) for f in duties}
    for k in range(n):
        y = bending.read_bending()
        for f in duties:
            out[f][k] = y[f]
        valves.set_duty({f: float(d[k]) for f, d in duties.items()})
        clock.sleep_until((k + 1) * TS)
    return out


def test_free_bending_is_the_arx_recursion_exactly() -> None:
    rng = np.random.default_rng(7)
    d1 = rng.uniform(0.0, 100.0, 300)
    d2 = np.clip(np.concatenate([np.linspace(0, 90, 150), np.linspace(90, 10, 150)]), 0, 100)
    y = drive({"F1": d1, "F2": d2})
    for d, got, (b, a), dz in ((d1, y["F1"], (B, A), 20.5), (d2, y["F2"], (B2, A2), 20.8)):
        u = np.maximum(0.0, d - dz)  # each valve's own dead zone (VALVE_DEAD_ZONE_PCT)
        expected = lfilter(b, a, u)  # y[k] from u[k-1], u[k-2]: the engine reads before it commands
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12)


def test_duty_at_or_below_dead_zone_gives_no_motion() -> None:
    d = np.concatenate([np.full(50, 20.5), np.linspace(0.0, 20.5, 50), np.full(20, 5.0)])
    y = drive({"F1": d, "F2": np.zeros_like(d)})
    assert np.all(y["F1"] == 0.0)
    assert np.all(y["F2"] == 0.0)


def test_duty_is_clamped_to_0_100() -> None:
    y_over = drive({"F1": np.full(60, 150.0), "F2": np.full(60, -30.0)})
    y_max = drive({"F1": np.full(60, 100.0), "F2": np.zeros(60)})
    np.testing.assert_array_equal(y_over["F1"], y_max["F1"])
    assert np.all(y_over["F2"] == 0.0)
    assert y_max["F1"][-1] == pytest.approx(79.5 * 1.4805, rel=1e-3)  # DC gain past the 20.5 %


def test_vent_zeroes_the_duty() -> None:
    clock = SimClock()
    world = build_sim_world(quiet_params(), Scene(present=False), TS, 0, clock)
    valves = SimValves(world)
    valves.set_duty({"F1": 70.0, "F2": 55.0})
    valves.vent()
    assert world.duty() == {"F1": 0.0, "F2": 0.0}
    clock.sleep_until(5.0)
    assert world.truth().fingers["F1"].y_free_deg == 0.0


def test_whole_samples_only() -> None:
    clock = SimClock()
    world = build_sim_world(quiet_params(), Scene(present=False), TS, 0, clock)
    SimValves(world).set_duty({"F1": 60.0})
    clock.sleep_until(0.25)
    assert world.truth().sample == 2
    clock.sleep_until(3 * 0.1)  # 0.30000000000000004 counts as sample 3
    assert world.truth().sample == 3
