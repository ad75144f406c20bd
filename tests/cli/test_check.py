"""``sglab check``: validate, run on the twin with the ``expect:`` checks, one line per protocol,
JUnit XML, exit codes. In-process, with click's CliRunner."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from click.testing import CliRunner, Result

from softgrip_lab.cli import cli
from softgrip_lab.testing.junit_schema import junit_10_problems
from softgrip_lab.testing.protocols import PINCH, grasp_protocol

ROOT = Path(__file__).resolve().parents[2]
LAB_RIG = ROOT / "protocols" / "rigs" / "lab.example.yaml"
SIM_RIG = ROOT / "protocols" / "rigs" / "sim.yaml"

BEND = "bend_deg: {signal: F1_y_deg, reduce: last}"
HOLD = "{kind: wait, id: hold, duration_s: 1}"


def _protocol(name: str, expect: str = "{min: 0, max: 120}", **kw: object) -> str:
    text = grasp_protocol(name, obj=PINCH, then=[HOLD], measures=[BEND], **kw)  # type: ignore[arg-type]
    return text + f"expect:\n  bend_deg: {expect}\n"


PROTOCOLS = {
    "ok": _protocol("ok"),
    "invalid": _protocol("invalid").replace("  bend_deg: {min", "  bend_dg: {min"),
    "failed": _protocol("failed", timeout_s=0.5),  # no contact within 0.5 s
    "expectation failed": _protocol("expect", expect="{max: -1}"),
}


def _write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def _check(*args: str | Path) -> Result:
    return CliRunner().invoke(cli, ["check", *map(str, args)])


@pytest.fixture(scope="module")
def four(tmp_path_factory: pytest.TempPathFactory) -> tuple[Result, dict[str, Path], Path]:
    """One check of the four kinds of protocol, with --junit and --out."""
    folder = tmp_path_factory.mktemp("four")
    paths = {
        kind: _write(folder, f"{kind.replace(' ', '_')}.yaml", text)
        for kind, text in PROTOCOLS.items()
    }
    junit = folder / "report.xml"
    result = _check(*paths.values(), "--junit", junit, "--out", folder / "runs")
    return result, paths, junit


def test_one_line_per_protocol_with_its_outcome_and_time(
    four: tuple[Result, dict[str, Path], Path],
) -> None:
    result, paths, _ = four
    lines = result.stdout.splitlines()
    assert len(lines) == 4
    for line, (kind, path) in zip(lines, paths.items(), strict=True):
        match = re.fullmatch(r"(.+?) +(\d+\.\d) s  (\S+)( \(\d+ trials?\))?", line)
        assert match is not None, line
        assert match[1] == kind and match[3] == str(path)
        assert (match[4] is None) == (kind == "invalid")  # nothing ran for an invalid protocol


def test_not_every_protocol_passed_exits_1_and_says_why(
    four: tuple[Result, dict[str, Path], Path],
) -> None:
    result, paths, _ = four
    assert result.exit_code == 1
    err = result.stderr
    assert "expect: no measure 'bend_dg'; did you mean 'bend_deg'?" in err
    assert f"{paths['invalid']}:10:3:" in err  # located
    assert "  trial 0: failed: wait_for_contact: no contact on F1 within timeout_s = 0.5 s" in err
    assert re.search(r"trial 0: bend_deg = -?\d[\d.e+-]*, expected max -1", err), err
    assert err.splitlines()[-1] == (
        "sglab: 4 protocols: 1 ok, 1 invalid, 1 failed, 1 expectation failed "
        "(not every protocol passed)"
    )


def test_the_junit_file_has_one_testcase_per_protocol(
    four: tuple[Result, dict[str, Path], Path],
) -> None:
    _, paths, junit = four
    root = ET.parse(junit).getroot()
    assert junit_10_problems(root) == []  # what Jenkins (junit-10.xsd), GitLab and GitHub read
    assert root.tag == "testsuites"
    suites = root.findall("testsuite")
    assert len(suites) == 1
    suite = suites[0]
    for element in (root, suite):
        assert {"name", "tests", "failures", "errors", "time"} <= set(element.attrib)
        assert element.get("tests") == "4"
        assert element.get("failures") == "2" and element.get("errors") == "1"
        float(element.get("time", "x"))
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d", suite.get("timestamp", ""))
    cases = suite.findall("testcase")
    assert [c.get("name") for c in cases] == [str(p) for p in paths.values()]
    for case, kind in zip(cases, paths, strict=True):
        assert case.get("classname") == "sglab.check" and float(case.get("time", "x")) >= 0
        verdicts = [e for e in case if e.tag in ("failure", "error", "skipped")]
        if kind == "ok":
            assert verdicts == []
            continue
        (verdict,) = verdicts
        assert verdict.tag == ("error" if kind == "invalid" else "failure")
        assert verdict.get("type") == kind
        text = verdict.text or ""
        assert verdict.get("message") == text.splitlines()[0]
    invalid = cases[1].find("error")
    assert invalid is not None and "did you mean 'bend_deg'?" in (invalid.text or "")


def test_the_run_directories_stay_under_out(four: tuple[Result, dict[str, Path], Path]) -> None:
    _, paths, junit = four
    runs = junit.parent / "runs"
    assert sorted(p.name for p in runs.iterdir()) == ["expect", "failed", "ok"]
    (run,) = (runs / "expect").iterdir()
    manifest = json.loads((run / "manifest.json").read_text(encoding="utf-8"))
    assert manifest["status"] == "completed"  # an expectation failed, yet the run is whole
    summary = (run / "summary.csv").read_text(encoding="utf-8").splitlines()
    assert summary[0].endswith(",reason,expect_failed") and summary[1].endswith(",bend_deg")


def test_all_ok_exits_0_and_runs_one_trial_per_point_by_default(tmp_path: Path) -> None:
    head = ["parameters: {mu: 1}", "sweep: {grid: {mu: [1, 2]}, repeats: 3}"]
    one = _write(tmp_path, "one.yaml", _protocol("one", then_mu='"${mu}"', head=head))
    every = _protocol("every", then_mu='"${mu}"', head=head) + "check: {trials: all}\n"
    result = _check(one, _write(tmp_path, "every.yaml", every), "--out", tmp_path / "runs")
    assert result.exit_code == 0, result.output
    assert [line.split("  ")[-1] for line in result.stdout.splitlines()] == [
        f"{one} (2 trials)",
        f"{tmp_path / 'every.yaml'} (6 trials)",
    ]
    assert result.stderr.splitlines()[-1] == "2 protocols: 2 ok"
    (run,) = (tmp_path / "runs" / "one").iterdir()
    rows = (run / "summary.csv").read_text(encoding="utf-8").splitlines()[1:]
    assert [r.split(",")[:3] for r in rows] == [["0", "0", "1"], ["1", "0", "2"]]


def test_a_folder_is_searched_for_protocols_and_rigs_folders_are_skipped(tmp_path: Path) -> None:
    _write(tmp_path, "lab/a.yaml", PROTOCOLS["ok"])
    _write(tmp_path, "lab/deeper/b.yml", PROTOCOLS["ok"].replace("name: ok", "name: b"))
    _write(tmp_path, "lab/rigs/sim.yaml", SIM_RIG.read_text(encoding="utf-8"))
    _write(tmp_path, "lab/notes.txt", "not a protocol")
    result = _check(tmp_path / "lab")
    assert result.exit_code == 0, result.output
    assert [line.split("  ")[-1].split(" (")[0] for line in result.stdout.splitlines()] == [
        str(tmp_path / "lab" / "a.yaml"),
        str(tmp_path / "lab" / "deeper" / "b.yml"),
    ]


def test_a_hardware_rig_is_checked_on_its_twin(tmp_path: Path) -> None:
    path = _write(tmp_path, "ok.yaml", PROTOCOLS["ok"])
    result = _check(path, "--rig", LAB_RIG, "--out", tmp_path / "runs")
    assert result.exit_code == 0, result.output
    (run,) = (tmp_path / "runs" / "ok").iterdir()
    rig = json.loads((run / "manifest.json").read_text(encoding="utf-8"))["rig"]
    assert rig["name"] == "lab" and rig["clock"] == "simulated"
    assert set(rig["devices"].values()) <= {"sim", "stub"}


@pytest.mark.parametrize("make", ["missing", "empty folder"])
def test_a_path_without_protocols_exits_2_before_anything_runs(tmp_path: Path, make: str) -> None:
    target = tmp_path / "nothing"
    if make == "empty folder":
        target.mkdir()
    junit = tmp_path / "report.xml"
    result = _check(target, "--junit", junit)
    assert result.exit_code == 2 and result.stdout == ""
    assert str(target) in result.stderr and not junit.exists()
