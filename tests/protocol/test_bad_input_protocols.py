"""A generated battery of bad protocols and ``--set`` values (issue 13, sections 2, 5 and 6).

Each case goes through the command line in process (click's CliRunner), as a user would give
it: ``sglab validate`` exits 2 with located ``PATH:LINE:COL: message`` lines that name what is
wrong and the limit (with its unit where it has one), and no traceback; for the ``run`` cases,
``sglab run`` exits 2 too and nothing is written under ``--out``. The battery grows with each
bug: add a row, not a test.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import NamedTuple

import pytest
from click.testing import CliRunner

from softgrip_lab.cli import cli

pytestmark = pytest.mark.usefixtures("restore_signal_handlers")  # `sglab run` in-process sets them

BASE = """\
name: p
parameters: {v: 10, k: 1, d: 1, mu: 1, lim: 60}
object: {radius_mm: 20, x_mm: 0, y_mm: 62.5, mount: arm}
steps:
  - {kind: wait, duration_s: "${d}"}
  - {kind: hold, mu: "${mu}", duration_s: 1}
  - {kind: pull, speed_mm_s: "${v}", distance_mm: 5}
"""
"""Every case edits this valid protocol (``BASE`` itself validates: see the last test)."""
VARY = "vary: {samples: 2, parameters: {object.radius_mm: {dist: uniform, low: 19, high: 21}}}\n"


class Case(NamedTuple):
    """One bad input: the protocol, ``--set`` values, and what the message must say."""

    text: str
    sets: tuple[str, ...] = ()
    says: tuple[str, ...] = ()
    run: bool = False
    """Also ``sglab run`` it and check nothing is written."""
    never: tuple[str, ...] = ()
    """What no message may say (a follow-on problem of the same mistake)."""


def _with(extra: str = "", old: str | None = None, new: str = "") -> str:
    text = BASE if old is None else BASE.replace(old, new, 1)
    assert old is None or old in BASE, old
    return text + extra


def _grid(grid: str, extra: str = "") -> str:
    return _with(f"sweep: {{grid: {{{grid}}}}}\n{extra}")


def _range(spec: str) -> str:
    return _grid(f"v: {spec}")


TOO_MANY = "has too many values to count; the limit is 100000 trials"
EXCEED = "trials exceed the limit of 100000 trials"
NOT_NUMBER = "is not a number (a boolean is never read as 1 or 0)"
COLUMN = "is a column summary.csv has of its own"

CASES: dict[str, Case] = {
    # ---- every sweep form: inf / nan / huge / tiny / negative / zero step, reversed, 0 points
    "range-step-inf": Case(
        _range("{start: 0, stop: 10, step: .inf}"), says=("step = inf", "finite")
    ),
    "range-step-nan": Case(
        _range("{start: 0, stop: 10, step: .nan}"), says=("step = nan", "finite")
    ),
    "range-step-zero": Case(_range("{start: 0, stop: 10, step: 0}"), says=("step = 0", "above 0")),
    "range-step-negative": Case(
        _range("{start: 0, stop: 10, step: -1}"), says=("step = -1", "above 0")
    ),
    "range-step-tiny": Case(
        _range("{start: 0, stop: 1, step: 1.0e-320}"), says=(TOO_MANY,), run=True
    ),
    "range-step-finer-than-rounding": Case(
        _range("{start: 0, stop: 1.0e-11, step: 1.0e-13}"),
        says=("step = 1e-13", "1e-12 resolution"),
    ),
    "range-start-inf": Case(
        _range("{start: .inf, stop: 10, step: 1}"), says=("start = inf", "finite")
    ),
    "range-start-minus-inf": Case(
        _range("{start: -.inf, stop: 10, step: 1}"), says=("start = -inf", "finite")
    ),
    "range-stop-nan": Case(
        _range("{start: 0, stop: .nan, step: 1}"), says=("stop = nan", "finite")
    ),
    "range-stop-huge": Case(
        _range("{start: 0, stop: 1.0e308, step: 1}"), says=(TOO_MANY,), run=True
    ),
    "range-span-overflows": Case(
        _range("{start: -1.0e308, stop: 1.0e308, step: 1.0e300}"),
        says=("sweep: 200000001 values of v", EXCEED),
    ),
    "range-span-overflows-values": Case(
        _range("{start: -1.0e308, stop: 1.0e308, step: 1.0e308}"),
        says=("speed_mm_s = 1e+308 exceeds the limit of 100 mm/s", "at v = 1e+308"),
    ),
    "range-stop-minus-inf": Case(
        _range("{start: 0, stop: -.inf, step: 1}"), says=("stop = -inf", "finite")
    ),
    "range-reversed": Case(
        _range("{start: 5, stop: 1, step: 1}"),
        says=("has no values", "stop = 1 must be at or above start = 5"),
        run=True,
    ),
    "range-1e7-points": Case(
        _range("{start: 0, stop: 9999999, step: 1}"),
        says=("10000000 values of v", "10000000 " + EXCEED),
        run=True,
    ),
    "range-1e9-points": Case(
        _range("{start: 0, stop: 999999999, step: 1}"),
        says=("1000000000 values of v", EXCEED),
        run=True,
    ),
    "grid-1e9-points-from-three": Case(
        _grid(
            "v: {start: 0, stop: 999, step: 1}, "
            "k: {start: 0, stop: 999, step: 1}, "
            "d: {start: 1, stop: 1000, step: 1}"
        ),
        says=("1000000000 " + EXCEED,),
    ),
    "grid-repeats-push-it-over": Case(
        _with("sweep: {grid: {v: {start: 1, stop: 100, step: 1}}, repeats: 1001}\n"),
        says=("100100 " + EXCEED,),
    ),
    "vary-samples-push-it-over": Case(
        _with(
            VARY.replace("samples: 2", "samples: 10000")
            + "sweep: {grid: {v: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, "
            "11]}}\n"
        ),
        says=("vary.samples", "110000 " + EXCEED),
    ),
    "list-empty": Case(_grid("v: []"), says=("the list of values is empty",), run=True),
    "list-empty-beside-huge-range": Case(
        _grid("v: [], k: {start: 0, stop: 1.0e308, step: 1}"), says=("the list of values is empty",)
    ),
    "list-inf-value": Case(_grid("v: [10, .inf]"), says=("sweep.grid.v[1]: inf", "finite")),
    "list-nan-value": Case(_grid("v: [10, .nan]"), says=("sweep.grid.v[1]: nan", "finite")),
    "list-huge-value": Case(
        _grid("v: [10, 1.0e308]"),
        says=("speed_mm_s = 1e+308", "limit of 100 mm/s", "at v = 1.0e308"),
    ),
    "list-negative-value": Case(
        _grid("v: [10, -5]"), says=("speed_mm_s = -5", "above 0 mm/s", "at v = -5")
    ),
    "list-zero-value": Case(_grid("v: [10, 0]"), says=("speed_mm_s = 0", "above 0 mm/s")),
    # ---- booleans in every numeric field kind
    "bool-step-field": Case(
        _with(old='duration_s: "${d}"', new="duration_s: true"),
        says=("steps[0] (wait): duration_s = true", NOT_NUMBER),
    ),
    "bool-step-int-field": Case(
        _with(
            old="steps:\n",
            new="steps:\n  - {kind: triangle, finger: "
            "F1, amplitude_deg: 10, period_s: 2, cycles: true}\n",
        ),
        says=("steps[0] (triangle): cycles = true", NOT_NUMBER),
    ),
    "bool-fingers": Case(
        _with("fingers: {F1: {e_tr_deg: true}}\n"), says=("fingers.F1: e_tr_deg = true", NOT_NUMBER)
    ),
    "bool-controller": Case(
        _with("controller: {K_t: true}\n"),
        says=("controller: K_t = true", NOT_NUMBER),
        never=("K_t = 1",),
    ),
    "bool-limits-beside-loosened": Case(
        _with("limits: {max_force_N: true, max_arm_speed_mm_s: 500}\n"),
        says=(
            "limits: max_force_N = true",
            NOT_NUMBER,
            "limits.max_arm_speed_mm_s = 500 mm/s loosens the rig's limit of 100 mm/s",
        ),
    ),
    "bool-object": Case(
        _with(old="radius_mm: 20", new="radius_mm: true"),
        says=("object: radius_mm = true", NOT_NUMBER),
        run=True,
    ),
    "bool-measure-q": Case(
        _with("measures:\n  m: {signal: Fy_N, reduce: percentile, q: true}\n"),
        says=("measures.m: q = true", NOT_NUMBER),
    ),
    "bool-measure-window": Case(
        _with("measures:\n  m: {signal: Fy_N, reduce: max, from: {t_s: false}}\n"),
        says=("measures.m.from: t_s = false", NOT_NUMBER),
    ),
    "bool-measure-arx": Case(
        _with("measures:\n  m: {identify: arx, finger: F1, output: a1, na: true}\n"),
        says=("measures.m: na = true", NOT_NUMBER),
    ),
    "bool-repeats": Case(
        _with("sweep: {repeats: true}\n"), says=("sweep: repeats = true", NOT_NUMBER), run=True
    ),
    "bool-vary-samples": Case(
        _with(VARY.replace("samples: 2", "samples: true")),
        says=("vary: samples = true", NOT_NUMBER),
    ),
    "bool-limits": Case(
        _with("limits: {max_force_N: true}\n"), says=("limits: max_force_N = true", NOT_NUMBER)
    ),
    "bool-range-bound": Case(
        _range("{start: true, stop: 2, step: 1}"), says=("sweep.grid.v: start = true", NOT_NUMBER)
    ),
    "bool-range-step": Case(
        _range("{start: 0, stop: 2, step: true}"), says=("sweep.grid.v: step = true", NOT_NUMBER)
    ),
    "bool-sweep-value": Case(
        _grid("v: [10, true]"),
        says=("steps[2] (pull): speed_mm_s = true", NOT_NUMBER, "at v = true"),
    ),
    "bool-sweep-value-late": Case(
        _grid("k: {start: 0, stop: 2999, step: 1}, mu: [1, false]"),
        says=("steps[1] (hold): mu = false", NOT_NUMBER, "at mu = false"),
    ),
    "bool-swept-limit": Case(
        _grid("lim: [60, true]", "limits: {max_arm_speed_mm_s: '${lim}'}\n"),
        says=("max_arm_speed_mm_s = true", NOT_NUMBER, "at lim = true"),
    ),
    "bool-set-step": Case(
        BASE, sets=("mu=true",), says=("steps[1] (hold): mu = true", NOT_NUMBER), run=True
    ),
    "bool-set-duration": Case(
        BASE, sets=("d=false",), says=("duration_s = false", NOT_NUMBER), run=True
    ),
    # ---- names summary.csv already has
    **{
        f"name-swept-{n}": Case(
            _with(f"sweep: {{grid: {{{n}: [1, 2]}}}}\n", old="lim: 60}", new=f"lim: 60, {n}: 1}}"),
            says=(f"sweep.grid: '{n}' {COLUMN}", "rename the parameter"),
        )
        for n in ("trial", "repeat", "status", "reason")
    },
    **{
        f"name-measure-{n}": Case(
            _with(f"measures:\n  {n}: {{signal: Fy_N, reduce: max}}\n"),
            says=(f"measures: '{n}' {COLUMN}", "one column per name"),
        )
        for n in ("trial", "repeat", "status", "reason")
    },
    "name-measure-empty": Case(
        _with("measures:\n  '': {signal: Fy_N, reduce: max}\n"),
        says=("measures: '' needs a name, not ''",),
    ),
    "name-parameter-empty": Case(
        _with(old="lim: 60}", new="lim: 60, '': 3}"),
        says=("parameters: a parameter needs a name, not ''",),
    ),
    "name-measure-sample-with-vary": Case(
        _with(VARY + "measures:\n  sample: {signal: Fy_N, reduce: max}\n"),
        says=(f"measures: 'sample' {COLUMN}",),
    ),
    "name-swept-sample-with-vary": Case(
        _with(
            VARY + "sweep: {grid: {sample: [1, 2]}}\n", old="lim: 60}", new="lim: 60, sample: 1}"
        ),
        says=(f"sweep.grid: 'sample' {COLUMN}",),
    ),
    "name-measure-like-swept": Case(
        _grid("v: [10, 20]", "measures:\n  v: {signal: Fy_N, reduce: max}\n"),
        says=("measures: 'v' is also a swept parameter",),
        run=True,
    ),
    # ---- limits at every sweep point, however late
    "limit-at-point-2000": Case(
        _grid(
            "v: [10, 50], k: {start: 0, stop: 1999, step: 1}", "limits: {max_arm_speed_mm_s: 30}\n"
        ),
        says=(
            (
                "steps[2] (pull): speed_mm_s = 50 exceeds the limit of 30 "
                "mm/s (limits.max_arm_speed_mm_s)"
            ),
            "at v = 50",
        ),
        run=True,
    ),
    "limit-at-point-50000": Case(
        _grid(
            "v: [10, 50], k: {start: 0, stop: 49999, step: 1}", "limits: {max_arm_speed_mm_s: 30}\n"
        ),
        says=("speed_mm_s = 50 exceeds the limit of 30 mm/s", "at v = 50"),
    ),
    "limit-at-last-of-100000": Case(
        _grid(
            "lim: [100, 49.9995], v: {start: 0.001, stop: 50, step: 0.001}",
            "limits: {max_arm_speed_mm_s: '${lim}'}\n",
        ),
        says=(
            "speed_mm_s = 50 exceeds the limit of 49.9995 mm/s (limits.max_arm_speed_mm_s)",
            "at v = 50, lim = 49.9995",
        ),
    ),
    "limit-travel-late": Case(
        _grid(
            "k: {start: 1, stop: 2999, step: 1}, d: [1, 2]", "limits: {max_arm_travel_mm: 100}\n"
        ).replace("distance_mm: 5", "distance_mm: '${d}0${d}'"),
        says=(
            ("distance_mm = 202 exceeds the limit of 100 mm (limits.max_arm_travel_mm)"),
            "at d = 2",
        ),
    ),
    "limit-loosened": Case(
        _with("limits: {max_arm_speed_mm_s: 500}\n"),
        says=(
            ("limits.max_arm_speed_mm_s = 500 mm/s loosens the rig's limit of 100 mm/s"),
            "may only tighten",
        ),
        run=True,
    ),
    "limit-loosened-late": Case(
        _grid(
            "k: {start: 0, stop: 2999, step: 1}, lim: [60, 500]",
            "limits: {max_arm_speed_mm_s: '${lim}'}\n",
        ),
        says=(
            ("max_arm_speed_mm_s = 500 mm/s loosens the rig's limit of 100 mm/s"),
            "at lim = 500",
        ),
    ),
    "limit-set-beyond": Case(
        _with("limits: {max_arm_speed_mm_s: 30}\n"),
        sets=("v=50",),
        says=("speed_mm_s = 50 exceeds the limit of 30 mm/s",),
        run=True,
    ),
    "limit-set-pins-swept": Case(
        _grid(
            "v: [10, 20], k: {start: 0, stop: 2999, step: 1}", "limits: {max_arm_speed_mm_s: 30}\n"
        ),
        sets=("v=50",),
        says=(("speed_mm_s = 50 exceeds the limit of 30 mm/s (limits.max_arm_speed_mm_s)"),),
    ),
    "limit-set-beyond-schema": Case(
        BASE, sets=("v=500",), says=("speed_mm_s = 500 exceeds the limit of 100 mm/s",)
    ),
    "limit-bending-late": Case(
        _grid(
            "k: {start: 0, stop: 2999, step: 1}, d: [10, 90]", "limits: {max_bending_deg: 80}\n"
        ).replace(
            "steps:\n", "steps:\n  - {kind: ramp, finger: F1, slope_deg_s: 10, to_deg: '${d}'}\n"
        ),
        says=(("to_deg = 90 exceeds the limit of 80 deg (limits.max_bending_deg)"), "at d = 90"),
    ),
    "limit-triangle-peak": Case(
        _with(
            "limits: {max_bending_deg: 55}\n",
            old="steps:\n",
            new="steps:\n  - {kind: triangle, finger: F1, amplitude_deg: "
            "50, base_deg: 10, period_s: 2}\n",
        ),
        says=(
            (
                "steps[0] (triangle): base_deg + amplitude_deg = 60 exceeds "
                "the limit of 55 deg (limits.max_bending_deg)"
            ),
        ),
        run=True,
    ),
    "limit-triangle-peak-swept": Case(
        _grid("k: [10, 60], lim: [10, 50]", "limits: {max_bending_deg: 100}\n")
        .replace(
            "steps:\n",
            "steps:\n  - {kind: triangle, finger: F1, amplitude_deg: '${k}', "
            "base_deg: '${lim}', period_s: 2}\n",
        )
        .replace("k: 1,", "k: 10,"),
        says=("base_deg + amplitude_deg = 110 exceeds the limit of 100 deg", "at k = 60, lim = 50"),
    ),
    "limit-travel-summed": Case(
        _with(
            "limits: {max_arm_travel_mm: 30}\n",
            old="distance_mm: 5}",
            new="distance_mm: 20}\n  - {kind: pull, speed_mm_s: 20, distance_mm: 20}",
        ),
        says=(
            (
                "steps[3] (pull): after this pull the arm is 40 mm from "
                "where the trial started, beyond the limit of 30 mm "
                "(limits.max_arm_travel_mm)"
            ),
        ),
        run=True,
    ),
    "limit-travel-summed-late": Case(
        _grid(
            "d: [1, 40], k: {start: 1, stop: 40, step: 1}", "limits: {max_arm_travel_mm: 50}\n"
        ).replace(
            "distance_mm: 5}",
            "distance_mm: '${d}'}\n  - {kind: pull, axis: +X, speed_mm_s: 20, distance_mm: '${k}'}",
        ),
        says=(
            (
                "after this pull the arm is 50.6063 mm from where the trial started, beyond the "
                "limit of 50 mm"
            ),
            "at d = 40, k = 31",
        ),
    ),
    "limit-trial-time": Case(
        _with("limits: {max_trial_s: 10}\n", old="duration_s: 1}", new="duration_s: 9}"),
        says=(
            (
                "steps[2] (pull): the steps up to its end take at least 10.5 "
                "s, beyond the limit of 10 s (limits.max_trial_s)"
            ),
        ),
    ),
    "limit-trial-time-late": Case(
        _grid("d: [1, 900], k: {start: 0, stop: 49999, step: 1}").replace(
            "duration_s: 1}", "duration_s: 1000}"
        ),
        says=(
            (
                "the steps up to its end take at least 1900 s, beyond the limit of 1800 s "
                "(limits.max_trial_s)"
            ),
            "at d = 900",
        ),
    ),
    # ---- a bad value only at late points
    "duration-negative-late": Case(
        _grid("d: [1, -5], k: {start: 0, stop: 1999, step: 1}"),
        says=("steps[0] (wait): duration_s = -5 must be above 0 s", "at d = -5"),
        run=True,
    ),
    "duration-negative-last": Case(
        _grid("k: {start: 1, stop: 49999, step: 1}, d: [1, -5]"),
        says=("duration_s = -5 must be above 0 s", "at d = -5"),
    ),
    "duration-set-negative": Case(
        BASE, sets=("d=-5",), says=("duration_s = -5 must be above 0 s",), run=True
    ),
    "duration-set-inf": Case(BASE, sets=("d=.inf",), says=("duration_s = inf", "finite")),
    "speed-set-nan": Case(BASE, sets=("v=.nan",), says=("speed_mm_s = nan", "finite")),
    "speed-set-overflow": Case(BASE, sets=("v=1.0e400",), says=("speed_mm_s", "finite")),
    # ---- measures
    "window-reversed": Case(
        _with("measures:\n  m: {signal: Fy_N, reduce: max, from: {t_s: 5}, to: {t_s: 2}}\n"),
        says=("measures.m: the window is reversed: from t = 5 s to t = 2 s",),
    ),
    "window-reversed-by-offsets": Case(
        _with(
            "measures:\n  m: {signal: Fy_N, reduce: max, "
            "from: {step: pull, offset_s: 1}, "
            "to: {step: pull, offset_s: -1}}\n"
        ),
        says=("measures.m: the window is reversed",),
    ),
    "q-without-percentile": Case(
        _with("measures:\n  m: {signal: Fy_N, reduce: max, q: 50}\n"),
        says=("measures.m: q = 50 is used only with reduce: percentile",),
    ),
    "percentile-without-q": Case(
        _with("measures:\n  m: {signal: Fy_N, reduce: percentile}\n"),
        says=("measures.m: reduce: percentile needs q (0..100)",),
    ),
    "q-out-of-range": Case(
        _with("measures:\n  m: {signal: Fy_N, reduce: percentile, q: 101}\n"),
        says=("q = 101", "100"),
    ),
    # ---- fields that must be finite
    "fingers-inf": Case(
        _with("fingers: {F1: {e_tr_deg: .inf}}\n"), says=("fingers.F1: e_tr_deg = inf", "finite")
    ),
    "fingers-nan": Case(_with("fingers: {F1: {e_tr_deg: .nan}}\n"), says=("e_tr_deg = nan",)),
    "controller-inf": Case(_with("controller: {K_t: .inf}\n"), says=("K_t = inf", "finite")),
    "controller-nan": Case(_with("controller: {z_f: .nan}\n"), says=("z_f = nan", "finite")),
    "repeats-zero": Case(_with("sweep: {repeats: 0}\n"), says=("repeats = 0", "1")),
    "vary-samples-zero": Case(
        _with(VARY.replace("samples: 2", "samples: 0")), says=("samples = 0", "1")
    ),
}
"""Case id -> case; the ids say what is wrong."""

LOCATED = re.compile(r"^(?P<path>.+?):(?P<line>\d+):(?P<col>\d+): (?P<message>.+)$")


def _files(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "p.yaml"
    path.write_text(text)
    return path


def _clean(result) -> str:
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exc_info
    assert "Traceback" not in result.output
    return result.output


@pytest.mark.parametrize("case_id", list(CASES))
def test_bad_input_exits_2_located_naming_what_and_the_limit(case_id: str, tmp_path: Path) -> None:
    case = CASES[case_id]
    path = _files(tmp_path, case.text)
    if case.sets:  # validate has no --set: the run's own check, before anything is written
        args = [
            "run",
            str(path),
            "--out",
            str(tmp_path / "out"),
            "-q",
            "--no-report",
            *(a for s in case.sets for a in ("--set", s)),
        ]
    else:
        args = ["validate", str(path)]
    result = CliRunner().invoke(cli, args)
    output = _clean(result)
    assert result.exit_code == 2, output
    lines = [line for line in output.splitlines() if LOCATED.match(line)]
    assert lines, output
    for line in lines:
        m = LOCATED.match(line)
        assert m is not None and m["path"] == str(path) and int(m["line"]) >= 1, line
        assert int(m["col"]) >= 1, line
    shown = "\n".join(lines)
    for fragment in case.says:
        assert fragment in shown, (fragment, shown)
    for fragment in case.never:
        assert fragment not in shown, (fragment, shown)
    if case.sets:
        assert not (tmp_path / "out").exists()


RUN_CASES = [i for i, c in CASES.items() if c.run and not c.sets]


@pytest.mark.parametrize("case_id", RUN_CASES)
def test_bad_input_is_refused_by_run_before_anything_is_written(
    case_id: str, tmp_path: Path
) -> None:
    case = CASES[case_id]
    path = _files(tmp_path, case.text)
    out = tmp_path / "out"
    result = CliRunner().invoke(cli, ["run", str(path), "--out", str(out), "-q", "--no-report"])
    output = _clean(result)
    assert result.exit_code == 2, output
    assert any(LOCATED.match(line) for line in output.splitlines()), output
    assert not out.exists() or not any(out.iterdir())
    assert not (tmp_path / "reports").exists()


def test_the_base_protocol_is_valid(tmp_path: Path) -> None:
    """Each case fails for its own edit, not for the protocol it edits."""
    result = CliRunner().invoke(cli, ["validate", str(_files(tmp_path, BASE))])
    assert result.exit_code == 0, result.output
    grid = _grid("v: [10, 20], k: {start: 0, stop: 49999, step: 1}")
    result = CliRunner().invoke(cli, ["validate", str(_files(tmp_path, grid))])
    assert result.exit_code == 0, result.output
    # pulls that add up to the travel limit, or come back, and steps that take the time limit
    back = _with(
        "limits: {max_arm_travel_mm: 30, max_trial_s: 5.75}\n",
        old="distance_mm: 5}",
        new="distance_mm: 15}\n  - {kind: pull, speed_mm_s: 10, distance_mm: 15}\n"
        "  - {kind: pull, axis: +Y, speed_mm_s: 40, distance_mm: 30}",
    )
    result = CliRunner().invoke(cli, ["validate", str(_files(tmp_path, back))])
    assert result.exit_code == 0, result.output


def test_the_battery_is_big_enough() -> None:
    assert len(CASES) >= 80


@pytest.mark.parametrize(
    ("rig", "where"),
    [
        ("limits: {max_force_N: true}\n", ":1:23: limits: max_force_N = true"),
        ("Ts_s: true\n", ":1:7: rig: Ts_s = true"),
        (
            "Ts_s: 0.01\nmodel:\n  F1: {b: [0.5], a: [1.0, false], Ts_s: 0.01, dead_zone_pct: 5}\n",
            ":3:27: model.F1.a[1]: false",
        ),
    ],
)
def test_a_boolean_in_a_rig_file_is_not_a_number(rig: str, where: str, tmp_path: Path) -> None:
    (tmp_path / "rig.yaml").write_text(rig)
    result = CliRunner().invoke(
        cli, ["validate", str(_files(tmp_path, BASE)), "--rig", str(tmp_path / "rig.yaml")]
    )
    assert result.exit_code == 2 and "is not a number" in _clean(result)
    assert f"rig.yaml{where}" in _clean(result), _clean(result)


def test_a_boolean_in_a_calibration_file_is_not_a_number(tmp_path: Path) -> None:
    (tmp_path / "cal.yaml").write_text(
        "model:\n  F2: {b: [0.5], a: [1.0, -0.5], Ts_s: true, dead_zone_pct: 5}\n"
    )
    (tmp_path / "rig.yaml").write_text("calibration: cal.yaml\n")
    result = CliRunner().invoke(
        cli, ["validate", str(_files(tmp_path, BASE)), "--rig", str(tmp_path / "rig.yaml")]
    )
    assert result.exit_code == 2, result.output
    assert "cal.yaml:2:40: model.F2: Ts_s = true " + NOT_NUMBER in _clean(result)
