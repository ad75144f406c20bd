"""The rig file: which drivers, what timing, the controller gains and limits of one rig."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal, Self

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from softgrip_lab.control.paper import (
    PAPER_A,
    PAPER_B,
    PAPER_DEAD_ZONE_PCT,
    PAPER_E_TR_DEG,
    PAPER_TS_S,
)
from softgrip_lab.control.settings import ControllerGains, FingerSettings
from softgrip_lab.core.errors import ConfigError, Problem, ValidationFailed
from softgrip_lab.core.names import FINGERS, FingerName, did_you_mean
from softgrip_lab.core.strict import bool_message, bools_in
from softgrip_lab.core.userfile import read_user_text
from softgrip_lab.protocol.messages import problems_from_validation_error
from softgrip_lab.protocol.source import SourceDoc, load_yaml
from softgrip_lab.rig.fault_schedule import MAX_FAULTS, Fault
from softgrip_lab.sim.params import SimFingerParams, SimParams


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class DriverSpec(BaseModel):
    """A device entry: the driver's name plus the driver's own settings."""

    model_config = ConfigDict(extra="allow", frozen=True)

    driver: str = Field(description="Registered driver name for this role (see `sglab steps`).")


class RigDevices(_Model):
    """The driver of each device role."""

    bending: DriverSpec = Field(default_factory=lambda: DriverSpec(driver="sim"))
    valves: DriverSpec = Field(default_factory=lambda: DriverSpec(driver="sim"))
    loadcell: DriverSpec = Field(default_factory=lambda: DriverSpec(driver="sim"))
    arm: DriverSpec = Field(default_factory=lambda: DriverSpec(driver="stub"))

    @field_validator("bending", "valves", "loadcell", "arm")
    @classmethod
    def _known_driver(cls, spec: DriverSpec, info: ValidationInfo) -> DriverSpec:
        from softgrip_lab.devices.driver_registry import driver_names  # the drivers load lazily

        names = driver_names(str(info.field_name))
        if spec.driver not in names:
            hint = did_you_mean(spec.driver, names) or f"; available: {', '.join(names)}"
            raise ValueError(f"unknown driver '{spec.driver}'{hint}")
        return spec


class RigLimits(_Model):
    """Hard limits of the rig: a violation vents and aborts the trial."""

    max_bending_deg: float = Field(
        120,
        gt=0,
        le=180,
        description="Largest bending measurement allowed (deg).",
        json_schema_extra={"unit": "deg"},
    )
    max_force_N: float = Field(
        5.0,
        gt=0,
        le=100,
        description="Largest force on the object allowed (N).",
        json_schema_extra={"unit": "N"},
    )
    max_duty_pct: float = Field(
        100,
        gt=0,
        le=100,
        description="Largest valve duty the controllers may command (%).",
        json_schema_extra={"unit": "%"},
    )
    max_arm_travel_mm: float = Field(
        300,
        gt=0,
        le=1000,
        description="Longest arm travel from where a trial started (mm).",
        json_schema_extra={"unit": "mm"},
    )
    max_arm_speed_mm_s: float = Field(
        100,
        gt=0,
        le=1000,
        description="Fastest arm move a step may ask for (mm/s).",
        json_schema_extra={"unit": "mm/s"},
    )
    max_dropout_ticks: int = Field(
        10,
        ge=1,
        le=10_000,
        description="Consecutive ticks a finger may go without a bending measurement (markers "
        "lost, stale frames) before the trial is aborted; meanwhile its last duty is held.",
    )
    max_trial_s: float = Field(
        1800,
        gt=0,
        le=86_400,
        description="Longest trial allowed (s); calibration runs are the "
        "long ones (two 5-minute sequences).",
        json_schema_extra={"unit": "s"},
    )


class PlantModel(_Model):
    """A finger's identified model from duty beyond the dead zone to bending, per sample:
    ``G(z) = B(z)/A(z)``, ``A = z^2 + a1 z + a2``, ``B = b1 z + b2`` (the paper's eq. 2), with the
    valve's dead zone removed from the duty and the sample time the data were taken at."""

    a: list[float] = Field(
        min_length=2, max_length=6, description="A(z), descending powers, A[0] = 1."
    )
    b: list[float] = Field(
        min_length=1, max_length=6, description="B(z), descending powers (deg/%)."
    )
    dead_zone_pct: float = Field(
        ge=0,
        le=100,
        description="Valve dead zone removed from the duty before B(z) (%).",
        json_schema_extra={"unit": "%"},
    )
    Ts_s: float = Field(
        gt=0,
        le=1.0,
        description="Sample time the model was identified at (s); a rig running at "
        "another Ts_s is refused (a model is never resampled silently).",
        json_schema_extra={"unit": "s"},
    )
    fit_pct: float | None = Field(
        None, description="Fit on held-out data (%), from sglab identify."
    )
    source: str | None = Field(
        None,
        description="Where the model comes from (the run directory sglab identify fitted it on).",
    )

    @model_validator(mode="after")
    def _proper_and_monic(self) -> Self:
        # The design checks and the twin need G(z) proper with a monic A(z): say so here, located.
        if self.a[0] != 1:
            raise ValueError(
                f"a[0] = {self.a[0]:g}: A(z) must be monic (a[0] = 1), e.g. a: {PAPER_MODEL['a']}"
            )
        b = list(self.b)
        while b and b[0] == 0:
            b.pop(0)
        if not b:
            raise ValueError("b is all zeros: the model would have no gain from duty to bending")
        if len(b) > len(self.a):
            raise ValueError(
                f"b has degree {len(b) - 1} above A(z)'s degree {len(self.a) - 1}: "
                "the model must be proper (no more zeros than poles)"
            )
        return self


PAPER_MODEL = {
    "a": list(PAPER_A),
    "b": list(PAPER_B),
    "dead_zone_pct": PAPER_DEAD_ZONE_PCT,
    "Ts_s": PAPER_TS_S,
    "source": "the paper's model (eq. 2)",
}
"""The paper identified it at 0.01 s but designed with it at the controller's 0.1 s
(docs/control-law.md)."""


def twin_plant_model(p: SimFingerParams, Ts_s: float, finger: str) -> PlantModel:
    """The twin's own plant of ``finger``: its ARX steps once per control period Ts_s."""
    return PlantModel(
        a=[1.0, p.a1, p.a2],
        b=[p.b1, p.b2],
        dead_zone_pct=p.dead_zone_pct,
        Ts_s=Ts_s,
        source=f"the twin's own plant (sim.fingers.{finger})",
    )


def _default_fingers() -> dict[FingerName, FingerSettings]:
    return {f: FingerSettings(e_tr_deg=e_tr) for f, e_tr in PAPER_E_TR_DEG.items()}


class RigFile(_Model):
    """A rig: its timing, devices, per-finger thresholds, controller gains, limits, twin params."""

    name: str = Field("sim", pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$", description="Rig name.")
    description: str = Field("", max_length=4000, description="What this rig is.")
    Ts_s: float = Field(
        0.1,
        gt=0.001,
        le=1.0,
        description="Control period (s); the camera rate on the paper's rig.",
        json_schema_extra={"unit": "s"},
    )
    clock: Literal["simulated", "realtime"] = Field(
        "simulated", description="simulated: as fast as it computes; realtime: wall-clock ticks."
    )
    devices: RigDevices = Field(default_factory=RigDevices, description="Driver per device role.")
    bending_source: Literal["direct", "rendered"] = Field(
        "direct",
        description="With the simulated bending sensor: direct (the twin's bending plus noise) or "
        "rendered (the fingers drawn into camera frames, measured by the real vision pipeline).",
    )
    fingers: dict[FingerName, FingerSettings] = Field(
        default_factory=_default_fingers, description="Per-finger contact thresholds."
    )
    controller: ControllerGains = Field(default_factory=ControllerGains, description="Gains.")
    model: dict[FingerName, PlantModel] = Field(
        default_factory=dict,
        description="Each finger's plant model the design checks use. A finger without one gets "
        "the twin's own plant (sim.fingers) when the bending comes from the twin "
        "(devices.bending: sim), else the paper's model at Ts_s = 0.1 s.",
    )
    calibration: str | None = Field(
        None,
        description="A calibration file (from sglab identify), relative to the rig file; "
        "its model and thresholds replace the rig's.",
    )
    limits: RigLimits = Field(default_factory=RigLimits, description="Hard limits.")
    sim: SimParams = Field(default_factory=SimParams, description="Digital-twin parameters.")
    faults: list[Fault] = Field(
        default_factory=list,
        max_length=MAX_FAULTS,
        description="Faults to inject (simulated devices, hardware-in-the-loop emulators), "
        "each at a trial time; docs/reliability.md.",
    )

    @field_validator("model", "fingers")
    @classmethod
    def _every_finger(cls, value: dict[str, Any], info: ValidationInfo) -> dict[str, Any]:
        missing = [f for f in FINGERS if f not in value]
        if missing and (value or info.field_name != "model"):  # model: {} is "the default"
            what = "model" if info.field_name == "model" else "settings (e_tr_deg)"
            raise ValueError(
                f"no {what} for {', '.join(missing)}: give one for each finger "
                f"({', '.join(FINGERS)}), or leave {info.field_name} out for the "
                "paper's"
            )
        return value

    @property
    def simulated(self) -> bool:
        """True when every tick runs on simulated time (no hardware is waited for)."""
        return self.clock == "simulated"

    def plant_model(self, finger: FingerName) -> PlantModel:
        """The model the design checks use for ``finger``: the rig's (or its calibration's),
        else the twin's own plant when the twin bends the fingers, else the paper's."""
        if finger in self.model:
            return self.model[finger]
        if self.devices.bending.driver == "sim":
            return twin_plant_model(self.sim.fingers[finger], self.Ts_s, finger)  # type: ignore[index]
        return PlantModel.model_validate(PAPER_MODEL)

    @model_validator(mode="after")
    def _check_force_rate(self) -> RigFile:
        """The twin's ``devices.loadcell.rate_hz``: a number of Hz, a whole multiple of 1/Ts."""
        from softgrip_lab.sim.substeps import checked_rate, samples_per_tick

        spec = self.devices.loadcell
        if spec.driver == "sim" and hasattr(spec, "rate_hz"):
            try:
                samples_per_tick(checked_rate(spec.rate_hz), self.Ts_s)
            except ConfigError as exc:
                raise ValueError(str(exc)) from None
        return self


class CalibrationFile(_Model):
    """What ``sglab identify`` writes: identified models and contact thresholds per finger."""

    model: dict[FingerName, PlantModel] = Field(default_factory=dict, description="Per finger.")
    fingers: dict[FingerName, FingerSettings] = Field(default_factory=dict, description="e_tr.")


def _validated(model: type[_Model], text: str, path: str, root: str) -> Any:
    doc = load_yaml(text, path)
    # pydantic's lax mode reads ``true`` as 1: walk the data as the protocol loader does
    bools = list(bools_in(model, doc.data)) if isinstance(doc.data, dict) else []
    problems = [doc.problem(loc, bool_message(loc, doc.data, root)) for loc in bools]
    try:
        validated = model.model_validate(doc.data)
    except ValidationError as exc:
        bad = {doc.locate(loc) for loc in bools}  # ``false`` read as 0 is below a minimum too
        found = problems_from_validation_error(exc, doc, model, root=root)
        problems += [p for p in found if (p.line, p.col) not in bad]
    if problems:
        raise ValidationFailed(problems)
    return validated, doc


def _calibration(path: Path) -> tuple[CalibrationFile, SourceDoc]:
    text = read_user_text(path, "calibration file")
    return _validated(CalibrationFile, text, str(path), "calibration")  # type: ignore[no-any-return]


def load_calibration(path: Path) -> CalibrationFile:
    """Read and validate a calibration file."""
    return _calibration(path)[0]


def sample_time_mismatches(rig: RigFile) -> list[tuple[FingerName, str]]:
    """(finger, message) for each finger whose model was identified at another Ts than the rig's."""
    out: list[tuple[FingerName, str]] = []
    for f in ("F1", "F2"):
        m = rig.plant_model(f)  # type: ignore[arg-type]
        if not math.isclose(m.Ts_s, rig.Ts_s, rel_tol=1e-9):
            out.append(
                (
                    f,
                    f"{f}'s model ({m.source or 'model.' + f}) was identified at Ts_s = "  # type: ignore[arg-type]
                    f"{m.Ts_s:g} s but the rig runs at Ts_s = {rig.Ts_s:g} s; identify "
                    f"{f} at {rig.Ts_s:g} s (sglab identify) or run the rig at {m.Ts_s:g} s",
                )
            )
    return out


def _sample_time_problems(
    rig: RigFile, doc: SourceDoc, cal: tuple[CalibrationFile, SourceDoc] | None
) -> list[Problem]:
    """Each mismatch located where its model is stated: calibration file, rig file, or Ts_s."""
    problems = []
    for f, message in sample_time_mismatches(rig):
        if cal is not None and f in cal[0].model:
            problems.append(cal[1].problem(("model", f, "Ts_s"), message))
        elif f in doc.data.get("model", {}):
            problems.append(doc.problem(("model", f, "Ts_s"), message))
        else:
            problems.append(doc.problem(("Ts_s",), message))
    return problems


def load_rig_text(text: str, path: str = "<rig>") -> RigFile:
    """Validate rig file text (and its calibration file); raise located problems."""
    rig, doc = _validated(RigFile, text, path, "rig")
    cal = None
    if rig.calibration is not None:
        cal = _calibration(Path(path).parent / rig.calibration)
        rig = rig.model_copy(
            update={
                "model": {**rig.model, **cal[0].model},
                "fingers": {**rig.fingers, **cal[0].fingers},
            }
        )
    problems = _sample_time_problems(rig, doc, cal)
    if problems:
        raise ValidationFailed(problems)
    return rig


def load_rig(
    path: str | Path | None, protocol_path: str | Path | None = None
) -> tuple[RigFile, str]:
    """The rig at ``path``, or ``rigs/sim.yaml`` beside the protocol, or the built-in sim."""
    if path is None and protocol_path is not None:
        beside = Path(protocol_path).parent / "rigs" / "sim.yaml"
        path = beside if beside.is_file() else None
    if path is None:
        return RigFile(), "<built-in sim>"
    p = Path(path)
    text = read_user_text(p, "rig file")
    return load_rig_text(text, str(p)), str(p)


def rig_summary(rig: RigFile) -> dict[str, Any]:
    """The rig facts recorded in a run's manifest."""
    return {
        "name": rig.name,
        "Ts_s": rig.Ts_s,
        "clock": rig.clock,
        "devices": {k: v.driver for k, v in rig.devices},
        "controller": rig.controller.model_dump(),
        "faults": [f.model_dump(exclude_none=True) for f in rig.faults],
    }
