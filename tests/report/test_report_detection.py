"""The report's contact-detection page: rates against the swept detector parameter."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

import softgrip_lab
from softgrip_lab.report import write_reports
from softgrip_lab.report.detection_stats import (
    detection_frame,
    detection_parameters,
    detection_rates,
)
from softgrip_lab.report.view import load_view

SLOPES = """\
name: detect_slopes
description: F1 ramps onto the fixed pinch cylinder at three slopes.
parameters: {slope: 4, mu: 0}
sweep:
  grid: {slope: [1, 4, 8]}
object: {radius_mm: 20, x_mm: 0, y_mm: 150, mount: loadcell}
steps:
  - {kind: ramp, finger: F1, slope_deg_s: "${slope}"}
  - {kind: wait_for_contact, finger: F1, timeout_s: 120, then_mu: "${mu}"}
measures:
  F_end_N: {signal: F_N, reduce: last}
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("detect")
    path = folder / "p.yaml"
    path.write_text(SLOPES, encoding="utf-8")
    return softgrip_lab.run_protocol(path, out=folder / "run", seed=0).dir


def test_rates_against_the_swept_slope(run_dir: Path) -> None:
    view = load_view(run_dir)
    assert detection_parameters(view) == ["slope"]
    assert not any("detect" in m or "missed" in m for m in view.measures)  # its own page
    rates = detection_rates(detection_frame(view), "slope")
    assert list(rates["finger"]) == ["F1"] * 3  # F2 never touched nor fired: left out
    slow, good, fast = (r for _, r in rates.iterrows())
    assert (slow["missed_rate"], slow["false_rate"]) == (1.0, 0.0)
    assert slow["force_N"] == pytest.approx(0.72, abs=0.1)  # pushed in before it noticed
    assert (good["missed_rate"], good["false_rate"]) == (0.0, 0.0)
    assert good["latency_s"] == pytest.approx(1.3, abs=0.5)
    assert (fast["missed_rate"], fast["false_rate"]) == (0.0, 1.0)
    assert math.isnan(fast["latency_s"]) and fast["force_N"] == 0.0


def test_the_page_is_written(run_dir: Path) -> None:
    write_reports(run_dir)
    assert (run_dir / "figures" / "detection_slope.png").stat().st_size > 10_000


def test_which_swept_parameters_get_a_page(run_dir: Path) -> None:
    view = load_view(run_dir)
    protocol = dict(view.protocol or {})
    only_mu = dataclasses.replace(view, swept=["mu"])
    assert detection_parameters(only_mu) == []  # mu does not move the detector
    e_tr = {**protocol, "fingers": {"F1": {"e_tr_deg": "${e}"}}}
    assert detection_parameters(dataclasses.replace(view, protocol=e_tr, swept=["e"])) == ["e"]
    duty = {**protocol, "controller": {"contact_duty_min_pct": "${d}"}}
    assert detection_parameters(dataclasses.replace(view, protocol=duty, swept=["d"])) == ["d"]
    pre = {
        **protocol,
        "steps": [
            {"kind": "move_to", "finger": "F1", "bending_deg": "${b}"},
            *protocol["steps"],
        ],
    }
    assert detection_parameters(dataclasses.replace(view, protocol=pre, swept=["b"])) == ["b"]
    unarmed = {
        **protocol,
        "steps": [{"kind": "ramp", "slope_deg_s": "${slope}", "detect_contact": False}],
    }
    assert detection_parameters(dataclasses.replace(view, protocol=unarmed)) == []
    real = dataclasses.replace(
        view,
        manifest=view.manifest.model_copy(
            update={"rig": view.manifest.rig.model_copy(update={"clock": "realtime"})}
        ),
    )
    assert detection_parameters(real) == []  # a real rig knows no truth
