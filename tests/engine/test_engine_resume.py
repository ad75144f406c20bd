"""``sglab run --resume``: an interrupted or killed sweep continues from its unfinished trials and
ends with the data an uninterrupted run would have written; a changed protocol or rig is refused."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from softgrip_lab.engine.resume import plan_resume, resume_run
from softgrip_lab.engine.rigfile import RigFile
from softgrip_lab.engine.runner import RunOptions, run_loaded
from softgrip_lab.errors import ConfigError, RunInterrupted
from softgrip_lab.protocol.loader import TrialPoint, load_protocol

SWEEP = """\
name: resumable
parameters: {mu: 0}
sweep:
  grid: {mu: [0, 2, 4]}
  repeats: 2
object: {radius_mm: 20, x_mm: 0, y_mm: 150}
steps:
  - {kind: ramp, finger: F1, slope_deg_s: 20}
  - {kind: wait_for_contact, finger: F1, timeout_s: 20, then_mu: "${mu}"}
  - {kind: wait, id: hold, duration_s: 3}
measures:
  grip_N: {signal: F_N, reduce: mean, from: {step: hold}}
"""


class InterruptAt:
    """Ctrl-C (KeyboardInterrupt) in the middle of trial ``index``."""

    def __init__(self, index: int) -> None:
        self.index = index

    def trial_started(self, tp: TrialPoint) -> None:
        """Nothing."""

    def step_started(self, tp: TrialPoint, label: str, t_s: float) -> None:
        """Interrupt when the trial's hold starts."""
        if tp.index == self.index and label.startswith("wait (hold)"):
            raise KeyboardInterrupt

    def trial_finished(self, tp: TrialPoint, outcome, done: int) -> None:
        """Nothing."""


@pytest.fixture
def protocol(tmp_path) -> Path:
    path = tmp_path / "resumable.yaml"
    path.write_text(SWEEP)
    return path


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("whole")
    (folder / "resumable.yaml").write_text(SWEEP)
    out = folder / "run"
    run_loaded(load_protocol(folder / "resumable.yaml"), RigFile(), "<built-in sim>", out, seed=3)
    return out


def _interrupted(protocol: Path, out: Path, at: int) -> None:
    with pytest.raises(RunInterrupted):
        run_loaded(load_protocol(protocol), RigFile(), "<built-in sim>", out,
                   options=RunOptions(seed=3, observer=InterruptAt(at)))


def test_resume_after_ctrl_c_redoes_the_cut_trial_and_matches_a_whole_run(
        run_files, protocol, tmp_path, uninterrupted) -> None:
    out = tmp_path / "run"
    _interrupted(protocol, out, at=2)
    assert json.loads((out / "manifest.json").read_text())["status"] == "aborted"
    plan = plan_resume(out)
    assert [tp.index for tp in plan.todo] == [2, 3, 4, 5]
    run = resume_run(plan, RunOptions())
    assert run.status == "completed"
    assert run_files(out) == run_files(uninterrupted)
    # the cut trial's partial data is kept aside, not deleted
    assert (out / "interrupted" / "002-1" / "samples.csv").is_file()
    resumed = run.manifest["resumed"]
    assert resumed[0]["previous_status"] == "aborted" and resumed[0]["trials_left"] == 4
    assert resumed[0]["set_aside"] == ["interrupted/002-1"]


def test_resume_with_workers_matches_too(run_files, protocol, tmp_path, uninterrupted) -> None:
    out = tmp_path / "run"
    _interrupted(protocol, out, at=1)
    run = resume_run(plan_resume(out), RunOptions(workers=2))
    assert run.status == "completed" and run_files(out) == run_files(uninterrupted)


def test_a_changed_protocol_is_refused(protocol, tmp_path) -> None:
    out = tmp_path / "run"
    _interrupted(protocol, out, at=1)
    protocol.write_text(SWEEP.replace("duration_s: 3", "duration_s: 4"))
    with pytest.raises(ConfigError, match=r"the protocol .*resumable.yaml changed since the run"):
        plan_resume(out)


def test_a_changed_rig_is_refused(protocol, tmp_path) -> None:
    rig_path = tmp_path / "rig.yaml"
    rig_path.write_text("name: sim\n")
    out = tmp_path / "run"
    with pytest.raises(RunInterrupted):
        run_loaded(load_protocol(protocol), RigFile(), str(rig_path), out,
                   options=RunOptions(observer=InterruptAt(1)))
    rig_path.write_text("name: sim\nlimits: {max_force_N: 4}\n")
    with pytest.raises(ConfigError, match=r"the rig .*rig.yaml changed since the run started"):
        plan_resume(out)


def test_a_finished_run_has_nothing_to_resume(uninterrupted) -> None:
    with pytest.raises(ConfigError, match="nothing to resume: all 6 trials have ended"):
        plan_resume(uninterrupted)


def test_not_a_run_directory(tmp_path) -> None:
    with pytest.raises(ConfigError, match="not a run directory"):
        plan_resume(tmp_path)


@pytest.mark.skipif(sys.platform == "win32", reason="needs SIGKILL")
def test_resume_after_kill_9(run_files, protocol, tmp_path, uninterrupted, sglab_argv,
                             run_sglab) -> None:
    out = tmp_path / "run"
    proc = subprocess.Popen([*sglab_argv, "run", str(protocol), "--out", str(out), "--seed", "3",
                             "--no-report", "-q"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:  # kill it once two trials are in the summary
        summary = out / "summary.csv"
        if summary.is_file() and summary.read_text().count("\n") >= 3:
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert json.loads((out / "manifest.json").read_text())["status"] == "running"
    done = run_sglab("run", "--resume", out, "--no-report", "-q", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert run_files(out) == run_files(uninterrupted)


def test_cli_refuses_options_that_the_manifest_decides(uninterrupted, run_sglab, tmp_path) -> None:
    proc = run_sglab("run", "--resume", uninterrupted, "--seed", "4", cwd=tmp_path)
    assert proc.returncode == 2
    assert "--seed" in proc.stderr and "Traceback" not in proc.stderr


def test_a_run_from_before_the_lock_that_is_still_running_is_not_resumed(protocol,
                                                                          tmp_path) -> None:
    out = tmp_path / "run"
    _interrupted(protocol, out, at=1)
    (out / ".sglab.lock").unlink()  # older runs had no lock: the manifest's pid decides
    manifest = json.loads((out / "manifest.json").read_text())
    with subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"]) as other:
        try:  # as if that process were still writing this run
            manifest.update(status="running", pid=other.pid)
            (out / "manifest.json").write_text(json.dumps(manifest))
            with pytest.raises(ConfigError, match=f"the run is still running \\(pid {other.pid}\\)"):
                plan_resume(out)
        finally:
            other.kill()
    other.wait()
    assert [tp.index for tp in plan_resume(out).todo] == [1, 2, 3, 4, 5]  # its owner is gone
