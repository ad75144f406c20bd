"""The per-finger control state machine of the paper's Fig. 2: idle, tracking, force modulation."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from softgrip_lab.control.references import Reference
from softgrip_lab.control.settings import ControllerGains, FingerSettings
from softgrip_lab.control.tf import DiscreteTF

Mode = Literal["idle", "tracking", "force", "open"]

_NAN = math.nan


@dataclass(frozen=True, slots=True)
class FingerOutput:
    """What one control period of one finger produced.

    ``error_deg`` is e_t in tracking, e_f in force, NaN when idle or when y is missing. On the
    tick that detects contact ``mode`` is already ``"force"`` while ``ref_deg``/``error_deg``
    are still the tracking values that triggered the detection. In force mode ``ref_deg`` is
    the force setpoint y_con + e_des. ``saturated`` means the duty was clamped at this tick.
    """

    t_s: float
    ref_deg: float
    y_deg: float
    error_deg: float
    duty_pct: float
    mode: Mode
    contact: bool
    contact_now: bool
    saturated: bool
    missing: bool


def tracking_controller(gains: ControllerGains) -> DiscreteTF:
    """D_t(z) = K_t (z - z_t) / (z - 1)^2, the ramp-tracking controller."""
    return DiscreteTF([gains.K_t, -gains.K_t * gains.z_t], [1.0, -2.0, 1.0])


def force_controller(gains: ControllerGains) -> DiscreteTF:
    """D_f(z) = K_f (z - z_f) / (z - 1), the force-modulation controller."""
    return DiscreteTF([gains.K_f, -gains.K_f * gains.z_f], [1.0, -1.0])


class FingerController:
    """Reference tracking with contact detection, then force modulation, for one finger.

    In tracking and in force mode the duty is clamped to [d_bias_pct, duty_max_pct]: below the
    valve's dead zone a lower duty changes nothing, so the loop is saturated there as much as at
    the top. Idle commands 0 %, and ``open_loop`` any duty in [0, duty_max_pct].

    Anti-windup: the controller output is first evaluated without advancing its state
    (``DiscreteTF.output``). If the duty it gives lies beyond a limit and the error pushes
    further out (both controllers have positive gain, so e > 0 above duty_max, e < 0 below
    d_bias), the state is reset to the one that holds the output at that limit with zero input
    (``DiscreteTF.settle_at``: zero slope, even for D_t's double integrator); the error of this
    tick is not integrated, and the duty leaves the limit as soon as the error turns. Otherwise
    the state advances and the duty is clamped. This needs no tuning constant and leaves the
    unsaturated loop exactly the paper's linear one.

    A measurement that is missing (None or not finite) holds the last duty and leaves every
    controller state and the contact detection untouched.
    """

    def __init__(self, gains: ControllerGains, settings: FingerSettings) -> None:
        self._gains = gains
        self._settings = settings
        self._d_t = tracking_controller(gains)
        self._d_f = force_controller(gains)
        self._mode: Mode = "idle"
        self._ref: Reference | None = None
        self._detect = False
        self._mu = 0.0
        self._duty = 0.0
        self._clear_contact()

    # -- commands -------------------------------------------------------------------------

    def start_reference(self, ref: Reference, t_s: float, detect_contact: bool) -> None:
        """Track ``ref`` from now on; D_t starts at rest from idle and keeps its state otherwise.

        ``t_s`` (s), the time now, is not stored: ``ref`` carries its own start time.
        """
        if self._mode == "force":
            raise ValueError(
                "cannot start a reference while the finger is in force mode (in contact); "
                "release the finger first"
            )
        if not isinstance(ref, Reference):
            raise TypeError(f"expected a reference signal, got {type(ref).__name__}")
        if self._mode == "idle":
            self._d_t.reset()
        self._mode = "tracking"
        self._ref = ref
        self._detect = bool(detect_contact)

    def set_mu(self, mu: float) -> None:
        """Set mu in e_des = mu * e_tr, used now in force mode and at the next contact."""
        if not (math.isfinite(mu) and mu >= 0):
            raise ValueError(f"mu must be a finite number >= 0, got {mu!r}")
        self._mu = float(mu)

    def open_loop(self, duty_pct: float) -> None:
        """Command a duty directly, without feedback (identification); leaves tracking/force."""
        if not (math.isfinite(duty_pct) and 0.0 <= duty_pct <= self._gains.duty_max_pct):
            raise ValueError(
                f"open-loop duty must be within 0..{self._gains.duty_max_pct:g} %, got {duty_pct!r}"
            )
        if self._mode != "open":
            self.release()
            self._mode = "open"
        self._duty = float(duty_pct)

    def release(self) -> None:
        """Go idle: duty 0, controllers at rest, no reference, contact forgotten."""
        self._mode = "idle"
        self._ref = None
        self._detect = False
        self._duty = 0.0
        self._d_t.reset()
        self._d_f.reset()
        self._clear_contact()

    def update(self, y: float | None, t_s: float) -> FingerOutput:
        """Run one control period with bending measurement ``y`` (deg) taken at ``t_s`` (s)."""
        if y is None or not math.isfinite(y):
            return self._missing(t_s)
        if self._mode == "tracking":
            return self._track(float(y), t_s)
        if self._mode == "force":
            return self._force(float(y), t_s)
        if self._mode == "idle":
            self._duty = 0.0
        return self._output(t_s, _NAN, float(y), _NAN, saturated=False)

    # -- state ----------------------------------------------------------------------------

    @property
    def mode(self) -> Mode:
        """Current mode."""
        return self._mode

    @property
    def in_contact(self) -> bool:
        """True in force mode entered by a contact detection."""
        return self._in_contact

    @property
    def detects_contact(self) -> bool:
        """True while tracking with the contact detector armed (it fires on a rising reference)."""
        return self._mode == "tracking" and self._detect

    @property
    def y_con(self) -> float | None:
        """Bending at the detecting tick (deg), None when not in contact."""
        return self._y_con

    @property
    def d_con(self) -> float | None:
        """Duty commanded at the detecting tick (%), None when not in contact."""
        return self._d_con

    @property
    def t_con(self) -> float | None:
        """Time of the detecting tick (s), None when not in contact."""
        return self._t_con

    @property
    def mu(self) -> float:
        """Current e_des multiplier."""
        return self._mu

    @property
    def e_des_deg(self) -> float:
        """Desired extra bending past contact, mu * e_tr (deg)."""
        return self._mu * self._settings.e_tr_deg

    @property
    def duty_pct(self) -> float:
        """Last commanded duty (%)."""
        return self._duty

    @property
    def reference(self) -> Reference | None:
        """The reference being tracked (kept, unused, in force mode), None when idle."""
        return self._ref

    # -- internals ------------------------------------------------------------------------

    def _clear_contact(self) -> None:
        """Forget the contact point."""
        self._in_contact = False
        self._y_con: float | None = None
        self._d_con: float | None = None
        self._t_con: float | None = None

    def _track(self, y: float, t_s: float) -> FingerOutput:
        """Tracking period; may detect contact and switch to force mode."""
        assert self._ref is not None
        ref = self._ref.value(t_s)
        e = ref - y
        duty, sat = self._apply(self._d_t, e, self._gains.d_bias_pct)
        contact_now = (
            self._detect
            and self._ref.rising(t_s)
            and e >= self._settings.e_tr_deg
            and duty >= self._gains.contact_duty_min_pct
        )
        if contact_now:
            self._enter_force(y, duty, t_s)
        return self._output(t_s, ref, y, e, saturated=sat, contact_now=contact_now)

    def _enter_force(self, y: float, duty: float, t_s: float) -> None:
        """Memorise the contact point; D_f and D_t start at rest, so the duty starts from d_con."""
        self._mode = "force"
        self._in_contact = True
        self._y_con, self._d_con, self._t_con = y, duty, float(t_s)
        self._d_f.reset()
        self._d_t.reset()

    def _force(self, y: float, t_s: float) -> FingerOutput:
        """Force-modulation period: hold y at y_con + e_des around the contact duty."""
        assert self._y_con is not None and self._d_con is not None
        setpoint = self._y_con + self.e_des_deg
        e = setpoint - y
        _, sat = self._apply(self._d_f, e, self._d_con)
        return self._output(t_s, setpoint, y, e, saturated=sat)

    def _apply(self, tf: DiscreteTF, e: float, base: float) -> tuple[float, bool]:
        """Set the clamped duty base + tf(e); return (duty, clamped).

        Clamped to [d_bias, duty_max]. When the error pushes further into the limit the duty is
        beyond, ``tf``'s state is settled at the limit (zero slope) instead of advanced; see the
        class docstring.
        """
        raw = base + tf.output(e)
        lo, hi = self._gains.d_bias_pct, self._gains.duty_max_pct
        if raw > hi and e > 0 or raw < lo and e < 0:
            duty = hi if raw > hi else lo
            tf.settle_at(duty - base)
            self._duty = duty
            return duty, True
        tf.commit(e)
        duty = min(max(raw, lo), hi)
        self._duty = duty
        return duty, duty != raw

    def _current_ref(self, t_s: float) -> float:
        """The value the loop is regulating to now (deg), NaN when idle."""
        if self._mode == "force" and self._y_con is not None:
            return self._y_con + self.e_des_deg
        if self._mode == "tracking" and self._ref is not None:
            return self._ref.value(t_s)
        return _NAN

    def _missing(self, t_s: float) -> FingerOutput:
        """Period without a measurement: hold the last duty, touch no state."""
        return self._output(t_s, self._current_ref(t_s), _NAN, _NAN, saturated=False, missing=True)

    def _output(
        self,
        t_s: float,
        ref: float,
        y: float,
        e: float,
        *,
        saturated: bool,
        contact_now: bool = False,
        missing: bool = False,
    ) -> FingerOutput:
        """Package this period's values."""
        return FingerOutput(
            t_s=float(t_s),
            ref_deg=ref,
            y_deg=y,
            error_deg=e,
            duty_pct=self._duty,
            mode=self._mode,
            contact=self._in_contact,
            contact_now=contact_now,
            saturated=saturated,
            missing=missing,
        )
