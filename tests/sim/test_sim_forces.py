"""Force at the load cell's own rate on the twin: sub-stepped pull-out, forces.csv, rate_hz."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from softgrip_lab.core.clock import SimClock
from softgrip_lab.core.errors import ConfigError, ValidationFailed
from softgrip_lab.data.reader import load_run
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import RigFile, load_rig_text
from softgrip_lab.run.runner import run_loaded
from softgrip_lab.sim.drivers import SimArm, SimLoadCell, SimValves
from softgrip_lab.sim.params import SimParams
from softgrip_lab.sim.substeps import MAX_SUBSTEP_S, samples_per_tick, substeps_per_sample
from softgrip_lab.sim.world import Scene, SimWorld, build_sim_world

PINCH_PULL = """
name: pinch_pull
parameters: {mu: 3, speed: 5}
object: {radius_mm: 20, height_mm: 84, x_mm: 0, y_mm: 150, mount: arm}
steps:
  - {kind: ramp, finger: F1, slope_deg_s: 4}
  - {kind: wait_for_contact, finger: F1, timeout_s: 60, then_mu: "${mu}"}
  - {kind: ramp, finger: F2, slope_deg_s: 4}
  - {kind: wait_for_contact, finger: F2, timeout_s: 60, then_mu: "${mu}"}
  - {kind: wait, id: settle, duration_s: 5}
  - {kind: pull, id: pull, axis: -Y, speed_mm_s: "${speed}", distance_mm: 30}
measures:
  peak_pullout_N: {signal: F_N, reduce: max, from: {step: pull}, to: {step: pull, edge: end}}
"""
SHORT = """
name: short_touch
object: {radius_mm: 20, x_mm: 0, y_mm: 150}
steps:
  - {kind: ramp, finger: F1, slope_deg_s: 20}
  - {kind: wait_for_contact, finger: F1, timeout_s: 20, then_mu: 2}
  - {kind: wait, id: hold, duration_s: 1}
measures:
  grip_N: {signal: F_N, reduce: mean, from: {step: hold}}
"""


def _pull(tmp: Path, speed: float, seed: int) -> tuple[float, Path]:
    """The peak of one pinch pull-out at ``speed`` (mm/s) and its run directory."""
    loaded = load_protocol_text(PINCH_PULL, "<pinch>", {"speed": speed})
    run = run_loaded(loaded, RigFile(), "<built-in sim>", tmp / f"run-{speed:g}-{seed}", seed=seed)
    assert run.status == "completed"
    return float(run.summary["peak_pullout_N"].iloc[0]), run.dir


@pytest.fixture(scope="module")
def pinch(tmp_path_factory) -> dict[float, tuple[float, Path]]:
    """Pinch pull-outs at 5 and 50 mm/s, with the same trial seed (same grasp, same noise)."""
    tmp = tmp_path_factory.mktemp("pinch")
    return {speed: _pull(tmp, speed, 0) for speed in (5.0, 50.0)}


def test_the_pinch_pull_out_peak_does_not_depend_on_the_pull_speed(pinch, tmp_path) -> None:
    """At 50 mm/s the object slides out within one control period: only the 1 kHz stream sees
    the peak (it used to read 0.09-0.10 N against 0.18 N at 5 mm/s)."""
    slow, fast = pinch[5.0][0], pinch[50.0][0]
    assert slow > 0.1
    assert fast == pytest.approx(slow, rel=0.15)
    slow, fast = _pull(tmp_path, 5.0, 1)[0], _pull(tmp_path, 50.0, 1)[0]  # another grasp
    assert fast == pytest.approx(slow, rel=0.15)


def test_forces_csv_holds_every_load_cell_sample_and_the_ticks_value(pinch) -> None:
    data = load_run(pinch[50.0][1])
    forces, samples = data.forces(0), data.samples(0)
    assert list(forces.columns) == ["t_s", "Fx_N", "Fy_N", "Fz_N", "F_N"]
    dt = np.diff(forces["t_s"].to_numpy())
    np.testing.assert_allclose(dt, 1e-3, atol=1e-6)  # 1000 Hz, the default rate_hz
    assert forces["t_s"].iloc[-1] == pytest.approx(samples["t_s"].iloc[-1])
    # the sample at each tick is the value the controller read (samples.csv), to 1 uN
    at_ticks = forces.set_index(forces["t_s"].round(6)).loc[samples["t_s"].round(6)]
    for col in ("Fx_N", "Fy_N", "Fz_N", "F_N"):
        np.testing.assert_allclose(at_ticks[col].to_numpy(), samples[col].to_numpy(), atol=1e-6)
    np.testing.assert_allclose(forces["F_N"], np.hypot(forces["Fx_N"], forces["Fy_N"]), atol=2e-6)


def test_a_force_measure_reduces_over_forces_csv(pinch) -> None:
    """Both measures name F_N over the pull: the value is the 1 kHz maximum, at or above the
    maximum of the ticks."""
    peak, out = pinch[50.0]
    data = load_run(out)
    samples = data.samples(0)
    pull = [
        e["t_s"]
        for e in data.events(0)
        if e.get("event") in ("step_start", "step_end") and e.get("id") == "pull"
    ]
    ticks = samples[(samples.t_s >= pull[0]) & (samples.t_s <= pull[1])]["F_N"].max()
    assert peak > ticks + 0.02


def test_the_rate_comes_from_the_rig_file(tmp_path) -> None:
    rig = load_rig_text("devices:\n  loadcell: {driver: sim, rate_hz: 2000}\n", "r.yaml")
    run = run_loaded(load_protocol_text(SHORT), rig, "r.yaml", tmp_path / "run", seed=1)
    forces = load_run(run.dir).forces(0)
    np.testing.assert_allclose(np.diff(forces["t_s"].to_numpy()), 5e-4, atol=1e-6)


def test_a_rate_that_is_no_multiple_of_1_over_ts_is_refused() -> None:
    with pytest.raises(
        ValidationFailed,
        match=r"devices.loadcell.rate_hz = 333 Hz gives 33.3 "
        r"samples per control period Ts_s = 0.1 s; it must be a whole multiple of "
        r"1/Ts = 10 Hz",
    ):
        load_rig_text("devices:\n  loadcell: {driver: sim, rate_hz: 333}\n", "r.yaml")
    with pytest.raises(ValidationFailed, match="devices.loadcell.rate_hz must be a number"):
        load_rig_text("devices:\n  loadcell: {driver: sim, rate_hz: fast}\n", "r.yaml")
    with pytest.raises(ConfigError, match="rate_hz = 15 Hz gives 1.5 samples"):
        SimWorld(SimParams(), Scene(), 0.1, 0, force_rate_hz=15.0)


def test_sub_steps_last_at_most_a_millisecond() -> None:
    for rate in (100.0, 500.0, 1000.0, 2200.0):
        assert 1.0 / (rate * substeps_per_sample(rate)) <= MAX_SUBSTEP_S + 1e-12
    assert samples_per_tick(1000.0, 0.1) == 100
    assert samples_per_tick(2200.0, 0.1) == 220


def test_the_pull_out_is_integrated_in_sub_steps_only_while_a_finger_holds_it() -> None:
    """The arm moving a touched object: the slip builds up over sub-steps and the release
    happens within the sample (the load cell's samples show it), not at its end."""
    clock = SimClock()
    p = SimParams.model_validate({"force_noise_N": 0.0, "stiffness_jitter_sigma": 0.0})
    world = build_sim_world(p, Scene(x_mm=0.0, y_mm=150.0, mount="arm"), 0.1, 0, clock)
    cell = SimLoadCell(world)
    SimValves(world).set_duty({"F1": 60.0, "F2": 60.0})
    clock.sleep_until(8.0)
    cell.drain_samples()
    assert world.truth().fingers["F1"].in_contact
    SimArm(world).start_move("-Y", 20.0, 30.0)  # out after ~5 mm: 0.25 s
    peaks = []
    for k in range(1, 6):
        clock.sleep_until(8.0 + 0.1 * k)
        f = np.asarray(cell.drain_samples())
        assert len(f) == 100
        peaks.append(np.hypot(f[:, 1], f[:, 2]))
    stream = np.concatenate(peaks)
    grip = stream[0]
    assert stream.max() > grip + 0.05  # the wrap friction rose above the grip force ...
    assert stream[-1] < 1e-9  # ... and the object came out
    released = int(np.argmax(stream < 1e-9))
    assert released % 100 not in (0, 99)  # within a control sample, not on its boundary
