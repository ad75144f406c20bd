"""The vary: section: distributions against scipy, per-trial seeding, trial layout, messages."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from softgrip_lab.core.errors import ValidationFailed
from softgrip_lab.protocol.loader import load_protocol, load_protocol_text
from softgrip_lab.protocol.vary import Vary, find_target

ROOT = Path(__file__).resolve().parents[2]
HEAD = """\
name: p
parameters: {mu: 0, x: 0, n: 3}
sweep: {grid: {mu: [0, 1, 2]}, repeats: 2}
object: {radius_mm: 20, x_mm: '${x}', y_mm: 62.5}
steps:
  - kind: ramp
    finger: F1
    slope_deg_s: 4
vary:
  samples: 3
  parameters:
"""
FRICTION = "    sim.finger_object_mu_static: {dist: uniform, low: 0.2, high: 0.3}\n"
X_OFFSET = "    object.x_mm: {dist: normal, mean: 0, sd: 1.5, low: -4, high: 4, apply: add}\n"


def _vary(parameters: dict, **kw) -> Vary:
    return Vary.model_validate({"samples": 1, "parameters": parameters, **kw})


def _draws(vary: Vary, name: str, n: int, seed: int = 3) -> np.ndarray:
    return np.array([vary.draw(0, s, seed)[name] for s in range(n)])


# -- distributions -----------------------------------------------------------------------------

CASES = [
    ({"dist": "uniform", "low": 2, "high": 3}, stats.uniform(2, 1)),
    ({"dist": "normal", "mean": 1, "sd": 0.5}, stats.norm(1, 0.5)),
    ({"dist": "normal", "mean": 0, "sd": 1, "low": -1, "high": 2}, stats.truncnorm(-1, 2)),
    ({"dist": "normal", "mean": 0, "sd": 1, "low": 1.5}, stats.truncnorm(1.5, np.inf)),
    ({"dist": "lognormal", "median": 2, "sigma": 0.3}, stats.lognorm(s=0.3, scale=2)),
]


@pytest.mark.parametrize(("spec", "reference"), CASES, ids=lambda c: str(c)[:40])
def test_draws_follow_the_distribution(spec: dict, reference) -> None:
    """3000 draws pass a KS test against scipy's distribution and stay inside any cut."""
    vary = _vary({"a": spec})
    x = _draws(vary, "a", 3000)
    assert stats.kstest(x, reference.cdf).pvalue > 1e-3
    if "low" in spec:
        assert x.min() >= spec["low"]
    if "high" in spec:
        assert x.max() <= spec["high"]


def test_truncated_lognormal_and_its_mass() -> None:
    dist = _vary(
        {"a": {"dist": "lognormal", "median": 1, "sigma": 0.5, "low": 0.8, "high": 2}}
    ).parameters["a"]
    ref = stats.lognorm(s=0.5, scale=1)
    x = _draws(_vary({"a": dist.model_dump()}), "a", 2000)
    assert x.min() >= 0.8 and x.max() <= 2
    cut = (ref.cdf(1.2) - ref.cdf(0.8)) / (ref.cdf(2) - ref.cdf(0.8))
    assert dist.mass(0.0, 1.2) == pytest.approx(cut, rel=1e-9)
    assert np.mean(x <= 1.2) == pytest.approx(cut, abs=0.04)


def test_parameters_are_drawn_independently() -> None:
    vary = _vary({n: {"dist": "uniform", "low": 0, "high": 1} for n in ("a", "b", "c")})
    x = np.array([[vary.draw(0, s, 1)[n] for n in "abc"] for s in range(2000)])
    corr = np.corrcoef(x.T)
    assert np.abs(corr[np.triu_indices(3, 1)]).max() < 0.1


def test_a_parameters_draws_do_not_depend_on_the_others() -> None:
    """Adding or removing a parameter leaves the other parameters' draws as they were."""
    a = {"dist": "normal", "mean": 0, "sd": 1}
    alone = _vary({"a": a})
    more = _vary({"z": {"dist": "uniform", "low": 0, "high": 1}, "a": a})
    assert [alone.draw(2, s, 5)["a"] for s in range(20)] == [
        more.draw(2, s, 5)["a"] for s in range(20)
    ]


# -- seeding and the trials ----------------------------------------------------------------


def _loaded(extra: str = FRICTION, overrides: dict | None = None):
    return load_protocol_text(HEAD + extra, "p.yaml", overrides)


def test_trials_multiply_and_repeats_share_their_draws() -> None:
    loaded = _loaded()
    trials = list(loaded.trials(seed=4))
    assert loaded.n_trials == len(trials) == 3 * 3 * 2  # points x samples x repeats
    assert [t.index for t in trials] == list(range(18))
    assert [(t.point, t.sample, t.repeat) for t in trials[:6]] == [
        (0, 0, 0),
        (0, 0, 1),
        (0, 1, 0),
        (0, 1, 1),
        (0, 2, 0),
        (0, 2, 1),
    ]
    assert trials[0].varied == trials[1].varied != trials[2].varied
    assert loaded.varied_names == ["sim.finger_object_mu_static"]
    assert all(0.2 <= t.varied["sim.finger_object_mu_static"] <= 0.3 for t in trials)


def test_draws_are_per_trial_and_order_free() -> None:
    """Any trial's values come from (seed, point, sample) alone, as a worker would compute them."""
    loaded = _loaded(extra=FRICTION + "  common_draws: false\n")
    trials = list(loaded.trials(seed=9))
    vary = loaded.model.vary
    for t in reversed(trials):
        assert vary.draw(t.point, t.sample, 9) == t.varied
    assert [t.varied for t in loaded.trials(seed=9)] == [t.varied for t in trials]
    assert [t.varied for t in loaded.trials(seed=10)] != [t.varied for t in trials]
    assert trials[0].varied != trials[6].varied  # independent draws at each point


def test_common_draws_repeat_sample_k_at_every_point() -> None:
    trials = list(_loaded().trials(seed=2))
    at = {(t.point, t.sample): t.varied for t in trials}
    assert at[(0, 1)] == at[(1, 1)] == at[(2, 1)] != at[(0, 2)]


def test_vary_seed_overrides_the_run_seed() -> None:
    loaded = _loaded(extra=FRICTION + "  seed: 77\n")
    assert [t.varied for t in loaded.trials(seed=1)] == [t.varied for t in loaded.trials(seed=2)]


def test_without_vary_nothing_changes() -> None:
    loaded = load_protocol(ROOT / "protocols" / "pullout_sweep.yaml")
    trials = list(loaded.trials())
    assert len(trials) == loaded.n_trials == 30 and loaded.varied_names == []
    assert all(t.varied == {} and t.sample == 0 for t in trials)


def test_samples_from_a_parameter_and_set_override() -> None:
    text = HEAD.replace("samples: 3", "samples: ${n}") + FRICTION
    assert load_protocol_text(text, "p.yaml").n_trials == 18
    assert load_protocol_text(text, "p.yaml", {"n": 5}).n_trials == 30
    assert "samples: 5" in load_protocol_text(text, "p.yaml", {"n": 5}).resolved_yaml()


def test_shipped_robustness_protocol() -> None:
    path = ROOT / "protocols" / "pullout_robustness.yaml"
    loaded = load_protocol(path)
    assert loaded.n_trials == 6 * 200
    assert load_protocol(path, {"samples": 2}).n_trials == 12
    assert "object.x_mm" in loaded.varied_names


def test_targets_know_units_and_limits() -> None:
    t = find_target("sim.fingers.F2.bending_noise_deg")
    assert (t.unit, t.low, t.high, t.keys) == (
        "deg",
        0.0,
        90.0,
        ("sim", "fingers", "F2", "bending_noise_deg"),
    )
    assert find_target("object.radius_mm").low_open  # gt=0
    assert find_target("object.radius_mm").clip(-3.0) > 0.0


# -- located messages -----------------------------------------------------------------------

P = "p.yaml:12:"
BROKEN = [
    (
        "    sim.fingers.F1.bending_stifness_Nmm_per_deg: {dist: normal, mean: 1, sd: 0.1}\n",
        (
            f"{P}5: vary.parameters: unknown parameter "
            "'sim.fingers.F1.bending_stifness_Nmm_per_deg'; "
            "did you mean 'sim.fingers.F1.bending_stiffness_Nmm_per_deg'?"
        ),
    ),
    (
        "    object.radus: {dist: normal, mean: 1, sd: 0.1}\n",
        f"{P}5: vary.parameters: unknown parameter 'object.radus'; "
        "did you mean 'object.radius_mm'?",
    ),
    (
        "    object.diameter: {dist: normal, mean: 1, sd: 0.1}\n",
        (
            f"{P}5: vary.parameters: unknown parameter 'object.diameter'; "
            "object.* takes: radius_mm, height_mm, x_mm, y_mm"
        ),
    ),
    (
        "    sim.fingers: {dist: normal, mean: 1, sd: 0.1}\n",
        f"{P}5: vary.parameters: 'sim.fingers' is a group; name one of its fields: F1, F2",
    ),
    (
        "    object.mount: {dist: normal, mean: 1, sd: 0.1}\n",
        f"{P}5: vary.parameters: 'object.mount' is not a number; vary draws numeric fields only",
    ),
    (
        "    arm.x_mm: {dist: normal, mean: 1, sd: 0.1}\n",
        (
            f"{P}5: vary.parameters: unknown parameter 'arm.x_mm'; "
            "a path starts with sim. or object. (docs/robustness.md)"
        ),
    ),
    (
        "    sim.plate_friction: {dist: normal, mean: 0.09, sd: 0.05}\n",
        (
            f"{P}25: vary.parameters.sim.plate_friction: normal(mean 0.09, sd 0.05) "
            "puts 3.59 % of its "
            "draws below the minimum of 0; truncate it with low: and high: inside 0..2"
        ),
    ),
    (
        "    sim.fingers.F1.bending_noise_deg: {dist: uniform, low: 1, high: 100}\n",
        (
            f"{P}39: vary.parameters.sim.fingers.F1.bending_noise_deg: uniform(1, 100) "
            "puts 10.1 % of "
            "its draws above the limit of 90; truncate it with low: and high: inside 0..90 deg"
        ),
    ),
    (
        "    sim.plate_friction: {dist: normal, mean: 1, sd: 0.6, apply: scale}\n",
        (
            f"{P}25: vary.parameters.sim.plate_friction: a factor (apply: scale) must be positive; "
            "normal(mean 1, sd 0.6) puts 4.78 % of its draws below the minimum of 0"
        ),
    ),
    (
        "    sim.plate_friction: {dist: uniform, low: 0.3, high: 0.1}\n",
        f"{P}25: vary.parameters.sim.plate_friction (uniform): low = 0.3 must be below high = 0.1",
    ),
    (
        "    sim.plate_friction: {dist: normal, mean: 1, sd: 0.1, low: 5, apply: scale}\n",
        (
            f"{P}25: vary.parameters.sim.plate_friction (normal): low = 5 keep less than 1e-06 of "
            "normal(mean 1, sd 0.1); widen the cut"
        ),
    ),
    (
        "    sim.plate_friction: {dist: gauss, mean: 1}\n",
        (
            f"{P}32: vary.parameters.sim.plate_friction: unknown dist 'gauss'; one of: uniform, "
            "normal, lognormal"
        ),
    ),
    (
        "    sim.plate_friction: {dist: normal, mean: 0.1, sd: 0.01, hgh: 1}\n",
        (
            f"{P}61: vary.parameters.sim.plate_friction (normal): unknown field 'hgh'; "
            "did you mean 'high'?"
        ),
    ),
]


@pytest.mark.parametrize(("line", "expected"), BROKEN, ids=lambda v: v[:30])
def test_broken_vary_gives_one_located_message(line: str, expected: str) -> None:
    with pytest.raises(ValidationFailed) as info:
        _loaded(extra=line)
    assert [str(p) for p in info.value.problems] == [expected]


def test_a_swept_object_field_must_be_varied_by_an_offset() -> None:
    text = HEAD.replace("grid: {mu: [0, 1, 2]}", "grid: {mu: [0, 1, 2], x: [0, 5]}")
    with pytest.raises(ValidationFailed) as info:
        load_protocol_text(text + "    object.x_mm: {dist: normal, mean: 0, sd: 1}\n", "p.yaml")
    assert [str(p) for p in info.value.problems] == [
        (
            "p.yaml:12:18: vary.parameters.object.x_mm: object.x_mm is swept; apply: add draws an "
            "offset around each sweep point's value"
        )
    ]
    assert load_protocol_text(text + X_OFFSET, "p.yaml").n_trials == 6 * 3 * 2


def test_vary_may_not_refer_to_a_swept_parameter() -> None:
    text = HEAD.replace("parameters: {mu: 0, x: 0, n: 3}", "parameters: {mu: 1, x: 0, n: 3}")
    with pytest.raises(ValidationFailed) as info:
        load_protocol_text(text.replace("samples: 3", "samples: ${mu}") + FRICTION, "p.yaml")
    assert [str(p) for p in info.value.problems] == [
        (
            "p.yaml:10:12: vary: '${mu}' "
            "refers to the swept parameter 'mu'; the draws are the same for the whole sweep"
        )
    ]


def test_object_paths_need_an_object() -> None:
    text = HEAD.replace("object: {radius_mm: 20, x_mm: '${x}', y_mm: 62.5}\n", "")
    with pytest.raises(ValidationFailed) as info:
        load_protocol_text(text + X_OFFSET, "p.yaml")
    assert [str(p) for p in info.value.problems] == [
        "p.yaml:11:5: vary.parameters.object.x_mm: the protocol has no object: to vary"
    ]


def test_too_many_trials_names_the_samples() -> None:
    text = HEAD.replace("samples: 3", "samples: 10000").replace("repeats: 2", "repeats: 4")
    with pytest.raises(ValidationFailed) as info:
        load_protocol_text(text + FRICTION, "p.yaml")
    assert [str(p) for p in info.value.problems] == [
        (
            "p.yaml:10:12: vary.samples: 3 point(s) x 10000 samples x 4 repeat(s) = 120000 trials "
            "exceed the limit of 100000 trials"
        )
    ]


def test_an_empty_parameters_mapping_is_refused() -> None:
    with pytest.raises(ValidationFailed) as info:
        load_protocol_text(HEAD.replace("  parameters:\n", "  parameters: {}\n"), "p.yaml")
    assert [str(p) for p in info.value.problems] == [
        "p.yaml:11:15: vary.parameters: name at least one parameter to draw"
    ]
