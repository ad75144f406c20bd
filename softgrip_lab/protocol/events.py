"""The event kinds a measure window may start or end at: what ``events.jsonl`` holds.

One table, so that the model's ``Literal``, the validation's did-you-mean, the evaluation and
the documentation name the same kinds. Each kind says which filters of a window bound apply
to it (``finger``, ``to``); ``nth`` (which occurrence, from 1) applies to all of them.
``measure_warning`` is left out: it is written after the measures are computed, from them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Literal, get_args

from softgrip_lab.control.finger import Mode

EventKind = Literal[
    "contact",
    "mode",
    "mu_set",
    "release",
    "step_start",
    "step_end",
    "prbs",
    "prompt",
    "prompt_answered",
    "fault",
    "trial_start",
    "trial_end",
]

MODES: tuple[str, ...] = get_args(Mode)
"""The finger modes a ``mode`` event may change ``to``."""


@dataclass(frozen=True)
class EventSpec:
    """What an event kind marks, and which window-bound filters apply to it."""

    what: str
    finger: bool = False
    to: bool = False


EVENTS: Mapping[str, EventSpec] = MappingProxyType(
    {
        "contact": EventSpec("a finger detects contact (needs finger)", finger=True),
        "mode": EventSpec(
            "a finger's controller changes mode (to: idle|tracking|force|open)", True, True
        ),
        "mu_set": EventSpec("a hold step sets mu on a finger", finger=True),
        "release": EventSpec(
            "a finger goes idle (vented): a `mode` event with to: idle", finger=True
        ),
        "step_start": EventSpec("a step starts (any step; {step: ID} names one)"),
        "step_end": EventSpec("a step ends (any step; {step: ID, edge: end} names one)"),
        "prbs": EventSpec("a prbs step starts its excitation (of finger, if given)", finger=True),
        "prompt": EventSpec("a prompt step asks the operator"),
        "prompt_answered": EventSpec("the operator answers a prompt"),
        "fault": EventSpec(
            "an injected fault starts or ends (of finger, if it names one)", finger=True
        ),
        "trial_start": EventSpec("the trial starts (t = 0)"),
        "trial_end": EventSpec("the trial ends"),
    }
)
assert tuple(EVENTS) == get_args(EventKind), "EVENTS and EventKind must name the same kinds"


def event_label(event: str, finger: Any = None, to: Any = None, nth: Any = 1) -> str:
    """How messages name an event bound: ``F1 contact``, ``F2 mode to force``, ``mu_set #2``."""
    text = f"{finger} {event}" if finger else str(event)
    if to:
        text += f" to {to}"
    return text + (f" #{nth}" if nth not in (None, 1) else "")


def _matches(e: Mapping[str, Any], event: str, finger: str | None, to: str | None) -> bool:
    """Whether the recorded event ``e`` is one of the kind and filters a bound asks for."""
    if event == "release":  # a derived kind: the mode event that vents the finger
        if e.get("event") != "mode" or e.get("to") != "idle":
            return False
    elif e.get("event") != event:
        return False
    if finger is not None and e.get("finger") != finger and finger not in (e.get("fingers") or ()):
        return False
    return to is None or e.get("to") == to


def event_time(
    events: Sequence[Mapping[str, Any]], event: str, finger: str | None, to: str | None, nth: int
) -> float | None:
    """Trial time (s) of the ``nth`` (from 1) event of that kind and filters; None if fewer."""
    hits = [e["t_s"] for e in events if _matches(e, event, finger, to)]
    return float(hits[nth - 1]) if len(hits) >= nth else None
