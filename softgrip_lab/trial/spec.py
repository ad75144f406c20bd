"""One trial resolved once: the frozen :class:`TrialSpec` every consumer of a trial takes.

A trial is resolved from (the loaded protocol, the rig file, its sweep point, repeat and draws,
the run seed) in one place, :class:`TrialResolver`: the protocol substituted and validated at
the sweep point (once per point: the repeats and draws of a point share it), the draws applied
to the rig and the protocol, then the controller gains, the finger settings and the effective
limits derived from the result. The tick loop, the executors, the rehearsal and the measures
read them from the spec; nothing downstream validates the protocol again.

A spec is picklable (process-pool workers and Dask receive it), although the protocol's model
class is built at run time (``protocol_model()``): it travels as its field values and is
rebuilt, without validation, around the receiving process's own model class.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from softgrip_lab.control.settings import ControllerGains, FingerSettings
from softgrip_lab.protocol.loader import LoadedProtocol, TrialPoint
from softgrip_lab.protocol.models import (
    ControllerOverrides,
    ProtocolBase,
    protocol_model,
    uses_forces,
)
from softgrip_lab.rig.hard_limits import effective_limits
from softgrip_lab.rig.rigfile import RigFile, RigLimits
from softgrip_lab.trial.draws import apply_variation, varied_values


def trial_seed(run_seed: int, index: int) -> int:
    """The seed of trial ``index``: from the run seed and the index only, never execution order."""
    return int(np.random.SeedSequence([run_seed, index]).generate_state(1)[0])


@dataclass(frozen=True)
class TrialSpec:
    """Everything one trial runs with, resolved once."""

    point: TrialPoint
    """The trial: index, grid point, repeat, swept values, sample and raw draws."""
    seed: int
    """The trial's seed (:func:`trial_seed` of the run seed and the index)."""
    rig: RigFile
    """The rig file with the trial's draws applied."""
    protocol: ProtocolBase
    """The protocol resolved at the sweep point, with the trial's draws applied."""
    varied: Mapping[str, float]
    """The values the trial runs with, per varied path (empty without ``vary:``)."""
    gains: ControllerGains
    """The rig's gains with the protocol's overrides, the duty ceiling within the duty limit."""
    fingers: Mapping[str, FingerSettings]
    """Per-finger settings: the rig's, replaced by the protocol's where it gives them."""
    limits: RigLimits
    """The rig's limits, each tightened to the protocol's where it gives a smaller one."""
    parameters: Mapping[str, Any] = field(default_factory=dict)
    """The protocol's parameters at this trial (defaults, ``--set`` values, the sweep point's):
    what derived measures read."""

    @property
    def index(self) -> int:
        """The trial's index."""
        return self.point.index

    @property
    def force_measures(self) -> bool:
        """True when a measure reads the load cell's own samples (forces.csv)."""
        return uses_forces(self.protocol.measures)

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle the protocol as its state: its model class is not importable by name."""
        others = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "protocol"}
        return (_unpickled, (others, self.protocol.__getstate__()))


def _unpickled(others: dict[str, Any], protocol_state: dict[str, Any]) -> TrialSpec:
    """A pickled spec again: the protocol rebuilt around this process's model class (the state
    was validated where it was resolved; it is not validated again)."""
    protocol = protocol_model().__new__(protocol_model())
    protocol.__setstate__(protocol_state)
    return TrialSpec(protocol=protocol, **others)


def _gains(rig: RigFile, controller: ControllerOverrides, limits: RigLimits) -> ControllerGains:
    """The rig's controller gains with the protocol's overrides applied; the duty ceiling within
    the duty limit (the rig's, or the protocol's tighter one)."""
    gains = {**rig.controller.model_dump(), **controller.model_dump(exclude_none=True)}
    gains["duty_max_pct"] = min(gains["duty_max_pct"], limits.max_duty_pct)
    return ControllerGains.model_validate(gains)


def finger_settings(rig: RigFile, protocol: ProtocolBase) -> dict[str, FingerSettings]:
    """Per-finger settings: the rig's, replaced by the protocol's where it gives them."""
    return {f: protocol.fingers.get(f, own) for f, own in rig.fingers.items()}


def derive_spec(
    rig: RigFile,
    protocol: ProtocolBase,
    point: TrialPoint,
    seed: int,
    parameters: Mapping[str, Any] | None = None,
) -> TrialSpec:
    """The spec of a trial whose protocol is already resolved and whose draws are applied to
    ``rig`` and ``protocol``: gains, finger settings and limits derived, nothing validated but
    the gains. ``parameters``: the trial's (default: the sweep point's values alone)."""
    limits = effective_limits(rig.limits, protocol)
    return TrialSpec(
        point,
        seed,
        rig,
        protocol,
        varied_values(rig, protocol),
        _gains(rig, protocol.controller, limits),
        finger_settings(rig, protocol),
        limits,
        dict(point.values if parameters is None else parameters),
    )


def _point_key(values: Mapping[str, Any]) -> tuple[tuple[str, type, Any], ...]:
    # 1, 1.0 and true are different sweep values: each resolves on its own
    return tuple((k, type(v), v) for k, v in values.items())


class TrialResolver:
    """Resolves one run's trials (one protocol, one rig, one run seed) into specs.

    The protocol is validated once per sweep point: trials come point-major, so the last
    point's resolution is kept for the next trial (its other repeats and draws).
    """

    def __init__(self, loaded: LoadedProtocol, rig: RigFile, run_seed: int) -> None:
        self.loaded, self.rig, self.run_seed = loaded, rig, run_seed
        self._last: tuple[tuple[tuple[str, type, Any], ...], ProtocolBase] | None = None

    def _at_point(self, values: Mapping[str, Any]) -> ProtocolBase:
        key = _point_key(values)
        if self._last is None or self._last[0] != key:
            self._last = (key, self.loaded.resolve(values))
        return self._last[1]

    def __call__(self, tp: TrialPoint) -> TrialSpec:
        """The spec of trial ``tp``."""
        rig, protocol = apply_variation(self.rig, self._at_point(tp.values), tp.varied)
        seed = trial_seed(self.run_seed, tp.index)
        return derive_spec(rig, protocol, tp, seed, {**self.loaded.parameters, **tp.values})


def resolve_trial(loaded: LoadedProtocol, rig: RigFile, tp: TrialPoint, run_seed: int) -> TrialSpec:
    """The spec of one trial (its sweep point, repeat and draws in ``tp``) of ``loaded`` on
    ``rig`` in a run seeded ``run_seed``; a run resolves its trials with one
    :class:`TrialResolver` instead."""
    return TrialResolver(loaded, rig, run_seed)(tp)


def sweep_gains(
    loaded: LoadedProtocol, rig: RigFile, swept: bool = True
) -> dict[ControllerGains, tuple[dict[str, Any], dict[str, Any]]]:
    """Each distinct gain set the sweep gives the controller -> (its swept values, the
    protocol's overrides there), at the protocol's limits; one set, the protocol's defaults,
    without ``swept`` or when no controller section resolves."""
    limits = effective_limits(rig.limits, loaded.model)
    sets: dict[ControllerGains, tuple[dict[str, Any], dict[str, Any]]] = {}
    for combo, controller in loaded.variants(("controller",)) if swept else ():
        sets.setdefault(
            _gains(rig, controller, limits), (combo, controller.model_dump(exclude_none=True))
        )
    defaults = loaded.model.controller
    return sets or {_gains(rig, defaults, limits): ({}, defaults.model_dump(exclude_none=True))}
