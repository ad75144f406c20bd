"""A swept controller gain is checked at every one of its values, before anything runs."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from softgrip_lab.cli import cli
from softgrip_lab.control import gain_design as control_design
from softgrip_lab.core.errors import ValidationFailed
from softgrip_lab.preflight import design_gate
from softgrip_lab.preflight.design_gate import design_problems
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import load_rig
from softgrip_lab.run.runner import run_protocol

ROOT = Path(__file__).resolve().parents[2]
SIM_RIG = ROOT / "protocols" / "rigs" / "sim.yaml"

SWEPT = """\
name: swept_gain
parameters: {K_t: 0.05, other: 1}
sweep:
  grid: {K_t: [0.05, 0.31, 0.05], other: [1, 2, 3]}
object: {radius_mm: 20, x_mm: 0, y_mm: 150, mount: loadcell}
controller:
  K_t: ${K_t}
steps:
  - kind: ramp
    finger: F1
    slope_deg_s: 4
    to_deg: 20
"""


def test_an_unstable_sweep_point_is_refused_by_validate_naming_the_point(tmp_path: Path) -> None:
    """K_t = 0.05 (the first point) is stable; 0.31 leaves the twin's F2 unstable."""
    proto = tmp_path / "swept.yaml"
    proto.write_text(SWEPT)
    result = CliRunner().invoke(cli, ["validate", str(proto), "--rig", str(SIM_RIG)])
    assert result.exit_code == 2, result.output
    at = SWEPT.splitlines().index("  K_t: ${K_t}") + 1
    assert (
        f"{proto}:{at}:8: F2 tracking loop (D_t, K_t = 0.31): unstable, largest pole "
        "magnitude 1.004; stable for 0 < K_t < 0.290 (at K_t = 0.31)"
    ) in result.output
    assert "K_t = 0.05" not in result.output and "Traceback" not in result.output


def test_run_refuses_the_swept_unstable_gain_before_anything_moves(tmp_path: Path) -> None:
    proto = tmp_path / "swept.yaml"
    proto.write_text(SWEPT)
    with pytest.raises(ValidationFailed, match=r"F2 tracking loop .*\(at K_t = 0.31\)"):
        run_protocol(proto, rig=SIM_RIG, out=tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_each_distinct_gain_set_is_checked_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """Nine grid points, two distinct K_t: two checks per finger, not nine."""
    calls: list[float] = []
    real = control_design.design_check

    def counting(model, gains):
        calls.append(gains.K_t)
        return real(model, gains)

    monkeypatch.setattr(design_gate, "design_check", counting)
    design_gate._checked.cache_clear()
    loaded = load_protocol_text(SWEPT)
    errors, _ = design_problems(loaded, load_rig(SIM_RIG)[0], str(SIM_RIG))
    assert sorted(calls) == [0.05, 0.05, 0.31, 0.31]  # F1 and F2 at each value
    assert len(errors) == 1 and "(at K_t = 0.31)" in errors[0].message


def test_a_gain_the_sweep_does_not_touch_is_named_without_a_point() -> None:
    text = SWEPT.replace("  K_t: ${K_t}", "  K_t: 0.31").replace(
        "grid: {K_t: [0.05, 0.31, 0.05], other: [1, 2, 3]}", "grid: {other: [1, 2, 3]}"
    )
    errors, _ = design_problems(load_protocol_text(text), load_rig(SIM_RIG)[0], str(SIM_RIG))
    assert [e.message.endswith("stable for 0 < K_t < 0.290") for e in errors] == [True]
