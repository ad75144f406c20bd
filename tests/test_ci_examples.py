"""examples/ci/: the GitHub Actions workflow and the .gitlab-ci.yml install softgrip-lab and run
``sglab check protocols/ --junit report.xml``; that very command passes on a lab's protocols
folder (the example protocols, with a rig folder beside them) and writes the JUnit file."""

from __future__ import annotations

import shlex
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from softgrip_lab.cli import cli
from softgrip_lab.testing.junit_schema import junit_10_problems

ROOT = Path(__file__).resolve().parents[1]
CI = ROOT / "examples" / "ci"
COMMAND = "sglab check protocols/ --junit report.xml"


def _github_steps() -> list[dict[str, object]]:
    workflow = yaml.safe_load((CI / "github-actions.yml").read_text(encoding="utf-8"))
    (job,) = workflow["jobs"].values()
    return list(job["steps"])


def test_the_github_workflow_installs_and_checks() -> None:
    runs = [str(s["run"]) for s in _github_steps() if "run" in s]
    assert runs == ['python -m pip install "$SOFTGRIP_LAB"', COMMAND]
    upload = next(s for s in _github_steps() if str(s.get("uses", "")).startswith("actions/upl"))
    assert upload["if"] == "always()" and upload["with"]["path"] == "report.xml"  # type: ignore[index]


def test_the_gitlab_job_installs_checks_and_reports_junit() -> None:
    config = yaml.safe_load((CI / ".gitlab-ci.yml").read_text(encoding="utf-8"))
    job = config["sglab-check"]
    assert job["script"] == ['python -m pip install "$SOFTGRIP_LAB"', COMMAND]
    assert job["artifacts"]["when"] == "always"
    assert job["artifacts"]["reports"]["junit"] == "report.xml"
    assert job["variables"]["SOFTGRIP_LAB"] == "softgrip-lab"


@pytest.mark.slow  # every example protocol, run on the twin
def test_the_ci_command_passes_on_a_protocols_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    shutil.copytree(ROOT / "examples" / "protocols", tmp_path / "protocols")
    shutil.copytree(ROOT / "protocols" / "rigs", tmp_path / "protocols" / "rigs")
    monkeypatch.chdir(tmp_path)
    args = shlex.split(COMMAND)
    assert args[0] == "sglab"
    result = CliRunner().invoke(cli, args[1:])
    assert result.exit_code == 0, result.output
    folder = tmp_path / "protocols"
    protocols = [
        p for p in folder.rglob("*.y*ml") if "rigs" not in p.relative_to(folder).parts[:-1]
    ]
    assert protocols
    assert len(result.stdout.splitlines()) == len(protocols)
    root = ET.parse(tmp_path / "report.xml").getroot()
    assert junit_10_problems(root) == []
    suite = root.find("testsuite")
    assert suite is not None and suite.get("tests") == str(len(protocols))
    assert suite.get("failures") == "0" and suite.get("errors") == "0"
