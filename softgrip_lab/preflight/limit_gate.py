"""Protocol limits against the rig's: a protocol may tighten them, never loosen them, and may
not ask for more than they allow (a pull faster or longer, a ramp or a triangle higher, a pull
along Z on the planar twin), at any sweep point.

Every point is covered without visiting the points: a step field and a limit each depend only
on the swept parameters they reference, so a step asks too much somewhere iff, for some values
of the parameters both share, its largest value over its own distinct resolutions exceeds the
smallest effective limit over the limit's (the other parameters vary freely on the grid).
Zipped or listed parameters are tied together: where a step and a limit reference parameters
of one zip (or of the listed points), they are compared at the points' combinations of them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

from softgrip_lab.core.errors import Problem, ValidationFailed
from softgrip_lab.preflight.sweep_view import sweep_view
from softgrip_lab.preflight.trial_gate import trial_problems
from softgrip_lab.preflight.wait_gate import wait_problems
from softgrip_lab.protocol.limits import ProtocolLimits
from softgrip_lab.protocol.loader import LoadedProtocol, draft_of, load_protocol
from softgrip_lab.protocol.points import WHOLE_REF, distinct, references, shown
from softgrip_lab.protocol.vary import find_target
from softgrip_lab.rig.rigfile import RigFile, RigLimits

#: each limit's unit, as its field declares it
UNITS = {
    name: f.json_schema_extra["unit"]  # type: ignore[index]
    for name, f in ProtocolLimits.model_fields.items()
}
#: step field -> the limit it must stay within
STEP_FIELDS = {
    "speed_mm_s": "max_arm_speed_mm_s",
    "distance_mm": "max_arm_travel_mm",
    "to_deg": "max_bending_deg",
    "from_deg": "max_bending_deg",
    "bending_deg": "max_bending_deg",
}

#: step kind -> (what, its value from a resolved step, the limit): values no one field holds
DERIVED = {
    "triangle": (
        "base_deg + amplitude_deg",
        "amplitude_deg",
        lambda step: step.base_deg + step.amplitude_deg,
        "max_bending_deg",
    )
}

Combo = dict[str, Any]
Worst = tuple[float, Combo]


def _at(*combos: Mapping[str, Any]) -> str:
    merged = {k: v for c in combos for k, v in c.items()}
    return f" (at {shown(merged)})" if merged else ""


def _loosened(
    loaded: LoadedProtocol,
    variants: list[tuple[Combo, ProtocolLimits]],
    rig: RigFile,
    rig_path: str,
) -> Iterator[Problem]:
    seen: set[str] = set()
    for combo, limits in variants:
        for key, value in limits.model_dump(exclude_none=True).items():
            allowed = getattr(rig.limits, key)
            if value > allowed and key not in seen:
                seen.add(key)
                line, col = loaded.doc.locate(("limits", key))
                yield Problem(
                    loaded.path,
                    line,
                    col,
                    f"limits.{key} = {value:g} {UNITS[key]} loosens the rig's limit of "
                    f"{allowed:g} {UNITS[key]} ({rig_path}); a protocol may only "
                    f"tighten it{_at(combo)}",
                )


def _key(combo: Mapping[str, Any], shared: tuple[str, ...]) -> tuple:
    return tuple((type(combo[n]), combo[n]) for n in shared)


def _lowest(
    variants: list[tuple[Combo, ProtocolLimits]], rig: RigLimits, key: str, shared: tuple[str, ...]
) -> dict[tuple, Worst]:
    """Per value of the shared parameters, the smallest effective limit ``key`` and where."""
    low: dict[tuple, Worst] = {}
    for combo, limits in variants:
        own = getattr(limits, key)
        value = min(getattr(rig, key), own if own is not None else math.inf)
        k = _key(combo, shared)
        if k not in low or value < low[k][0]:
            low[k] = (value, combo)
    return low


def _highest(values: Iterable[tuple[Combo, Any]], shared: tuple[str, ...]) -> dict[tuple, Worst]:
    """Per value of the shared parameters, the largest of the numeric ``values`` and where."""
    high: dict[tuple, Worst] = {}
    for combo, value in values:
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            continue
        k = _key(combo, shared)
        if k not in high or value > high[k][0]:
            high[k] = (float(value), combo)
    return high


def _as_number(value: Any) -> Any:
    """A swept value as the step's float field reads it (``"50"`` is 50, as pydantic has it)."""
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return None
    return value


class _Step:
    """The values one step's limited fields take over the sweep."""

    def __init__(self, loaded: LoadedProtocol, i: int) -> None:
        self.loaded, self.i = loaded, i
        self.raw = loaded.doc.data["steps"][i]
        self.first = next(loaded.variants(("steps", i)), (None, None))[1]
        self._all: list[tuple[Combo, Any]] | None = None

    def values(self, name: str, number: bool = True) -> list[tuple[Combo, Any]]:
        """(swept values, value of field ``name``, a number with ``number``) over every
        distinct resolution."""
        raw = self.raw.get(name) if isinstance(self.raw, dict) else None
        whole = WHOLE_REF.match(raw) if isinstance(raw, str) else None
        if whole and whole.group(1) in self.loaded.grid:  # the swept value itself: linear
            p = whole.group(1)
            read = _as_number if number else (lambda v: v)
            return [({p: v}, read(v)) for v in distinct(self.loaded.grid[p])]
        if not references(raw) & set(self.loaded.grid):  # no sweep changes it
            return [({}, getattr(self.first, name))]
        if self._all is None:
            self._all = list(self.loaded.variants(("steps", self.i)))
        return [(combo, getattr(step, name)) for combo, step in self._all]

    def derived(self, names: tuple[str, ...], value: Any) -> list[tuple[Combo, Any]]:
        """(swept values, ``value(step)``) over every distinct resolution of the fields
        ``names`` (the step's own, when no sweep changes them)."""
        raw = self.raw if isinstance(self.raw, dict) else {}
        if not set().union(*(references(raw.get(n)) for n in names)) & set(self.loaded.grid):
            return [({}, value(self.first))]
        if self._all is None:
            self._all = list(self.loaded.variants(("steps", self.i)))
        return [(combo, value(step)) for combo, step in self._all]


def _step_problems(
    loaded: LoadedProtocol, i: int, variants: list[tuple[Combo, ProtocolLimits]], rig: RigLimits
) -> Iterator[Problem]:
    """The fields of step ``i`` beyond the effective limits at some sweep point."""
    step = _Step(loaded, i)
    if step.first is None:
        return  # the step is invalid everywhere: the loader reports it
    checks = [
        (name, name, key, step.values(name))
        for name, key in STEP_FIELDS.items()
        if name in type(step.first).model_fields
    ]
    if step.first.kind in DERIVED:
        what, name, value, key = DERIVED[step.first.kind]
        checks.append((what, name, key, step.derived(tuple(what.split(" + ")), value)))
    for what, name, key, values in checks:
        problem = _beyond(loaded, i, step.first.kind, (what, name, key), values, variants, rig)
        if problem is not None:
            yield problem


def _beyond(
    loaded: LoadedProtocol,
    i: int,
    kind: str,
    field: tuple[str, str, str],
    values: list[tuple[Combo, Any]],
    variants: list[tuple[Combo, ProtocolLimits]],
    rig: RigLimits,
) -> Problem | None:
    """The first value of ``field`` (what, where, limit) beyond the effective limit, if any."""
    what, name, key = field
    limit_names = set(variants[0][0]) if variants else set()
    step_names = tuple(values[0][0]) if values else ()
    shared = tuple(n for n in step_names if n in limit_names)
    # zipped or listed names tie values together: compare at the points' combinations of them
    tied = loaded.space.linked(step_names, limit_names)
    mine = tuple(n for n in tied if n in step_names)
    theirs = tuple(n for n in tied if n in limit_names)
    low = _lowest(variants, rig, key, theirs)
    high = _highest(values, mine)
    keys = (
        [(k, k) for k in high]
        if set(tied) == set(shared)
        else [(_key(c, mine), _key(c, theirs)) for c in loaded.space.combos(tied)]
    )
    for k_high, k_low in keys:
        if k_high in high and k_low in low and high[k_high][0] > low[k_low][0]:
            (value, combo), (limit, where) = high[k_high], low[k_low]
            line, col = loaded.doc.locate(("steps", i, name))
            return Problem(
                loaded.path,
                line,
                col,
                f"steps[{i}] ({kind}): {what} = {value:g} exceeds the limit of "
                f"{limit:g} {UNITS[key]} (limits.{key}){_at(combo, where)}",
            )
    return None


def _twin_arm(rig: RigFile) -> bool:
    """True when the arm moves the twin's object: the sim arm, or the stub on a rig with a
    simulated device (see :func:`~softgrip_lab.devices.builtin.stub_arm`)."""
    arm = rig.devices.arm.driver
    return arm == "sim" or (
        arm == "stub"
        and any(spec.driver.startswith("sim") for role, spec in rig.devices if role != "arm")
    )


def _planar_pulls(loaded: LoadedProtocol, i: int, rig: RigFile, rig_path: str) -> Iterator[Problem]:
    """A pull along Z on a rig whose arm is the twin's: its world is the plate's plane, so the
    object would stay gripped while the move "completes"."""
    step = _Step(loaded, i)
    if step.first is None or step.first.kind != "pull":
        return
    for combo, axis in step.values("axis", number=False):
        if axis in ("+Z", "-Z"):
            line, col = loaded.doc.locate(("steps", i, "axis"))
            yield Problem(
                loaded.path,
                line,
                col,
                f"steps[{i}] (pull): axis = {axis} cannot be pulled on rig '{rig.name}' "
                f"({rig_path}): its arm is the twin's (devices.arm: "
                f"{rig.devices.arm.driver}), which moves in the plate's plane only "
                f"(+X, -X, +Y, -Y); a real arm pulls along Z{_at(combo)}",
            )
            return


def limit_problems(loaded: LoadedProtocol, rig: RigFile, rig_path: str) -> list[Problem]:
    """Every limit a protocol loosens or goes beyond, at every sweep point (the duty ceiling is
    clamped to the duty limit instead: see :attr:`~softgrip_lab.trial.spec.TrialSpec.gains`)."""
    variants = list(loaded.variants(("limits",))) or [({}, ProtocolLimits())]
    found = list(_loosened(loaded, variants, rig, rig_path))
    raw = loaded.doc.data.get("steps")
    twin = _twin_arm(rig)
    for i in range(len(raw) if isinstance(raw, list) else 0):
        found.extend(_step_problems(loaded, i, variants, rig.limits))
        found.extend(wait_problems(loaded, i, variants, rig.limits))
        if twin:
            found.extend(_planar_pulls(loaded, i, rig, rig_path))
    return found + trial_problems(loaded, rig.limits)


def _targets_known(loaded: LoadedProtocol) -> bool:
    """Whether every path the ``vary:`` section names exists (the loader reports those that
    do not; the draws can be checked against the rig only when all do)."""
    vary = loaded.model.vary
    try:
        for name in vary.parameters if vary is not None else ():
            find_target(name)
    except ValueError:
        return False
    return True


def checked_protocol(
    path: str | Path, rig: RigFile, rig_path: str, overrides: Mapping[str, Any] | None = None
) -> tuple[LoadedProtocol | None, list[Problem], list[str]]:
    """Load a protocol and check it against a rig in one pass: (the protocol, or None when it
    could not be read; every problem, schema, design, limits and draws alike; the warnings).

    An invalid protocol is still checked against the rig in the sections that are valid, so
    that a loosened limit shows up next to a mistyped step, not after it is fixed.
    """
    from softgrip_lab.preflight.design_gate import design_problems  # it imports this module
    from softgrip_lab.trial.draws import variation_problems

    loaded: LoadedProtocol | None
    try:
        loaded, problems = load_protocol(path, overrides), []
    except ValidationFailed as exc:
        loaded, problems = draft_of(exc), list(exc.problems)
    if loaded is None:
        return None, problems, []
    loaded = sweep_view(loaded)  # what the run checks again: each part validated once
    errors, warnings = design_problems(loaded, rig, rig_path)
    drawn = (
        [loaded.doc.problem(("vary",), m) for m in variation_problems(rig, loaded)]
        if _targets_known(loaded)
        else []
    )
    found = dict.fromkeys([*problems, *errors, *drawn])
    ordered = sorted(found, key=lambda p: (p.path != loaded.path, p.path, p.line, p.col))
    return (loaded if not ordered else None), ordered, warnings


def load_checked(
    path: str | Path, rig: RigFile, rig_path: str, overrides: Mapping[str, Any] | None = None
) -> LoadedProtocol:
    """The protocol, checked against the rig in one pass (:func:`checked_protocol`); raise
    ValidationFailed with every problem at once (what ``sglab run`` refuses)."""
    loaded, problems, _ = checked_protocol(path, rig, rig_path, overrides)
    if loaded is None:
        raise ValidationFailed(problems)
    return loaded
