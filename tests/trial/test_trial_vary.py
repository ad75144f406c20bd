"""apply_variation on the rig and the protocol, the checks before a run, and the twin reacting."""

from __future__ import annotations

from pathlib import Path

import pytest

from softgrip_lab.core.columns import SAMPLE_COLUMNS
from softgrip_lab.core.errors import ConfigError
from softgrip_lab.data.measures import evaluate_measures
from softgrip_lab.data.memory import MemoryTrialWriter
from softgrip_lab.protocol.loader import TrialPoint, load_protocol, load_protocol_text
from softgrip_lab.rig.assembly import build_rig
from softgrip_lab.rig.rigfile import RigFile, load_rig
from softgrip_lab.trial.draws import (
    apply_variation,
    check_variation,
    variation_problems,
    varied_values,
)
from softgrip_lab.trial.loop import run_trial
from softgrip_lab.trial.spec import derive_spec

ROOT = Path(__file__).resolve().parents[2]
ROBUST = ROOT / "protocols" / "pullout_robustness.yaml"
TEXT = """\
name: p
parameters: {x: 0}
sweep: {grid: {x: [0, 140]}}
object: {radius_mm: 20, x_mm: '${x}', y_mm: 62.5, mount: arm}
steps:
  - kind: wait
    duration_s: 1
vary:
  samples: 2
  parameters:
    sim.plate_friction: {dist: uniform, low: 0.05, high: 0.1}
    sim.fingers.F1.bending_stiffness_Nmm_per_deg:
      {dist: lognormal, median: 1, sigma: 0.1, apply: scale}
    object.x_mm: {dist: uniform, low: -3, high: 3, apply: add}
"""
STIFF = "sim.fingers.F1.bending_stiffness_Nmm_per_deg"


def _loaded(text: str = TEXT):
    return load_protocol_text(text, "p.yaml")


def test_set_add_and_scale_land_in_copies() -> None:
    rig, loaded = RigFile(), _loaded()
    protocol = loaded.resolve({"x": 0})
    drawn = {"sim.plate_friction": 0.07, STIFF: 1.25, "object.x_mm": -2.0}
    rig2, protocol2 = apply_variation(rig, protocol, drawn)
    assert rig2.sim.plate_friction == 0.07
    assert rig2.sim.fingers["F1"].bending_stiffness_Nmm_per_deg == pytest.approx(0.88 * 1.25)
    assert rig2.sim.fingers["F2"] == rig.sim.fingers["F2"]  # F2 not varied
    assert protocol2.object.x_mm == -2.0 and protocol2.object.radius_mm == 20
    assert protocol2.steps == protocol.steps
    # the inputs are untouched
    assert rig.sim.plate_friction == 0.09 and protocol.object.x_mm == 0
    assert rig.sim.fingers["F1"].bending_stiffness_Nmm_per_deg == 0.88
    assert varied_values(rig2, protocol2) == {
        "sim.plate_friction": 0.07,
        STIFF: pytest.approx(1.1),
        "object.x_mm": -2.0,
    }


def test_an_offset_is_added_to_each_sweep_points_value() -> None:
    loaded = _loaded()
    _, protocol = apply_variation(RigFile(), loaded.resolve({"x": 140}), {"object.x_mm": 2.5})
    assert protocol.object.x_mm == 142.5


def test_draws_beyond_a_fields_limits_are_clipped() -> None:
    """x_mm is limited to 150 mm: 140 + 30 is clipped, never an invalid object."""
    loaded = _loaded()
    _, protocol = apply_variation(RigFile(), loaded.resolve({"x": 140}), {"object.x_mm": 30.0})
    assert protocol.object.x_mm == 150.0


def test_nothing_drawn_returns_the_same_objects() -> None:
    rig, protocol = RigFile(), _loaded().resolve({"x": 0})
    assert apply_variation(rig, protocol, {}) == (rig, protocol)


def test_names_outside_the_vary_section_are_refused() -> None:
    protocol = _loaded().resolve({"x": 0})
    with pytest.raises(ConfigError, match="'sim.force_noise_N' is not a parameter"):
        apply_variation(RigFile(), protocol, {"sim.force_noise_N": 0.1})
    plain = load_protocol(ROOT / "protocols" / "pullout_sweep.yaml").model
    with pytest.raises(ConfigError, match="has no vary: section"):
        apply_variation(RigFile(), plain, {"sim.plate_friction": 0.1})


def test_relative_draws_are_checked_at_every_sweep_point() -> None:
    """+-3 mm around x = 140 stays inside 150; +-30 mm does not, and only there."""
    assert variation_problems(RigFile(), _loaded()) == []
    wide = _loaded(TEXT.replace("low: -3, high: 3", "low: -30, high: 30"))
    assert variation_problems(RigFile(), wide) == [
        (
            "vary.parameters.object.x_mm: 33.3 % of the draws of uniform(-30, 30) added to the "
            "protocol's object.x_mm = 140 mm fall outside its limits -150..150 mm; narrow or "
            "truncate the distribution"
        )
    ]
    with pytest.raises(ConfigError, match="33.3 %"):
        check_variation(RigFile(), wide)


def test_scaling_a_zero_is_refused() -> None:
    text = TEXT.replace("low: -3, high: 3, apply: add", "low: 0.9, high: 1.1, apply: scale")
    assert (
        "vary.parameters.object.x_mm: apply: scale on the protocol's object.x_mm = 0 gives "
        "0 every time; use apply: add or set"
    ) in variation_problems(RigFile(), _loaded(text))


def test_a_rig_without_the_twin_is_refused() -> None:
    rig, _ = load_rig(ROOT / "protocols" / "rigs" / "lab.example.yaml")
    problems = variation_problems(rig, _loaded())
    assert len(problems) == 1 and "has no simulated device" in problems[0]


def test_shipped_robustness_protocol_fits_the_shipped_twin() -> None:
    rig, _ = load_rig(None, ROBUST)
    assert variation_problems(rig, load_protocol(ROBUST, {"samples": 2})) == []


# -- the twin runs with the drawn values ------------------------------------------------------


def _peak(rig: RigFile, protocol, seed: int = 11) -> tuple[float, MemoryTrialWriter]:
    writer = MemoryTrialWriter(SAMPLE_COLUMNS)
    spec = derive_spec(rig, protocol, TrialPoint(0, 0, 0, {}), seed)
    outcome = run_trial(build_rig(rig, protocol.object, seed), spec, writer)
    assert outcome.status == "completed", outcome.reason
    measures = evaluate_measures(protocol.measures, writer.samples(), writer.events, protocol.steps)
    return measures["peak_pullout_N"], writer


def test_more_wrap_friction_holds_harder_on_the_twin() -> None:
    """Same trial seed, only the kinetic wrap-friction factor differs: the peak follows it."""
    loaded = load_protocol(ROBUST, {"samples": 1})
    rig, _ = load_rig(None, ROBUST)
    protocol = loaded.resolve({"mu": 2})
    peaks = []
    for factor in (0.7, 1.0, 1.3):
        varied_rig, varied = apply_variation(
            rig, protocol, {"sim.finger_object_mu_kinetic": factor}
        )
        peaks.append(_peak(varied_rig, varied)[0])
    assert peaks[0] < peaks[1] < peaks[2]


def test_a_varied_trial_is_deterministic_and_moves_the_object() -> None:
    loaded = load_protocol(ROBUST, {"samples": 3})
    rig, _ = load_rig(None, ROBUST)
    tp = next(t for t in loaded.trials(seed=5) if t.sample == 2)
    runs = [_peak(*apply_variation(rig, loaded.resolve(tp.values), tp.varied)) for _ in range(2)]
    assert runs[0][1].rows == runs[1][1].rows
    first = runs[0][1].samples().iloc[0]
    assert first["obj_x_mm"] == pytest.approx(tp.varied["object.x_mm"], abs=1e-9)
    assert first["obj_y_mm"] == pytest.approx(62.5 + tp.varied["object.y_mm"], abs=1e-9)
