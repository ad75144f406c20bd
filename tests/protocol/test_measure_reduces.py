"""The reduces and event windows of issue 15 (section 2) are validated with located messages:
options a reduce needs or does not use, at_max_of's other signal, the unit a name declares,
event kinds and their filters (finger, to, nth)."""

from __future__ import annotations

from pathlib import Path
from typing import get_args

import pytest

from softgrip_lab.core.errors import ValidationFailed
from softgrip_lab.data.reduces import REDUCES
from softgrip_lab.protocol.events import EVENTS, EventKind
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.protocol.measure_checks import REDUCE_OPTIONS, REDUCE_UNITS
from softgrip_lab.protocol.models import Reduction
from softgrip_lab.testing.protocols import grasp_protocol

# the measure on line 8: the expected locations count on it
BASE = grasp_protocol("p", then=["{id: hold, kind: wait, duration_s: 2}"], measures=["m: MEASURE"])


def _problems(measure: str, name: str = "m") -> list[str]:
    text = BASE.replace("m: MEASURE", f"{name}: {measure}")
    with pytest.raises(ValidationFailed) as info:
        load_protocol_text(text, "p.yaml")
    return [str(p) for p in info.value.problems]


@pytest.mark.parametrize(
    ("measure", "expected"),
    [
        (
            "{signal: F1_y_deg, reduce: crossing_t}",
            "p.yaml:8:6: measures.m: reduce: crossing_t needs level "
            "(in the signal's unit: F1_y_deg is in deg)",
        ),
        (
            "{signal: Fy_N, reduce: count_crossings}",
            "p.yaml:8:6: measures.m: reduce: count_crossings needs level "
            "(in the signal's unit: Fy_N is in N)",
        ),
        (
            "{signal: F1_y_deg, reduce: settling_time}",
            "p.yaml:8:6: measures.m: reduce: settling_time needs band_pct "
            "(the settling band, % of the step, e.g. band_pct: 2)",
        ),
        (
            "{signal: F1_y_deg, reduce: max, level: 20}",
            "p.yaml:8:45: measures.m: level = 20 is used only with reduce: crossing_t or "
            "count_crossings, not with reduce: max; remove level or use one of those reduces",
        ),
        (
            "{signal: F1_y_deg, reduce: max, band_pct: 2}",
            "p.yaml:8:48: measures.m: band_pct = 2 is used only with reduce: settling_time, "
            "not with reduce: max; remove band_pct or use reduce: settling_time",
        ),
        (
            "{signal: F1_y_deg, reduce: settling_time, band_pct: 0}",
            "p.yaml:8:58: measures.m: band_pct = 0 must be above 0",
        ),
        (
            "{signal: F1_y_deg, reduce: at_max_of}",
            "p.yaml:8:6: measures.m: reduce: at_max_of needs at_max_of: OTHER_SIGNAL "
            "(the column whose peak picks the time)",
        ),
        (
            "{signal: F1_y_deg, reduce: max, at_max_of: Fy_N}",
            "p.yaml:8:33: measures.m: at_max_of: Fy_N is a reduce of its own (this signal's "
            "value when Fy_N peaks); remove reduce: max",
        ),
        (
            "{signal: F1_y_deg, at_max_of: Fy_n}",
            "p.yaml:8:36: measures.m: at_max_of: unknown signal 'Fy_n'; did you mean 'Fy_N'?",
        ),
        ("{signal: F1_y_deg}", "p.yaml:8:6: measures.m: missing required field 'reduce'"),
        (
            "{signal: F1_y_deg, reduce: argmax_tt}",
            "p.yaml:8:33: measures.m: reduce 'argmax_tt' is not one of max, min, max_abs, mean, "
            "std, first, last, percentile, delta, argmax_t, argmin_t, at_max_of, integral, "
            "rise_time, settling_time, overshoot_pct, crossing_t, count_crossings; "
            "did you mean 'argmax_t'?",
        ),
        (
            "{signal: F1_y_deg, at_max_of: Fy_N, q: 80}",
            "p.yaml:8:45: measures.m: q = 80 is used only with reduce: percentile, not with "
            "reduce: at_max_of; remove q or use reduce: percentile",
        ),
    ],
)
def test_a_reduces_options_are_checked_located(measure: str, expected: str) -> None:
    assert _problems(measure) == [expected]


@pytest.mark.parametrize(
    ("name", "measure", "expected"),
    [
        (
            "t_peak_N",
            "{signal: Fy_N, reduce: argmax_t}",
            "p.yaml:8:3: measures.t_peak_N: reduce: argmax_t of Fy_N gives s, but the name's "
            "suffix says N (reports label it so); name it t_peak_s",
        ),
        (
            "impulse_N",
            "{signal: Fy_N, reduce: integral}",
            "p.yaml:8:3: measures.impulse_N: reduce: integral of Fy_N gives N·s, but the name's "
            "suffix says N (reports label it so); name it impulse_Ns",
        ),
        (
            "iae_deg_s",  # _deg_s is a rate (deg/s): an integral of degrees is _degs
            "{signal: F1_error_deg, reduce: integral, abs: true}",
            "p.yaml:8:3: measures.iae_deg_s: reduce: integral of F1_error_deg gives deg·s, but "
            "the name's suffix says deg/s (reports label it so); name it iae_degs",
        ),
        (
            "os_deg",
            "{signal: F1_y_deg, reduce: overshoot_pct}",
            "p.yaml:8:3: measures.os_deg: reduce: overshoot_pct of F1_y_deg gives %, but the "
            "name's suffix says deg (reports label it so); name it os_pct",
        ),
        (
            "n_cross_deg",
            "{signal: F1_y_deg, reduce: count_crossings, level: 3}",
            "p.yaml:8:3: measures.n_cross_deg: reduce: count_crossings of F1_y_deg gives a count "
            "or a number without a unit, but the name's suffix says deg (reports label it so); "
            "name it n_cross",
        ),
        (
            "y_at_peak_N",
            "{signal: F1_y_deg, at_max_of: Fy_N}",
            "p.yaml:8:3: measures.y_at_peak_N: reduce: at_max_of of F1_y_deg gives deg, but the "
            "name's suffix says N (reports label it so); name it y_at_peak_deg",
        ),
    ],
)
def test_a_name_declaring_another_unit_than_its_reduce_gives_is_refused(
    name: str, measure: str, expected: str
) -> None:
    assert _problems(measure, name) == [expected]


@pytest.mark.parametrize(
    ("name", "measure"),
    [
        ("t_peak_s", "{signal: Fy_N, reduce: argmax_t}"),
        ("t_peak", "{signal: Fy_N, reduce: argmin_t}"),  # no suffix: no unit declared
        ("impulse_Ns", "{signal: Fy_N, reduce: integral}"),
        ("contact_time_s", "{signal: F1_contact, reduce: integral}"),  # 0/1 integrates to s
        ("rise_s", "{signal: F1_y_deg, reduce: rise_time, from: {step: hold}}"),
        ("settle_s", "{signal: F1_y_deg, reduce: settling_time, band_pct: 2}"),
        ("os_pct", "{signal: F1_y_deg, reduce: overshoot_pct}"),
        ("cross_s", "{signal: F1_y_deg, reduce: crossing_t, level: 20}"),
        ("n_cross", "{signal: F1_error_deg, reduce: count_crossings, level: 0}"),
        ("y_at_peak_deg", "{signal: F1_y_deg, at_max_of: Fy_N}"),
        ("y_at_peak2_deg", "{signal: F1_y_deg, reduce: at_max_of, at_max_of: F_N}"),
        ("peak_deg", "{signal: Fy_N, reduce: max}"),  # the older reduces are not checked
    ],
)
def test_new_reduces_with_their_options_validate(name: str, measure: str) -> None:
    loaded = load_protocol_text(BASE.replace("m: MEASURE", f"{name}: {measure}"), "p.yaml")
    assert name in loaded.model.measures


@pytest.mark.parametrize(
    ("bound", "expected"),
    [
        (
            "{event: mu_sett}",
            "p.yaml:8:52: measures.m.from: event 'mu_sett' is not one of contact, mode, mu_set, "
            "release, step_start, step_end, prbs, prompt, prompt_answered, fault, trial_start, "
            "trial_end; did you mean 'mu_set'?",
        ),
        (
            "{event: contact, finger: F1, nth: 0}",
            "p.yaml:8:78: measures.m.from: nth = 0 is below the minimum of 1",
        ),
        (
            "{event: mode, finger: F2, to: forc}",
            "p.yaml:8:74: measures.m.from: to 'forc' is not one of idle, tracking, force, open; "
            "did you mean 'force'?",
        ),
        (
            "{event: trial_end, finger: F2}",
            "p.yaml:8:71: measures.m.from: event: trial_end names no finger; remove finger",
        ),
        (
            "{event: mu_set, to: force}",
            "p.yaml:8:64: measures.m.from: to: force is used only with event: mode, not with "
            "event: mu_set",
        ),
        (
            "{step: hold, nth: 2}",
            "p.yaml:8:62: measures.m.from: nth = 2 counts the occurrences of an event; it is used "
            "only with event:",
        ),
        ("{t_s: 1, to: idle}", "p.yaml:8:57: measures.m.from: to: idle needs event: mode"),
        ("{event: contact}", "p.yaml:8:44: measures.m.from: event: contact needs finger: F1 or F2"),
        (
            "{event: release, t_s: 1}",
            "p.yaml:8:44: measures.m.from: give exactly one of step, event, t_s (got 2)",
        ),
    ],
)
def test_an_event_bound_is_checked_located(bound: str, expected: str) -> None:
    assert _problems(f"{{signal: F1_y_deg, reduce: max, from: {bound}}}") == [expected]


def test_a_window_between_two_bounds_on_the_same_event_is_known_reversed() -> None:
    bound = "{event: contact, finger: F1, nth: 2"
    measure = f"{{signal: Fy_N, reduce: max, from: {bound}, offset_s: 1}}, to: {bound}}}}}"
    assert _problems(measure) == [
        "p.yaml:8:95: measures.m: the window is reversed: from F1 contact #2 +1 s to "
        "F1 contact #2; it would hold no samples"
    ]


@pytest.mark.parametrize(
    "bound",
    [
        "{event: contact, finger: F1, nth: 2}",
        "{event: mu_set}",
        "{event: mode, finger: F2, to: force}",
        "{event: mode, to: idle, nth: 3}",
        "{event: release}",
        "{event: release, finger: F1}",
        "{event: step_end, nth: 2, offset_s: -0.5}",
        "{event: prbs, finger: F1}",
        "{event: fault, finger: F1}",
        "{event: prompt_answered}",
        "{event: trial_start}",
        "{event: trial_end, offset_s: -1}",
    ],
)
def test_every_event_kind_may_bound_a_window(bound: str) -> None:
    text = BASE.replace("MEASURE", f"{{signal: Fy_N, reduce: mean, from: {bound}}}")
    start = load_protocol_text(text, "p.yaml").model.measures["m"].start
    assert start is not None and start.event == bound.split(",")[0].split(": ")[1].rstrip("}")


def test_the_tables_of_the_protocol_and_the_data_layer_agree() -> None:
    """Reduction, the option and unit tables and data.reduces.REDUCES name the same reduces."""
    new = [r for r in get_args(Reduction) if r in REDUCES]
    assert new == list(REDUCES) == list(REDUCE_UNITS)
    for name, spec in REDUCES.items():
        assert spec.unit == REDUCE_UNITS[name], name
        options = tuple("at_max_of" if o == "other" else o for o in spec.options)
        assert options == REDUCE_OPTIONS.get(name, ()), name
    assert tuple(EVENTS) == get_args(EventKind)


def test_the_reference_and_sglab_steps_name_every_reduce_and_event_kind() -> None:
    from click.testing import CliRunner

    from softgrip_lab.cli import cli

    doc = (Path(__file__).resolve().parents[2] / "docs/measures.md").read_text(encoding="utf-8")
    listed = CliRunner().invoke(cli, ["steps"]).output
    for name in (*get_args(Reduction), *get_args(EventKind)):
        assert f"`{name}`" in doc, name
        assert name in listed, name
