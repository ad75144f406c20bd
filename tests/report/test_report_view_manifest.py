"""The report's view reads the manifest through the model and goes on without a bad one."""

from __future__ import annotations

import json
from pathlib import Path

from softgrip_lab.report.view import load_view


def _run(tmp_path: Path, manifest: dict) -> Path:
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    (tmp_path / "summary.csv").write_text("trial,repeat,mu,status,reason\n0,0,0.5,completed,\n")
    return tmp_path


def test_the_manifest_fields_reach_the_view(tmp_path: Path) -> None:
    view = load_view(_run(tmp_path, {"status": "aborted", "reason": "Ctrl-C", "n_trials": 3}))
    assert view.manifest.status == "aborted" and view.swept == ["mu"]
    assert "the run was aborted: Ctrl-C" in view.notes
    assert "1 of 3 trials have data; the rest never started" in view.notes


def test_a_manifest_of_the_wrong_types_is_a_note_not_an_error(tmp_path: Path) -> None:
    view = load_view(_run(tmp_path, {"n_trials": "many", "swept": ["x"]}))
    assert view.manifest.is_blank and view.swept == ["mu"]  # from summary.csv, not the manifest
    (note,) = [n for n in view.notes if n.startswith("manifest.json is unreadable")]
    assert "field 'n_trials' = 'many' is not an integer" in note
