"""Property-based: mutations of the shipped protocols never give a traceback, only located
problems (ValidationFailed) or a clear configuration error."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from softgrip_lab.core.errors import ConfigError, ValidationFailed
from softgrip_lab.protocol.loader import load_protocol, load_protocol_text
from softgrip_lab.rig.rigfile import load_rig_text

ROOT = Path(__file__).resolve().parents[2]
TEXTS = [p.read_text() for p in sorted((ROOT / "protocols").glob("*.yaml"))]
NASTY = [
    "nan",
    ".inf",
    "-.inf",
    "-1",
    "1e9",
    "''",
    "[]",
    "{}",
    "~",
    "${mu}",
    "${nope}",
    "&a x",
    "*a",
    "!!python/object:os.system",
    "F3",
    "both",
    "0x10",
    "yes",
    "\t",
    "'",
    ":",
    "- -",
]


@st.composite
def mutated(draw: st.DrawFn, texts: list[str] = TEXTS) -> str:
    """One of ``texts`` with up to four lines' values, keys or presence changed."""
    lines = draw(st.sampled_from(texts)).splitlines()
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(lines) - 1))
        action = draw(st.sampled_from(["value", "delete", "duplicate", "key"]))
        if action == "value" and ":" in lines[i]:
            key = lines[i].split(":", 1)[0]
            lines[i] = f"{key}: {draw(st.sampled_from(NASTY))}"
        elif action == "delete":
            del lines[i]
        elif action == "duplicate":
            lines.insert(i, lines[i])
        else:
            lines[i] = lines[i].replace("_", draw(st.sampled_from(["", "__", "-"])), 1)
        if not lines:
            lines = ["name: x"]
    return "\n".join(lines) + "\n"


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutated_protocols_fail_only_with_located_problems(text: str) -> None:
    try:
        load_protocol_text(text, "fuzz.yaml")
    except ValidationFailed as exc:
        assert exc.problems and all(p.path == "fuzz.yaml" and p.line >= 1 for p in exc.problems)
    except ConfigError:
        pass


def test_a_100_mb_file_is_refused_without_reading_it(tmp_path: Path) -> None:
    big = tmp_path / "big.yaml"
    with big.open("wb") as f:
        f.seek(100 * 1024 * 1024)
        f.write(b"\n")
    try:
        load_protocol(big)
    except ValidationFailed as exc:
        assert "limit is 1000000 bytes" in str(exc)
    else:
        raise AssertionError("a 100 MB protocol was accepted")


def test_nan_infinity_and_negative_durations_are_refused() -> None:
    for value, needle in (
        (".nan", "not a finite number"),
        (".inf", "not a finite number"),
        ("-1", "must be above 0 s"),
    ):
        text = f"name: p\nsteps:\n  - kind: wait\n    duration_s: {value}\n"
        try:
            load_protocol_text(text, "p.yaml")
        except ValidationFailed as exc:
            assert needle in str(exc), str(exc)
        else:
            raise AssertionError(f"duration_s: {value} was accepted")


RIG_TEXTS = [p.read_text() for p in sorted((ROOT / "protocols" / "rigs").glob("*.yaml"))]


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated(RIG_TEXTS))
def test_mutated_rig_files_fail_only_with_located_problems(text: str) -> None:
    try:
        load_rig_text(text, str(ROOT / "protocols" / "rigs" / "fuzz.yaml"))
    except ValidationFailed as exc:
        assert exc.problems and all(p.line >= 1 for p in exc.problems)
    except ConfigError:
        pass  # e.g. a calibration: file that is not there, named in the message


@given(st.text(max_size=300))
@settings(max_examples=100, deadline=None)
@pytest.mark.slow
def test_random_text_as_a_rig_file_gives_only_located_problems(text: str) -> None:
    try:
        load_rig_text(text, "rig.yaml")
    except ValidationFailed as exc:
        assert all(p.path == "rig.yaml" for p in exc.problems)
    except ConfigError:
        pass


def test_mu_out_of_range_is_refused() -> None:
    text = (
        "name: p\nsteps:\n  - {kind: ramp, finger: F1, slope_deg_s: 4}\n"
        "  - {kind: wait_for_contact, finger: F1, timeout_s: 5, then_mu: 12}\n"
    )
    try:
        load_protocol_text(text, "p.yaml")
    except ValidationFailed as exc:
        (problem,) = exc.problems
        assert str(problem).startswith("p.yaml:4:")
        assert "then_mu = 12 exceeds the limit of" in str(problem), str(problem)
    else:
        raise AssertionError("then_mu: 12 was accepted")
