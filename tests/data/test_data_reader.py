"""load_run: writer -> reader round trip, identical bytes for identical input, cut-short runs."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.data import RunManifest, RunWriter, load_run

COLUMNS = ["t_s", "step", "F1_y_deg", "F1_mode", "F1_contact", "n", "note"]


def _rows(n: int, seed: int = 0) -> list[tuple[object, ...]]:
    rng = np.random.default_rng(seed)
    modes = ["idle", "tracking", "force"]
    return [
        (
            k * 0.1,
            "NA" if k % 7 == 0 else "ramp_F1",
            float(rng.normal()) * 10.0 ** int(rng.integers(-20, 20)),
            modes[k % 3],
            bool(k % 2),
            int(rng.integers(-(10**12), 10**12)),
            'a, "b"' if k % 5 == 0 else None,
        )
        for k in range(n)
    ]


def _write_run(run_dir: Path, rows: list[tuple[object, ...]]) -> RunWriter:
    run = RunWriter(run_dir, utcnow=lambda: pd.Timestamp("2024-05-01T12:00:00Z").to_pydatetime())
    run.write_protocol("name: demo\n")
    run.start_manifest(RunManifest(protocol="demo", seed=1, ts=0.1))
    with run.trial(0, COLUMNS) as trial:
        trial.event("step_start", 0.0, index=0, kind="ramp")
        for row in rows:
            trial.append(row)
        trial.event("contact", 1.5, finger="F1", y_con=1 / 3, d_con=30.0)
    run.write_summary(
        [{"trial": 0, "repeat": 0, "mu": 0.5, "status": "completed", "peak_N": 0.1 + 0.2}],
        ["trial", "repeat", "mu", "status", "peak_N"],
    )
    run.finish("completed")
    return run


def test_round_trip_values_and_types(tmp_path: Path) -> None:
    rows = _rows(500)
    _write_run(tmp_path, rows)
    data = load_run(str(tmp_path))
    assert data.dir == tmp_path
    assert data.manifest.status == "completed" and data.manifest.ts == 0.1
    assert data.trial_indexes == [0]
    assert data.protocol_text == "name: demo\n"
    df = data.samples(0)
    assert list(df.columns) == COLUMNS and len(df) == len(rows)
    expected = pd.DataFrame(rows, columns=COLUMNS)
    for col in ("t_s", "F1_y_deg"):
        assert df[col].dtype == np.float64
        assert df[col].tolist() == expected[col].tolist()  # exact, not approx
    assert df["F1_contact"].dtype == np.int64
    assert df["F1_contact"].tolist() == [int(v) for v in expected["F1_contact"]]
    assert df["n"].dtype == np.int64 and df["n"].tolist() == expected["n"].tolist()
    assert df["step"].tolist() == expected["step"].tolist()  # "NA" stays text
    assert df["F1_mode"].tolist() == expected["F1_mode"].tolist()
    notes = df["note"].tolist()
    assert notes[0] == 'a, "b"' and pd.isna(notes[1])


def test_nan_and_infinities_round_trip(tmp_path: Path) -> None:
    run = RunWriter(tmp_path)
    run.start_manifest()
    with run.trial(0, ["x", "y"]) as trial:
        trial.append((float("nan"), 1.0))
        trial.append((float("inf"), None))
        trial.append((float("-inf"), -0.0))
    df = load_run(tmp_path).samples(0)
    x, y = df["x"].tolist(), df["y"].tolist()
    assert math.isnan(x[0]) and x[1:] == [math.inf, -math.inf]
    assert y[0] == 1.0 and math.isnan(y[1]) and math.copysign(1, y[2]) == -1


def test_events_and_summary_round_trip(tmp_path: Path) -> None:
    _write_run(tmp_path, _rows(3))
    data = load_run(tmp_path)
    assert data.events(0) == [
        {"t_s": 0.0, "event": "step_start", "index": 0, "kind": "ramp"},
        {"t_s": 1.5, "event": "contact", "finger": "F1", "y_con": 1 / 3, "d_con": 30.0},
    ]
    s = data.summary
    assert list(s.columns) == ["trial", "repeat", "mu", "status", "peak_N"]
    assert s.iloc[0].tolist() == [0, 0, 0.5, "completed", 0.1 + 0.2]


def test_identical_input_gives_identical_bytes(tmp_path: Path) -> None:
    for name in ("a", "b"):
        _write_run(tmp_path / name, _rows(300, seed=5))
    files = ["manifest.json", "protocol.yaml", "summary.csv"]
    files += ["trials/000/samples.csv", "trials/000/events.jsonl"]
    for f in files:
        assert (tmp_path / "a" / f).read_bytes() == (tmp_path / "b" / f).read_bytes(), f
    _write_run(tmp_path / "c", _rows(300, seed=6))
    assert (tmp_path / "c" / files[3]).read_bytes() != (tmp_path / "a" / files[3]).read_bytes()


def test_not_a_run_directory(tmp_path: Path) -> None:
    with pytest.raises(ConfigError) as info:
        load_run(tmp_path)
    assert str(info.value) == f"not a run directory: no manifest.json in {tmp_path}"


def test_partial_run_without_summary_or_trials(tmp_path: Path) -> None:
    RunWriter(tmp_path).start_manifest(RunManifest(protocol="p"))
    data = load_run(tmp_path)
    assert data.manifest.status == "running"
    assert data.summary.empty and data.trial_indexes == [] and data.protocol_text is None
    with pytest.raises(ConfigError, match="no trial 0"):
        data.samples(0)


def test_trial_with_header_only(tmp_path: Path) -> None:
    run = RunWriter(tmp_path)
    run.start_manifest()
    run.trial(2, COLUMNS).close()
    (tmp_path / "trials" / "junk").mkdir()
    data = load_run(tmp_path)
    assert data.trial_indexes == [2]
    df = data.samples(2)
    assert df.empty and list(df.columns) == COLUMNS
    assert data.events(2) == []


def test_samples_cut_mid_line_drop_only_the_last_line(tmp_path: Path) -> None:
    _write_run(tmp_path, _rows(50))
    path = tmp_path / "trials" / "000" / "samples.csv"
    full = path.read_bytes()
    full_df = load_run(tmp_path).samples(0)
    line_ends = [i for i, b in enumerate(full) if b == ord("\n")]
    # Cut inside the header, inside several rows, and just before a newline.
    for cut in [3, line_ends[0] + 5, line_ends[10] + 1 + 4, line_ends[30] - 1, len(full) - 2]:
        path.write_bytes(full[:cut])
        complete_rows = sum(1 for e in line_ends if e < cut) - 1
        df = load_run(tmp_path).samples(0)
        if complete_rows < 0:
            assert df.empty
            continue
        assert len(df) == complete_rows
        pd.testing.assert_frame_equal(df, full_df.iloc[:complete_rows], check_dtype=False)


def test_events_truncated_last_line_is_skipped(tmp_path: Path) -> None:
    _write_run(tmp_path, _rows(3))
    path = tmp_path / "trials" / "000" / "events.jsonl"
    full = path.read_text()
    path.write_text(full[:-10])
    assert load_run(tmp_path).events(0) == [
        {"t_s": 0.0, "event": "step_start", "index": 0, "kind": "ramp"}
    ]
    path.write_text(full[:-1])  # only the newline lost: the record is complete
    assert len(load_run(tmp_path).events(0)) == 2


def test_events_corrupt_middle_line_is_an_error(tmp_path: Path) -> None:
    _write_run(tmp_path, _rows(3))
    path = tmp_path / "trials" / "000" / "events.jsonl"
    first, second = path.read_text().splitlines()
    path.write_text(first[:-5] + "\n" + second + "\n")
    with pytest.raises(ConfigError, match=r"events.jsonl:1:"):
        load_run(tmp_path).events(0)


def test_bad_manifest_json_is_a_config_error(tmp_path: Path) -> None:
    (tmp_path / "manifest.json").write_text('{"status": ')
    with pytest.raises(ConfigError, match="manifest.json:1:"):
        load_run(tmp_path)


_KILLED_WRITER = """
import sys, time
from pathlib import Path
from softgrip_lab.data import RunManifest, RunWriter
run = RunWriter(Path(sys.argv[1]))
run.start_manifest(RunManifest(protocol="killed"))
trial = run.trial(0, ["k", "x", "label"])
trial.event("step_start", 0.0, index=0)
print("ready", flush=True)
k = 0
while True:
    trial.append((k, k * 0.1, "row"))
    k += 1
    if k % 50 == 0:
        time.sleep(0.001)
"""


@pytest.mark.skipif(sys.platform == "win32", reason="needs SIGKILL")
def test_kill_9_loses_at_most_about_a_second(tmp_path: Path) -> None:
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    with subprocess.Popen(
        [sys.executable, "-c", _KILLED_WRITER, str(tmp_path)], stdout=subprocess.PIPE, env=env
    ) as proc:
        try:
            assert proc.stdout is not None and proc.stdout.readline() == b"ready\n"
            time.sleep(2.5)
        finally:
            proc.send_signal(signal.SIGKILL)
            proc.wait()
    data = load_run(tmp_path)
    assert data.manifest.status == "running"
    assert data.events(0) == [{"t_s": 0.0, "event": "step_start", "index": 0}]
    df = data.samples(0)
    # Rows flushed during the last ~FLUSH_INTERVAL_S survive, so well over a second's worth.
    assert len(df) > 1000
    assert df["k"].tolist() == list(range(len(df)))
    assert df["x"].tolist() == [k * 0.1 for k in range(len(df))]
    assert json.loads((tmp_path / "manifest.json").read_text())["protocol"] == "killed"
