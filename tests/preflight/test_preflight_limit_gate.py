"""The analytic limit gate against brute force (issue 13, section 2).

Random sweep grids (up to 10^5 points) whose pull step's speed and distance, ramp's end and
triangle's base and amplitude (its peak is their sum), and whose protocol limits, are affine in
the swept parameters: ``${a}`` (the value), ``${a}0`` (10 a), ``${a}${b}``
(10 a + b for digits) and ``${a}.${b}`` (a + b / 10). The gate (which never visits the points)
must refuse the protocol exactly when some point, computed here in plain Python over every point
of the grid, asks for more than the limit in force at that point; and the value and limit it
names must be a pair that some point really has.
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from fractions import Fraction

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from softgrip_lab.preflight.limit_gate import limit_problems
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import RigFile

RIG = RigFile()
DIGITS = "abc"
"""Parameters whose values are digits 1..9 (written as lists): the composite forms use them."""
RANGE = "r"
"""A parameter written as a range of dyadic values (exact in binary floats)."""
FILLER = "z"
"""A parameter nothing references: it multiplies the points, not the work."""


@dataclass(frozen=True)
class Form:
    """A field's text in the protocol and the same value computed from a point."""

    text: str
    value: Callable[[dict[str, Fraction]], Fraction]
    names: tuple[str, ...]


def _forms(lo: int, hi: int) -> st.SearchStrategy[Form]:
    """Forms whose values all lie in ``lo..hi`` for digits 1..9 and a range inside 1..hi."""
    literal = st.integers(lo, hi).map(lambda n: Form(str(n), lambda p, n=n: Fraction(n), ()))
    digit = st.sampled_from(DIGITS)
    forms = [
        literal,
        st.just(Form(f"${{{RANGE}}}", lambda p: p[RANGE], (RANGE,))),
        digit.map(lambda a: Form(f"${{{a}}}", lambda p, a=a: p[a], (a,))),
        digit.map(lambda a: Form(f"${{{a}}}0", lambda p, a=a: 10 * p[a], (a,))),
        st.tuples(digit, digit).map(
            lambda ab: Form(
                f"${{{ab[0]}}}${{{ab[1]}}}", lambda p, a=ab[0], b=ab[1]: 10 * p[a] + p[b], ab
            )
        ),
        st.tuples(digit, digit).map(
            lambda ab: Form(
                f"${{{ab[0]}}}.${{{ab[1]}}}", lambda p, a=ab[0], b=ab[1]: p[a] + p[b] / 10, ab
            )
        ),
    ]
    return st.one_of(*forms)


@st.composite
def _grids(draw: st.DrawFn, cap: int = 100_000) -> tuple[dict[str, list[Fraction]], dict[str, str]]:
    """(values of each swept parameter, its YAML) with at most ``cap`` points in all."""
    values: dict[str, list[Fraction]] = {}
    yaml: dict[str, str] = {}
    for name in DIGITS:
        digits = sorted(draw(st.sets(st.integers(1, 9), min_size=1, max_size=4)))
        values[name] = [Fraction(d) for d in digits]
        yaml[name] = "[" + ", ".join(map(str, digits)) + "]"
    step = Fraction(1, draw(st.sampled_from([1, 2, 4, 8, 1024])))
    start = Fraction(draw(st.integers(1, 60)))
    room = cap // math.prod(len(v) for v in values.values())
    n = draw(st.integers(1, min(int((100 - start) / step) + 1, 5000, room)))
    values[RANGE] = [start + i * step for i in range(n)]
    yaml[RANGE] = (
        f"{{start: {float(start)!r}, stop: {float(values[RANGE][-1])!r}, step: {float(step)!r}}}"
    )
    points = math.prod(len(v) for v in values.values())
    filler = draw(st.integers(1, 100_000 // points))  # free: nothing references it
    values[FILLER] = [Fraction(i) for i in range(filler)]
    yaml[FILLER] = f"{{start: 0, stop: {filler - 1}, step: 1}}"
    return values, yaml


def _protocol(yaml: dict[str, str], fields: dict[str, Form]) -> str:
    grid = ", ".join(f"{n}: {v}" for n, v in yaml.items())
    defaults = ", ".join(f"{n}: 1" for n in yaml)
    return (
        f"name: p\nparameters: {{{defaults}}}\nsweep: {{grid: {{{grid}}}}}\n"
        "object: {radius_mm: 20, x_mm: 0, y_mm: 62.5, mount: arm}\n"
        f"limits: {{max_arm_speed_mm_s: '{fields['speed_limit'].text}', "
        f"max_arm_travel_mm: '{fields['travel_limit'].text}', "
        f"max_bending_deg: '{fields['bending_limit'].text}'}}\n"
        f"steps:\n  - {{kind: pull, axis: -Y, speed_mm_s: '{fields['speed'].text}', "
        f"distance_mm: '{fields['distance'].text}'}}\n"
        f"  - {{kind: ramp, finger: F1, slope_deg_s: 20, to_deg: '{fields['to'].text}'}}\n"
        f"  - {{kind: triangle, finger: F2, period_s: 1, base_deg: '{fields['base'].text}', "
        f"amplitude_deg: '{fields['amplitude'].text}'}}\n"
    )


def _violations(
    values: dict[str, list[Fraction]], step: Form, limit: Form, rig: float
) -> set[tuple[str, str]]:
    """Every (value, limit) pair, as the gate prints them, of a point beyond its limit, found
    by visiting every point the two fields depend on (the others repeat them)."""
    names = sorted(set(step.names) | set(limit.names))
    found = set()
    for combo in itertools.product(*(values[n] for n in names)):
        point = dict(zip(names, combo))
        asked, allowed = step.value(point), min(Fraction(rig), limit.value(point))
        if asked > allowed:
            found.add((f"{float(asked):g}", f"{float(allowed):g}"))
    return found


def _brute_points(values: dict[str, list[Fraction]]) -> int:
    return math.prod(len(v) for v in values.values())


SHOWN = re.compile(
    r"(speed_mm_s|distance_mm|to_deg|base_deg \+ amplitude_deg) = (\S+) exceeds "
    r"the limit of (\S+) (mm/s|mm|deg) "
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    grid=_grids(),
    speed=_forms(1, 99),
    distance=_forms(1, 99),
    to=_forms(1, 99),
    base=_forms(1, 99),
    amplitude=_forms(1, 99),
    speed_limit=_forms(1, 99),
    travel_limit=_forms(1, 99),
    bending_limit=_forms(1, 99),
)
def test_the_gate_refuses_exactly_the_grids_a_point_of_which_is_beyond_its_limit(
    grid,
    speed: Form,
    distance: Form,
    to: Form,
    base: Form,
    amplitude: Form,
    speed_limit: Form,
    travel_limit: Form,
    bending_limit: Form,
) -> None:
    values, yaml = grid
    fields = {
        "speed": speed,
        "distance": distance,
        "to": to,
        "base": base,
        "amplitude": amplitude,
        "speed_limit": speed_limit,
        "travel_limit": travel_limit,
        "bending_limit": bending_limit,
    }
    peak = Form("", lambda p: base.value(p) + amplitude.value(p), base.names + amplitude.names)
    loaded = load_protocol_text(_protocol(yaml, fields), "p.yaml")
    assert loaded.n_trials == _brute_points(values) <= 100_000
    problems = [str(p) for p in limit_problems(loaded, RIG, "rig.yaml")]
    shown = {m[1]: (m[2], m[3]) for p in problems if (m := SHOWN.search(p))}
    assert len(shown) == len(problems), problems  # nothing else (no loosening: all below 100)
    for field, step, limit, rig in (
        ("speed_mm_s", speed, speed_limit, RIG.limits.max_arm_speed_mm_s),
        ("distance_mm", distance, travel_limit, RIG.limits.max_arm_travel_mm),
        ("to_deg", to, bending_limit, RIG.limits.max_bending_deg),
        ("base_deg + amplitude_deg", peak, bending_limit, RIG.limits.max_bending_deg),
    ):
        beyond = _violations(values, step, limit, rig)
        assert (field in shown) == bool(beyond), (field, problems, sorted(beyond)[:5])
        if beyond:
            assert shown[field] in beyond, (shown[field], sorted(beyond)[:5])


AXIS = {"+X": (1, 0), "-X": (-1, 0), "+Y": (0, 1), "-Y": (0, -1)}


def _whole_trial(
    values: dict[str, list[Fraction]],
    pulls: list[tuple[str, Form, Form]],
    wait: Form,
    travel: Form,
    time: Form,
) -> tuple[set[str], set[str]]:
    """The (distance, limit) and (time, limit) texts of every point beyond its whole-trial
    limit, by visiting every point: the arm's position after each pull, the steps' time summed."""
    forms = [f for _, d, s in pulls for f in (d, s)] + [wait, travel, time]
    names = sorted({n for f in forms for n in f.names})
    far, slow = set(), set()
    for combo in itertools.product(*(values[n] for n in names)):
        point = dict(zip(names, combo))
        limit = min(Fraction(300), travel.value(point))
        x = y = Fraction(0)
        for axis, distance, _ in pulls:
            d = distance.value(point)
            if d > limit:
                break  # one pull beyond the limit: the per-step check says so
            x, y = x + AXIS[axis][0] * d, y + AXIS[axis][1] * d
            if x * x + y * y > limit * limit:
                far.add(
                    f"{math.hypot(x, y):g} mm from where the trial started, beyond the "
                    f"limit of {float(limit):g} mm"
                )
                break
        lim_t = min(Fraction(1800), time.value(point))
        total = Fraction(0)
        for t in [wait.value(point)] + [d.value(point) / s.value(point) for _, d, s in pulls]:
            total += t
            if total > lim_t:  # named at the step by whose end the steps take too long
                slow.add(f"{float(total):g} s, beyond the limit of {float(lim_t):g} s")
                break
    return far, slow


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    grid=_grids(cap=10_000),
    axes=st.lists(st.sampled_from(list(AXIS)), min_size=2, max_size=3),
    distances=st.lists(_forms(1, 99), min_size=3, max_size=3),
    speeds=st.lists(_forms(1, 99), min_size=3, max_size=3),
    wait=_forms(1, 99),
    travel=_forms(1, 99),
    time=_forms(1, 99),
)
@pytest.mark.slow
def test_the_whole_trial_gate_agrees_with_every_point(
    grid, axes, distances, speeds, wait, travel, time
) -> None:
    """Summed travel and least trial time, against the same sums over every point."""
    values, yaml = grid
    pulls = list(zip(axes, distances, speeds))
    text = _protocol(
        yaml,
        {
            "speed": speeds[0],
            "distance": distances[0],
            "to": wait,
            "base": wait,
            "amplitude": wait,
            "speed_limit": Form("100", None, ()),
            "travel_limit": travel,
            "bending_limit": Form("120", None, ()),
        },
    )
    head, _ = text.split("steps:\n")
    head = head.replace("max_arm_speed_mm_s: '100'", f"max_trial_s: '{time.text}'")
    steps = [f"  - {{kind: wait, duration_s: '{wait.text}'}}\n"] + [
        f"  - {{kind: pull, axis: '{a}', speed_mm_s: '{s.text}', distance_mm: '{d.text}'}}\n"
        for a, d, s in pulls
    ]
    loaded = load_protocol_text(head + "steps:\n" + "".join(steps), "p.yaml")
    problems = [str(p) for p in limit_problems(loaded, RIG, "rig.yaml")]
    far, slow = _whole_trial(values, pulls, wait, travel, time)
    travelled = [p for p in problems if "from where the trial started" in p]
    timed = [p for p in problems if "take at least" in p]
    assert bool(travelled) == bool(far), (problems, sorted(far)[:3])
    assert bool(timed) == bool(slow), (problems, sorted(slow)[:3])
    assert all(any(f in p for f in far) for p in travelled), (travelled, sorted(far)[:3])
    assert all(any(f in p for f in slow) for p in timed), (timed, sorted(slow)[:3])
