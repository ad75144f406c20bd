"""Validated controller settings (gains per the paper, contact threshold per finger)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class ControllerGains(BaseModel):
    """Gains and limits of the tracking and force controllers (paper defaults)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    K_t: float = Field(
        0.066,
        gt=0,
        description="Gain of the tracking controller D_t(z) = K_t (z - z_t)/(z - 1)^2 (% per deg)",
        json_schema_extra={"unit": "%/deg"},
    )
    z_t: float = Field(
        # a zero at 1 cancels an integrator: a pole at 1 for every gain, never stable
        0.97,
        ge=-1,
        lt=1,
        description="Zero of the tracking controller D_t(z) (dimensionless)",
    )
    K_f: float = Field(
        0.21,
        gt=0,
        description="Gain of the force controller D_f(z) = K_f (z - z_f)/(z - 1) (% per deg)",
        json_schema_extra={"unit": "%/deg"},
    )
    z_f: float = Field(
        0.44, ge=-1, lt=1, description="Zero of the force controller D_f(z) (dimensionless)"
    )
    d_bias_pct: float = Field(
        20.0,
        ge=0,
        le=100,
        description="Duty added to the tracking controller output to cross the valve dead zone (%)",
        json_schema_extra={"unit": "%"},
    )
    contact_duty_min_pct: float = Field(
        30.0,
        ge=0,
        le=100,
        description=(
            "Contact is only declared when the duty is at least this, i.e. well above the valve "
            "dead zone, as in the paper (30 % at contact); below it the start-of-ramp transient "
            "of the free finger would exceed e_tr on ramps of 4 deg/s (%)"
        ),
        json_schema_extra={"unit": "%"},
    )
    duty_max_pct: float = Field(
        100.0,
        gt=0,
        le=100,
        description="Upper duty limit; the lower limit is 0 % (%)",
        json_schema_extra={"unit": "%"},
    )


class FingerSettings(BaseModel):
    """Per-finger settings of the controller."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    e_tr_deg: float = Field(
        ...,
        gt=0,
        description=(
            "Contact threshold on the tracking error; the paper uses the 80th percentile of "
            "|e_t| in free triangular tracking: 3.88 (F1), 4.71 (F2) (deg)"
        ),
        json_schema_extra={"unit": "deg"},
    )
