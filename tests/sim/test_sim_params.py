"""Twin parameters: documented, bounded, and the rig file repeats every default."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from pydantic import BaseModel, ValidationError

from softgrip_lab.control.settings import ControllerGains
from softgrip_lab.sim.params import SimFingerParams, SimParams

RIG = Path(__file__).resolve().parents[2] / "protocols" / "rigs" / "sim.yaml"


@pytest.mark.parametrize("model", [SimParams, SimFingerParams])
def test_every_number_has_a_unit_and_a_description(model: type[BaseModel]) -> None:
    for name, field in model.model_fields.items():
        if name == "fingers":
            continue
        assert field.description and field.description.endswith(")"), name
        assert isinstance(field.json_schema_extra, dict) and field.json_schema_extra["unit"], name


def test_rig_file_lists_every_parameter_at_its_default() -> None:
    sim = yaml.safe_load(RIG.read_text(encoding="utf-8"))["sim"]
    assert set(sim) == set(SimParams.model_fields)
    for finger in ("F1", "F2"):
        assert set(sim["fingers"][finger]) == set(SimFingerParams.model_fields)
    assert SimParams.model_validate(sim) == SimParams()


def test_rig_file_comments_every_parameter() -> None:
    lines = RIG.read_text(encoding="utf-8").split("sim:", 1)[1].splitlines()
    valued = [ln for ln in lines if ":" in ln and ln.split(":", 1)[1].strip() not in ("", "#")]
    assert valued and all("#" in ln for ln in valued)


def test_partial_finger_override_keeps_that_fingers_defaults() -> None:
    p = SimParams.model_validate({"fingers": {"F2": {"bending_noise_deg": 0.0}}})
    assert p.fingers["F2"].base_x_mm == -75.0
    assert p.fingers["F2"].bending_noise_deg == 0.0
    assert p.fingers["F1"] == SimParams().fingers["F1"]


@pytest.mark.parametrize(
    "bad",
    [
        {"plate_friction": -0.1},
        {"fingers": {"F1": {"wrap_gain": 0.0}}},
        {"fingers": {"F3": {}}},
        {"fingers": {"F1": {"stiffness": 1.0}}},
        {"object_mass": 1.0},
        {"force_noise_N": float("nan")},
    ],
)
def test_invalid_parameters_are_rejected(bad: dict) -> None:
    with pytest.raises(ValidationError):
        SimParams.model_validate(bad)


def test_paper_plant_by_default() -> None:
    f1 = SimParams().fingers["F1"]
    paper = (-0.7655, 0.03624, 0.04074, 0.3601)
    assert (f1.a1, f1.a2, f1.b1, f1.b2) == paper


def test_each_valves_dead_zone_is_a_little_above_the_controllers_bias() -> None:
    """The paper's "about 20 %", calibrated on Fig. 3: F1's valve 20.5 %, F2's 20.8 %, both
    above the 20 % d_bias the tracking controller adds (so e_tr lands on 3.88 / 4.71 deg)."""
    p = SimParams().fingers
    assert (p["F1"].dead_zone_pct, p["F2"].dead_zone_pct) == (20.5, 20.8)
    assert ControllerGains().d_bias_pct == 20.0


def test_f2_is_the_paper_plant_with_a_slower_pole() -> None:
    p = SimParams().fingers
    f1, f2 = p["F1"], p["F2"]
    poles = sorted(np.roots([1.0, f2.a1, f2.a2]).real)
    assert poles == pytest.approx([0.0507, 0.85], abs=1e-9)
    dc = [(f.b1 + f.b2) / (1.0 + f.a1 + f.a2) for f in (f1, f2)]
    assert dc[1] == pytest.approx(dc[0], rel=1e-5)  # same DC gain, 1.4805 deg/%
    assert -f2.b2 / f2.b1 == pytest.approx(-f1.b2 / f1.b1, rel=1e-4)  # same zero, -8.839
    assert f2.bending_noise_deg > f1.bending_noise_deg
