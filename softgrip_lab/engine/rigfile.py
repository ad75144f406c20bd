"""The rig file: which drivers, what timing, the controller gains and limits of one rig."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from softgrip_lab.control.settings import ControllerGains, FingerSettings
from softgrip_lab.engine.faults import Fault
from softgrip_lab.errors import ConfigError, ValidationFailed
from softgrip_lab.protocol.messages import problems_from_validation_error
from softgrip_lab.protocol.source import load_yaml
from softgrip_lab.sim.params import SimParams

FingerName = Literal["F1", "F2"]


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


class RigLimits(_Model):
    """Hard limits of the rig: a violation vents and aborts the trial."""

    max_bending_deg: float = Field(
        120, gt=0, le=180, description="Largest bending measurement allowed (deg).",
        json_schema_extra={"unit": "deg"},
    )
    max_force_N: float = Field(
        5.0, gt=0, le=100, description="Largest force on the object allowed (N).",
        json_schema_extra={"unit": "N"},
    )
    max_duty_pct: float = Field(
        100, gt=0, le=100, description="Largest valve duty the controllers may command (%).",
        json_schema_extra={"unit": "%"},
    )
    max_arm_travel_mm: float = Field(
        300, gt=0, le=1000, description="Longest arm travel from where a trial started (mm).",
        json_schema_extra={"unit": "mm"},
    )
    max_arm_speed_mm_s: float = Field(
        100, gt=0, le=1000, description="Fastest arm move a step may ask for (mm/s).",
        json_schema_extra={"unit": "mm/s"},
    )
    max_dropout_ticks: int = Field(
        10, ge=1, le=10_000,
        description="Consecutive ticks a finger may go without a bending measurement (markers "
        "lost, stale frames) before the trial is aborted; meanwhile its last duty is held.",
    )
    max_trial_s: float = Field(
        1800, gt=0, le=86_400, description="Longest trial allowed (s); calibration runs are the "
        "long ones (two 5-minute sequences).", json_schema_extra={"unit": "s"}
    )


class PlantModel(_Model):
    """A finger's identified model from duty beyond the dead zone to bending, per sample:
    ``G(z) = B(z)/A(z)``, ``A = z^2 + a1 z + a2``, ``B = b1 z + b2`` (the paper's eq. 2)."""

    a: list[float] = Field(min_length=2, max_length=6, description="A(z), descending powers, A[0] = 1.")
    b: list[float] = Field(min_length=1, max_length=6, description="B(z), descending powers (deg/%).")
    fit_pct: float | None = Field(None, description="Fit on held-out data (%), from sglab identify.")
    source: str | None = Field(None, description="Run directory the model was identified from.")


PAPER_MODEL = {"a": [1.0, -0.7655, 0.03624], "b": [0.04074, 0.3601]}


def _paper_models() -> dict[FingerName, PlantModel]:
    return {f: PlantModel.model_validate(PAPER_MODEL) for f in ("F1", "F2")}  # type: ignore[misc]


def _default_fingers() -> dict[FingerName, FingerSettings]:
    return {"F1": FingerSettings(e_tr_deg=3.88), "F2": FingerSettings(e_tr_deg=4.71)}


class RigFile(_Model):
    """A rig: its timing, devices, per-finger thresholds, controller gains, limits, twin params."""

    name: str = Field("sim", pattern=r"^[A-Za-z0-9][A-Za-z0-9._-]{0,63}$", description="Rig name.")
    description: str = Field("", max_length=4000, description="What this rig is.")
    Ts_s: float = Field(
        0.1, gt=0.001, le=1.0, description="Control period (s); the camera rate on the paper's rig.",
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
        default_factory=_paper_models,
        description="Each finger's identified plant, used by the design checks (paper's default).",
    )
    calibration: str | None = Field(
        None, description="A calibration file (from sglab identify), relative to the rig file; "
        "its model and thresholds replace the rig's.",
    )
    limits: RigLimits = Field(default_factory=RigLimits, description="Hard limits.")
    sim: SimParams = Field(default_factory=SimParams, description="Digital-twin parameters.")
    faults: list[Fault] = Field(
        default_factory=list, max_length=100,
        description="Faults to inject (simulated devices, hardware-in-the-loop emulators), "
        "each at a trial time; docs/reliability.md.",
    )

    @property
    def simulated(self) -> bool:
        """True when every tick runs on simulated time (no hardware is waited for)."""
        return self.clock == "simulated"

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
    try:
        return model.model_validate(doc.data), doc
    except ValidationError as exc:
        raise ValidationFailed(problems_from_validation_error(exc, doc, model, root=root)) from None


def load_calibration(path: Path) -> CalibrationFile:
    """Read and validate a calibration file."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read calibration file: {exc.strerror or exc}") from exc
    return _validated(CalibrationFile, text, str(path), "calibration")[0]


def load_rig_text(text: str, path: str = "<rig>") -> RigFile:
    """Validate rig file text (and its calibration file); raise located problems."""
    rig, _ = _validated(RigFile, text, path, "rig")
    if rig.calibration is None:
        return rig
    cal = load_calibration(Path(path).parent / rig.calibration)
    return rig.model_copy(update={"model": {**rig.model, **cal.model},
                                  "fingers": {**rig.fingers, **cal.fingers}})


def load_rig(path: str | Path | None, protocol_path: str | Path | None = None) -> tuple[RigFile, str]:
    """The rig at ``path``; without one, ``rigs/sim.yaml`` beside the protocol, else built-in sim."""
    if path is None and protocol_path is not None:
        beside = Path(protocol_path).parent / "rigs" / "sim.yaml"
        path = beside if beside.is_file() else None
    if path is None:
        return RigFile(), "<built-in sim>"
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read rig file: {exc.strerror or exc}") from exc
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
