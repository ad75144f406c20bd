"""Notebook-style use of the Python API: run a short pull-out sweep, then plot its summary.

Run it as a script (``python examples/notebook_pullout.py [OUT_DIR]``) or cell by cell.
"""

# %% Run two points of the pull-out sweep (mu pinned by an override, 5 repeats each).
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed
import matplotlib.pyplot as plt

import softgrip_lab as sg

here = Path(__file__).resolve().parent
out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("reports/notebook_pullout")
protocol = here.parent / "protocols" / "pullout_sweep.yaml"

runs = [
    sg.run_protocol(protocol, out=out / f"mu{mu}", overrides={"mu": mu}, seed=1) for mu in (0, 5)
]

# %% Combine the summaries and look at the peak pull-out force per mu.
import pandas as pd

summary = pd.concat([r.summary.assign(mu=mu) for r, mu in zip(runs, (0, 5))])
print(summary[["trial", "mu", "status", "peak_pullout_N"]].to_string(index=False))

# %% One trial's time series, read back from disk.
data = sg.load_run(runs[-1].dir)
samples = data.samples(0)
fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
ax1.plot(samples["t_s"], samples["F1_y_deg"], label="F1 y")
ax1.plot(samples["t_s"], samples["F2_y_deg"], label="F2 y")
ax1.set_ylabel("bending (deg)")
ax1.legend()
ax2.plot(samples["t_s"], samples["F_N"])
ax2.set_ylabel("force (N)")
ax2.set_xlabel("time (s)")
fig.savefig(out / "pullout_trial.png", dpi=100)
print(out / "pullout_trial.png")
