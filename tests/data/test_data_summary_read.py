"""read_recorded: summary.csv read back as the run wrote it, for --resume and sglab report."""

from __future__ import annotations

from pathlib import Path

import pytest

from softgrip_lab.core.errors import ValidationFailed
from softgrip_lab.data.summary import read_recorded

TEXT = "trial,repeat,mu,status,reason\n0,0,0.5,completed,\n1,0,1.0,failed,timeout\n2,0,1.5,comp"


def test_rows_stay_text_and_a_cut_short_line_is_no_row(tmp_path: Path) -> None:
    (tmp_path / "summary.csv").write_text(TEXT)
    recorded = read_recorded(tmp_path)
    assert recorded.columns == ["trial", "repeat", "mu", "status", "reason"]
    assert [line for line, _ in recorded.rows] == [2, 3]
    assert recorded.rows[0][1] == {
        "trial": "0",
        "repeat": "0",
        "mu": "0.5",
        "status": "completed",
        "reason": "",
    }
    assert sorted(recorded.by_trial()) == [0, 1]
    assert recorded.by_trial()[1]["reason"] == "timeout"


def test_no_file_no_rows(tmp_path: Path) -> None:
    recorded = read_recorded(tmp_path)
    assert recorded.columns is None and recorded.rows == [] and recorded.by_trial() == {}
    (tmp_path / "summary.csv").write_text("trial,status\n0,comp")  # the header alone is whole
    assert read_recorded(tmp_path).columns == ["trial", "status"]


def test_by_trial_skips_non_numbers_and_keeps_the_last_of_a_trial_twice(tmp_path: Path) -> None:
    (tmp_path / "summary.csv").write_text("trial,status\nx,completed\n0,failed\n0,completed\n")
    recorded = read_recorded(tmp_path)
    assert len(recorded.rows) == 3  # --resume sees each line, to refuse what is wrong
    assert recorded.by_trial() == {0: {"trial": "0", "status": "completed"}}


def test_a_binary_summary_is_a_located_error(tmp_path: Path) -> None:
    (tmp_path / "summary.csv").write_bytes(b"trial,status\n0,\xff\n")
    with pytest.raises(ValidationFailed, match=r"summary\.csv:2:3: not UTF-8 text"):
        read_recorded(tmp_path)
