"""The gates share one view of the sweep: each part's resolutions are validated once for all
of them, and ``sglab run``'s second check (right before the run) validates nothing again."""

from __future__ import annotations

from collections import Counter
from typing import Any

import pytest

from softgrip_lab.preflight.design_gate import preflight
from softgrip_lab.preflight.limit_gate import load_checked
from softgrip_lab.preflight.sweep_view import sweep_view
from softgrip_lab.protocol import loader
from softgrip_lab.protocol.loader import load_protocol_text
from softgrip_lab.rig.rigfile import RigFile
from softgrip_lab.testing.protocols import f1_grasp_sweep

# a pull (limited, timed) whose speed is swept, and a controller gain swept: every gate reads
PROTOCOL = (
    f1_grasp_sweep("view", mu=(0, 2, 4))
    .replace("parameters: {mu: 0}", "parameters: {mu: 0, v: 10, k: 0.066}")
    .replace(
        "sweep:\n  grid: {mu: [0, 2, 4]}",
        "sweep:\n  grid: {mu: [0, 2, 4], v: [10, 20], k: [0.05, 0.066]}",
    )
)
PROTOCOL += "controller: {K_t: '${k}'}\nlimits: {max_arm_speed_mm_s: 40}\n"
PROTOCOL = PROTOCOL.replace(
    "  - {kind: wait, id: hold",
    "  - {kind: pull, axis: -Y, speed_mm_s: '${v}', distance_mm: 10}\n  - {kind: wait, id: hold",
)


@pytest.fixture
def resolutions(monkeypatch: pytest.MonkeyPatch) -> Counter[tuple[Any, ...]]:
    """How often each part (by location) had its resolutions validated."""
    seen: Counter[tuple[Any, ...]] = Counter()
    plain = loader.variants

    def counted(data: Any, model: Any, loc: tuple[Any, ...], *args: Any) -> Any:
        seen[loc] += 1
        return plain(data, model, loc, *args)

    monkeypatch.setattr(loader, "variants", counted)
    return seen


def test_the_protocol_is_valid_and_sweeps_what_the_gates_read(tmp_path: Any) -> None:
    path = tmp_path / "view.yaml"
    path.write_text(PROTOCOL)
    loaded = load_checked(path, RigFile(), "<rig>")
    assert set(loaded.grid) == {"mu", "v", "k"}


def test_each_part_is_validated_once_over_both_checks_of_a_run(
    resolutions: Counter[tuple[Any, ...]], tmp_path: Any
) -> None:
    path = tmp_path / "view.yaml"
    path.write_text(PROTOCOL)
    loaded = load_checked(path, RigFile(), "<rig>")
    first = dict(resolutions)
    assert ("controller",) in first and ("steps", 2) in first  # the gates read them
    assert max(first.values()) == 1
    preflight(loaded, RigFile(), "<rig>")  # what run_loaded does before the trials
    assert dict(resolutions) == first


def test_a_view_gives_what_the_protocol_gives_to_every_reader() -> None:
    loaded = load_protocol_text(PROTOCOL)
    view = sweep_view(loaded)
    assert sweep_view(view) is view
    loc = ("steps", 2)
    a, b = view.variants(loc), view.variants(loc)
    first = next(a)  # two readers, interleaved
    assert list(b) == list(loaded.variants(loc)) == [first, *a]
    assert len(list(view.variants(loc))) == 2  # the two swept speeds
