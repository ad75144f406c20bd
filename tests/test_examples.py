"""The examples work as documented: the notebook script, and the step plug-in once installed."""

from __future__ import annotations

import csv
import importlib.util
import json
import math
import os
import re
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
PLUGIN = EXAMPLES / "step_plugin"
SETTLE_DEMO = PLUGIN / "settle_demo.yaml"


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def last_line(text: str) -> str:
    lines = [line for line in text.splitlines() if line.strip()]
    assert lines, f"no output at all: {text!r}"
    return lines[-1]


@pytest.mark.subprocess
@pytest.mark.slow
def test_notebook_example_writes_the_figure(tmp_path):
    pytest.importorskip("matplotlib", reason="examples/notebook_pullout.py plots with matplotlib")
    out = tmp_path / "nb"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.run(
        [sys.executable, str(EXAMPLES / "notebook_pullout.py"), str(out)],
        cwd=tmp_path,
        env=env,
        check=False,
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    png = out / "pullout_trial.png"
    data = png.read_bytes()
    assert data.startswith(b"\x89PNG\r\n\x1a\n")
    assert len(data) > 1024
    for run in ("mu0", "mu5"):
        manifest = json.loads((out / run / "manifest.json").read_text(encoding="utf-8"))
        assert manifest["status"] == "completed", run
    assert "completed" in proc.stdout and "peak_pullout_N" in proc.stdout


# ----------------------------------------------------------------------------- the plug-in


def _pip_install(source: Path, target: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--no-deps",
            "--disable-pip-version-check",
            "--no-input",
            *extra,
            "--target",
            str(target),
            str(source),
        ],
        check=False,
        stdin=subprocess.DEVNULL,
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.fixture(scope="module")
def plugin_path(tmp_path_factory) -> Path:
    """The plug-in pip-installed into a folder of its own (used via PYTHONPATH)."""
    base = tmp_path_factory.mktemp("plugin")
    source = base / "step_plugin"  # a copy: pip builds in the source tree (build/, egg-info)
    shutil.copytree(PLUGIN, source, ignore=shutil.ignore_patterns("build", "*.egg-info"))
    target = base / "site"
    proc = _pip_install(source, target, "--no-build-isolation")
    if proc.returncode != 0:
        # --no-build-isolation builds with this interpreter's setuptools/wheel; without them
        # (an environment lacking the [dev] extra) let pip fetch the build backend instead.
        warnings.warn(
            "pip install --no-build-isolation of examples/step_plugin failed; retried with build "
            "isolation: " + (proc.stderr.strip().splitlines() or ["?"])[-1],
            stacklevel=1,
        )
        retry = _pip_install(source, target)
        if retry.returncode != 0:
            pytest.fail(
                "cannot pip install examples/step_plugin:\n"
                f"--no-build-isolation: {proc.stderr}\nisolated: {retry.stderr}"
            )
    assert (target / "sglab_settle" / "__init__.py").is_file()
    assert list(target.glob("sglab_settle-*.dist-info/entry_points.txt"))
    return target


def _with_path(path: Path) -> dict[str, str | None]:
    old = os.environ.get("PYTHONPATH")
    return {"PYTHONPATH": str(path) + (os.pathsep + old if old else ""), "COLUMNS": "250"}


@pytest.mark.subprocess
def test_plugin_step_is_listed(plugin_path, tmp_path, run_sglab):
    proc = run_sglab("steps", cwd=tmp_path, env=_with_path(plugin_path))
    assert proc.returncode == 0, proc.stderr
    assert re.search(r"(?<!\w)settle(?!\w)", proc.stdout), proc.stdout
    for field in ("tolerance_deg", "hold_s"):
        assert field in proc.stdout, field


@pytest.mark.subprocess
@pytest.mark.slow
def test_plugin_step_runs(plugin_path, tmp_path, run_sglab):
    env = _with_path(plugin_path)
    proc = run_sglab("validate", SETTLE_DEMO, cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out = tmp_path / "run"
    proc = run_sglab("run", SETTLE_DEMO, "--out", out, cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr
    assert Path(last_line(proc.stdout)).resolve() == out.resolve()
    rows = read_csv(out / "summary.csv")
    assert len(rows) == 1 and rows[0]["status"] == "completed", rows
    force = float(rows[0]["settled_force_N"])
    assert math.isfinite(force) and force > 0
    events = [
        json.loads(ln)
        for ln in (out / "trials" / "000" / "events.jsonl").read_text(encoding="utf-8").splitlines()
    ]
    names = [e["event"] for e in events]
    assert "settled" in names
    assert names.index("contact") < names.index("settled") < names.index("trial_end")


@pytest.mark.subprocess
def test_plugin_step_unknown_without_the_plugin(tmp_path, run_sglab):
    if importlib.util.find_spec("sglab_settle") is not None:
        pytest.skip("the settle plug-in is installed in this environment")
    proc = run_sglab("validate", SETTLE_DEMO, cwd=tmp_path)
    assert proc.returncode == 2
    text = SETTLE_DEMO.read_text(encoding="utf-8")
    at = text.index("kind: settle") + len("kind: ")
    line = text.count("\n", 0, at) + 1
    col = at - (text.rfind("\n", 0, at) + 1) + 1
    located = [
        ln for ln in proc.stdout.splitlines() if ln.startswith(f"{SETTLE_DEMO}:{line}:{col}: ")
    ]
    assert located and "unknown step kind 'settle'" in located[0], proc.stdout
    assert "Traceback" not in proc.stderr


def test_readme_quotes_the_real_validate_output(sglab, repo):
    """The README's validation example is the command's actual output, line for line."""
    readme = (repo / "README.md").read_text(encoding="utf-8")
    block = readme.split("$ sglab validate examples/broken_protocol.yaml\n", 1)[1].split("```", 1)[
        0
    ]
    result = sglab("validate", "examples/broken_protocol.yaml", cwd=repo)
    assert result.returncode == 2
    assert result.stdout == block
