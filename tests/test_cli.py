"""End-to-end tests of the ``sglab`` command line (DESIGN.md section 4).

The commands run in this process (the ``sglab`` fixture, click's CliRunner); the tests of what
only a process shows (a signal, stdin and stdout through pipes, the terminal width of a pipe)
run ``sglab`` as a subprocess. A run writes its reports only where a test reads them.

Every run writes under ``tmp_path``; nothing is written into the repository. The data files are
read with the standard library (csv, json), not with the package's own readers.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import re
import shutil
import signal
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest
import yaml

import softgrip_lab

REPO = Path(__file__).resolve().parents[1]
PROTOCOLS = REPO / "protocols"
PULLOUT = PROTOCOLS / "pullout_sweep.yaml"
LIGHT_TOUCH = PROTOCOLS / "light_touch.yaml"
SIM_RIG = PROTOCOLS / "rigs" / "sim.yaml"

STEP_KINDS = ("ramp", "wait_for_contact", "hold", "wait", "pull", "triangle", "release", "prompt")
SAMPLE_COLUMNS = [
    "t_s",
    "step",
    *(
        f"{f}_{c}"
        for f in ("F1", "F2")
        for c in ("ref_deg", "y_deg", "error_deg", "duty_pct", "mode", "contact")
    ),
    "Fx_N",
    "Fy_N",
    "Fz_N",
    "arm_y_mm",
]
MODES = {"idle", "tracking", "force"}
PROBLEM_LINE = re.compile(r"^.+:\d+:\d+: .+$")


# ----------------------------------------------------------------------------- helpers


def last_line(text: str) -> str:
    """The last non-empty line of a program's output."""
    lines = [line for line in text.splitlines() if line.strip()]
    assert lines, f"no output at all: {text!r}"
    return lines[-1]


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def csv_header(path: Path) -> list[str]:
    with path.open(newline="", encoding="utf-8") as fh:
        return next(csv.reader(fh))


def read_events(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text(encoding="utf-8").splitlines() if line]


def trial_dirs(run_dir: Path) -> list[Path]:
    return sorted(p for p in (run_dir / "trials").iterdir() if p.is_dir())


def no_traceback(proc: subprocess.CompletedProcess) -> None:
    assert "Traceback" not in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stdout, proc.stdout


def parse_utc(text: str) -> datetime:
    stamp = datetime.fromisoformat(text)
    assert stamp.tzinfo is not None and stamp.utcoffset().total_seconds() == 0, text
    return stamp


def write_protocol(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


# ----------------------------------------------------------------------------- the full sweep


@pytest.fixture(scope="module")
def sweep(tmp_path_factory, sglab):
    """The whole pull-out sweep (6 mu x 5 repeats), seed 0, into a fresh --out folder."""
    base = tmp_path_factory.mktemp("sweep")
    out = base / "run"
    proc = sglab("run", PULLOUT, "--out", out, "--no-report", cwd=base)
    return proc, out


@pytest.mark.slow
def test_run_sweep_exits_0_and_prints_run_dir_last(sweep):
    proc, out = sweep
    assert proc.returncode == 0, proc.stderr
    no_traceback(proc)
    assert Path(last_line(proc.stdout)).resolve() == out.resolve()


@pytest.mark.slow
def test_run_sweep_summary(sweep):
    proc, out = sweep
    assert proc.returncode == 0, proc.stderr
    header = csv_header(out / "summary.csv")
    assert header[:5] == ["trial", "repeat", "mu", "status", "peak_pullout_N"]
    rows = read_csv(out / "summary.csv")
    assert len(rows) == 30
    assert [int(r["trial"]) for r in rows] == list(range(30))
    assert {r["status"] for r in rows} == {"completed"}
    assert sorted({int(r["repeat"]) for r in rows}) == list(range(5))

    by_mu: dict[float, list[float]] = {}
    for r in rows:
        peak = float(r["peak_pullout_N"])
        assert math.isfinite(peak) and peak > 0, r
        by_mu.setdefault(float(r["mu"]), []).append(peak)
    assert sorted(by_mu) == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
    assert all(len(v) == 5 for v in by_mu.values())
    means = {mu: float(np.mean(v)) for mu, v in by_mu.items()}
    assert means[5.0] > means[0.0], means
    mus = np.array(sorted(means))
    slope = np.polyfit(mus, [means[m] for m in mus], 1)[0]
    assert slope > 0, means


@pytest.mark.slow
def test_run_sweep_manifest(sweep):
    _, out = sweep
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    assert manifest["protocol"] == "pullout_sweep"
    assert manifest["protocol_sha256"] == hashlib.sha256(PULLOUT.read_bytes()).hexdigest()
    rig = manifest["rig"]
    assert rig["name"] == "sim"
    assert Path(rig["path"]).resolve() == SIM_RIG.resolve()  # rigs/sim.yaml beside the protocol
    assert manifest["seed"] == 0
    assert manifest["version"] == softgrip_lab.__version__
    start, end = parse_utc(manifest["start_utc"]), parse_utc(manifest["end_utc"])
    assert start <= end
    assert manifest["status"] == "completed"


@pytest.mark.slow
def test_run_sweep_resolved_protocol(sweep):
    _, out = sweep
    text = (out / "protocol.yaml").read_text(encoding="utf-8")
    # fixed parameters are substituted; the swept one stays a reference, resolved per trial
    assert "${slope_deg_s}" not in text and set(re.findall(r"\$\{(\w+)\}", text)) == {"mu"}
    data = yaml.safe_load(text)
    assert data["name"] == "pullout_sweep"
    ramps = [s for s in data["steps"] if s["kind"] == "ramp"]
    assert ramps and all(s["slope_deg_s"] == 4.0 for s in ramps)
    waits = [s for s in data["steps"] if s["kind"] == "wait_for_contact"]
    assert waits and all(s["then_mu"] == "${mu}" for s in waits)
    assert data["sweep"]["grid"]["mu"] == [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]


@pytest.mark.slow
def test_run_sweep_samples(sweep):
    _, out = sweep
    dirs = trial_dirs(out)
    assert [d.name for d in dirs] == [f"{i:03d}" for i in range(30)]
    header = csv_header(dirs[0] / "samples.csv")
    missing = [c for c in SAMPLE_COLUMNS if c not in header]
    assert not missing, f"samples.csv lacks {missing}; has {header}"
    for d in dirs:
        rows = read_csv(d / "samples.csv")
        assert len(rows) > 100, d
        for f in ("F1", "F2"):
            modes = {r[f"{f}_mode"] for r in rows}
            assert modes <= MODES, (d, f, modes)
            assert "force" in modes, (d, f, modes)  # the grasp did close on the object
            assert {r[f"{f}_contact"] for r in rows} <= {"0", "1"}
        t = np.array([float(r["t_s"]) for r in rows])
        assert t[0] == 0.0 and np.all(np.diff(t) > 0)
        for col in ("Fx_N", "Fy_N", "Fz_N", "arm_y_mm", "F1_duty_pct", "F2_duty_pct"):
            assert np.all(np.isfinite([float(r[col]) for r in rows])), (d, col)


@pytest.mark.slow
def test_run_sweep_events(sweep):
    _, out = sweep
    n_steps = len(yaml.safe_load(PULLOUT.read_text(encoding="utf-8"))["steps"])
    for d in trial_dirs(out):
        events = read_events(d / "events.jsonl")
        names = [e["event"] for e in events]
        assert names[0] == "trial_start" and names[-1] == "trial_end", (d, names)
        assert events[-1]["status"] == "completed"
        starts = [e["index"] for e in events if e["event"] == "step_start"]
        ends = [e["index"] for e in events if e["event"] == "step_end"]
        assert starts == ends == list(range(n_steps)), d
        contacts = {e["finger"]: e for e in events if e["event"] == "contact"}
        assert set(contacts) == {"F1", "F2"}, d
        rows = read_csv(d / "samples.csv")
        for f, c in contacts.items():
            assert 0 < c["y_con_deg"] < 120 and 0 < c["d_con_pct"] <= 100, c
            # The samples agree with the event: the contact flag rises at that tick.
            first = next(r for r in rows if r[f"{f}_contact"] == "1")
            assert float(first["t_s"]) == pytest.approx(c["t_s"]), (d, f)


def test_seed_option_gives_the_apis_bytes_for_that_seed(tmp_path, sglab, run_files):
    """``--seed N`` is the run's seed: the same bytes as run_protocol(seed=N), not seed 0's.

    That a seed gives the same bytes every time and another seed other bytes is
    tests/run/test_run_determinism.py's (for every file of every trial).
    """
    from softgrip_lab.run.runner import run_protocol

    out = tmp_path / "cli"
    proc = sglab("run", LIGHT_TOUCH, "--seed", "7", "--out", out, "--no-report", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "manifest.json").read_text(encoding="utf-8"))["seed"] == 7
    seven = run_protocol(LIGHT_TOUCH, out=tmp_path / "api7", seed=7).dir
    zero = run_protocol(LIGHT_TOUCH, out=tmp_path / "api0", seed=0).dir
    assert run_files(out) == run_files(seven)
    assert run_files(out) != run_files(zero)


# ----------------------------------------------------------------------------- run options


def test_run_without_out_uses_reports_under_cwd(tmp_path, sglab):
    before = datetime.now(UTC).replace(microsecond=0)
    proc = sglab("run", PULLOUT, "--set", "mu=0", "--no-report", cwd=tmp_path)
    after = datetime.now(UTC)
    assert proc.returncode == 0, proc.stderr
    run_dir = (tmp_path / last_line(proc.stdout)).resolve()
    assert run_dir.parent == (tmp_path / "reports" / "pullout_sweep").resolve()
    assert re.fullmatch(r"\d{8}T\d{6}Z(-\d+)?", run_dir.name), run_dir.name
    stamp = datetime.strptime(run_dir.name[:16], "%Y%m%dT%H%M%SZ").replace(tzinfo=UTC)
    assert before <= stamp <= after
    assert len(read_csv(run_dir / "summary.csv")) == 5  # mu pinned: only the repeats remain
    assert not (REPO / "reports" / "pullout_sweep" / run_dir.name).exists()


def test_set_pins_the_swept_parameter(tmp_path, sglab):
    out = tmp_path / "run"
    proc = sglab("run", PULLOUT, "--set", "mu=3", "--out", out, "--no-report", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    rows = read_csv(out / "summary.csv")
    assert len(rows) == 5
    assert [int(r["repeat"]) for r in rows] == list(range(5))
    assert {r["status"] for r in rows} == {"completed"}
    if "mu" in rows[0]:
        assert {float(r["mu"]) for r in rows} == {3.0}
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    assert manifest["parameters"]["mu"] == 3
    e_tr = yaml.safe_load(SIM_RIG.read_text(encoding="utf-8"))["fingers"]
    for d in trial_dirs(out):
        contacts = [e for e in read_events(d / "events.jsonl") if e["event"] == "contact"]
        assert len(contacts) == 2
        for c in contacts:  # every trial really ran at mu = 3: e_des = mu * e_tr
            assert c["mu"] == 3
            assert c["e_des_deg"] == pytest.approx(3 * e_tr[c["finger"]]["e_tr_deg"])


def test_set_unknown_parameter_suggests_the_name(tmp_path, sglab):
    out = tmp_path / "run"
    proc = sglab("run", PULLOUT, "--set", "muu=3", "--out", out, cwd=tmp_path)
    assert proc.returncode == 2
    assert "did you mean 'mu'" in proc.stderr
    no_traceback(proc)
    assert not (out / "manifest.json").exists()


# ----------------------------------------------------------------------------- validate


def test_validate_every_shipped_protocol(tmp_path, sglab):
    rigs = PROTOCOLS / "rigs"
    files = sorted(p for p in PROTOCOLS.rglob("*.yaml") if rigs not in p.parents)
    assert len(files) >= 2
    proc = sglab("validate", *files, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert not [ln for ln in proc.stdout.splitlines() if PROBLEM_LINE.match(ln)], proc.stdout
    no_traceback(proc)


def misspell_first_ramp(tmp_path: Path) -> tuple[Path, int, int]:
    """A copy of light_touch.yaml whose first ``kind: ramp`` says ``rmap``; (path, line, col)."""
    text = LIGHT_TOUCH.read_text(encoding="utf-8")
    at = text.index("kind: ramp") + len("kind: ")
    bad = text[:at] + "rmap" + text[at + len("ramp") :]
    line = bad.count("\n", 0, at) + 1
    col = at - (bad.rfind("\n", 0, at) + 1) + 1
    return write_protocol(tmp_path / "light_touch_typo.yaml", bad), line, col


def test_validate_misspelt_step_kind_is_located(tmp_path, sglab):
    path, line, col = misspell_first_ramp(tmp_path)
    proc = sglab("validate", path, cwd=tmp_path)
    assert proc.returncode == 2
    expected = re.compile(
        rf"^{re.escape(str(path))}:{line}:{col}: steps\[1\]: unknown step kind 'rmap'; "
        r"did you mean 'ramp'\?$"
    )
    assert [ln for ln in proc.stdout.splitlines() if expected.match(ln)], proc.stdout
    no_traceback(proc)


def test_validate_refuses_python_tags_without_running_them(tmp_path, sglab):
    marker = tmp_path / "MARKER"
    path = write_protocol(
        tmp_path / "evil.yaml",
        (
            "name: evil\n"
            'steps: !!python/object/apply:os.system ["echo hi"]\n'
            "measures:\n"
            f'  x: !!python/object/apply:os.system ["touch {marker}"]\n'
        ),
    )
    proc = sglab("validate", path, cwd=tmp_path)
    assert proc.returncode == 2
    located = re.compile(rf"^{re.escape(str(path))}:2:\d+: .*!!python/object/apply:os\.system")
    assert [ln for ln in proc.stdout.splitlines() if located.match(ln)], proc.stdout
    assert "hi" not in proc.stdout.splitlines() and "hi" not in proc.stderr.splitlines()
    assert not marker.exists()
    no_traceback(proc)
    # run refuses it the same way, before anything is created
    out = tmp_path / "run"
    proc = sglab("run", path, "--out", out, cwd=tmp_path)
    assert proc.returncode == 2
    assert "hi" not in proc.stdout.splitlines() and not marker.exists()
    assert not out.exists()
    no_traceback(proc)


def test_validate_several_files_reports_each(tmp_path, sglab):
    typo, line, col = misspell_first_ramp(tmp_path)
    evil = write_protocol(
        tmp_path / "evil.yaml", 'name: e\nsteps: !!python/object/apply:os.system ["x"]\n'
    )
    proc = sglab("validate", typo, LIGHT_TOUCH, evil, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stdout.splitlines()
    assert any(ln.startswith(f"{typo}:{line}:{col}: ") for ln in lines), lines
    assert any(ln.startswith(f"{evil}:2:") for ln in lines), lines
    assert not any(ln.startswith(f"{LIGHT_TOUCH}:") for ln in lines), lines
    assert all(PROBLEM_LINE.match(ln) for ln in lines), lines
    no_traceback(proc)


def test_validate_missing_file(tmp_path, sglab):
    missing = tmp_path / "nope.yaml"
    proc = sglab("validate", missing, cwd=tmp_path)
    assert proc.returncode == 2
    out = proc.stdout + proc.stderr
    assert str(missing) in out
    assert re.search(r"no such|not found|does not exist|cannot read", out, re.IGNORECASE), out
    no_traceback(proc)


# ----------------------------------------------------------------------------- steps, schema


@pytest.fixture(scope="module")
def schema(tmp_path_factory, sglab) -> dict:
    proc = sglab("schema", cwd=tmp_path_factory.mktemp("schema"))
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def schema_step_kinds(schema: dict) -> dict[str, dict]:
    """kind -> the step's $defs entry, from the step union of the protocol schema."""
    items = schema["properties"]["steps"]["items"]
    union = items.get("oneOf") or items.get("anyOf") or []
    kinds = {}
    for ref in union:
        definition = schema["$defs"][ref["$ref"].rsplit("/", 1)[-1]]
        if "kind" not in definition["properties"]:
            continue  # a repeat: block, not a step kind
        kind = definition["properties"]["kind"]
        for value in [kind.get("const"), *kind.get("enum", [])]:
            if value is not None:
                kinds[value] = definition
    return kinds


def test_schema_structure_lists_every_step_kind(schema):
    assert "$defs" in schema
    assert schema["properties"]["steps"]["type"] == "array"
    kinds = schema_step_kinds(schema)
    assert set(STEP_KINDS) <= set(kinds), sorted(kinds)
    mapping = schema["properties"]["steps"]["items"].get("discriminator", {}).get("mapping")
    if mapping is not None:
        assert set(mapping) == set(kinds)


@pytest.mark.slow
def test_schema_accepts_a_resolved_protocol(schema, sweep):
    jsonschema = pytest.importorskip("jsonschema")
    _, out = sweep
    data = yaml.safe_load((out / "protocol.yaml").read_text(encoding="utf-8"))
    errors = [e.message for e in jsonschema.Draft202012Validator(schema).iter_errors(data)]
    assert not errors


def test_schema_accepts_the_shipped_protocols(schema):
    jsonschema = pytest.importorskip("jsonschema")
    validator = jsonschema.Draft202012Validator(schema)
    for path in (PULLOUT, LIGHT_TOUCH):
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
        errors = [e.message for e in validator.iter_errors(data)]
        assert not errors, (path.name, errors)


def assert_steps_lists_everything(text: str, schema: dict) -> None:
    for kind in STEP_KINDS:
        assert re.search(rf"(?<![\w]){kind}(?![\w])", text), f"kind {kind!r} not listed"
    expected_fields = {
        "slope_deg_s",
        "timeout_s",
        "then_mu",
        "speed_mm_s",
        "distance_mm",
        "amplitude_deg",
        "period_s",
        "duration_s",
        "message",
    }
    for definition in schema_step_kinds(schema).values():
        expected_fields |= set(definition["properties"]) - {"kind"}
    missing = sorted(f for f in expected_fields if not re.search(rf"(?<![\w]){f}(?![\w])", text))
    assert not missing, f"fields not listed by `sglab steps`: {missing}"


def test_steps_lists_kinds_and_fields(tmp_path, sglab, schema):
    proc = sglab("steps", cwd=tmp_path, env={"COLUMNS": "250"})
    assert proc.returncode == 0, proc.stderr
    assert_steps_lists_everything(proc.stdout, schema)


@pytest.mark.subprocess
def test_steps_piped_at_default_width_keeps_names_whole(tmp_path, run_sglab, schema):
    # Regression: piped output was an 80-column table folding names (wait_for_co / ntact).
    proc = run_sglab("steps", cwd=tmp_path, env={"COLUMNS": None, "LINES": None})
    assert proc.returncode == 0, proc.stderr
    assert_steps_lists_everything(proc.stdout, schema)


# ----------------------------------------------------------------------------- report


@pytest.mark.slow
def test_report_rebuilds_summary_identically(sweep, tmp_path, sglab, monkeypatch):
    _, out = sweep
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    original = (out / "summary.csv").read_bytes()
    (copy / "summary.csv").unlink()  # rebuilt from samples, events and protocol.yaml alone
    proc = sglab("report", copy, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    no_traceback(proc)
    assert (copy / "summary.csv").read_bytes() == original
    assert (copy / "report.pdf").read_bytes().startswith(b"%PDF")
    # and again over an existing summary: unchanged. The figures and report.pdf (which never
    # touch summary.csv) were drawn just above: this time the call is only recorded.
    drawn: list[Path] = []
    monkeypatch.setattr("softgrip_lab.report.write_reports", lambda d: drawn.append(d) or [])
    proc = sglab("report", copy, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (copy / "summary.csv").read_bytes() == original
    assert [Path(d).resolve() for d in drawn] == [copy.resolve()]


@pytest.mark.slow
def test_report_marks_a_killed_trial_aborted(sweep, tmp_path, sglab):
    _, out = sweep
    copy = tmp_path / "killed"
    shutil.copytree(out, copy)
    last = trial_dirs(copy)[-1]
    events = (last / "events.jsonl").read_text(encoding="utf-8").splitlines(keepends=True)
    kept = [ln for ln in events if json.loads(ln)["event"] != "trial_end"]
    assert len(kept) == len(events) - 1
    (last / "events.jsonl").write_text("".join(kept), encoding="utf-8")
    samples = (last / "samples.csv").read_bytes()
    cut = samples.index(b"\n", len(samples) // 2) + 8  # mid-line, half-way through
    (last / "samples.csv").write_bytes(samples[:cut])

    proc = sglab("report", copy, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    no_traceback(proc)
    before, after = read_csv(out / "summary.csv"), read_csv(copy / "summary.csv")
    assert len(after) == len(before) == 30
    assert after[:-1] == before[:-1]
    assert after[-1]["trial"] == before[-1]["trial"]
    assert after[-1]["status"] == "aborted"


@pytest.mark.slow
def test_report_recomputes_measures_at_each_trials_values(tmp_path, sglab):
    path = write_protocol(
        tmp_path / "lag_sweep.yaml",
        """\
name: lag_sweep
parameters:
  lag_s: 1
sweep:
  grid:
    lag_s: [1, 8]
object: {radius_mm: 20, x_mm: 0, y_mm: 150, mount: loadcell}
steps:
  - kind: ramp
    finger: F1
    slope_deg_s: 4
  - kind: wait_for_contact
    finger: F1
    timeout_s: 60
    then_mu: 3
  - kind: wait
    id: hold
    duration_s: 10
measures:
  window_start_s:
    signal: t_s
    reduce: min
    from: {step: hold, offset_s: "${lag_s}"}
    to: {step: hold, edge: end}
""",
    )
    out = tmp_path / "run"
    proc = sglab("run", path, "--rig", SIM_RIG, "--out", out, "--no-report", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    before = read_csv(out / "summary.csv")
    starts = [float(r["window_start_s"]) for r in before]
    assert starts[1] - starts[0] > 5  # the run itself honoured the swept offset
    proc = sglab("report", out, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert read_csv(out / "summary.csv") == before


# ----------------------------------------------------------------------------- failures


def test_failed_trial_exit_1_and_recorded(tmp_path, sglab):
    text = LIGHT_TOUCH.read_text(encoding="utf-8")
    assert "timeout_s: 60" in text
    path = write_protocol(
        tmp_path / "impatient.yaml", text.replace("timeout_s: 60", "timeout_s: 1")
    )
    out = tmp_path / "run"
    proc = sglab("run", path, "--rig", SIM_RIG, "--out", out, "--no-report", cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    no_traceback(proc)
    assert Path(last_line(proc.stdout)).resolve() == out.resolve()
    rows = read_csv(out / "summary.csv")
    assert len(rows) == 1
    assert rows[0]["status"] == "failed"
    assert "timeout_s" in rows[0]["reason"]
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    assert manifest["status"] == "failed" and manifest["reason"]
    events = read_events(out / "trials" / "000" / "events.jsonl")
    ends = [i for i, e in enumerate(events) if e["event"] == "trial_end"]
    assert len(ends) == 1 and events[ends[0]]["status"] == "failed"
    # the measures of steps never reached are evaluated after the end, and say so
    assert {e["event"] for e in events[ends[0] + 1 :]} <= {"measure_warning"}


def test_sweep_goes_on_after_a_failed_trial(tmp_path, sglab):
    text = LIGHT_TOUCH.read_text(encoding="utf-8")
    text = text.replace("  mu: 0\n", "  mu: 0\n  patience_s: 60\n", 1)
    text = text.replace("timeout_s: 60", "timeout_s: ${patience_s}")
    text = text.replace("\nobject:", "\nsweep:\n  grid:\n    patience_s: [1, 60]\nobject:", 1)
    path = write_protocol(tmp_path / "patience.yaml", text)
    out = tmp_path / "run"
    proc = sglab("run", path, "--rig", SIM_RIG, "--out", out, "--no-report", cwd=tmp_path)
    assert proc.returncode == 1, proc.stderr
    assert Path(last_line(proc.stdout)).resolve() == out.resolve()
    rows = read_csv(out / "summary.csv")
    assert [(float(r["patience_s"]), r["status"]) for r in rows] == [
        (1, "failed"),
        (60, "completed"),
    ]
    assert math.isfinite(float(rows[1]["grasp_force_N"]))
    for d in trial_dirs(out):  # every trial, failed or not, closed with trial_end (valves vented)
        events = [e for e in read_events(d / "events.jsonl") if e["event"] != "measure_warning"]
        assert events[-1]["event"] == "trial_end", d
    assert json.loads((out / "manifest.json").read_text(encoding="utf-8"))["status"] == "failed"


# ----------------------------------------------------------------------------- real-time clock


@pytest.fixture(scope="module")
def realtime_rig(tmp_path_factory) -> Path:
    text = SIM_RIG.read_text(encoding="utf-8")
    assert "clock: simulated" in text
    path = tmp_path_factory.mktemp("rig") / "realtime.yaml"
    path.write_text(text.replace("clock: simulated", "clock: realtime"), encoding="utf-8")
    return path


# A shell without job control starts background jobs with SIGINT ignored, and children inherit
# that (so would sglab); this launcher restores the default before exec'ing sglab, so the child
# gets Ctrl-C as a terminal delivers it, whatever ran pytest.
_SIGINT_DEFAULT_EXEC = (
    "import os, signal, sys; signal.signal(signal.SIGINT, signal.SIG_DFL); "
    "os.execv(sys.argv[1], sys.argv[1:])"
)


@pytest.fixture(scope="module", params=[signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def interrupted(request, tmp_path_factory, sglab_argv, realtime_rig):
    """The pull-out sweep on a real-time clock, stopped with SIGINT (Ctrl-C) or SIGTERM (a
    process manager) once samples are streaming."""
    base = tmp_path_factory.mktemp("sigint")
    out = base / "run"
    argv = [*sglab_argv, "run", str(PULLOUT), "--rig", str(realtime_rig), "--out", str(out)]
    proc = subprocess.Popen(
        [sys.executable, "-c", _SIGINT_DEFAULT_EXEC, *argv],
        cwd=base,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdin is not None
        proc.stdin.write("\n" * 64)  # the operator confirms the prompts of a real-time rig
        proc.stdin.flush()
        samples = out / "trials" / "000" / "samples.csv"
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and proc.poll() is None:
            if samples.is_file() and samples.read_text(encoding="utf-8").count("\n") >= 3:
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the run ended before it could be interrupted"
        assert samples.is_file(), "no samples streamed within 30 s"
        sent = time.monotonic()
        proc.send_signal(request.param)
        stdout, stderr = proc.communicate(timeout=15)
        elapsed = time.monotonic() - sent
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, stdout, stderr, elapsed, out


@pytest.mark.realtime
@pytest.mark.subprocess
@pytest.mark.slow
def test_sigint_aborts_the_run_cleanly(interrupted):
    code, _, stderr, elapsed, out = interrupted
    assert code == 130, stderr
    assert elapsed < 5
    assert "Traceback" not in stderr
    manifest = json.loads((out / "manifest.json").read_text(encoding="utf-8"))
    assert manifest["status"] == "aborted"
    assert manifest["reason"] in (
        "interrupted by the operator (Ctrl-C)",
        "interrupted by the operator (SIGTERM)",
    )
    events = read_events(out / "trials" / "000" / "events.jsonl")
    assert events[-1]["event"] == "trial_end"  # the trial's finally ran: the valves were vented


@pytest.mark.realtime
@pytest.mark.subprocess
@pytest.mark.slow
def test_sigint_interrupted_trial_recorded_aborted(interrupted, tmp_path, sglab):
    # Regression: the interrupted trial's trial_end used to say "completed".
    _, _, _, _, out = interrupted
    end = read_events(out / "trials" / "000" / "events.jsonl")[-1]
    assert end["event"] == "trial_end"
    assert end["status"] == "aborted", end
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    proc = sglab("report", copy, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    # the report shows it aborted, but leaves it out of summary.csv: --resume redoes it
    from softgrip_lab.report.view import load_view

    rows = load_view(copy).summary
    assert rows["trial"].iloc[0] == 0 and rows["status"].iloc[0] == "aborted", rows
    assert "0" not in [r["trial"] for r in read_csv(copy / "summary.csv")]


@pytest.mark.realtime
@pytest.mark.subprocess
@pytest.mark.slow
def test_realtime_prompt_keeps_run_dir_last_on_stdout(tmp_path, run_sglab, realtime_rig):
    path = write_protocol(
        tmp_path / "ask.yaml",
        (
            "name: ask\nsteps:\n  - kind: prompt\n    message: Ready?\n"
            "  - kind: wait\n    duration_s: 0.3\n"
        ),
    )
    out = tmp_path / "run"
    # --no-report: the reports' lines before the run directory are test_run_writes_the_reports'
    proc = run_sglab(
        "run", path, "--rig", realtime_rig, "--out", out, "--no-report", cwd=tmp_path, input="\n"
    )
    assert proc.returncode == 0, proc.stderr
    assert Path(last_line(proc.stdout)).resolve() == out.resolve(), proc.stdout


@pytest.mark.slow
def test_run_writes_the_reports_unless_told_not_to(tmp_path, sglab, repo):
    """sglab run ends with stats.csv, fits.csv, figures/ and report.pdf; --no-report skips them."""
    light = str(repo / "protocols" / "light_touch.yaml")
    with_report = sglab("run", light, "--out", str(tmp_path / "a"), cwd=tmp_path)
    assert with_report.returncode == 0, with_report.stderr
    assert Path(last_line(with_report.stdout)).resolve() == (tmp_path / "a").resolve()
    made = {p.name for p in (tmp_path / "a").iterdir()}
    assert {"stats.csv", "fits.csv", "report.pdf", "figures"} <= made
    assert (tmp_path / "a" / "report.pdf").read_bytes().startswith(b"%PDF")
    manifest = json.loads((tmp_path / "a" / "manifest.json").read_text())
    assert manifest["fingers"] == {"F1": {"e_tr_deg": 3.88}, "F2": {"e_tr_deg": 4.71}}
    bare = sglab("run", light, "--out", str(tmp_path / "b"), "--no-report", cwd=tmp_path)
    assert bare.returncode == 0
    assert not {"stats.csv", "fits.csv", "report.pdf"} & {
        p.name for p in (tmp_path / "b").iterdir()
    }
