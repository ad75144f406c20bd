"""Validation of the motion and waiting steps (``move_to``, ``wait_until``, a falling ``ramp``):
located ``file:line:column`` problems with units, did-you-mean, and the rig's limits at every
sweep point."""

from __future__ import annotations

from pathlib import Path

import pytest

from softgrip_lab.core.errors import ValidationFailed
from softgrip_lab.preflight.limit_gate import checked_protocol
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import RigFile, RigLimits

HEAD = "name: v\nsteps:\n"  # the steps start on line 3


def problems(steps: str) -> list[str]:
    """The located problems of a protocol with these step lines (one per line from line 3)."""
    with pytest.raises(ValidationFailed) as err:
        load_protocol_text(HEAD + steps, "p.yaml")
    return [str(p) for p in err.value.problems]


@pytest.mark.parametrize(
    ("step", "expected"),
    [
        (
            "{kind: move_to, finger: F1, bending_deg: 130, slope_deg_s: 5, timeout_s: 5}",
            "p.yaml:3:46: steps[0] (move_to): bending_deg = 130 exceeds the limit of 120 deg",
        ),
        (
            "{kind: move_to, finger: F1, bending_deg: -5, slope_deg_s: 5, timeout_s: 5}",
            "p.yaml:3:46: steps[0] (move_to): bending_deg = -5 is below the minimum of 0 deg",
        ),
        (
            "{kind: move_to, finger: F1, bending_deg: 10, slope_deg_s: 25, timeout_s: 5}",
            "p.yaml:3:63: steps[0] (move_to): slope_deg_s = 25 exceeds the limit of 20 deg/s",
        ),
        (
            "{kind: move_to, finger: F1, bending_deg: 10, slope_deg_s: 5, timeout_s: 0}",
            "p.yaml:3:77: steps[0] (move_to): timeout_s = 0 must be above 0 s",
        ),
        (
            "{kind: move_to, finger: F1, bending_deg: 10, slope_deg_s: 5, timeout_s: 5, "
            "tolerance_deg: 0}",
            "p.yaml:3:95: steps[0] (move_to): tolerance_deg = 0 must be above 0 deg",
        ),
        (
            "{kind: move_to, finger: F1, bending_deg: 10, slope_deg_s: 5, timeout_s: 5, "
            "tolerance: 1}",
            "p.yaml:3:80: steps[0] (move_to): unknown field 'tolerance'; "
            "did you mean 'tolerance_deg'?",
        ),
        (
            "{kind: move_to, finger: F3, bending_deg: 10, slope_deg_s: 5, timeout_s: 5}",
            "p.yaml:3:29: steps[0] (move_to): finger 'F3' is not one of F1, F2, both",
        ),
        (
            "{kind: move_to, finger: F1, bending_deg: 10, slope_deg_s: 5}",
            "p.yaml:3:5: steps[0] (move_to): missing required field 'timeout_s'",
        ),
        (
            "{kind: move_too, finger: F1, bending_deg: 10, slope_deg_s: 5, timeout_s: 5}",
            "p.yaml:3:12: steps[0]: unknown step kind 'move_too'; did you mean 'move_to'?",
        ),
        (
            "{kind: wait_until, signal: F_n, above: 1, timeout_s: 5}",
            "p.yaml:3:32: steps[0] (wait_until).signal: unknown signal 'F_n'; did you mean 'F_N'?",
        ),
        (
            "{kind: wait_until, signal: F1_bending_deg, above: 1, timeout_s: 5}",
            "p.yaml:3:32: steps[0] (wait_until).signal: unknown signal 'F1_bending_deg'; "
            "did you mean 'F1_ref_deg'?",
        ),
        (
            "{kind: wait_until, signal: F2_mode, above: 1, timeout_s: 5}",
            "p.yaml:3:32: steps[0] (wait_until).signal: signal 'F2_mode' is text "
            "(a mode name), not a number",
        ),
        (
            "{kind: wait_until, signal: F_N, above: 1, below: 3, timeout_s: 5}",
            "p.yaml:3:5: steps[0] (wait_until): give exactly one of above, below "
            "(got above and below)",
        ),
        (
            "{kind: wait_until, signal: F_N, timeout_s: 5}",
            "p.yaml:3:5: steps[0] (wait_until): give exactly one of above, below (got neither)",
        ),
        (
            "{kind: wait_until, signal: F_N, below: 1, for_s: 9, timeout_s: 5}",
            "p.yaml:3:5: steps[0] (wait_until): for_s = 9 s is longer than timeout_s = 5 s: "
            "the condition could never hold long enough",
        ),
        (
            "{kind: wait_until, signal: F_N, below: 1, for_s: -1, timeout_s: 5}",
            "p.yaml:3:54: steps[0] (wait_until): for_s = -1 is below the minimum of 0 s",
        ),
        (
            "{kind: wait_until, signal: F_N, below: 1, timeout: 5}",
            "p.yaml:3:5: steps[0] (wait_until): missing required field 'timeout_s'",
        ),
    ],
)
def test_a_bad_field_is_located_with_its_unit_or_a_suggestion(step: str, expected: str) -> None:
    assert expected in problems(f"  - {step}\n")


def test_a_wait_until_condition_in_block_style_points_at_the_step() -> None:
    found = problems("  - {kind: wait, duration_s: 1}\n  - kind: wait_until\n    signal: F_N\n")
    assert found == [
        "p.yaml:4:5: steps[1] (wait_until): missing required field 'timeout_s'",
    ]
    found = problems(
        "  - {kind: wait, duration_s: 1}\n"
        "  - kind: wait_until\n"
        "    signal: F_N\n"
        "    above: 1\n"
        "    below: 2\n"
        "    timeout_s: 5\n"
    )
    assert found == [
        "p.yaml:4:5: steps[1] (wait_until): give exactly one of above, below (got above and below)"
    ]


def test_a_swept_signal_is_checked_at_every_point() -> None:
    text = (
        "name: v\nparameters: {sig: F_N}\nsweep:\n  grid: {sig: [F_N, Fy_N, F_M]}\n"
        'steps:\n  - {kind: wait_until, signal: "${sig}", above: 1, timeout_s: 5}\n'
    )
    with pytest.raises(ValidationFailed) as err:
        load_protocol_text(text, "p.yaml")
    assert len(err.value.problems) == 1
    message = str(err.value.problems[0])
    assert message.startswith("p.yaml:6:")
    assert "unknown signal 'F_M'; did you mean 'F_N'?" in message
    assert "sig = 'F_M'" in message or "sig = F_M" in message


def test_valid_motion_steps_and_a_falling_ramp_load() -> None:
    loaded = load_protocol_text(
        HEAD + "  - {kind: ramp, finger: F1, slope_deg_s: 5, from_deg: 50, to_deg: 10}\n"
        "  - {kind: move_to, finger: both, bending_deg: 0, slope_deg_s: 20, timeout_s: 9}\n"
        "  - {kind: wait_until, signal: F1_y_deg, below: 2.5, for_s: 0.5, timeout_s: 9}\n",
        "p.yaml",
    )
    ramp, move, wait = loaded.model.steps  # type: ignore[attr-defined]
    assert (ramp.from_deg, ramp.to_deg) == (50, 10)
    assert (move.tolerance_deg, move.finger) == (1, "both")
    assert (wait.signal, wait.below, wait.above, wait.for_s) == ("F1_y_deg", 2.5, None, 0.5)


MOVES = """\
name: v
parameters: {b: 30}
sweep:
  grid: {b: [30, 90]}
limits: {max_bending_deg: 60}
steps:
  - {kind: move_to, finger: F1, bending_deg: "${b}", slope_deg_s: 5, timeout_s: 5}
  - {kind: move_to, finger: F2, bending_deg: 45, slope_deg_s: 5, timeout_s: 5}
  - {kind: ramp, finger: F1, slope_deg_s: 5, from_deg: 50, to_deg: 10}
"""


def test_move_to_stays_within_the_bending_limit_at_every_sweep_point(tmp_path: Path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text(MOVES)
    rig = RigFile(limits=RigLimits(max_bending_deg=40))
    _, found, _ = checked_protocol(path, rig, "rig.yaml")
    assert [f"{p.line}:{p.col}: {p.message}" for p in found] == [
        "5:27: limits.max_bending_deg = 60 deg loosens the rig's limit of 40 deg (rig.yaml); "
        "a protocol may only tighten it",
        "7:46: steps[0] (move_to): bending_deg = 90 exceeds the limit of 40 deg "
        "(limits.max_bending_deg) (at b = 90)",
        "8:46: steps[1] (move_to): bending_deg = 45 exceeds the limit of 40 deg "
        "(limits.max_bending_deg)",
        "9:56: steps[2] (ramp): from_deg = 50 exceeds the limit of 40 deg (limits.max_bending_deg)",
    ]
    path.write_text(MOVES.replace("45", "40").replace("from_deg: 50", "from_deg: 35"))
    loaded, found, _ = checked_protocol(path, RigFile(), "rig.yaml")
    assert [p.message for p in found] == [
        "steps[0] (move_to): bending_deg = 90 exceeds the limit of 60 deg "
        "(limits.max_bending_deg) (at b = 90)"
    ]


WAITS = """\
name: w
parameters: {f: 1, sig: F_N}
sweep:
  grid: {f: [1, 6], sig: [F_N, Fx_N]}
limits: {max_force_N: 4}
steps:
  - {kind: wait_until, signal: "${sig}", above: "${f}", timeout_s: 5}
  - {kind: wait_until, signal: Fy_N, below: -4, timeout_s: 5}
  - {kind: wait_until, signal: F1_y_deg, above: 120, timeout_s: 5}
  - {kind: wait_until, signal: F2_y_deg, above: 119.5, timeout_s: 5}
  - {kind: wait_until, signal: t_s, above: 1800, timeout_s: 5}
  - {kind: wait_until, signal: Fz_N, below: -3.9, timeout_s: 5}
"""


def test_a_wait_until_beyond_an_abort_limit_is_refused_at_every_point(tmp_path: Path) -> None:
    path = tmp_path / "w.yaml"
    path.write_text(WAITS)
    _, found, _ = checked_protocol(path, RigFile(), "rig.yaml")
    assert [f"{p.line}:{p.col}: {p.message}" for p in found] == [
        "7:49: steps[0] (wait_until): above = 6 N on F_N can never hold: the trial is aborted "
        "beyond 4 N (limits.max_force_N) (at f = 6, sig = F_N)",
        "8:45: steps[1] (wait_until): below = -4 N on Fy_N can never hold: the trial is aborted "
        "beyond 4 N (limits.max_force_N)",
        "9:49: steps[2] (wait_until): above = 120 deg on F1_y_deg can never hold: the trial is "
        "aborted beyond 120 deg (limits.max_bending_deg)",
        "11:44: steps[4] (wait_until): above = 1800 s on t_s can never hold: the trial is "
        "aborted beyond 1800 s (limits.max_trial_s)",
    ]
    # within the limits at every point (a looser protocol limit where the rig allows it): valid
    path.write_text(
        WAITS.replace("[1, 6]", "[1, 3.9]")
        .replace("-4,", "-3,")
        .replace("above: 120,", "above: 100,")
        .replace("above: 1800", "above: 10")
    )
    loaded, found, _ = checked_protocol(path, RigFile(), "rig.yaml")
    assert found == [] and loaded is not None
