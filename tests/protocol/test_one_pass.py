"""``sglab validate`` reports every problem of a protocol in one pass: schema, sweep points,
design, limits and draws together, not one stage at a time (issue 12, section 5)."""

from __future__ import annotations

import tempfile
from pathlib import Path

from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from test_fuzz_protocols import mutated

from softgrip_lab.cli import cli
from softgrip_lab.core.errors import ConfigError
from softgrip_lab.preflight.limit_gate import checked_protocol
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.testing.protocols import ON_ARM, grasp_protocol

STAGED = grasp_protocol(
    "staged",
    finger="both",
    slope_deg_s=4,
    then_mu='"${mu}"',
    obj=ON_ARM,
    head=["parameters: {mu: 1}", "sweep: {grid: {mu: [1, 12]}}"],
    before_steps=["controller: {K_t: 0.5}", "limits: {max_force_N: 8}"],
    then=["{kind: pull, axis: -Y, speed_mm_s: 50, distance_mm: 400}"],
)


def _validate(tmp_path: Path, text: str) -> tuple[int, list[str]]:
    path = tmp_path / "p.yaml"
    path.write_text(text)
    result = CliRunner().invoke(cli, ["validate", str(path)])
    lines = [line.replace(str(path), "p.yaml") for line in result.output.splitlines()]
    return result.exit_code, lines


def test_schema_point_design_and_limit_problems_appear_together(tmp_path) -> None:
    code, lines = _validate(tmp_path, STAGED)
    assert code == 2
    problems = [line for line in lines if line.startswith("p.yaml:")]
    # the first pass of the old code stopped at the distance: the rest came one fix at a time
    assert any(
        ":10:" in p and "distance_mm = 400 exceeds the limit of 300 mm" in p for p in problems
    ), lines
    assert any(
        ":9:" in p and "then_mu = 12 exceeds the limit of 10 (at mu = 12)" in p for p in problems
    ), lines
    assert any(
        ":6:" in p and "limits.max_force_N = 8 N loosens the rig's limit of 5 N" in p
        for p in problems
    ), lines
    assert any(":5:" in p and "tracking loop" in p.lower() for p in problems), lines
    assert [int(p.split(":")[1]) for p in problems] == sorted(
        int(p.split(":")[1]) for p in problems
    )


def test_a_valid_protocol_still_validates(tmp_path) -> None:
    text = (
        STAGED.replace("12]", "2]")
        .replace("K_t: 0.5", "K_t: 0.066")
        .replace("max_force_N: 8", "max_force_N: 4")
        .replace("distance_mm: 400", "distance_mm: 100")
    )
    code, lines = _validate(tmp_path, text)
    assert code == 0, lines


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutated_protocols_go_through_every_gate_without_a_traceback(text: str) -> None:
    # the rig's gates now also see the valid sections of an invalid protocol: they must cope
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "fuzz.yaml"
        path.write_text(text)
        try:
            _, problems, _ = checked_protocol(path, RigFile(), "rig.yaml")
        except ConfigError:
            return
        assert all(p.line >= 1 for p in problems)


def test_run_and_plan_refuse_with_the_same_problems_in_one_pass(tmp_path) -> None:
    """``sglab run``, ``plan`` and ``run_protocol`` list what validate lists; nothing is created."""
    from softgrip_lab.core.errors import ValidationFailed
    from softgrip_lab.run.runner import run_protocol

    _, validated = _validate(tmp_path, STAGED)
    expected = [line for line in validated if line.startswith("p.yaml:")]
    path = tmp_path / "p.yaml"
    result = CliRunner().invoke(cli, ["run", str(path), "--out", str(tmp_path / "run"), "-q"])
    assert result.exit_code == 2 and "Traceback" not in result.output
    ran = [line.replace(str(path), "p.yaml") for line in result.output.splitlines()]
    assert [line for line in ran if line.startswith("p.yaml:")] == expected
    planned = CliRunner().invoke(cli, ["plan", str(path)])
    assert planned.exit_code == 2 and "Traceback" not in planned.output
    lines = [line.replace(str(path), "p.yaml") for line in planned.output.splitlines()]
    assert [line for line in lines if line.startswith("p.yaml:")] == expected
    try:
        run_protocol(path, out=tmp_path / "run")
    except ValidationFailed as exc:
        assert [str(p).replace(str(path), "p.yaml") for p in exc.problems] == expected
    else:
        raise AssertionError("run_protocol ran a protocol that validate refuses")
    assert not (tmp_path / "run").exists()
