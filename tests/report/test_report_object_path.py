"""The object-path figure: drawn for a protocol with a free object, never for the others."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from softgrip_lab.protocol.loader import load_protocol
from softgrip_lab.report import write_reports
from softgrip_lab.report.object_path import (
    grasp_end_index,
    has_free_object,
    object_paths,
)
from softgrip_lab.report.view import load_view
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.run.runner import run_loaded

REPO = Path(__file__).resolve().parents[2]


def _run(name: str, out: Path) -> Path:
    """A shipped protocol on the default twin (not a rig file, which may change), seed 0."""
    run_loaded(load_protocol(REPO / "protocols" / f"{name}.yaml"), RigFile(), "twin", out, seed=0)
    return out


@pytest.fixture(scope="module")
def asymmetric(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _run("asymmetric_grasp", tmp_path_factory.mktemp("asym") / "run")


def test_a_free_object_gets_its_path_drawn(asymmetric: Path) -> None:
    write_reports(asymmetric)
    assert (asymmetric / "figures" / "object_path.png").stat().st_size > 10_000


def test_the_path_is_the_trials_own(asymmetric: Path) -> None:
    (path,) = object_paths(load_view(asymmetric))
    summary = pd.read_csv(asymmetric / "summary.csv").iloc[0]
    events = pd.read_json(asymmetric / "trials" / "000" / "events.jsonl", lines=True)
    ends = events[events["event"] == "step_end"]
    assert (path.x_mm[0], path.y_mm[0]) == (12.5, 150.0)  # where the protocol stands it
    # the grasp ends where the release begins: the measures' window end (the hold's end)
    dx, dy = path.displacement_mm
    assert dx == pytest.approx(float(summary["displacement_x_mm"]), abs=1e-9)
    assert dy == pytest.approx(float(summary["displacement_y_mm"]), abs=1e-9)
    # the hold (step 7) is the last before the release: the path ends with it
    assert path.t_end_s == pytest.approx(float(ends.loc[ends["index"] == 7, "t_s"].iloc[0]))
    # at the start both fingers are straight (camera noise only): tips near (+-75, 65 + 107)
    for f, x in (("F1", 75.0), ("F2", -75.0)):
        tip = path.start[f].tip_mm
        assert tip == pytest.approx((x, 172.0), abs=1.5), f
        # at the end both are bent toward the object: the tips moved toward the axis
        assert abs(path.end[f].tip_mm[0]) < abs(x) - 10.0, f


@pytest.mark.parametrize("name", ["light_touch", "tracking_validation"])
def test_no_path_without_a_free_object(name: str, tmp_path: Path) -> None:
    run = _run(name, tmp_path / "run")
    assert object_paths(load_view(run)) == []
    write_reports(run)
    assert not (run / "figures" / "object_path.png").exists()


def test_which_objects_are_free() -> None:
    assert has_free_object({"object": {"mount": "plate", "fixed": False}})
    assert not has_free_object({"object": {"mount": "plate", "fixed": True}})
    assert not has_free_object({"object": {"mount": "plate"}})  # fixed unless said
    assert not has_free_object({"object": {"mount": "arm", "fixed": False}})
    assert not has_free_object({"steps": []})
    assert not has_free_object(None)


def test_the_grasp_ends_before_the_first_release() -> None:
    samples = pd.DataFrame({"step": [0, 0, 1, 1, 2, 2, 3]})
    assert grasp_end_index(samples, [2]) == 3
    assert grasp_end_index(samples, []) == 6
    assert grasp_end_index(samples, [5]) == 6  # never reached: the trial's end
    assert grasp_end_index(samples, [0, 2]) == 6  # released from the first sample: no grasp
