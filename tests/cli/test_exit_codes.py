"""Every command ends with the exit code of its error's class, in one place (``cli/main.py``).

A table: each command, made to meet each kind of error where it first reaches into the library,
must exit with that class's code (README, "Exit codes"): invalid input 2, a trial or a device
failed 1, vent failed 3, interrupted 130. In-process, with click's CliRunner.
"""

from __future__ import annotations

import re
import signal
from collections.abc import Iterator
from pathlib import Path

import pytest
from click.testing import CliRunner

from softgrip_lab.cli import cli
from softgrip_lab.cli.main import EXIT_CODES
from softgrip_lab.core.errors import (
    ConfigError,
    DeviceError,
    DiskFull,
    LimitExceeded,
    Problem,
    RunInterrupted,
    SglabError,
    TrialFailed,
    ValidationFailed,
    VentFailed,
)

ROOT = Path(__file__).resolve().parents[2]
PROTOCOL = ROOT / "protocols" / "light_touch.yaml"
SIM_RIG = ROOT / "protocols" / "rigs" / "sim.yaml"
LOAD_RIG = "softgrip_lab.rig.rigfile.load_rig"

# command line (RUN_DIR stands for an existing folder) -> where it first calls the library
COMMANDS: dict[str, tuple[list[str], str]] = {
    "run": (["run", str(PROTOCOL), "--out", "RUN_DIR/run", "-q", "--no-report"], LOAD_RIG),
    "run --resume": (["run", "--resume", "RUN_DIR", "-q"], "softgrip_lab.run.resume.plan_resume"),
    "plan": (["plan", str(PROTOCOL)], LOAD_RIG),
    "report": (["report", "RUN_DIR"], "softgrip_lab.report.rebuild.rebuild_reports"),
    "identify": (["identify", "RUN_DIR"], "softgrip_lab.report.identification.identify_run"),
    "design": (["design", "--out", "RUN_DIR/design"], LOAD_RIG),
    "devices check": (["devices", "check", "--rig", str(SIM_RIG)], LOAD_RIG),
    "vision measure": (["vision", "measure", "RUN_DIR/v.avi"], LOAD_RIG),
    "vision snapshot": (["vision", "snapshot", "--rig", str(SIM_RIG)], LOAD_RIG),
    "steps": (["steps"], "softgrip_lab.cli.steps.print_steps"),
    "twin fit": (
        ["twin", "fit", "RUN_DIR", "--params", "sim.plate_friction"],
        "softgrip_lab.fit.session.fit_runs",
    ),
    "schema": (["schema"], "softgrip_lab.protocol.json_schema.protocol_json_schema"),
}

ERRORS: dict[str, tuple[BaseException, int]] = {
    "validation": (ValidationFailed([Problem("p.yaml", 3, 8, "K_t = 0.31: unstable")]), 2),
    "config": (ConfigError("--out /x: exists and is not a folder"), 2),
    "sglab": (SglabError("step plug-in 'x' failed to load"), 2),
    "trial": (TrialFailed("wait_for_contact: no contact within timeout_s = 1 s"), 1),
    "limit": (LimitExceeded("duty 120 % exceeds the limit of 100 %"), 1),
    "device": (DeviceError("devices.valves (serial): no reply"), 1),
    "disk": (DiskFull("no space left on device while writing samples.csv"), 1),
    "vent": (VentFailed("venting the valves failed: no reply to V"), 3),
    "interrupt": (RunInterrupted("interrupted by the operator (SIGINT)", signal="SIGINT"), 130),
}


@pytest.fixture(autouse=True)
def _signals_put_back() -> Iterator[None]:
    """``sglab run`` installs its interrupt handlers in this process: put them back after."""
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    yield
    for s, handler in saved.items():
        signal.signal(s, handler)


def _invoke(args: list[str], run_dir: Path) -> tuple[int, str, str]:
    result = CliRunner().invoke(cli, [a.replace("RUN_DIR", str(run_dir)) for a in args])
    assert not isinstance(result.exception, (TypeError, NameError)), result.exception
    return result.exit_code, result.stdout, result.stderr


@pytest.mark.parametrize("kind", list(ERRORS))
@pytest.mark.parametrize("name", list(COMMANDS))
def test_each_command_exits_with_the_code_of_its_error(
    name: str, kind: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    args, target = COMMANDS[name]
    error, expected = ERRORS[kind]

    def fail(*_args: object, **_kwargs: object) -> None:
        raise error

    monkeypatch.setattr(target, fail)
    code, _, stderr = _invoke(args, tmp_path)
    assert code == expected, stderr
    assert "Traceback" not in stderr and "internal error" not in stderr
    assert str(error).splitlines()[0] in stderr


@pytest.mark.parametrize("name", list(COMMANDS))
def test_a_bug_is_one_line_with_a_crash_log_and_exit_1(
    name: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    args, target = COMMANDS[name]

    def broken(*_args: object, **_kwargs: object) -> None:
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(target, broken)
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr("tempfile.tempdir", None)  # re-read TMPDIR
    code, _, stderr = _invoke(args, tmp_path)
    assert code == 1
    assert stderr.startswith("sglab: internal error: ZeroDivisionError: a bug (a bug in sglab")


@pytest.mark.parametrize(
    ("args", "expected", "says"),
    [
        (["run"], 2, "sglab: sglab run: give a PROTOCOL file, or --resume RUN_DIR"),
        (["run", str(PROTOCOL), "--retry-failed"], 2, "--retry-failed redoes the failed trials"),
        (["run", str(PROTOCOL), "--set", "nope=1", "--out", "RUN_DIR/r"], 2, "nope"),
        (["run", "--resume", "RUN_DIR", "--seed", "0"], 2, "drop --seed"),
        (["run", "RUN_DIR/missing.yaml"], 2, "missing.yaml"),
        (["plan", "RUN_DIR/missing.yaml"], 2, "missing.yaml"),
        (["validate", "RUN_DIR/missing.yaml"], 2, "missing.yaml"),
        (["design", "--out", str(PROTOCOL)], 2, "is a file"),
        (["design", "--rig", "RUN_DIR/missing.yaml"], 2, "missing.yaml"),
        (
            ["vision", "measure", "RUN_DIR/v.avi", "--rig", "RUN_DIR/missing.yaml"],
            2,
            "missing.yaml",
        ),
        (
            ["vision", "snapshot", "--rig", str(SIM_RIG), "--out", "RUN_DIR/s.png"],
            2,
            "not a camera",
        ),
        (["report", "RUN_DIR/none"], 2, "does not exist"),
        (["run", "--workers", "0", str(PROTOCOL)], 2, "--workers"),
    ],
)
def test_real_invalid_input_exits_2(
    args: list[str], expected: int, says: str, tmp_path: Path
) -> None:
    code, stdout, stderr = _invoke(args, tmp_path)
    assert code == expected, stderr
    assert says in stdout + stderr  # validate's located problems go to stdout
    assert "Traceback" not in stderr


def test_an_interrupted_run_prints_its_directory_last(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def interrupted(*_args: object, **_kwargs: object) -> None:
        raise RunInterrupted("interrupted by the operator (SIGTERM)", tmp_path, "SIGTERM")

    monkeypatch.setattr("softgrip_lab.cli.run.run_command", interrupted)
    code, stdout, stderr = _invoke(["run", str(PROTOCOL)], tmp_path)
    assert code == 130
    assert stdout.splitlines()[-1] == str(tmp_path)
    assert stderr == ("sglab: run aborted: interrupted by the operator (SIGTERM); valves vented\n")


def _codes(text: str) -> dict[int, str]:
    rows = re.finditer(r"^\|? *`?(\d+)`? *[|] *(.+?) *\|?$", text, re.MULTILINE)
    return {int(m[1]): m[2] for m in rows}


def test_the_exit_codes_are_documented_once_and_the_same_in_help_and_readme() -> None:
    result = CliRunner().invoke(cli, ["--help"])
    assert result.exit_code == 0
    epilog = {int(m[1]): m[2] for m in re.finditer(r"^  (\d+) +(.+)$", EXIT_CODES, re.MULTILINE)}
    assert set(epilog) == {0, 1, 2, 3, 130}
    for code, meaning in epilog.items():
        line = rf"^ *{code} +{re.escape(meaning)}$"
        assert re.search(line, result.output, re.MULTILINE), result.output
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme.split("## Exit codes", 1)[1].split("\n## ", 1)[0]
    assert _codes(section) == epilog
    for cls, code in (
        (SglabError, 2),
        (ValidationFailed, 2),
        (ConfigError, 2),
        (TrialFailed, 1),
        (DeviceError, 1),
        (DiskFull, 1),
        (VentFailed, 3),
        (RunInterrupted, 130),
    ):
        assert cls.exit_code == code, cls
