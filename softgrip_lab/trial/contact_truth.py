"""The twin's truth about contact, written to events.jsonl on a simulated rig only.

A real rig cannot know when a finger really touches the object; the twin can. The tick loop
gives this recorder the twin's world (never on a real rig), and it writes the events that
:mod:`softgrip_lab.data.contact_score` scores the contact detector against:

* ``true_contact`` (finger, armed, y_touch_deg, y_free_deg): the first tick of a touch, the
  finger's surface on the object; ``armed`` says whether the detector was watching then;
* ``true_release`` (finger): the first tick the finger no longer touches it;
* ``detection_truth`` (finger, in_contact, normal_N): at each detection, the true contact
  state and normal force (N) at that tick.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import Any

from softgrip_lab.control.finger import FingerController, FingerOutput
from softgrip_lab.core.names import FINGERS
from softgrip_lab.sim.world import SimWorld


class ContactTruthRecorder:
    """Writes the twin's contact onsets, releases and the truth at each detection."""

    def __init__(self, world: SimWorld, log: Callable[..., None]) -> None:
        self._world = world
        self._log = log
        self._touching = dict.fromkeys(FINGERS, False)

    def record(self, outs: Sequence[FingerOutput], fingers: Mapping[str, FingerController]) -> None:
        """Log this tick's onsets and releases, then the truth of each detection (same tick)."""
        truth = self._world.truth().fingers
        for f, o in zip(FINGERS, outs):
            ft = truth.get(f)
            touching = ft is not None and ft.in_contact
            if touching and not self._touching[f]:
                assert ft is not None
                armed = o.contact_now or fingers[f].detects_contact
                self._emit(
                    "true_contact",
                    finger=f,
                    armed=armed,
                    y_touch_deg=ft.y_touch_deg,
                    y_free_deg=ft.y_free_deg,
                )
            elif self._touching[f] and not touching:
                self._emit("true_release", finger=f)
            self._touching[f] = touching
            if o.contact_now:
                force = ft.normal_N if ft is not None and touching else 0.0
                self._emit("detection_truth", finger=f, in_contact=touching, normal_N=force)

    def _emit(self, event: str, **data: Any) -> None:
        self._log(event, **data)
