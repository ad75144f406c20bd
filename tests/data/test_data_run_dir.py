"""make_run_dir: safe protocol names, timestamped default folders, explicit --out folders."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta, timezone
from pathlib import Path

import pytest

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.data import make_run_dir

NOW = datetime(2024, 5, 1, 12, 34, 56, 789000, tzinfo=UTC)


@pytest.mark.parametrize(
    "name", ["", ".", "..", "../x", "a/b", "a\\b", "/abs", "a b", "µ", "x\n", "a:b", "~"]
)
def test_unsafe_protocol_names_are_refused(tmp_path: Path, name: str) -> None:
    root = tmp_path / "root"
    with pytest.raises(ConfigError, match="protocol name"):
        make_run_dir(None, name, root=root, now=NOW)
    assert not root.exists()
    assert [p.name for p in tmp_path.iterdir()] == []


@pytest.mark.parametrize("name", ["pull_out-sweep.v2", "A", "...", "-x"])
def test_safe_names_stay_inside_root(tmp_path: Path, name: str) -> None:
    run = make_run_dir(None, name, root=tmp_path, now=NOW)
    assert run.resolve().is_relative_to(tmp_path.resolve())
    assert run.parent.name == name


def test_default_is_timestamped_under_root(tmp_path: Path) -> None:
    run = make_run_dir(None, "light_touch", root=tmp_path / "reports", now=NOW)
    assert run == tmp_path / "reports" / "light_touch" / "20240501T123456Z"
    assert run.is_dir() and [p.name for p in run.iterdir()] == [".sglab.lock"]  # the claim


def test_existing_timestamp_gets_numbered_suffix(tmp_path: Path) -> None:
    runs = [make_run_dir(None, "p", root=tmp_path, now=NOW) for _ in range(3)]
    assert [r.name for r in runs] == [
        "20240501T123456Z",
        "20240501T123456Z-2",
        "20240501T123456Z-3",
    ]
    assert all(r.is_dir() for r in runs)


def test_timestamp_is_utc(tmp_path: Path) -> None:
    cest = timezone(timedelta(hours=2))
    run = make_run_dir(None, "p", root=tmp_path, now=datetime(2024, 5, 1, 14, 0, 0, tzinfo=cest))
    assert run.name == "20240501T120000Z"
    naive = make_run_dir(None, "q", root=tmp_path, now=datetime(2024, 5, 1, 14, 0, 0))
    assert naive.name == "20240501T140000Z"


def test_default_now_is_current_utc(tmp_path: Path) -> None:
    before = datetime.now(UTC).replace(microsecond=0)
    run = make_run_dir(None, "p", root=tmp_path)
    after = datetime.now(UTC)
    stamp = datetime.strptime(run.name, "%Y%m%dT%H%M%SZ").replace(tzinfo=UTC)
    assert before <= stamp <= after


def test_out_is_created_and_used(tmp_path: Path) -> None:
    out = tmp_path / "a" / "b" / "run"
    assert make_run_dir(out, "ignored/even bad", root=tmp_path / "r", now=NOW) == out
    assert out.is_dir()
    assert not (tmp_path / "r").exists()


def test_out_existing_empty_is_accepted(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    assert make_run_dir(out, "p") == out


def test_out_not_empty_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "manifest.json").write_text("{}")
    with pytest.raises(ConfigError) as info:
        make_run_dir(out, "p")
    assert str(info.value) == f"output folder {out} is not empty; choose another --out"
    assert (out / "manifest.json").read_text() == "{}"


def test_out_that_is_a_file_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "run"
    out.write_text("x")
    with pytest.raises(ConfigError, match="not a folder"):
        make_run_dir(out, "p")
