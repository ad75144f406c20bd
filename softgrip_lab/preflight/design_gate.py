"""The design check that runs in ``sglab validate``, ``sglab plan`` and before every ``sglab run``.

Each finger is checked with its own plant model (:meth:`RigFile.plant_model`: the rig's or its
calibration's, else the twin's own plant on a simulated rig). Gains that make a loop unstable
are an error naming the finger, the loop, the largest pole magnitude and the stable range,
located at the protocol's override when the protocol set the gain; marginal gains (largest pole
magnitude above 0.98) a warning. Only numpy is needed: validate stays quick to start.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

from softgrip_lab.control.arx import ArxModel
from softgrip_lab.control.gain_design import DesignCheck, design_check
from softgrip_lab.control.settings import ControllerGains
from softgrip_lab.core.errors import Problem, SglabError, ValidationFailed
from softgrip_lab.core.names import FINGERS
from softgrip_lab.preflight.limit_gate import limit_problems
from softgrip_lab.preflight.sweep_view import sweep_view
from softgrip_lab.protocol.loader import LoadedProtocol
from softgrip_lab.protocol.points import shown
from softgrip_lab.protocol.source import load_yaml
from softgrip_lab.rig.rigfile import RigFile, sample_time_mismatches
from softgrip_lab.trial.draws import check_variation
from softgrip_lab.trial.spec import sweep_gains

LOOP_GAINS = {"tracking": ("K_t", "z_t"), "force": ("K_f", "z_f")}


def finger_model(rig: RigFile, finger: str) -> ArxModel:
    """The model the checks use for ``finger`` (:meth:`RigFile.plant_model`), as an ArxModel."""
    m = rig.plant_model(finger)  # type: ignore[arg-type]
    return ArxModel.from_polynomials(m.a, m.b, m.Ts_s, m.dead_zone_pct)


def design_checks(rig: RigFile, gains: ControllerGains | None = None) -> dict[str, DesignCheck]:
    """Both loops of every finger checked with that finger's model and the gains."""
    return {f: _checked(finger_model(rig, f), gains or rig.controller) for f in FINGERS}


@lru_cache(maxsize=64)
def _checked(model: ArxModel, gains: ControllerGains) -> DesignCheck:
    # a few ms per finger, but a sweep of runs in a notebook asks again and again
    return design_check(model, gains)


def _where(
    loaded: LoadedProtocol, loop: str, rig_path: str, overrides: dict | None = None
) -> tuple[str, int, int]:
    """The protocol's override of the loop's gain or zero, else the rig file's (or its top)."""
    if overrides is None:
        overrides = loaded.model.controller.model_dump(exclude_none=True)
    for key in LOOP_GAINS[loop]:
        if key in overrides:
            line, col = loaded.doc.locate(("controller", key))
            return loaded.path, line, col
    try:
        doc = load_yaml(Path(rig_path).read_text(encoding="utf-8"), rig_path)
    except (OSError, SglabError):  # a built-in or in-memory rig: no file to point into
        return rig_path, 1, 1
    for key in LOOP_GAINS[loop]:
        if ("controller", key) in doc.value_positions:
            return rig_path, *doc.locate(("controller", key))
    return rig_path, 1, 1


def _gain_sets(
    loaded: LoadedProtocol, rig: RigFile
) -> dict[ControllerGains, tuple[dict[str, Any], dict[str, Any]]]:
    """Each distinct gain set the sweep gives the controller -> (its swept values, the
    protocol's overrides there); a sweep of a gain is checked at each of its values, once."""
    raw = loaded.doc.data.get("controller")
    # ``K_t: true`` is reported as no number, not checked as a gain of 1
    swept = raw is not None and not (
        isinstance(raw, dict) and any(isinstance(v, bool) for v in raw.values())
    )
    return sweep_gains(loaded, rig, swept)


def design_problems(
    loaded: LoadedProtocol, rig: RigFile, rig_path: str
) -> tuple[list[Problem], list[str]]:
    """(errors, warnings) of both loops of both fingers with the protocol's effective gains, at
    every distinct gain set of the sweep (the point named when the sweep sets a gain)."""
    loaded = sweep_view(loaded)  # the gates below share each part's resolutions
    # a rig file's mismatches are refused, located, when it loads; a rig built in Python is here
    errors = [Problem(rig_path, 1, 1, m) for _, m in sample_time_mismatches(rig)]
    if errors:
        return errors + limit_problems(loaded, rig, rig_path), []
    warnings: list[str] = []
    for gains, (combo, overrides) in _gain_sets(loaded, rig).items():
        at = f" (at {shown(combo)})" if combo else ""
        for finger, check in design_checks(rig, gains).items():
            for loop in (check.tracking, check.force):
                message = f"{finger} {loop.message}{at}"
                if loop.status == "unstable":
                    errors.append(Problem(*_where(loaded, loop.loop, rig_path, overrides), message))
                elif loop.status == "marginal":
                    warnings.append(f"warning: {message}")
    return errors + limit_problems(loaded, rig, rig_path), warnings


def preflight(loaded: LoadedProtocol, rig: RigFile, rig_path: str) -> list[str]:
    """The checks before anything runs (``sglab run`` and ``sglab plan``): raise ValidationFailed
    for unstable loops and broken limits, ConfigError for unusable draws; return the warnings."""
    loaded = sweep_view(loaded)  # a protocol load_checked gave: checked there already
    errors, warnings = design_problems(loaded, rig, rig_path)
    if errors:
        raise ValidationFailed(errors)
    check_variation(rig, loaded)  # vary: draws must fit this rig's values
    return warnings
