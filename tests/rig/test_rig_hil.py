"""Hardware in the loop: the real valve-board and load-cell drivers against their emulators,
fed by the twin, on the real-time clock."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import pandas as pd
import pytest

from softgrip_lab.core.errors import VentFailed
from softgrip_lab.protocol.loader import load_protocol, load_protocol_text
from softgrip_lab.rig.assembly import RigHooks
from softgrip_lab.rig.rigfile import load_rig
from softgrip_lab.run.runner import run_loaded
from softgrip_lab.testing.hil import HilBench

ROOT = Path(__file__).resolve().parents[2]
SIM = load_rig(ROOT / "protocols" / "rigs" / "sim.yaml")[0]
FAST = {"slope_deg_s": 8}  # light_touch with faster ramps: ~28 s of real time
WATCHDOG_MS = 2000


@pytest.fixture
def bench():
    # A whole-machine stall (a load of 5 on 2 cores, a hypervisor's steal) silences the host
    # for a few hundred ms now and then, and the emulated firmware, on the same machine, sees
    # that; a real rig keeps its 300 ms, these tests are about data, not about the watchdog.
    b = HilBench(watchdog_ms=WATCHDOG_MS)
    yield b
    b.close()


def _contacts(run_dir: Path) -> dict[str, float]:
    lines = (run_dir / "trials" / "000" / "events.jsonl").read_text().splitlines()
    return {e["finger"]: e["t_s"] for e in map(json.loads, lines) if e["event"] == "contact"}


@pytest.mark.realtime
@pytest.mark.slow
def test_light_touch_on_real_drivers_matches_pure_simulation(bench, tmp_path) -> None:
    loaded = load_protocol(ROOT / "protocols" / "light_touch.yaml", FAST)
    # the operator confirms light_touch's prompt at once (a real rig needs someone to)
    hil = run_loaded(
        loaded,
        bench.rig(SIM),
        "hil",
        tmp_path / "hil",
        seed=0,
        operator=lambda message: None,
        hooks=bench.hooks,
    )
    sim = run_loaded(loaded, SIM, "sim", tmp_path / "sim", seed=0)
    assert hil.status == sim.status == "completed", hil.manifest.reason
    a, b = _contacts(hil.dir), _contacts(sim.dir)
    assert set(a) == set(b) == {"F1", "F2"}
    for f in a:
        assert abs(a[f] - b[f]) <= 1.0
    for m in ("F1_contact_force_N", "grasp_force_N"):
        assert hil.summary[m][0] < 0.1
    assert bench.board.duties() == {"F1": 0.0, "F2": 0.0}  # vented at the end
    assert hil.manifest.rig.clock == "realtime"
    assert bench.ft.commands  # the driver really spoke RDT to the emulated Net F/T


class CablePuller:
    """A world hook: once the trial's simulated time reaches ``at_s``, pull the board's cable
    (trial time, not wall time: the machine's load cannot move it)."""

    def __init__(self, bench: HilBench, at_s: float) -> None:
        self.bench, self.at_s, self.stop = bench, at_s, threading.Event()
        self.pulled = threading.Event()

    def __call__(self, world) -> None:
        threading.Thread(target=self._watch, args=(world,), daemon=True).start()

    def _watch(self, world) -> None:
        while world.t_s < self.at_s:
            if self.stop.wait(0.005):
                return
        self.bench.board.disconnect()
        self.pulled.set()


def _run_to_the_pull(bench: HilBench, text: str, folder: Path, attempts: int = 3) -> Path:
    """Run ``text`` with the cable pulled at 2.0 s of trial time until the run stops with
    VentFailed; a run that ended before the pull (the host stalled so long that the trial was
    aborted first: the scenario never happened) is run again. The run directory."""
    for attempt in range(attempts):
        hook = CablePuller(bench, at_s=2.0)
        hooks = bench.hooks + RigHooks(world=(hook,))
        run_dir = folder / f"run{attempt}"
        try:
            run_loaded(
                load_protocol_text(text), bench.rig(SIM), "hil", run_dir, seed=0, hooks=hooks
            )
        except VentFailed as exc:
            assert f"watchdog vents within {WATCHDOG_MS} ms" in str(exc), exc
            return run_dir
        finally:
            hook.stop.set()
        reason = json.loads((run_dir / "manifest.json").read_text())["reason"]
        # the cable was pulled and yet a vent was confirmed: that is the failure under test
        assert not hook.pulled.is_set(), f"no VentFailed after the cable was pulled: {reason}"
    pytest.fail(f"the trial never reached the pull at 2.0 s in {attempts} runs: {reason}")


@pytest.mark.realtime
def test_a_dead_serial_link_aborts_vents_and_keeps_the_data(bench, tmp_path) -> None:
    text = (
        "name: long_hold\nobject: {radius_mm: 20, x_mm: 0, y_mm: 150}\nsteps:\n"
        "  - kind: ramp\n    finger: F1\n    slope_deg_s: 8\n"
        "  - kind: wait\n    duration_s: 30\n"
    )
    # the host cannot confirm a vent over a dead link: the run stops loudly (VentFailed), the
    # board's firmware watchdog vents the fingers
    run_dir = _run_to_the_pull(bench, text, tmp_path)
    deadline = time.monotonic() + 30.0  # a poll, not a timing: the watchdog acts within 2 s
    while any(bench.board.duties().values()) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert all(d == 0.0 for d in bench.board.duties().values())
    assert bench.board.watchdog == "tripped"
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["status"] == "failed" and "VentFailed" in manifest["reason"]
    end = json.loads((run_dir / "trials" / "000" / "events.jsonl").read_text().splitlines()[-1])
    assert end["event"] == "trial_end" and end["status"] == "aborted"
    assert "link lost" in end["reason"]
    samples = pd.read_csv(run_dir / "trials" / "000" / "samples.csv")
    assert samples["t_s"].iloc[-1] >= 1.9 and (samples["F1_duty_pct"] > 20).any()
    assert end["t_s"] < 10  # stopped at the dead link, not after the 30 s wait
