"""RunWriter and TrialWriter: manifest lifecycle, sample and event streaming, flushing, summary."""

from __future__ import annotations

import json
import math
import os
from datetime import UTC, datetime, timedelta
from pathlib import Path

import numpy as np
import pytest

from softgrip_lab.data import FLUSH_INTERVAL_S, RunManifest, RunWriter, format_field, writer

COLUMNS = ["t_s", "step", "F1_y_deg", "F1_mode", "F1_contact", "n"]


class FakeMonotonic:
    """A monotonic clock the test advances by hand."""

    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture
def clock(monkeypatch: pytest.MonkeyPatch) -> FakeMonotonic:
    fake = FakeMonotonic()
    monkeypatch.setattr(writer.time, "monotonic", fake)
    return fake


def _disk(path: Path) -> str:
    """What another process would read now."""
    with open(path, encoding="utf-8", newline="") as fh:
        return fh.read()


# ---------------------------------------------------------------- formatting


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (0.1 + 0.2, "0.30000000000000004"),
        (1.0, "1.0"),
        (-0.0, "-0.0"),
        (1e-300, "1e-300"),
        (float("nan"), "nan"),
        (float("inf"), "inf"),
        (float("-inf"), "-inf"),
        (7, "7"),
        (True, "1"),
        (False, "0"),
        (None, ""),
        ("tracking", "tracking"),
        ("a,b", '"a,b"'),
        ('say "hi"', '"say ""hi"""'),
        ("two\nlines", '"two\nlines"'),
        (np.float64(0.1), "0.1"),
        (np.float32(0.5), "0.5"),
        (np.int64(-3), "-3"),
        (np.bool_(True), "1"),
        (Path("x"), "x"),
    ],
)
def test_format_field(value: object, text: str) -> None:
    assert format_field(value) == text


def test_float_fields_round_trip_exactly() -> None:
    rng = np.random.default_rng(1)
    values = np.concatenate([rng.normal(size=2000) * 10.0 ** rng.integers(-30, 30, 2000)])
    for v in values.tolist():
        assert float(format_field(v)) == v


# ---------------------------------------------------------------- samples


def test_header_is_written_and_flushed_at_creation(tmp_path: Path) -> None:
    run = RunWriter(tmp_path)
    with run.trial(0, COLUMNS) as trial:
        assert _disk(trial.dir / "samples.csv") == "t_s,step,F1_y_deg,F1_mode,F1_contact,n\n"
        assert _disk(trial.dir / "events.jsonl") == ""


def test_trial_folders_are_zero_padded_from_zero(tmp_path: Path) -> None:
    run = RunWriter(tmp_path)
    for i in (0, 7, 123):
        run.trial(i, COLUMNS).close()
    assert sorted(p.name for p in (tmp_path / "trials").iterdir()) == ["000", "007", "123"]


@pytest.mark.parametrize("index", [-1, 1.0, True, "1"])
def test_bad_trial_index_is_refused(tmp_path: Path, index: object) -> None:
    with pytest.raises(ValueError, match="trial index"):
        RunWriter(tmp_path).trial(index, COLUMNS)  # type: ignore[arg-type]


def test_trial_is_never_overwritten(tmp_path: Path) -> None:
    run = RunWriter(tmp_path)
    run.trial(0, COLUMNS).close()
    with pytest.raises(FileExistsError):
        run.trial(0, COLUMNS)


@pytest.mark.parametrize("columns", [[], ["a", "a"], ["a", ""]])
def test_bad_columns_are_refused(tmp_path: Path, columns: list[str]) -> None:
    with pytest.raises(ValueError, match="column"):
        RunWriter(tmp_path).trial(0, columns)


def test_rows_are_formatted_exactly(tmp_path: Path) -> None:
    with RunWriter(tmp_path).trial(0, COLUMNS) as trial:
        trial.append((0.1, "ramp", 1 / 3, "tracking", False, 0))
        trial.append([0.2, "hold, then pull", float("nan"), "force", True, None])
    assert _disk(trial.dir / "samples.csv").splitlines()[1:] == [
        "0.1,ramp,0.3333333333333333,tracking,0,0",
        '0.2,"hold, then pull",nan,force,1,',
    ]


def test_wrong_row_length_is_refused(tmp_path: Path) -> None:
    trial = RunWriter(tmp_path).trial(0, COLUMNS)
    with pytest.raises(ValueError, match="6 columns"):
        trial.append((0.1, "ramp"))
    trial.close()
    assert _disk(trial.dir / "samples.csv").count("\n") == 1


def test_rows_reach_disk_after_flush_interval_before_close(
    tmp_path: Path, clock: FakeMonotonic
) -> None:
    trial = RunWriter(tmp_path).trial(0, COLUMNS)
    path = trial.dir / "samples.csv"
    header = _disk(path)
    for i in range(10):
        trial.append((i * 0.1, "s", 1.5, "idle", False, i))
    # Buffered, not yet flushed: this shows the flush below is due to the clock.
    assert _disk(path) == header
    clock.t += 1.1
    trial.append((1.0, "s", 1.5, "idle", False, 10))
    lines = _disk(path).splitlines()
    assert len(lines) == 12 and lines[-1] == "1.0,s,1.5,idle,0,10"
    # Flushing restarts the interval: rows right after a flush stay buffered again.
    trial.append((1.1, "s", 1.5, "idle", False, 11))
    assert len(_disk(path).splitlines()) == 12
    clock.t += FLUSH_INTERVAL_S
    trial.append((1.2, "s", 1.5, "idle", False, 12))
    assert len(_disk(path).splitlines()) == 14
    trial.close()


def test_flush_interval_is_at_most_one_second() -> None:
    assert 0 < FLUSH_INTERVAL_S <= 1.0


def test_close_flushes_and_is_idempotent(tmp_path: Path, clock: FakeMonotonic) -> None:
    trial = RunWriter(tmp_path).trial(0, COLUMNS)
    trial.append((0.0, "s", 1.0, "idle", False, 0))
    trial.close()
    trial.close()
    assert trial.closed
    assert len(_disk(trial.dir / "samples.csv").splitlines()) == 2


def test_exception_inside_with_still_closes_and_flushes(
    tmp_path: Path, clock: FakeMonotonic
) -> None:
    with pytest.raises(RuntimeError, match="boom"), RunWriter(tmp_path).trial(0, COLUMNS) as trial:
        trial.append((0.0, "s", 1.0, "idle", False, 0))
        trial.event("warning", 0.0, message="about to fail")
        raise RuntimeError("boom")
    assert trial.closed
    assert len(_disk(trial.dir / "samples.csv").splitlines()) == 2
    assert len(_disk(trial.dir / "events.jsonl").splitlines()) == 1


def test_append_after_close_fails(tmp_path: Path) -> None:
    trial = RunWriter(tmp_path).trial(0, COLUMNS)
    trial.close()
    with pytest.raises(ValueError):
        trial.append((0.0, "s", 1.0, "idle", False, 0))


# ---------------------------------------------------------------- events


def test_events_are_flushed_immediately(tmp_path: Path, clock: FakeMonotonic) -> None:
    trial = RunWriter(tmp_path).trial(0, COLUMNS)
    trial.event("contact", 1.25, finger="F1", y_con=12.5, d_con=31.0)
    trial.event("mode", 1.25, finger="F1", mode="force", where=Path("p"), n=np.int64(3))
    lines = _disk(trial.dir / "events.jsonl").splitlines()
    trial.close()
    assert [json.loads(line) for line in lines] == [
        {"t_s": 1.25, "event": "contact", "finger": "F1", "y_con": 12.5, "d_con": 31.0},
        {"t_s": 1.25, "event": "mode", "finger": "F1", "mode": "force", "where": "p", "n": 3},
    ]
    assert lines[0].startswith('{"t_s": 1.25, "event": "contact"')


def test_event_multiline_text_stays_one_line(tmp_path: Path) -> None:
    with RunWriter(tmp_path).trial(0, COLUMNS) as trial:
        trial.event("error", 2.0, message="line 1\nline 2", value=float("nan"))
    (line,) = _disk(trial.dir / "events.jsonl").splitlines()
    record = json.loads(line)
    assert record["message"] == "line 1\nline 2" and math.isnan(record["value"])


@pytest.mark.parametrize("key", ["event", "t_s"])
def test_event_data_may_not_overwrite_record_fields(tmp_path: Path, key: str) -> None:
    with RunWriter(tmp_path).trial(0, COLUMNS) as trial, pytest.raises(ValueError, match=key):
        trial.event("x", 0.0, **{key: "y"})
    assert _disk(trial.dir / "events.jsonl") == ""


def test_event_data_may_use_the_name_kind(tmp_path: Path) -> None:
    with RunWriter(tmp_path).trial(0, COLUMNS) as trial:
        trial.event("step_start", 0.0, kind="ramp", index=0)
    assert json.loads(_disk(trial.dir / "events.jsonl")) == {
        "t_s": 0.0,
        "event": "step_start",
        "kind": "ramp",
        "index": 0,
    }


# ---------------------------------------------------------------- manifest


def _ticking(start: datetime) -> object:
    times = iter(start + timedelta(seconds=s) for s in range(100))
    return lambda: next(times)


def _manifest(run_dir: Path) -> dict[str, object]:
    return json.loads((run_dir / "manifest.json").read_text())


def test_manifest_lifecycle(tmp_path: Path) -> None:
    run = RunWriter(tmp_path, utcnow=_ticking(datetime(2024, 5, 1, 12, tzinfo=UTC)))
    run.start_manifest(RunManifest(protocol="light_touch", sha256="ab" * 32, seed=3, ts=0.1))
    assert _manifest(tmp_path) == {
        "protocol": "light_touch",
        "sha256": "ab" * 32,
        "seed": 3,
        "ts": 0.1,
        "pid": os.getpid(),
        "start_utc": "2024-05-01T12:00:00.000Z",
        "end_utc": None,
        "status": "running",
        "reason": None,
    }
    run.update_manifest(seed=4, trials_done=1)
    run.finish("aborted", "operator pressed Ctrl-C", trials_done=2)
    m = _manifest(tmp_path)
    # the model's fields in its order, then the keys it does not know, as given
    assert list(m) == [
        "protocol",
        "seed",
        "pid",
        "start_utc",
        "end_utc",
        "status",
        "reason",
        "trials_done",
        "sha256",
        "ts",
    ]
    assert m["seed"] == 4 and m["trials_done"] == 2
    assert m["end_utc"] == "2024-05-01T12:00:01.000Z"
    assert (m["status"], m["reason"]) == ("aborted", "operator pressed Ctrl-C")
    assert run.manifest.to_json_dict() == m


def test_manifest_is_pretty_and_floats_round_trip(tmp_path: Path) -> None:
    run = RunWriter(tmp_path)
    run.start_manifest(RunManifest(a=0.1 + 0.2, b=1e-17, c=np.float64(2 / 3)))
    text = (tmp_path / "manifest.json").read_text()
    assert text.startswith('{\n  "') and '\n  "a": 0.30000000000000004,\n' in text
    m = _manifest(tmp_path)
    assert (m["a"], m["b"], m["c"]) == (0.1 + 0.2, 1e-17, 2 / 3)
    assert m["start_utc"].endswith("Z")


def test_manifest_default_clock_is_utc_now(tmp_path: Path) -> None:
    before = datetime.now(UTC) - timedelta(seconds=1)
    run = RunWriter(tmp_path)
    run.start_manifest()
    run.finish("completed")
    m = _manifest(tmp_path)
    for key in ("start_utc", "end_utc"):
        moment = datetime.strptime(m[key], "%Y-%m-%dT%H:%M:%S.%fZ").replace(tzinfo=UTC)
        assert before <= moment <= datetime.now(UTC)
    assert m["status"] == "completed" and m["reason"] is None


@pytest.mark.parametrize("key", ["status", "start_utc", "end_utc", "reason"])
def test_reserved_manifest_keys_are_refused(tmp_path: Path, key: str) -> None:
    run = RunWriter(tmp_path)
    with pytest.raises(ValueError, match=key):
        run.start_manifest(RunManifest(**{key: "running" if key == "status" else "x"}))
    run.start_manifest()
    with pytest.raises(ValueError, match=key):
        run.update_manifest(**{key: "x"})


def test_finish_refuses_unknown_status(tmp_path: Path) -> None:
    run = RunWriter(tmp_path)
    run.start_manifest()
    with pytest.raises(ValueError, match="status"):
        run.finish("running")  # type: ignore[arg-type]
    assert _manifest(tmp_path)["status"] == "running"


def test_manifest_must_be_started_first(tmp_path: Path) -> None:
    with pytest.raises(RuntimeError, match="start_manifest"):
        RunWriter(tmp_path).update_manifest(x=1)


def test_write_protocol(tmp_path: Path) -> None:
    RunWriter(tmp_path).write_protocol("name: p\nsteps: []\n")
    assert (tmp_path / "protocol.yaml").read_text() == "name: p\nsteps: []\n"


# ---------------------------------------------------------------- summary


def test_summary_columns_in_order_missing_empty(tmp_path: Path) -> None:
    run = RunWriter(tmp_path)
    columns = ["trial", "repeat", "mu", "status", "peak_N"]
    run.write_summary([{"trial": 0, "repeat": 0, "mu": 0.5, "status": "completed"}], columns)
    assert (
        tmp_path / "summary.csv"
    ).read_text() == "trial,repeat,mu,status,peak_N\n0,0,0.5,completed,\n"
    rows = [
        {"peak_N": 0.25, "status": "completed", "mu": 0.5, "repeat": 0, "trial": 0},
        {"trial": 1, "repeat": 1, "mu": 1.0, "status": "failed", "peak_N": float("nan")},
    ]
    run.write_summary(rows, columns)
    assert (tmp_path / "summary.csv").read_text().splitlines() == [
        "trial,repeat,mu,status,peak_N",
        "0,0,0.5,completed,0.25",
        "1,1,1.0,failed,nan",
    ]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.csv"]


def test_summary_unknown_key_is_refused_and_old_file_kept(tmp_path: Path) -> None:
    run = RunWriter(tmp_path)
    run.write_summary([{"trial": 0}], ["trial"])
    with pytest.raises(ValueError, match="peak_N"):
        run.write_summary([{"trial": 0}, {"trial": 1, "peak_N": 1.0}], ["trial"])
    assert (tmp_path / "summary.csv").read_text() == "trial\n0\n"
