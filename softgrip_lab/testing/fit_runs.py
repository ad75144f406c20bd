"""Small recorded runs for the tests of ``sglab twin fit``: made on a twin whose F1 stiffness and
kinetic wrap friction are perturbed (+20 %, -15 %), so that a fit from the default twin has
values to find."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import load_rig
from softgrip_lab.run.runner import run_loaded

SIM_RIG = Path(__file__).resolve().parents[2] / "protocols" / "rigs" / "sim.yaml"
"""The shipped twin's rig file: the runs perturb it, the fits start from it."""
K_F1 = "sim.fingers.F1.bending_stiffness_Nmm_per_deg"
MU_K = "sim.finger_object_mu_kinetic"
FACTORS = {K_F1: 1.20, MU_K: 0.85}

# F1 alone at two force levels, twice each: contact force (N) follows F1's stiffness
SINGLE = """
name: fit_single
parameters: {mu: 0}
sweep:
  grid: {mu: {start: 1, stop: 4, step: 3}}
  repeats: 2
object: {radius_mm: 20, x_mm: 0, y_mm: 150, mount: loadcell}
steps:
  - {kind: ramp, finger: F1, slope_deg_s: 4.0}
  - {kind: wait_for_contact, finger: F1, timeout_s: 60, then_mu: "${mu}"}
  - {kind: wait, id: settle, duration_s: 4}
measures:
  contact_force_N:
    signal: F_N
    reduce: mean
    from: {step: settle, offset_s: 2}
    to: {step: settle, edge: end}
"""

# a power grasp pulled out, twice: the peak (N) follows the stiffness and the wrap friction
PULL = """
name: fit_pull
parameters: {mu: 3}
sweep: {repeats: 2}
object: {radius_mm: 20, height_mm: 84, x_mm: 0, y_mm: 62.5, mount: arm}
steps:
  - {kind: ramp, finger: F1, slope_deg_s: 4.0}
  - {kind: wait_for_contact, finger: F1, timeout_s: 60, then_mu: "${mu}"}
  - {kind: ramp, finger: F2, slope_deg_s: 4.0}
  - {kind: wait_for_contact, finger: F2, timeout_s: 60, then_mu: "${mu}"}
  - {kind: wait, id: settle, duration_s: 2}
  - {kind: pull, id: pull, axis: -Y, speed_mm_s: 50, distance_mm: 120}
measures:
  peak_pullout_N:
    signal: F_N
    reduce: max
    from: {step: pull}
    to: {step: pull, edge: end}
"""


@dataclass(frozen=True)
class Recorded:
    """The perturbed rig, the true values of the fitted parameters, and the two runs."""

    rig: Path
    truth: dict[str, float]
    single: Path
    pull: Path


def perturbed_rig(folder: Path) -> tuple[Path, dict[str, float]]:
    """sim.yaml with F1's stiffness and the kinetic wrap friction scaled by FACTORS."""
    data = yaml.safe_load(SIM_RIG.read_text(encoding="utf-8"))
    default, _ = load_rig(SIM_RIG)
    k = default.sim.fingers["F1"].bending_stiffness_Nmm_per_deg * FACTORS[K_F1]
    mu = default.sim.finger_object_mu_kinetic * FACTORS[MU_K]
    data["sim"]["fingers"]["F1"]["bending_stiffness_Nmm_per_deg"] = k
    data["sim"]["finger_object_mu_kinetic"] = mu
    path = folder / "perturbed.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return path, {K_F1: k, MU_K: mu}


def record_fit_runs(folder: Path) -> Recorded:
    """The two small runs (6 trials) recorded on the perturbed twin into ``folder``, seed 0."""
    rig_path, truth = perturbed_rig(folder)
    rig, _ = load_rig(rig_path)
    dirs = []
    for name, text in (("single", SINGLE), ("pull", PULL)):
        loaded = load_protocol_text(text, f"{name}.yaml")
        run = run_loaded(loaded, rig, str(rig_path), folder / name, seed=0)
        if run.status != "completed":
            raise RuntimeError(f"{name}: the perturbed twin's run failed: {run.manifest.reason}")
        dirs.append(run.dir)
    return Recorded(rig_path, truth, dirs[0], dirs[1])
