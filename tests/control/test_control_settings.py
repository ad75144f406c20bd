"""Controller settings: defaults, ranges, JSON schema."""

from __future__ import annotations

import pydantic
import pytest

from softgrip_lab.control import ControllerGains, FingerSettings


def test_paper_defaults() -> None:
    g = ControllerGains()
    assert (g.K_t, g.z_t, g.K_f, g.z_f) == (0.066, 0.97, 0.21, 0.44)
    assert (g.d_bias_pct, g.contact_duty_min_pct, g.duty_max_pct) == (20.0, 30.0, 100.0)


@pytest.mark.parametrize(
    "bad",
    [
        {"K_t": 0.0},
        {"z_t": 1.5},
        {"K_f": -1.0},
        {"z_f": -2.0},
        {"d_bias_pct": 101.0},
        {"contact_duty_min_pct": -1.0},
        {"duty_max_pct": 0.0},
        {"duty_max_pct": 120.0},
        {"Kt": 0.1},
    ],
)
def test_invalid_gains_refused(bad: dict[str, float]) -> None:
    with pytest.raises(pydantic.ValidationError):
        ControllerGains(**bad)


def test_finger_settings() -> None:
    assert FingerSettings(e_tr_deg=3.88).e_tr_deg == 3.88
    for bad in ({}, {"e_tr_deg": 0.0}, {"e_tr_deg": 3.0, "extra": 1}):
        with pytest.raises(pydantic.ValidationError):
            FingerSettings(**bad)


def test_json_schema_carries_units() -> None:
    props = ControllerGains.model_json_schema()["properties"]
    assert props["d_bias_pct"]["unit"] == "%"
    assert props["duty_max_pct"]["maximum"] == 100
    assert all(p.get("description") for p in props.values())
    assert FingerSettings.model_json_schema()["properties"]["e_tr_deg"]["unit"] == "deg"


@pytest.mark.parametrize("zero", ["z_t", "z_f"])
def test_a_zero_at_one_is_refused_it_cancels_an_integrator(zero: str) -> None:
    """(z - 1) divides the characteristic polynomial for every gain: a pole at 1, never stable
    (the design check used to call K_f = 0.21 unstable and 'stable for 0.200 < K_f < 0.214')."""
    import numpy as np

    from softgrip_lab.control import PAPER_A, PAPER_B

    den = [1.0, -2.0, 1.0] if zero == "z_t" else [1.0, -1.0]
    for k in (0.01, 0.21, 1.0):
        char = np.polyadd(np.polymul(den, PAPER_A), np.polymul([k, -k], PAPER_B))
        assert abs(np.polyval(char, 1.0)) < 1e-12
    with pytest.raises(pydantic.ValidationError):
        ControllerGains(**{zero: 1.0})
    assert getattr(ControllerGains(**{zero: 0.999}), zero) == 0.999


def test_a_protocol_zero_at_one_is_a_located_error() -> None:
    from softgrip_lab.core.errors import ValidationFailed
    from softgrip_lab.protocol.loader import load_protocol_text

    text = "name: z\ncontroller: {z_f: 1}\nsteps:\n  - {kind: wait, duration_s: 1}\n"
    with pytest.raises(ValidationFailed) as info:
        load_protocol_text(text, "z.yaml")
    assert [str(p) for p in info.value.problems] == [
        "z.yaml:2:19: controller: z_f = 1 must be below 1"
    ]
