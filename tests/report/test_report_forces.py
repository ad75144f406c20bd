"""Reports on forces.csv: the force panels draw the load cell's trace; a rebuild of summary.csv
from the run directory gives the same force measures as the run itself."""

from __future__ import annotations

import pytest

pytest.importorskip("matplotlib")

from softgrip_lab.data.reader import load_run
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.report import figures as F
from softgrip_lab.report.rebuild import rebuild_reports
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.run.runner import run_loaded
from softgrip_lab.testing.protocols import f1_grasp_sweep

PROTOCOL = f1_grasp_sweep(
    "held",
    mu=(1, 3),
    hold_s=1,
    measures=(
        "peak_N: {signal: F_N, reduce: max, from: {step: hold}}",
        "mean_Fy_N: {signal: Fy_N, reduce: mean}",
    ),
)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    run = run_loaded(
        load_protocol_text(PROTOCOL),
        RigFile(),
        "<built-in sim>",
        tmp_path_factory.mktemp("r") / "run",
        seed=2,
    )
    assert run.status == "completed"
    return run.dir


def test_the_force_panels_draw_the_load_cells_rate(run_dir) -> None:
    data = load_run(run_dir)
    samples, forces = data.samples(0), data.forces(0)
    assert len(forces) > 50 * len(samples)
    fig = F.timeseries_figure(samples, [], None, "t", forces=forces)
    d, e = fig.axes[3], fig.axes[4]
    assert len(d.lines[0].get_xdata()) == len(forces)
    assert len(e.lines[0].get_ydata()) == len(forces)
    assert "load cell rate" in d.lines[0].get_label()
    bare = F.timeseries_figure(samples, [], None, "t")  # an old run: the ticks' values
    assert len(bare.axes[3].lines[0].get_xdata()) == len(samples)


def test_a_rebuilt_summary_equals_the_runs_own(run_dir) -> None:
    before = (run_dir / "summary.csv").read_bytes()
    rebuild_reports(run_dir)
    assert (run_dir / "summary.csv").read_bytes() == before
