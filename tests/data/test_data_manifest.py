"""The run manifest model: manifests written before it still load and write back unchanged;
corrupt ones are named; unknown keys and later schema versions are handled on purpose."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.data.manifest import (
    SCHEMA_VERSION,
    ExecutorRecord,
    RunManifest,
    manifest_of,
    read_manifest,
    write_manifest,
)
from softgrip_lab.data.manifest_check import manifest_checksums
from softgrip_lab.data.writer import RunWriter

FIXTURES = Path(__file__).parent / "fixtures"
#: Written by ``sglab`` before the model existed (commit 7053bcf): a run interrupted then
#: resumed, one with an injected fault, one with a vary: section, one with --set.
WRITTEN_BEFORE = sorted(FIXTURES.glob("manifest_*.json"))

#: The layout of the first runs (no overrides, checksums, pid, executor, fingers...).
FIRST_LAYOUT = {
    "protocol": "light_touch",
    "protocol_path": "protocols/light_touch.yaml",
    "protocol_sha256": "ab" * 32,
    "rig": {
        "name": "sim",
        "Ts_s": 0.1,
        "clock": "simulated",
        "devices": {"bending": "sim", "valves": "sim", "loadcell": "sim", "arm": "stub"},
    },
    "seed": 0,
    "version": "0.1.0",
    "parameters": {},
    "swept": [],
    "n_trials": 1,
    "start_utc": "2024-05-01T12:00:00.000Z",
    "end_utc": "2024-05-01T12:00:01.000Z",
    "status": "completed",
    "reason": None,
    "trials_done": 1,
    "timing": {"max_lateness_ms": 0.0, "overruns": 0},
}


def _run_dir(tmp_path: Path, data: object) -> Path:
    (tmp_path / "manifest.json").write_text(json.dumps(data, indent=2))
    return tmp_path


def test_the_fixtures_are_there() -> None:
    assert len(WRITTEN_BEFORE) == 4


@pytest.mark.parametrize("path", WRITTEN_BEFORE, ids=lambda p: p.stem)
def test_a_manifest_written_before_the_model_loads_and_writes_back_the_same(
    path: Path, tmp_path: Path
) -> None:
    shutil.copy(path, tmp_path / "manifest.json")
    raw = json.loads(path.read_text())
    manifest = read_manifest(tmp_path, checksums=True)  # its checksums still match
    assert manifest.to_json_dict() == raw
    # same keys, in the same order, and the same JSON text for each value
    write_manifest(tmp_path, manifest)
    again = json.loads((tmp_path / "manifest.json").read_text())
    assert list(again) == list(raw)
    assert (tmp_path / "manifest.json").read_text() == json.dumps(raw, indent=2) + "\n"
    assert "schema_version" not in again  # version 1 says nothing (the JSON stays as it was)


def test_typed_fields_of_a_written_manifest() -> None:
    manifest = manifest_of(json.loads((FIXTURES / "manifest_resumed.json").read_text()), "f")
    assert manifest.schema_version == SCHEMA_VERSION == 1
    assert (manifest.status, manifest.seed, manifest.n_trials) == ("completed", 3, 6)
    assert manifest.rig.controller.d_bias_pct == 20.0 and manifest.rig.path == "<built-in sim>"
    assert manifest.executor == ExecutorRecord(kind="local", workers=1)
    assert manifest.resumed is not None and manifest.resumed[0].set_aside == ["interrupted/001-1"]
    assert manifest.fingers is not None and manifest.fingers["F2"].e_tr_deg == 4.71
    faults = manifest_of(json.loads((FIXTURES / "manifest_faults.json").read_text()), "f")
    assert faults.rig.faults == [
        {"at_s": 1.0, "trials": [3], "device": "loadcell", "fault": "status_fault"}
    ]


def test_the_first_layout_loads_with_defaults_and_stays_as_it_was(tmp_path: Path) -> None:
    manifest = read_manifest(_run_dir(tmp_path, FIRST_LAYOUT), checksums=True)
    assert manifest.rig.controller.d_bias_pct == 20.0  # no controller recorded: the default
    assert manifest.overrides is None and manifest.checksums is None and manifest.pid is None
    assert manifest.to_json_dict() == FIRST_LAYOUT


def test_numbers_keep_their_type_so_checksums_survive_a_rewrite(tmp_path: Path) -> None:
    data = {**FIRST_LAYOUT, "rig": {**FIRST_LAYOUT["rig"], "Ts_s": 1, "controller": {}}}
    data["rig"]["controller"] = {"d_bias_pct": 20, "K_t": 0.066}
    data["checksums"] = manifest_checksums(data)
    manifest = read_manifest(_run_dir(tmp_path, data), checksums=True)
    assert manifest.rig.Ts_s == 1 and isinstance(manifest.rig.Ts_s, int)
    write_manifest(tmp_path, manifest.updated(status="running"))
    assert read_manifest(tmp_path, checksums=True).rig.controller.d_bias_pct == 20


def test_unknown_keys_are_kept_in_place_of_a_newer_writer(tmp_path: Path) -> None:
    """A field a later softgrip-lab adds reads here and is written back (extra="allow")."""
    data = {**FIRST_LAYOUT, "camera": {"fps": 30}, "rig": {**FIRST_LAYOUT["rig"], "gpu": True}}
    manifest = read_manifest(_run_dir(tmp_path, data))
    assert manifest.model_extra == {"camera": {"fps": 30}}
    assert manifest.updated(reason="x").to_json_dict() == {**data, "reason": "x"}


def test_a_later_schema_version_is_refused_by_name(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="schema_version 2; this softgrip-lab reads up to 1"):
        read_manifest(_run_dir(tmp_path, {**FIRST_LAYOUT, "schema_version": 2}))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ({"seed": "five"}, "field 'seed' = 'five' is not an integer"),
        ({"seed": True}, "field 'seed' = 'True' is not an integer"),
        ({"seed": None}, "field 'seed' = 'None' is not an integer"),
        ({"n_trials": -1}, "field 'n_trials' = -1 is negative"),
        ({"swept": "mu"}, "field 'swept' = 'mu' is not a list"),
        ({"rig": []}, "field 'rig' = '\\[\\]' is not an object"),
        ({"rig": {"Ts_s": "fast"}}, "field 'rig.Ts_s' = 'fast' is not a number"),
        ({"status": "paused"}, "field 'status' = 'paused': Input should be 'running'"),
    ],
)
def test_a_field_of_the_wrong_type_is_named(tmp_path: Path, edit: dict, message: str) -> None:
    run = _run_dir(tmp_path, {**FIRST_LAYOUT, **edit})
    with pytest.raises(ConfigError, match=f"^{tmp_path}: manifest.json is corrupt: {message}"):
        read_manifest(run)


def test_missing_corrupt_and_non_object_manifests_name_the_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=f"not a run directory: no manifest.json in {tmp_path}"):
        read_manifest(tmp_path)
    (tmp_path / "manifest.json").write_text('{"status": ')
    with pytest.raises(ConfigError, match=r"manifest\.json:1:\d+: manifest.json is corrupt: bad"):
        read_manifest(tmp_path)
    (tmp_path / "manifest.json").write_text("[]")
    with pytest.raises(ConfigError, match="--resume x: manifest.json is corrupt: it holds a list"):
        read_manifest(tmp_path, where="--resume x")


def test_a_changed_resume_field_is_refused_only_when_checksums_are_asked(tmp_path: Path) -> None:
    data = {**FIRST_LAYOUT, "checksums": manifest_checksums(FIRST_LAYOUT), "seed": 6}
    run = _run_dir(tmp_path, data)
    assert read_manifest(run).seed == 6  # a report reads it
    with pytest.raises(ConfigError, match="field 'seed' was changed after the run started"):
        read_manifest(run, checksums=True)


def test_the_writer_writes_through_the_model(tmp_path: Path) -> None:
    writer = RunWriter(tmp_path)
    writer.start_manifest(RunManifest(protocol="p", seed=2))
    writer.update_manifest(executor=ExecutorRecord(kind="local", workers=2))
    with pytest.raises(ValueError, match="workers"):
        writer.update_manifest(executor={"kind": "local", "workers": "two"})
    writer.finish("completed", trials_done=0)
    written = read_manifest(tmp_path)
    assert written == writer.manifest
    assert (written.status, written.executor, written.trials_done) == (
        "completed",
        ExecutorRecord(kind="local", workers=2),
        0,
    )
