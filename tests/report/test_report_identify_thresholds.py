"""`sglab identify` on the twin's thresholds run gives back the rig's contact thresholds.

The default rig states the paper's e_tr (3.88 / 4.71 deg, Fig. 3); the twin is calibrated so that
its free fingers' 80th percentile of |e_t| lands on them, so the calibration a lab would take
from the twin's thresholds run must give them back, within 5 %, at every seed 0 to 4.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner

from softgrip_lab.cli import cli
from softgrip_lab.rig.rigfile import load_rig
from softgrip_lab.run.runner import run_protocol

ROOT = Path(__file__).resolve().parents[2]
THRESHOLDS = ROOT / "protocols" / "calibration" / "thresholds.yaml"


@pytest.mark.parametrize("seed", [0, 1, 2, 3, 4])
def test_identify_on_the_thresholds_run_gives_the_rigs_e_tr(seed: int, tmp_path: Path) -> None:
    run = run_protocol(THRESHOLDS, out=tmp_path / "tri", seed=seed)
    cal = tmp_path / "calibration.yaml"
    result = CliRunner().invoke(cli, ["identify", str(run.dir), "--out", str(cal)])
    assert result.exit_code == 0, result.output
    written = yaml.safe_load(cal.read_text())["fingers"]
    rig = load_rig(None, THRESHOLDS)[0]
    for f in ("F1", "F2"):
        assert written[f]["e_tr_deg"] == pytest.approx(rig.fingers[f].e_tr_deg, rel=0.05), f
    assert (rig.fingers["F1"].e_tr_deg, rig.fingers["F2"].e_tr_deg) == (3.88, 4.71)
