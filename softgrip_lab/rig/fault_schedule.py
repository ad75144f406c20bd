"""Injected faults: the rig file's ``faults:`` schedule, ``sglab run --fault`` specs, injection.

A fault is switched on, at a trial time, inside the device that would show it: a simulated
device of the twin (``softgrip_lab.sim.drivers``), or the emulator that a hardware-in-the-loop
bench put behind a real driver (``softgrip_lab.testing.hil``). The engine never learns that a
fault was injected; it sees only the symptom the real device gives (a ``DeviceError``, missing
bending, a stale frame), so an injected fault is handled on the same code path as a real one.
Injection itself: :mod:`softgrip_lab.rig.fault_injection`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from typing import TYPE_CHECKING, Annotated, Any, Literal, Self, get_args

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter, ValidationError, model_validator

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.core.names import did_you_mean
from softgrip_lab.protocol.loader import MAX_TRIALS

if TYPE_CHECKING:
    from softgrip_lab.rig.rigfile import RigFile

MAX_FAULTS = 100
"""Most faults one rig may schedule (rig file and ``--fault`` options together)."""
ROLE = {"camera": "bending", "valves": "valves", "loadcell": "loadcell", "arm": "arm"}
"""The rig-file device role each fault device stands for."""


class _Fault(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    at_s: float = Field(
        ge=0,
        le=86_400,
        description="Trial time at which the fault starts (s).",
        json_schema_extra={"unit": "s"},
    )
    duration_s: float | None = Field(
        None,
        gt=0,
        le=86_400,
        json_schema_extra={"unit": "s"},
        description="How long the fault lasts (s), at least one tick; "
        "null: to the end of the trial.",
    )
    trials: list[Annotated[int, Field(ge=0, lt=MAX_TRIALS)]] | None = Field(
        None,
        min_length=1,
        max_length=MAX_TRIALS,
        description="Indices of the trials it is injected in; null: every trial.",
    )

    @property
    def end_s(self) -> float:
        """Trial time at which the fault ends (s); infinite when it lasts to the end."""
        return math.inf if self.duration_s is None else self.at_s + self.duration_s

    def applies_to(self, trial: int | None) -> bool:
        """True when the fault is injected in ``trial`` (None: unknown, only every-trial faults)."""
        return self.trials is None or (trial is not None and trial in self.trials)


class CameraFault(_Fault):
    """The camera loses a finger's markers, or its frames stop coming (stale frames)."""

    device: Literal["camera"] = Field(description="The bending sensor (camera).")
    fault: Literal["markers_lost", "frames_stalled"] = Field(
        description="markers_lost: no bending for the finger(s); frames_stalled: the newest "
        "frame stops changing and goes stale (both fingers)."
    )
    finger: Literal["F1", "F2"] | None = Field(
        None, description="markers_lost only: whose markers vanish; null: both fingers."
    )

    @model_validator(mode="after")
    def _finger_for_markers_only(self) -> Self:
        if self.finger is not None and self.fault != "markers_lost":
            raise ValueError(
                "finger applies to markers_lost only (a stalled frame stalls both fingers)"
            )
        return self


class ValvesFault(_Fault):
    """The valve board's link or firmware fails."""

    device: Literal["valves"] = Field(description="The valve board.")
    fault: Literal["disconnect", "timeout", "corrupt_reply", "watchdog_trip"] = Field(
        description="disconnect: the cable is pulled; timeout: the board stops replying (it "
        "still obeys); corrupt_reply: every reply fails its CRC; watchdog_trip: the board's "
        "watchdog trips and vents (only while a valve is open)."
    )


class LoadCellFault(_Fault):
    """The load cell stops streaming, reports errors, or is overloaded."""

    device: Literal["loadcell"] = Field(description="The six-axis load cell.")
    fault: Literal["timeout", "error_frame", "status_fault", "overload"] = Field(
        description="timeout: no more samples (stale); error_frame: bus errors (CAN error "
        "frames; malformed packets on UDP); status_fault: a non-zero status word; overload: "
        "Fz beyond the sensor's rated range."
    )


class ArmFault(_Fault):
    """The arm faults (a reflex) or stops before the end of its move."""

    device: Literal["arm"] = Field(description="The robot arm.")
    fault: Literal["fault", "unexpected_stop"] = Field(
        description="fault: the arm halts on an error and refuses moves; unexpected_stop: the "
        "move ends early without an error (seen only while a pull is moving)."
    )


Fault = Annotated[
    CameraFault | ValvesFault | LoadCellFault | ArmFault, Field(discriminator="device")
]
FAULT_KINDS: dict[str, tuple[str, ...]] = {
    get_args(m.model_fields["device"].annotation)[0]: get_args(m.model_fields["fault"].annotation)
    for m in (CameraFault, ValvesFault, LoadCellFault, ArmFault)
}
"""The fault kinds of each device."""
_ADAPTER: TypeAdapter[Any] = TypeAdapter(Fault)


# --- sglab run --fault DEVICE:FAULT@AT_S[,duration=S][,trials=N+M][,finger=F1] -----------------

SPEC_FORMAT = "DEVICE:FAULT@AT_S[,duration=S][,trials=N+M|N-M][,finger=F1|F2]"
_SPEC = re.compile(r"^(?P<device>[^:@,]*):(?P<fault>[^@,]*)@(?P<at>[^,]*)(?P<options>(,[^,]*)*)$")
_OPTIONS = {
    "duration": "duration_s",
    "duration_s": "duration_s",
    "trials": "trials",
    "trial": "trials",
    "finger": "finger",
}
_BOUNDS = {
    "greater_than_equal": ("ge", "is below the minimum of"),
    "greater_than": ("gt", "must be above"),
    "less_than_equal": ("le", "exceeds the limit of"),
}


def parse_fault_spec(spec: str) -> Fault:
    """A ``--fault`` spec such as ``loadcell:status_fault@2.5`` or ``valves:timeout@1,trials=3``."""
    where = f"--fault {spec!r}"
    m = _SPEC.match(spec.strip())
    if m is None:
        raise ConfigError(f"{where}: expected {SPEC_FORMAT}, e.g. 'loadcell:status_fault@2.5'")
    device, fault = m["device"].strip(), m["fault"].strip()
    if device not in FAULT_KINDS:
        hint = did_you_mean(device, FAULT_KINDS) or f"; one of: {', '.join(FAULT_KINDS)}"
        raise ConfigError(f"{where}: unknown device '{device}'{hint}")
    if fault not in FAULT_KINDS[device]:
        kinds = FAULT_KINDS[device]
        hint = did_you_mean(fault, kinds) or f"; one of: {', '.join(kinds)}"
        raise ConfigError(f"{where}: unknown {device} fault '{fault}'{hint}")
    data: dict[str, Any] = {
        "device": device,
        "fault": fault,
        "at_s": _number(where, "at_s", m["at"]),
    }
    for option in filter(None, m["options"].split(",")):
        data.update(_option(where, option))
    try:
        return _ADAPTER.validate_python(data)
    except ValidationError as exc:
        raise ConfigError(f"{where}: {_message(exc)}") from None


def _number(where: str, name: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(
            f"{where}: {name} = {text.strip()!r} is not a number of seconds"
        ) from None
    if not math.isfinite(value):
        raise ConfigError(f"{where}: {name} must be a finite number of seconds")
    return value


def _option(where: str, option: str) -> dict[str, Any]:
    key, sep, value = (part.strip() for part in option.partition("="))
    name = _OPTIONS.get(key)
    if name is None or not sep:
        hint = (
            did_you_mean(key, ["duration", "trials", "finger"])
            or "; options: duration, trials, finger"
        )
        raise ConfigError(f"{where}: unknown option '{option.strip()}'{hint}")
    if name == "duration_s":
        return {name: _number(where, "duration", value)}
    if name == "trials":
        return {name: _trials(where, value)}
    return {name: value}


def _trials(where: str, text: str) -> list[int]:
    """``3``, ``1+4`` or ``0-2`` (inclusive) as a list of trial indices."""
    out: set[int] = set()
    for part in text.split("+"):
        low, dash, high = part.partition("-")
        try:
            first, last = int(low), int(high if dash else low)
        except ValueError:
            raise ConfigError(
                f"{where}: trials = {text[:40]!r}: expected N, N+M or N-M (trial indices from 0)"
            ) from None
        if last >= MAX_TRIALS:  # checked before the range is built: 0-99999999 is 10^8 ints
            raise ConfigError(
                f"{where}: trials = {text[:40]!r}: trial {last} is beyond the "
                f"largest sweep ({MAX_TRIALS} trials: 0 to {MAX_TRIALS - 1})"
            )
        if first > last:
            raise ConfigError(
                f"{where}: trials = {text[:40]!r}: {first}-{last} is empty "
                "(write the smaller index first)"
            )
        out.update(range(first, last + 1))
    return sorted(out)


def _message(exc: ValidationError) -> str:
    """The first pydantic error in words, with the unit of the value."""
    err = exc.errors(include_url=False)[0]
    name = str(err["loc"][-1]) if err["loc"] else "fault"
    if err["type"] in _BOUNDS:
        key, words = _BOUNDS[err["type"]]
        unit = " s" if name.endswith("_s") else ""
        return f"{name} = {err['input']:g} {words} {err['ctx'][key]:g}{unit}"
    text = err["msg"].removeprefix("Value error, ")
    return text if name in FAULT_KINDS else f"{name}: {text}"  # a whole-entry check: no field


def with_faults(rig: RigFile, specs: Sequence[str]) -> RigFile:
    """The rig with the ``--fault`` specs appended to its fault schedule."""
    if not specs:
        return rig
    if len(rig.faults) + len(specs) > MAX_FAULTS:
        raise ConfigError(
            f"--fault: {len(specs)} given and {len(rig.faults)} in the rig file; "
            f"a rig takes at most {MAX_FAULTS} faults"
        )
    return rig.model_copy(update={"faults": [*rig.faults, *(parse_fault_spec(s) for s in specs)]})
