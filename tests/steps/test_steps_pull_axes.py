"""A pull along Z: refused where the arm is the planar twin's, kept for a real arm."""

from __future__ import annotations

import pytest

from softgrip_lab.core.errors import ValidationFailed
from softgrip_lab.preflight.design_gate import design_problems
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import RigFile, load_rig_text
from softgrip_lab.run.runner import run_loaded

LIFT = """name: lift
parameters: {axis: -Y}
sweep: {grid: {axis: [-Y, +Z]}}
object: {radius_mm: 20, x_mm: 0, y_mm: 62.5, mount: arm}
steps:
  - kind: ramp
    finger: both
    slope_deg_s: 4
  - kind: wait_for_contact
    finger: both
    timeout_s: 30
  - kind: pull
    axis: ${axis}
    speed_mm_s: 10
    distance_mm: 150
"""
ARM_RIG = "name: arm_rig\ndevices:\n  arm: {driver: sim}\n"
FRANKA = "name: lab\nclock: realtime\ndevices:\n  arm: {driver: franky, host: 172.16.0.2}\n"


@pytest.mark.parametrize("rig_text", [None, ARM_RIG], ids=["stub arm on the twin", "sim arm"])
def test_a_pull_along_z_is_refused_on_the_twin_located_naming_step_and_rig(rig_text) -> None:
    loaded = load_protocol_text(LIFT, "lift.yaml")
    rig = load_rig_text(rig_text, "arm.yaml") if rig_text else RigFile()
    errors, _ = design_problems(loaded, rig, "arm.yaml")
    assert len(errors) == 1, errors
    (p,) = errors
    assert (p.path, p.line) == ("lift.yaml", 13)  # the pull's axis
    assert p.message.startswith(f"steps[2] (pull): axis = +Z cannot be pulled on rig '{rig.name}'")
    assert "(+X, -X, +Y, -Y)" in p.message and p.message.endswith("(at axis = +Z)")


def test_a_refused_z_pull_never_runs(tmp_path) -> None:
    with pytest.raises(ValidationFailed, match=r"steps\[2\] \(pull\): axis = \+Z"):
        run_loaded(load_protocol_text(LIFT, "lift.yaml"), RigFile(), "sim", tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_a_real_arm_keeps_its_z_pulls() -> None:
    loaded = load_protocol_text(LIFT, "lift.yaml")
    errors, _ = design_problems(loaded, load_rig_text(FRANKA, "lab.yaml"), "lab.yaml")
    assert errors == []


def test_plane_pulls_stay_valid_on_the_twin() -> None:
    loaded = load_protocol_text(LIFT.replace("[-Y, +Z]", "[-Y, +X, -X, +Y]"), "lift.yaml")
    assert design_problems(loaded, RigFile(), "sim")[0] == []
