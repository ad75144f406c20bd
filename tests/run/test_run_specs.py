"""The run resolves each trial into its spec before handing it out: a trial that cannot be
resolved fails on its own and the sweep goes on; hooks act in this process only."""

from __future__ import annotations

from pathlib import Path

import pytest

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.protocol.loader import TrialPoint, load_protocol_text
from softgrip_lab.rig.assembly import RigHooks
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.run import runner
from softgrip_lab.run.runner import RunOptions, run_loaded
from softgrip_lab.testing.protocols import f1_grasp_sweep
from softgrip_lab.trial.spec import TrialResolver, TrialSpec


class _RefusesTrial1(TrialResolver):
    """A resolver for which trial 1's draws make an invalid rig."""

    def __call__(self, tp: TrialPoint) -> TrialSpec:
        if tp.index == 1:
            raise ConfigError("vary: the drawn values {} make an invalid rig: no")
        return super().__call__(tp)


def test_a_trial_that_cannot_be_resolved_fails_and_the_sweep_goes_on(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    monkeypatch.setattr(runner, "TrialResolver", _RefusesTrial1)
    loaded = load_protocol_text(f1_grasp_sweep("unresolved", hold_s=0.3))
    run = run_loaded(loaded, RigFile(), "<rig>", tmp_path / "run", seed=0)
    assert list(run.summary["status"]) == ["completed", "failed", "completed"]
    assert run.summary["reason"][1] == (
        "worker error: ConfigError: vary: the drawn values {} make an invalid rig: no"
    )
    assert run.summary["grip_N"].isna().tolist() == [False, True, False]
    assert not (run.dir / "trials" / "001").exists()  # it never started


def test_hooks_refuse_worker_processes(tmp_path: Path) -> None:
    loaded = load_protocol_text(f1_grasp_sweep("hooked", hold_s=0.3))
    options = RunOptions(workers=2, hooks=RigHooks(world=(lambda world: None,)))
    with pytest.raises(ConfigError, match="act in this process"):
        run_loaded(loaded, RigFile(), "<rig>", tmp_path / "run", options=options)
    assert not (tmp_path / "run").exists()
