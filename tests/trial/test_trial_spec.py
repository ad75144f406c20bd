"""The trial spec: each trial resolved once, the protocol validated once per sweep point and
never again downstream (executors, tick loop, measures), and the spec picklable."""

from __future__ import annotations

import pickle
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from softgrip_lab.protocol.loader import LoadedProtocol, load_protocol_text
from softgrip_lab.protocol.models import protocol_model
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.run.execute import TrialJob, execute_trial
from softgrip_lab.run.runner import run_loaded
from softgrip_lab.testing.protocols import f1_grasp_sweep
from softgrip_lab.trial.spec import TrialResolver, resolve_trial, trial_seed

MU = (0, 2)
REPEATS = 2
VARY = """vary:
  samples: 2
  parameters:
    sim.force_noise_N: {dist: uniform, low: 0.5, high: 2, apply: scale}
    object.x_mm: {dist: normal, mean: 0, sd: 1, low: -2, high: 2, apply: add}
"""


class Validations:
    """Counts the validations of the whole protocol model (a spy on its ``model_validate``)."""

    def __init__(self) -> None:
        self.count = 0

    def reset(self) -> int:
        """The count so far; counting starts again from zero."""
        count, self.count = self.count, 0
        return count


@pytest.fixture
def validations(monkeypatch: pytest.MonkeyPatch) -> Iterator[Validations]:
    spy = Validations()
    model = protocol_model()
    validate = model.model_validate.__func__  # type: ignore[attr-defined]

    def counted(cls: type, *args: Any, **kwargs: Any) -> Any:
        spy.count += 1
        return validate(cls, *args, **kwargs)

    monkeypatch.setattr(model, "model_validate", classmethod(counted))
    yield spy


def _loaded(vary: bool = False) -> LoadedProtocol:
    text = f1_grasp_sweep("spec", mu=MU, repeats=REPEATS, hold_s=0.3)
    return load_protocol_text(text + (VARY if vary else ""))


def test_the_spy_counts_a_resolution(validations: Validations) -> None:
    """The counter sees what the loader does: one validation per resolution."""
    loaded = _loaded()
    validations.reset()
    loaded.resolve({"mu": 2})
    assert validations.reset() == 1


def test_a_run_validates_the_protocol_once_per_sweep_point(
    validations: Validations, tmp_path: Path
) -> None:
    loaded = _loaded(vary=True)
    validations.reset()
    run = run_loaded(loaded, RigFile(), "<rig>", tmp_path / "run", seed=3)
    assert run.status == "completed", run.manifest["reason"]
    assert len(run.summary) == len(MU) * 2 * REPEATS  # points x samples x repeats
    # every trial of a point shares its resolution: never more than one per trial
    assert validations.reset() == len(MU)


def test_executing_a_resolved_trial_validates_nothing(
    validations: Validations, tmp_path: Path
) -> None:
    loaded = _loaded(vary=True)
    tp = list(loaded.trials(5))[-1]
    spec = resolve_trial(loaded, RigFile(), tp, 5)
    validations.reset()
    result = execute_trial(TrialJob(spec, str(tmp_path)))
    assert result.outcome.status == "completed", result.outcome.reason
    assert validations.reset() == 0


def test_the_resolver_validates_each_point_once_over_its_trials(
    validations: Validations,
) -> None:
    loaded = _loaded(vary=True)
    resolve = TrialResolver(loaded, RigFile(), 0)
    validations.reset()
    specs = [resolve(tp) for tp in loaded.trials(0)]
    assert len(specs) == loaded.n_trials == 8
    assert validations.reset() == len(MU)


def test_a_spec_holds_the_trial_as_resolved() -> None:
    text = f1_grasp_sweep("spec", mu=MU).replace(
        "steps:",
        "controller: {K_t: 0.05}\nlimits: {max_duty_pct: 60}\n"
        "fingers: {F2: {e_tr_deg: 2.5}}\nsteps:",
    )
    loaded = load_protocol_text(text + VARY)
    rig = RigFile()
    tp = list(loaded.trials(9))[3]
    spec = resolve_trial(loaded, rig, tp, 9)
    assert spec.point == tp and spec.seed == trial_seed(9, tp.index)
    assert spec.protocol.steps[1].then_mu == tp.values["mu"]  # type: ignore[attr-defined]
    assert spec.gains.K_t == 0.05 and spec.gains.z_t == rig.controller.z_t
    assert rig.controller.duty_max_pct > 60
    assert spec.gains.duty_max_pct == 60  # within the protocol's tighter duty limit
    assert spec.limits.max_duty_pct == 60 and spec.limits.max_force_N == rig.limits.max_force_N
    assert spec.fingers["F2"].e_tr_deg == 2.5 and spec.fingers["F1"] == rig.fingers["F1"]
    # the draws, applied: the values the trial runs with
    assert spec.rig.sim.force_noise_N == pytest.approx(
        rig.sim.force_noise_N * tp.varied["sim.force_noise_N"]
    )
    assert spec.protocol.object is not None
    assert spec.protocol.object.x_mm == pytest.approx(tp.varied["object.x_mm"])
    assert spec.varied == {
        "sim.force_noise_N": spec.rig.sim.force_noise_N,
        "object.x_mm": spec.protocol.object.x_mm,
    }


def test_a_spec_survives_pickling_without_a_validation(validations: Validations) -> None:
    loaded = _loaded(vary=True)
    spec = resolve_trial(loaded, RigFile(), list(loaded.trials(1))[5], 1)
    data = pickle.dumps(spec)
    validations.reset()
    again = pickle.loads(data)
    assert validations.reset() == 0
    assert again == spec
    assert type(again.protocol) is protocol_model()
    assert again.protocol.steps == spec.protocol.steps
