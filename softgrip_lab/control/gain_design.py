"""Controller design checks on an identified plant: loops, closed-loop poles, gain margins, loci.

Everything here computes; :mod:`softgrip_lab.report.design_plots` draws the results. The loops
are the paper's: the tracking loop ``L_t = D_t G`` with ``D_t = K_t (z - z_t)/(z - 1)^2`` and
the force loop ``L_f = D_f G`` with ``D_f = K_f (z - z_f)/(z - 1)``, both in unity feedback.
Polynomials are numpy arrays in descending powers of z; transfer functions are python-control's.

The checks (:func:`design_check`: closed-loop poles, stable gain ranges) need numpy only, because
``sglab validate`` and every run compute them; python-control (transfer functions, responses)
and scipy (root-locus branch matching) are imported by the functions that draw figures.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from softgrip_lab.control.arx import ArxModel
from softgrip_lab.control.settings import ControllerGains

if TYPE_CHECKING:
    import control as ct

Status = Literal["stable", "marginal", "unstable"]
Loop = Literal["tracking", "force"]
LOOPS: tuple[Loop, Loop] = ("tracking", "force")
Poly = np.ndarray | Sequence[float]

MARGINAL_ABS_POLE = 0.98  # slower than this, a 0.1 s loop takes > 5 s to settle: call it marginal


def controller_polynomials(gains: ControllerGains) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(num, den) of D_t and D_f *without* their gains, keyed "tracking" and "force"."""
    return {
        "tracking": (np.array([1.0, -gains.z_t]), np.array([1.0, -2.0, 1.0])),
        "force": (np.array([1.0, -gains.z_f]), np.array([1.0, -1.0])),
    }


def loop_transfer_functions(
    model_a: Poly, model_b: Poly, gains: ControllerGains, Ts: float
) -> dict[str, ct.TransferFunction]:
    """G = B/A, D_t, D_f, L_t = D_t G, L_f = D_f G and the unity-feedback loops T_t, T_f."""
    import control as ct

    G = ct.tf(np.asarray(model_b, float), np.asarray(model_a, float), Ts)
    polys = controller_polynomials(gains)
    D_t = ct.tf(gains.K_t * polys["tracking"][0], polys["tracking"][1], Ts)
    D_f = ct.tf(gains.K_f * polys["force"][0], polys["force"][1], Ts)
    L_t, L_f = D_t * G, D_f * G
    return {
        "G": G,
        "D_t": D_t,
        "D_f": D_f,
        "L_t": L_t,
        "L_f": L_f,
        "T_t": ct.feedback(L_t, 1),
        "T_f": ct.feedback(L_f, 1),
    }


def open_loops(
    model_a: Poly, model_b: Poly, gains: ControllerGains
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """(num, den) of each loop gain with its controller gain left out: L = K num/den."""
    out = {}
    for loop, (c_num, c_den) in controller_polynomials(gains).items():
        out[loop] = (np.polymul(c_num, model_b), np.polymul(c_den, model_a))
    return out


def characteristic(num: Poly, den: Poly, k: float) -> np.ndarray:
    """``den + k num``: the characteristic polynomial of the unity loop ``1 + k num/den``."""
    return np.polyadd(np.asarray(den, float), k * np.asarray(num, float))


def closed_loop_poles(
    model_a: Poly, model_b: Poly, gains: ControllerGains
) -> dict[str, np.ndarray]:
    """Poles of T_t and T_f, keyed "tracking" and "force": roots of ``c_den A + K c_num B``.

    The poles of a discrete loop do not depend on its sample time (only their meaning does).
    """
    ks = {"tracking": gains.K_t, "force": gains.K_f}
    return {
        loop: np.roots(characteristic(num, den, ks[loop]))
        for loop, (num, den) in open_loops(model_a, model_b, gains).items()
    }


def max_abs_pole(num: Poly, den: Poly, k: float) -> float:
    """Largest closed-loop pole magnitude of ``1 + k num/den``, i.e. roots of ``den + k num``.

    Where the leading coefficient cancels, a pole has gone to infinity: the result is inf.
    """
    char = characteristic(num, den, k)
    if len(char) < len(den) or abs(char[0]) <= 1e-12 * np.max(np.abs(char)):
        return math.inf
    return float(np.max(np.abs(np.roots(char)), initial=0.0))


def max_abs_poles(num: Poly, den: Poly, ks: np.ndarray) -> np.ndarray:
    """:func:`max_abs_pole` at every gain of ``ks`` at once (stacked companion matrices)."""
    polys = _stacked(np.asarray(num, float), np.asarray(den, float), ks)
    out = np.full(len(ks), math.inf)
    lead = np.abs(polys[:, 0])
    ok = lead > 1e-12 * np.abs(polys).max(axis=1)
    if polys.shape[1] < 2:
        out[ok] = 0.0
    elif ok.any():
        out[ok] = np.abs(np.linalg.eigvals(_companions(polys[ok]))).max(axis=1)
    return out


def _crossing(num: Poly, den: Poly, k_a: float, k_b: float, iters: int = 80) -> float:
    """Gain between k_a and k_b (stability differs at the two) where max |pole| = 1, bisected."""
    stable_a = max_abs_pole(num, den, k_a) < 1.0
    for _ in range(iters):
        k_m = math.sqrt(k_a * k_b)  # gains span decades: bisect in log space
        if (max_abs_pole(num, den, k_m) < 1.0) == stable_a:
            k_a = k_m
        else:
            k_b = k_m
        if abs(k_b / k_a - 1.0) < 1e-13:
            break
    return 0.5 * (k_a + k_b)


def _stable_runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) indices of each run of True in ``flags``."""
    edges = np.diff(np.concatenate([[0], flags.astype(int), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1, strict=True))


def stable_gain_range(
    num_no_gain: Poly,
    den: Poly,
    near: float | None = None,
    k_lo: float = 1e-6,
    k_hi: float = 1e6,
    n: int = 1201,
) -> tuple[float, float] | None:
    """(k_min, k_max): the interval of K > 0 with every root of ``den + K num`` inside |z| < 1.

    K is scanned on a log grid over [k_lo, k_hi] and each stability change bisected. k_min is
    0 when the loop is stable at k_lo (the integrator poles at z = 1 move inwards), k_max is
    inf when it is still stable at k_hi. Of several stable intervals, the one holding ``near``
    (else the lowest) is returned; None when no scanned gain is stable.
    """
    ks = np.logspace(math.log10(k_lo), math.log10(k_hi), n)
    stable = max_abs_poles(num_no_gain, den, ks) < 1.0
    runs = _stable_runs(stable)
    if not runs:
        return None
    if near is not None:
        holding = [r for r in runs if ks[max(r[0] - 1, 0)] <= near <= ks[min(r[1] + 1, n - 1)]]
        runs = holding or runs
    first, last = runs[0]
    k_min = 0.0 if first == 0 else _crossing(num_no_gain, den, ks[first], ks[first - 1])
    k_max = math.inf if last == n - 1 else _crossing(num_no_gain, den, ks[last], ks[last + 1])
    return k_min, k_max


@dataclass(frozen=True, slots=True)
class LoopCheck:
    """One loop's verdict: closed-loop poles, their largest magnitude, its stable gain range."""

    loop: Loop
    gain: float
    poles: np.ndarray
    max_abs_pole: float
    stable_range: tuple[float, float] | None
    status: Status
    message: str


@dataclass(frozen=True, slots=True)
class DesignCheck:
    """Both loops of one finger's design."""

    tracking: LoopCheck
    force: LoopCheck

    @property
    def ok(self) -> bool:
        """True when neither loop is unstable (marginal passes, with its message as a warning)."""
        return self.tracking.status != "unstable" and self.force.status != "unstable"

    @property
    def messages(self) -> list[str]:
        """The two loops' messages, tracking first."""
        return [self.tracking.message, self.force.message]


_LOOP_NAMES = {"tracking": ("tracking loop", "D_t", "K_t"), "force": ("force loop", "D_f", "K_f")}


def classify(max_abs: float) -> Status:
    """stable below 0.98, marginal up to 1, unstable from 1 (a pole on the circle never decays)."""
    if max_abs >= 1.0:
        return "unstable"
    return "marginal" if max_abs > MARGINAL_ABS_POLE else "stable"


def _range_text(symbol: str, rng: tuple[float, float] | None) -> str:
    """'stable for 0 < K_f < 1.92' (or the lack of any stable gain)."""
    if rng is None:
        return f"no {symbol} > 0 is stable"
    lo = "0" if rng[0] == 0.0 else f"{rng[0]:#.3g}"
    if math.isinf(rng[1]):
        return f"stable for {symbol} > {lo}"
    return f"stable for {lo} < {symbol} < {rng[1]:#.3g}"


def loop_message(
    loop: Loop, gain: float, status: Status, max_abs: float, rng: tuple[float, float] | None
) -> str:
    """'force loop (D_f, K_f = 2.5): unstable, largest pole magnitude 1.07; stable for ...'."""
    name, ctrl, symbol = _LOOP_NAMES[loop]
    digits = 3 if abs(max_abs - 1.0) >= 0.005 else 4  # never "unstable, ... magnitude 1.00"
    text = (
        f"{name} ({ctrl}, {symbol} = {gain:g}): {status}, largest pole magnitude "
        f"{max_abs:#.{digits}g}"
    )
    return text if status == "stable" else f"{text}; {_range_text(symbol, rng)}"


def design_check(model: ArxModel, gains: ControllerGains) -> DesignCheck:
    """Check both loops of ``gains`` on ``model``: poles, largest magnitude, stable gain range."""
    poles = closed_loop_poles(model.den, model.num, gains)
    opens = open_loops(model.den, model.num, gains)
    ks = {"tracking": gains.K_t, "force": gains.K_f}
    checks = {}
    for loop in LOOPS:
        max_abs = float(np.max(np.abs(poles[loop])))
        rng = stable_gain_range(*opens[loop], near=ks[loop])
        status = classify(max_abs)
        message = loop_message(loop, ks[loop], status, max_abs, rng)
        checks[loop] = LoopCheck(loop, ks[loop], poles[loop], max_abs, rng, status, message)
    return DesignCheck(tracking=checks["tracking"], force=checks["force"])


# -- root locus and responses -------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class RootLocusData:
    """Closed-loop poles of ``1 + K num/den`` along a gain grid, one column per branch."""

    gains: np.ndarray
    branches: np.ndarray  # (len(gains), n_poles) complex; column j is one continuous branch
    num: np.ndarray
    den: np.ndarray

    @property
    def poles(self) -> np.ndarray:
        """Open-loop poles (where the branches start, K = 0)."""
        return np.roots(self.den)

    @property
    def zeros(self) -> np.ndarray:
        """Open-loop finite zeros (where branches end, K -> inf)."""
        return np.roots(self.num)

    def poles_at(self, k: float) -> np.ndarray:
        """Closed-loop poles at gain ``k``."""
        return np.roots(np.polyadd(self.den, k * self.num))


def gain_grid(k_lo: float = 1e-5, k_hi: float = 1e7, n: int = 2400) -> np.ndarray:
    """0 followed by a log-spaced grid: the loci start exactly at the open-loop poles."""
    return np.concatenate([[0.0], np.logspace(math.log10(k_lo), math.log10(k_hi), n)])


def _tf_polys(L0: ct.TransferFunction | tuple[Poly, Poly]) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) of a SISO transfer function or a (num, den) pair."""
    if isinstance(L0, (tuple, list)):
        return np.asarray(L0[0], float), np.asarray(L0[1], float)
    import control as ct

    num, den = ct.tfdata(L0)
    return np.trim_zeros(np.asarray(num[0][0], float), "f"), np.asarray(den[0][0], float)


def _stacked(num: np.ndarray, den: np.ndarray, ks: np.ndarray) -> np.ndarray:
    """One row ``den + k num`` per gain, both padded to the same width."""
    width = max(len(num), len(den))
    num_w = np.concatenate([np.zeros(width - len(num)), num])
    den_w = np.concatenate([np.zeros(width - len(den)), den])
    return den_w[None, :] + np.asarray(ks, float)[:, None] * num_w[None, :]


def _companions(polys: np.ndarray) -> np.ndarray:
    """Companion matrices of the rows of ``polys`` (each row's eigenvalues are its roots)."""
    n = polys.shape[1] - 1
    comp = np.zeros((len(polys), n, n))
    comp[:, 0, :] = -polys[:, 1:] / polys[:, :1]
    comp[:, np.arange(1, n), np.arange(n - 1)] = 1.0
    return comp


def _roots_batch(num: np.ndarray, den: np.ndarray, ks: np.ndarray) -> np.ndarray:
    """Roots of den + k num for every k at once (eigenvalues of stacked companion matrices)."""
    polys = _stacked(num, den, ks)
    lead = polys[:, :1]
    if polys.shape[1] < 2 or np.any(
        np.abs(lead) < 1e-12 * np.abs(polys).max(axis=1, keepdims=True)
    ):
        raise ValueError("the characteristic polynomial loses degree on this gain grid")
    return np.linalg.eigvals(_companions(polys)).astype(complex)


def _sorted_roots(num: np.ndarray, den: np.ndarray, ks: np.ndarray) -> np.ndarray:
    """Roots of den + k num for each k, each column one continuous branch."""
    from scipy.optimize import linear_sum_assignment

    rows = _roots_batch(num, den, ks)
    for i in range(1, len(rows)):
        # Root order is arbitrary: pair each root with the closest one of the previous gain
        # (an optimal assignment, so branches meeting at a break-in point stay apart).
        _, cols = linear_sum_assignment(np.abs(rows[i - 1][:, None] - rows[i][None, :]))
        rows[i] = rows[i][cols]
    return rows


def _refine(num: np.ndarray, den: np.ndarray, ks: np.ndarray, scale: float) -> np.ndarray:
    """The gain grid with geometric midpoints added where a root in view moves > 1 % of scale.

    Roots beyond 3 scales are ignored: they head for infinity and would refine forever.
    """
    for _ in range(10):
        z = _sorted_roots(num, den, ks)
        in_view = np.minimum(np.abs(z[1:]), np.abs(z[:-1])) < 3.0 * scale
        moves = np.where(in_view, np.abs(np.diff(z, axis=0)), 0.0).max(axis=1)
        coarse = np.flatnonzero(moves > 0.01 * scale)
        if coarse.size == 0 or ks.size > 20000:
            break
        lo, hi = ks[coarse], ks[coarse + 1]
        ks = np.sort(np.concatenate([ks, np.where(lo > 0, np.sqrt(lo * hi), hi / 2)]))
    return ks


def root_locus_data(
    L0: ct.TransferFunction | tuple[Poly, Poly],
    gains_grid: np.ndarray | None = None,
    refine: bool = True,
) -> RootLocusData:
    """Branches of the root locus of ``1 + K L0`` over ``gains_grid`` (default :func:`gain_grid`).

    With ``refine`` gains are added where a root jumps by more than 1 % of the loop's scale, the
    farthest open-loop pole or zero (near a break-in point roots move like the root of the gain).
    """
    num, den = _tf_polys(L0)
    ks = gain_grid() if gains_grid is None else np.asarray(gains_grid, float)
    if refine:
        scale = max(1.0, float(np.max(np.abs(np.concatenate([np.roots(num), np.roots(den)])))))
        ks = _refine(num, den, ks, scale)
    return RootLocusData(gains=ks, branches=_sorted_roots(num, den, ks), num=num, den=den)


@dataclass(frozen=True, slots=True)
class Response:
    """A closed loop's response: sample index, time (s), reference and output (deg)."""

    k: np.ndarray
    t_s: np.ndarray
    ref: np.ndarray
    y: np.ndarray

    @property
    def error(self) -> np.ndarray:
        """Reference minus output (deg)."""
        return self.ref - self.y


def _forced(T: ct.TransferFunction, ref: np.ndarray) -> Response:
    """Response of the discrete loop T to ``ref`` from rest."""
    import control as ct

    k = np.arange(len(ref))
    t = k * T.dt
    out = ct.forced_response(T, T=t, U=ref)
    return Response(k=k, t_s=t, ref=ref, y=np.asarray(out.outputs, float).reshape(-1))


def step_response(T_f: ct.TransferFunction, n: int = 60, amplitude_deg: float = 1.0) -> Response:
    """Force loop T_f answering a step of the setpoint (e_des) of ``amplitude_deg``."""
    return _forced(T_f, np.full(n, float(amplitude_deg)))


def ramp_response(T_t: ct.TransferFunction, n: int = 150, slope_deg_s: float = 5.0) -> Response:
    """Tracking loop T_t following a ramp of ``slope_deg_s`` from 0 (zero error once settled)."""
    return _forced(T_t, slope_deg_s * np.arange(n) * T_t.dt)


# -- contact threshold from free tracking -----------------------------------------------------


def ecdf(values: np.ndarray | Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Empirical CDF of the finite values: (sorted values, fraction <= each)."""
    arr = np.asarray(values, float)
    v = np.sort(arr[np.isfinite(arr)])
    return v, np.arange(1, v.size + 1) / v.size


def tracking_threshold(errors: np.ndarray | Sequence[float], percentile: float = 80.0) -> float:
    """e_tr: the ``percentile`` of |e_t| in free tracking (paper: 80 %, 3.88 / 4.71 deg)."""
    mags = np.abs(np.asarray(errors, float))
    mags = mags[np.isfinite(mags)]
    if mags.size == 0:
        raise ValueError("no finite tracking errors to take a threshold from")
    return float(np.percentile(mags, percentile))
