"""forces.csv: the bulk six-decimal format, streaming and flushing, reading back, force measures."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from softgrip_lab.core.columns import FORCE_COLUMNS, SAMPLE_COLUMNS
from softgrip_lab.data import FLUSH_INTERVAL_S, RunManifest, RunWriter, writer
from softgrip_lab.data.forces_csv import as_stored, format_block
from softgrip_lab.data.measures import evaluate_measures
from softgrip_lab.data.reader import load_run, read_csv_tolerant
from softgrip_lab.protocol.loader import load_protocol_text


def _printf(values: np.ndarray) -> bytes:
    """The reference: C's %.6f per value, negative zero written as zero."""
    lines = []
    for row in values:
        fields = [f"{v:.6f}" for v in row]
        lines.append(",".join("0.000000" if f == "-0.000000" else f for f in fields) + "\n")
    return "".join(lines).encode()


@pytest.mark.parametrize("scale", [1e-3, 0.3, 40.0, 3000.0, 2e5])
def test_the_bulk_format_is_printf_with_six_decimals(scale: float) -> None:
    rng = np.random.default_rng(int(scale * 10))
    values = rng.normal(0.0, scale, (3000, 5))
    values[0, :] = (-1e-7, 0.0, -0.0, 999.9999996, -4e-7)
    got = format_block(values)
    if scale <= 40.0:
        assert got == _printf(values)
    else:  # |v| 10^6 rounds in the product: at most one unit of the last decimal off printf
        ours = np.loadtxt(got.decode().splitlines(), delimiter=",")
        ref = np.loadtxt(_printf(values).decode().splitlines(), delimiter=",")
        assert np.abs(ours - ref).max() <= 1.001e-6
        assert got.count(b"\n") == 3000 and got.count(b",") == 3000 * 4


def test_what_does_not_fit_six_digits_is_written_exactly() -> None:
    values = np.array([[1.5, 2e7, 0.25], [math.nan, -1.0, math.inf]])
    assert format_block(values) == b"1.5,20000000.0,0.25\nnan,-1.0,inf\n"


def test_values_kept_in_memory_equal_what_reading_the_file_gives(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    values = rng.normal(0.0, 0.5, (2000, 5))
    path = tmp_path / "f.csv"
    path.write_bytes(",".join(FORCE_COLUMNS).encode() + b"\n" + format_block(values))
    back = read_csv_tolerant(path).to_numpy()
    assert np.array_equal(back, as_stored(values))  # exactly: the same doubles


class FakeMonotonic:
    """A monotonic clock the test advances by hand."""

    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def _rows_on_disk(path: Path) -> int:
    with open(path, "rb") as fh:
        return fh.read().count(b"\n") - 1


def test_forces_stream_and_flush_like_samples(tmp_path: Path, monkeypatch) -> None:
    """1 kHz rows reach the OS every FLUSH_INTERVAL_S: a kill -9 loses at most that much."""
    clock = FakeMonotonic()
    monkeypatch.setattr(writer.time, "monotonic", clock)
    trial = RunWriter(tmp_path).trial(0, SAMPLE_COLUMNS)
    path = tmp_path / "trials" / "000" / "forces.csv"
    assert path.read_text() == "t_s,Fx_N,Fy_N,Fz_N,F_N\n"  # the header at once
    row = [0.0] * len(SAMPLE_COLUMNS)
    t = 0.0
    for tick in range(12):  # 1.2 s of 1 kHz samples, 10 ticks per second
        block = np.column_stack([t + np.arange(1, 101) * 1e-3, np.full((100, 3), 0.01)])
        t += 0.1
        trial.append_forces(block)
        clock.t += 0.1
        trial.append(row)
        # never more than FLUSH_INTERVAL_S of samples only in this process
        assert (tick + 1) * 100 - _rows_on_disk(path) <= FLUSH_INTERVAL_S * 1000
    trial.close()
    data = read_csv_tolerant(path)
    assert len(data) == 1200
    assert data["F_N"].iloc[0] == pytest.approx(math.hypot(0.01, 0.01), abs=1e-6)


def test_load_run_reads_forces_and_copes_with_runs_without_them(tmp_path: Path) -> None:
    run = RunWriter(tmp_path)
    run.start_manifest(RunManifest(protocol="p"))
    with run.trial(0, SAMPLE_COLUMNS) as trial:
        trial.append_forces(np.array([[0.0, 1.0, -2.0, 0.5], [0.001, 3.0, 4.0, 0.0]]))
    (tmp_path / "trials" / "001").mkdir()
    data = load_run(tmp_path)
    forces = data.forces(0)
    assert list(forces.columns) == list(FORCE_COLUMNS)
    assert forces["F_N"].tolist() == pytest.approx([math.sqrt(5.0), 5.0])
    assert data.forces(1).empty


MEASURES = """
name: m
steps:
  - {kind: wait, id: a, duration_s: 1}
measures:
  peak: {signal: F_N, reduce: max, from: {t_s: 0.2}, to: {t_s: 0.3}}
  bend: {signal: F1_y_deg, reduce: max, from: {t_s: 0.2}, to: {t_s: 0.3}}
"""


def test_force_measures_reduce_over_forces_csv_within_the_same_window() -> None:
    model = load_protocol_text(MEASURES).model
    t = np.round(np.arange(0, 11) * 0.1, 9)
    samples = pd.DataFrame({"t_s": t, "F_N": 0.1, "F1_y_deg": np.arange(11.0)})
    tf = np.round(np.arange(0, 1001) * 1e-3, 6)
    f = np.where((tf > 0.2) & (tf < 0.3), 1.0 + tf, 0.1)  # a peak between two ticks
    f[tf == 0.35] = 9.0  # outside the window
    forces = pd.DataFrame({"t_s": tf, "Fx_N": f, "Fy_N": 0.0, "Fz_N": 0.0, "F_N": f})
    got = evaluate_measures(model.measures, samples, [], model.steps, forces=forces)
    assert got["peak"] == pytest.approx(1.299)
    assert got["bend"] == 3.0  # not a force column: samples.csv, as before
    assert evaluate_measures(model.measures, samples, [], model.steps)["peak"] == 0.1
