"""Parameters of the simulated rig: every number of the digital twin, with its unit and source.

The defaults come from the paper (ARX plant, dead zone, finger and marker geometry, plate friction)
or were calibrated so that the six shipped protocols reproduce the paper's results (Figs. 3-9);
docs/simulated-rig.md says which figure fixes which number. The rig file
``protocols/rigs/sim.yaml`` repeats every default under ``sim:``.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, model_validator

from softgrip_lab.control.paper import PAPER_A, PAPER_B
from softgrip_lab.core.names import FingerName

VALVE_DEAD_ZONE_PCT: Mapping[FingerName, float] = MappingProxyType({"F1": 20.5, "F2": 20.8})
"""Each valve's true dead zone (%). The paper found "a dead zone of about 20 %" and adds
d_bias = 20 % to the tracking controller's output (Sec. III); a real valve's dead zone is not
exactly that bias. The gap is what the twin's free fingers otherwise lacked on Fig. 3: after each
turn at the bottom of the triangle the double integrator of D_t must wind the duty through it
before the finger moves, so the error jumps after the slope change grow and the 80th percentile
of |e_t| lands on the paper's e_tr (3.88 / 4.71 deg); each finger has its own valve, F2's a
little wider. With 20 % (the bias exactly) the twin gave 3.62 / 4.34 deg (means, seeds 0-4)."""


def _f(default: float, unit: str, description: str, **bounds: Any) -> Any:
    """A documented float field: default, description with unit, and the unit as schema metadata."""
    return Field(
        default, description=f"{description} ({unit})", json_schema_extra={"unit": unit}, **bounds
    )


class SimFingerParams(BaseModel):
    """One finger: identified plant, kinematic geometry, contact law and camera noise."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    a1: float = _f(
        PAPER_A[1],
        "1",
        "ARX A(z) = z^2 + a1 z + a2, coefficient a1; paper eq. (2)",
        ge=-2.0,
        le=2.0,
    )
    a2: float = _f(PAPER_A[2], "1", "ARX A(z) coefficient a2; paper eq. (2)", ge=-1.0, le=1.0)
    b1: float = _f(
        PAPER_B[0],
        "deg/%",
        "ARX B(z) = b1 z + b2, coefficient b1; paper eq. (2)",
        ge=-10.0,
        le=10.0,
    )
    b2: float = _f(PAPER_B[1], "deg/%", "ARX B(z) coefficient b2; paper eq. (2)", ge=-10.0, le=10.0)
    dead_zone_pct: float = _f(
        VALVE_DEAD_ZONE_PCT["F1"],
        "%",
        "Valve dead zone: duty below it does not inflate; paper 'about 20 %', "
        "calibrated a little above the controller's 20 % bias on Fig. 3 (e_tr)",
        ge=0.0,
        le=100.0,
    )
    base_x_mm: float = _f(
        75.0, "mm", "X of the finger base (bases 150 mm apart; paper)", ge=-500.0, le=500.0
    )
    base_y_mm: float = _f(
        65.0,
        "mm",
        "Y of the finger base; chosen so the pinch (0,150) and "
        "power (0,62.5) positions are physical and F2 reaches (12.5,150) "
        "with margin",
        ge=-500.0,
        le=500.0,
    )
    length_mm: float = _f(107.0, "mm", "Finger length; paper", gt=0.0, le=1000.0)
    marker_s0_mm: float = _f(
        45.0,
        "mm",
        "Arc length from the base to the first marker (no effect on a single arc)",
        ge=0.0,
        le=1000.0,
    )
    marker_spacing_mm: float = _f(
        27.3, "mm", "Arc length between adjacent markers; paper", gt=0.0, le=500.0
    )
    half_thickness_mm: float = _f(
        10.0,
        "mm",
        "Half thickness of the finger (centre line to contact surface)",
        ge=0.0,
        le=100.0,
    )
    bending_stiffness_Nmm_per_deg: float = _f(
        0.88,
        "N mm/deg",
        "Pseudo-rigid-body bending stiffness: moment about the base per degree "
        "of free bending beyond touch; the normal force is it over the contact's moment arm; "
        "Fig. 7 (0.25 N at mu = 5)",
        ge=0.0,
        le=1000.0,
    )
    onset_gain: float = _f(
        0.2,
        "1",
        "Fraction of the free bending beyond touch the camera sees "
        "while the finger first conforms to the object",
        ge=0.0,
        le=1.0,
    )
    wrap_onset_deg: float = _f(
        10.0,
        "deg",
        "Free bending beyond touch over which the finger "
        "conforms (onset_gain and onset_force_fraction apply); 0 gives one "
        "linear wrap law",
        ge=0.0,
        le=180.0,
    )
    onset_force_fraction: float = _f(
        0.3,
        "1",
        "Fraction of the free excess that loads the "
        "spring while the finger conforms (its pad flattens); "
        "Figs. 4, 7, 8 (gentle forces at mu = 0)",
        ge=0.0,
        le=1.0,
    )
    wrap_gain: float = _f(
        0.7,
        "1",
        "Fraction of the free bending beyond touch the camera sees "
        "once the finger wraps (past the onset)",
        gt=0.0,
        le=1.0,
    )
    bending_noise_deg: float = _f(
        0.4, "deg", "Std of the Gaussian camera noise on the bending", ge=0.0, le=90.0
    )


F2_PLANT = {"a1": -0.9007, "a2": 0.043095, "b1": 0.021427, "b2": 0.189394}
"""F2's ARX: the paper's with its slow pole moved from 0.7148 to 0.85 (poles 0.85 and 0.0507),
the same DC gain 1.4805 deg/% and zero -8.839: a finger that inflates more slowly, which with its
valve's wider dead zone (VALVE_DEAD_ZONE_PCT) makes its tracking threshold larger (paper: e_tr
4.71 deg against F1's 3.88)."""


def default_fingers() -> dict[FingerName, SimFingerParams]:
    """F1 with the paper's plant; F2 mirrored, slower (larger e_tr), noisier, a little softer, with
    its own valve's dead zone."""
    return {
        "F1": SimFingerParams(),
        "F2": SimFingerParams(
            base_x_mm=-75.0,
            bending_noise_deg=0.5,
            bending_stiffness_Nmm_per_deg=0.84,
            dead_zone_pct=VALVE_DEAD_ZONE_PCT["F2"],
            **F2_PLANT,
        ),
    }


class SimParams(BaseModel):
    """Every parameter of the simulated rig (the ``sim:`` section of a rig file)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    fingers: dict[FingerName, SimFingerParams] = Field(
        default_factory=default_fingers,
        description="Per-finger parameters (F1 on +X, F2 on -X); given keys override that "
        "finger's defaults, a finger left out keeps all of them",
    )
    force_noise_N: float = _f(
        0.002, "N", "Std of the Gaussian load-cell noise per axis", ge=0.0, le=10.0
    )
    stiffness_jitter_sigma: float = _f(
        0.08,
        "1",
        "Sigma of the per-trial lognormal factor on "
        "the bending stiffness (spread of forces grows with mu)",
        ge=0.0,
        le=2.0,
    )
    plate_friction: float = _f(
        0.09, "1", "Object-plate Coulomb friction coefficient; paper", ge=0.0, le=2.0
    )
    object_mass_kg: float = _f(
        0.08,
        "kg",
        "Mass of the cylinder (PLA print, r 20 mm, h 84 mm, partly filled)",
        gt=0.0,
        le=10.0,
    )
    slide_damping_N_s_per_mm: float = _f(
        0.05,
        "N s/mm",
        "Viscous coefficient of the quasi-static slide: speed = excess force / damping",
        gt=0.0,
        le=100.0,
    )
    finger_object_mu_static: float = _f(
        0.25,
        "1",
        "Effective static friction coefficient of "
        "the finger wrap on the object (capstan law); Fig. 9",
        ge=0.0,
        le=5.0,
    )
    finger_object_mu_kinetic: float = _f(
        0.2,
        "1",
        "Effective kinetic friction coefficient of the finger wrap on the object",
        ge=0.0,
        le=5.0,
    )
    tangential_stiffness_N_per_mm: float = _f(
        0.05,
        "N/mm",
        "Stiffness of a sticking finger "
        "contact along the object's motion (skin shear "
        "and finger drag) before it slips",
        ge=0.0,
        le=100.0,
    )
    sensor_yaw_deg: float = _f(
        180.0,
        "deg",
        "Rotation about Z from the rig frame to the "
        "measurement frame of the load cell and the arm; 180: the paper's "
        "frame, in which the arm's -Y pull draws the object out of the "
        "grasp (+Y in the rig frame)",
        ge=-360.0,
        le=360.0,
    )

    @model_validator(mode="before")
    @classmethod
    def _merge_finger_defaults(cls, data: Any) -> Any:
        """Overlay each given finger on its own defaults (F2's differ from the class defaults)."""
        if isinstance(data, dict) and isinstance(data.get("fingers"), dict):
            return {**data, "fingers": _overlay_fingers(data["fingers"])}
        return data


def _overlay_fingers(given: dict[Any, Any]) -> dict[Any, Any]:
    """Per-finger defaults updated with the given keys; unknown names pass on to be rejected."""
    merged: dict[Any, Any] = dict(given)
    for name, default in default_fingers().items():
        value = given.get(name)
        if value is None:
            merged[name] = default
        elif isinstance(value, dict):
            merged[name] = default.model_dump() | value
    return merged
