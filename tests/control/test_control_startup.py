"""`sglab validate` and `sglab steps` start quickly: their import path leaves python-control,
scipy, matplotlib, pandas and OpenCV alone (bench/startup.py times it; this checks what is
imported)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ["control", "scipy", "matplotlib", "pandas", "cv2"]
UNSTABLE = "name: greedy\ncontroller:\n  K_t: 0.31\nsteps:\n  - kind: wait\n    duration_s: 1\n"


def _imported_by(*args: str) -> tuple[int, str, list[str]]:
    """Run ``sglab ARGS`` in-process in a fresh interpreter: exit code, output, heavy modules."""
    code = (
        "import json, sys\n"
        "from click.testing import CliRunner\n"
        "from softgrip_lab.cli import cli\n"
        f"r = CliRunner().invoke(cli, {list(args)!r})\n"
        f"heavy = sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r}))\n"
        "print(json.dumps([r.exit_code, r.output, heavy]))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=ROOT,
        check=True,
        text=True,
        capture_output=True,
        timeout=120,
    )
    code_, output, heavy = json.loads(out.stdout.splitlines()[-1])
    return code_, output, heavy


@pytest.mark.parametrize(
    "protocol", ["protocols/pullout_sweep.yaml", "protocols/pullout_robustness.yaml"]
)
@pytest.mark.subprocess
def test_validate_imports_no_control_scipy_matplotlib_pandas_or_opencv(protocol: str) -> None:
    code, output, heavy = _imported_by("validate", protocol)
    assert code == 0, output
    assert heavy == []


@pytest.mark.subprocess
def test_the_design_gate_still_runs_in_validate_without_them(tmp_path: Path) -> None:
    path = tmp_path / "greedy.yaml"
    path.write_text(UNSTABLE)
    code, output, heavy = _imported_by(
        "validate", str(path), "--rig", str(ROOT / "protocols" / "rigs" / "sim.yaml")
    )
    assert code == 2
    assert f"{path}:3:8: F2 tracking loop (D_t, K_t = 0.31): unstable" in output
    assert heavy == []


@pytest.mark.subprocess
def test_steps_imports_none_of_them() -> None:
    code, output, heavy = _imported_by("steps")
    assert code == 0 and "wait_for_contact" in output
    assert heavy == []


@pytest.mark.subprocess
def test_a_camera_driver_without_opencv_gives_the_install_hint() -> None:
    """The drivers import OpenCV when built: without it, the hint, not an ImportError."""
    code = (
        "import sys\n"
        "sys.modules['cv2'] = None\n"  # ``import cv2`` now raises ImportError
        "from softgrip_lab.devices.driver_registry import drivers\n"
        "from softgrip_lab.core.errors import ConfigError\n"
        "try:\n"
        "    drivers()[('bending', 'camera')]("
        "{'driver': 'camera', 'camera': {'source': 0}}, None)\n"
        "except ConfigError as exc:\n"
        "    print(exc)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, text=True, capture_output=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == (
        "devices.bending: the camera drivers need OpenCV: pip install 'softgrip-lab[lab]'"
    )
