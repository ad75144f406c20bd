"""The fit's parts: parameter names and bounds, deterministic re-runs, what the data cannot
determine; the round trip itself is in tests/cli/test_cli_twin.py."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from softgrip_lab.core.errors import ConfigError, NotIdentifiable
from softgrip_lab.fit.params import parse_parameter, parse_parameters
from softgrip_lab.fit.recorded import read_recorded_run
from softgrip_lab.fit.session import FitOptions, scheduler_for
from softgrip_lab.fit.simulate import RunJobs, TwinRuns, fit_twin
from softgrip_lab.fit.twin_fit import fit, undetermined
from softgrip_lab.rig.rigfile import load_rig
from softgrip_lab.run.dask_executor import DaskExecutor
from softgrip_lab.run.pool import InlineExecutor, ProcessExecutor
from softgrip_lab.sim.params import SimParams
from softgrip_lab.testing.fit_runs import K_F1, MU_K, SIM_RIG, Recorded


def test_a_parameter_has_its_declared_bounds_and_unit() -> None:
    k = parse_parameter(K_F1)
    assert (k.finger, k.field, k.unit, k.lower, k.upper) == (
        "F1",
        K_F1.split(".")[-1],
        "N mm/deg",
        0.0,
        1000.0,
    )
    mass = parse_parameter("sim.object_mass_kg")  # gt=0: the nearest number above 0
    assert 0.0 < mass.lower < 1e-300 and mass.upper == 10.0
    sim = k.set(SimParams(), 1.5)
    assert k.get(sim) == 1.5 and sim.fingers["F2"] == SimParams().fingers["F2"]


@pytest.mark.parametrize(
    ("names", "words"),
    [
        (["sim.fingers.F1.contact_stiffness"], "'contact_stiffness' is not a numeric"),
        (["sim.fingers.F3.bending_stiffness_Nmm_per_deg"], "no finger 'F3'"),
        (["fingers.F1.onset_gain"], "sim.<name> or sim.fingers"),
        (["sim.sensor_yaw_deg", "sim.sensor_yaw_deg"], "named twice"),
        (["sim.fingers"], "not a numeric twin parameter"),
        ([], "name at least one"),
    ],
)
def test_a_bad_parameter_name_is_refused_by_name(names: list[str], words: str) -> None:
    with pytest.raises(ConfigError, match=words):
        parse_parameters(names)


def _twin_runs(
    recorded: Recorded,
    names: list[str],
    run_jobs: Callable[[], RunJobs],
    dirs: list[Path] | None = None,
) -> TwinRuns:
    runs = [read_recorded_run(d) for d in dirs or (recorded.single, recorded.pull)]
    twin = fit_twin(load_rig(SIM_RIG)[0])
    scratch = Path(recorded.rig).parent
    return TwinRuns(runs, parse_parameters(names), twin, run_jobs, scratch)


def test_the_twin_at_the_true_values_gives_the_recorded_measures_in_any_executor(
    recorded: Recorded,
) -> None:
    """Each trial re-runs with its own seed: at the values the runs were made with, the twin
    gives back every recorded number, in this process and in two worker processes alike."""
    truth = np.array([recorded.truth[K_F1], recorded.truth[MU_K]])
    inline = _twin_runs(recorded, [K_F1, MU_K], lambda: InlineExecutor().run)
    parallel = _twin_runs(recorded, [K_F1, MU_K], lambda: ProcessExecutor(2).run)
    here, there = inline.simulate([truth]), parallel.simulate([truth])
    for run, a, b in zip(inline.runs, here[0], there[0]):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_allclose(a, run.values, rtol=1e-9)
    assert inline.trials_run == parallel.trials_run == 6


def test_on_dask_one_cluster_serves_every_batch_and_gives_the_same_numbers(
    recorded: Recorded,
) -> None:
    pytest.importorskip("distributed")
    truth = np.array([recorded.truth[K_F1], recorded.truth[MU_K]])
    with scheduler_for(FitOptions(workers=1, executor="dask")) as address:
        assert address is not None and address.startswith("tcp://")
        runs = _twin_runs(recorded, [K_F1, MU_K], lambda: DaskExecutor(1, address).run)
        first, second = runs.simulate([truth]), runs.simulate([truth * 1.01])
    for run, a, b in zip(runs.runs, first[0], second[0]):
        np.testing.assert_allclose(a, run.values, rtol=1e-9)
        assert np.all(b != a)  # both parameters moved every measure: a second batch really ran
    with scheduler_for(FitOptions(executor="dask", scheduler="tcp://h:1")) as given:
        assert given == "tcp://h:1"  # a scheduler given is used as it is


def test_a_parameter_no_measure_depends_on_is_named_instead_of_fitted(recorded: Recorded) -> None:
    """F1 alone on a fixed object: nothing slides, so the wrap friction cannot be fitted."""
    twin = _twin_runs(recorded, [K_F1, MU_K], lambda: InlineExecutor().run, [recorded.single])
    with pytest.raises(NotIdentifiable) as err:
        fit(twin, np.array([p.get(twin.twin.sim) for p in twin.params]))
    message = str(err.value)
    assert f"{MU_K}: no recorded measure changes with it" in message
    assert K_F1 not in message and str(recorded.single) in message
    assert twin.trials_run == 3 * 4  # the start and its two steps: no fit was run


def test_parameters_the_data_tie_together_are_named_after_the_fit(recorded: Recorded) -> None:
    """Two pull-outs at one mu: both stiffnesses raise the peak alike, so neither is fixed."""
    k_f2 = "sim.fingers.F2.bending_stiffness_Nmm_per_deg"
    twin = _twin_runs(recorded, [K_F1, k_f2], lambda: InlineExecutor().run, [recorded.pull])
    with pytest.raises(NotIdentifiable) as err:
        fit(twin, np.array([p.get(twin.twin.sim) for p in twin.params]))
    message = str(err.value)
    assert "(at the fitted values)" in message
    for name in (K_F1, k_f2):
        assert re.search(
            rf"{name} = [0-9.]+ \+/- [0-9.]+ N mm/deg: the uncertainty is larger", message
        )


def test_undetermined_names_too_few_values_and_tied_parameters() -> None:
    names, steps = ["sim.a", "sim.b"], np.array([0.01, 0.01])
    assert "1 recorded value(s) for 2 parameters" in undetermined(np.ones((1, 2)), names, steps)[0]
    tied = np.array([[1.0, 2.0], [2.0, 4.0 + 1e-9], [3.0, 6.0]])
    (problem,) = undetermined(tied, names, steps)
    assert "sim.a and sim.b change the measures alike" in problem
    free = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    assert undetermined(free, names, steps) == []
