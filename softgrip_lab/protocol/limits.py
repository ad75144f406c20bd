"""A protocol's own limits: they may tighten the rig's hard limits, never loosen them."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class ProtocolLimits(BaseModel):
    """Tighter limits for this protocol; each unset one is the rig's (a larger one is refused)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    max_duty_pct: float | None = Field(
        None,
        gt=0,
        le=100,
        description="Largest valve duty commanded (%).",
        json_schema_extra={"unit": "%"},
    )
    max_bending_deg: float | None = Field(
        None,
        gt=0,
        le=180,
        description="Largest bending measurement allowed (deg).",
        json_schema_extra={"unit": "deg"},
    )
    max_force_N: float | None = Field(
        None,
        gt=0,
        le=100,
        description="Largest force on the object allowed (N).",
        json_schema_extra={"unit": "N"},
    )
    max_arm_travel_mm: float | None = Field(
        None,
        gt=0,
        le=1000,
        description="Longest arm travel from where the trial started (mm).",
        json_schema_extra={"unit": "mm"},
    )
    max_arm_speed_mm_s: float | None = Field(
        None,
        gt=0,
        le=1000,
        description="Fastest arm move allowed (mm/s).",
        json_schema_extra={"unit": "mm/s"},
    )
    max_trial_s: float | None = Field(
        None,
        gt=0,
        le=86_400,
        description="Longest trial allowed (s).",
        json_schema_extra={"unit": "s"},
    )
