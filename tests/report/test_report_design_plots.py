"""Design figures: the root locus (paper's Fig. 6 style) and the loops' responses, as PNGs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from softgrip_lab.control import PAPER_A, PAPER_B, ControllerGains
from softgrip_lab.control.gain_design import (
    loop_transfer_functions,
    open_loops,
    ramp_response,
    root_locus_data,
    step_response,
)
from softgrip_lab.report.design_plots import INSET_BOX, plot_responses, plot_root_locus

GAINS = ControllerGains()
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def force_locus():
    """Root-locus data of the paper's force loop."""
    return root_locus_data(open_loops(PAPER_A, PAPER_B, GAINS)["force"])


def _save(fig, path: Path) -> bytes:
    """Save as PNG, close, return the bytes."""
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path.read_bytes()


def test_root_locus_png(tmp_path: Path, force_locus) -> None:
    fig = plot_root_locus(
        force_locus,
        GAINS.K_f,
        force_locus.zeros,
        force_locus.poles,
        highlight_zero=GAINS.z_f,
        gain_name="K_f",
    )
    main, inset = fig.axes[0], fig.axes[0].child_axes[0]
    assert main.get_xlabel() == "Re(z)" and main.get_ylabel() == "Im(z)"
    assert main.get_aspect() == 1.0 and inset.get_aspect() == 1.0
    assert inset.get_xlim() == pytest.approx(INSET_BOX[:2])
    assert inset.get_ylim() == pytest.approx(INSET_BOX[2:])
    # The view holds the break-in point of the circle around the zero (about -18.5).
    assert main.get_xlim()[0] < -18.5 and main.get_xlim()[1] > 1.0
    # Magenta squares at the chosen gain's closed-loop poles, in the inset too.
    squares = [ln for ln in inset.get_lines() if ln.get_marker() == "s"]
    assert len(squares) == 1
    got = np.sort_complex(squares[0].get_xdata() + 1j * squares[0].get_ydata())
    np.testing.assert_allclose(got, np.sort_complex(force_locus.poles_at(GAINS.K_f)))
    data = _save(fig, tmp_path / "locus.png")
    assert data.startswith(PNG_MAGIC) and len(data) > 5000


def test_root_locus_on_given_axes(tmp_path: Path) -> None:
    import matplotlib.pyplot as plt

    data = root_locus_data(open_loops(PAPER_A, PAPER_B, GAINS)["tracking"])
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 5))
    out = plot_root_locus(
        data, GAINS.K_t, data.zeros, data.poles, ax=right, highlight_zero=GAINS.z_t, gain_name="K_t"
    )
    assert out is fig and right.get_xlabel() == "Re(z)" and not left.has_data()
    png = _save(fig, tmp_path / "two.png")
    assert png.startswith(PNG_MAGIC) and len(png) > 5000


@pytest.mark.parametrize("unit, label", [("s", "time (s)"), ("samples", "time (samples)")])
def test_responses_png(tmp_path: Path, unit: str, label: str) -> None:
    tfs = loop_transfer_functions(PAPER_A, PAPER_B, GAINS, 0.1)
    fig = plot_responses(step_response(tfs["T_f"]), ramp_response(tfs["T_t"]), time_unit=unit)
    assert len(fig.axes) == 3
    for ax in fig.axes:
        assert ax.get_xlabel() == label
        assert ax.get_ylabel().endswith("(deg)")
    png = _save(fig, tmp_path / "responses.png")
    assert png.startswith(PNG_MAGIC) and len(png) > 5000
