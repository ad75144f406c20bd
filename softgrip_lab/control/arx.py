"""ARX identification of a finger from duty (%) to bending (deg): excitation, fit, validation.

The model is the paper's eq. (2), ``A(q) y = B(q) u + e`` with ``A = 1 + a1 q^-1 + ... + a_na
q^-na`` and ``B = q^-nk (b1 + b2 q^-1 + ... + b_nb q^-(nb-1))``, fitted by least squares on the
duty beyond the valve's dead zone, ``u_eff = max(u - dead_zone, 0)``. Coefficients are per
sample and, for na = nb = 2, nk = 1, read as the paper's z-polynomials
``A(z) = z^2 + a1 z + a2`` and ``B(z) = b1 z + b2``.

Excitation: an identification step should use :func:`prbs` (any length, seeded, levels above
the dead zone); :func:`mls` is the classical LFSR sequence for who wants its flat spectrum.
Only numpy is needed here; :meth:`ArxModel.tf` imports python-control when called.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

# Feedback taps (1-based, Fibonacci form) of primitive polynomials: x^n + x^m + 1 style tables
# as in Xilinx XAPP052; each gives a period of 2^n - 1.
_MLS_TAPS: dict[int, tuple[int, ...]] = {
    2: (2, 1),
    3: (3, 2),
    4: (4, 3),
    5: (5, 3),
    6: (6, 5),
    7: (7, 6),
    8: (8, 6, 5, 4),
    9: (9, 5),
    10: (10, 7),
    11: (11, 9),
    12: (12, 6, 4, 1),
    13: (13, 4, 3, 1),
    14: (14, 5, 3, 1),
    15: (15, 14),
    16: (16, 15, 13, 4),
    17: (17, 14),
    18: (18, 11),
}


def prbs(n: int, bit_samples: int, levels: Sequence[float], seed: int) -> np.ndarray:
    """``n`` samples of a random sequence of ``levels``, each draw held ``bit_samples`` samples."""
    if n < 0 or bit_samples < 1:
        raise ValueError(f"need n >= 0 and bit_samples >= 1, got n={n}, bit_samples={bit_samples}")
    values = np.asarray(levels, dtype=float)
    if values.ndim != 1 or values.size < 2:
        raise ValueError(f"need at least two levels, got {levels!r}")
    n_bits = -(-n // bit_samples)
    picks = np.random.default_rng(seed).integers(0, values.size, size=n_bits)
    return np.repeat(values[picks], bit_samples)[:n]


def mls(order: int) -> np.ndarray:
    """Maximum-length sequence (0/1, period 2^order - 1) of a Fibonacci LFSR seeded with ones."""
    taps = _MLS_TAPS.get(order)
    if taps is None:
        raise ValueError(f"mls order must be in {min(_MLS_TAPS)}..{max(_MLS_TAPS)}, got {order}")
    state = [1] * order
    out = np.empty(2**order - 1, dtype=np.int8)
    for k in range(out.size):
        out[k] = state[-1]
        feedback = 0
        for t in taps:
            feedback ^= state[t - 1]
        state = [feedback, *state[:-1]]
    return out


def remove_dead_zone(u: np.ndarray | Sequence[float], dead_zone: float) -> np.ndarray:
    """The duty that actually inflates the finger, ``max(u - dead_zone, 0)``."""
    return np.maximum(np.asarray(u, dtype=float) - dead_zone, 0.0)


def _history(na: int, nb: int, nk: int) -> int:
    """Samples of the past one ARX prediction needs (the first usable index)."""
    return max(na, nk + nb - 1)


def arx_regressors(
    u: np.ndarray, y: np.ndarray, na: int, nb: int, nk: int
) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, target): rows ``[-y[k-1..k-na], u[k-nk..k-nk-nb+1]]`` and ``y[k]`` for usable k."""
    start = _history(na, nb, nk)
    k = np.arange(start, len(y))
    past_y = [-y[k - i] for i in range(1, na + 1)]
    past_u = [u[k - nk - j] for j in range(nb)]
    return np.column_stack(past_y + past_u), y[k]


@dataclass(frozen=True, slots=True)
class ArxModel:
    """An identified ARX model; ``a`` = (1, a1, ..., a_na), ``b`` = (b1, ..., b_nb), per sample."""

    a: tuple[float, ...]
    b: tuple[float, ...]
    nk: int
    na: int
    nb: int
    Ts_s: float
    dead_zone_pct: float = 0.0

    def __post_init__(self) -> None:
        if len(self.a) != self.na + 1 or self.a[0] != 1.0:
            raise ValueError(f"a must be (1, a1..a_na) with na={self.na}, got {self.a!r}")
        if len(self.b) != self.nb or self.nb < 1 or self.nk < 0:
            raise ValueError(f"b must hold nb={self.nb} >= 1 coefficients and nk >= 0")

    @classmethod
    def from_polynomials(
        cls, den: Sequence[float], num: Sequence[float], Ts_s: float, dead_zone_pct: float = 0.0
    ) -> ArxModel:
        """The model of ``G(z) = num(z)/den(z)`` (descending powers, den monic), e.g. PAPER_A/B."""
        d = [float(c) for c in den]
        n = np.trim_zeros(np.asarray(num, dtype=float), "f").tolist()
        if d[0] != 1.0 or len(n) == 0 or len(n) > len(d):
            raise ValueError("den must be monic and num non-zero of degree <= deg den")
        return cls(
            tuple(d),
            tuple(n),
            nk=len(d) - len(n),
            na=len(d) - 1,
            nb=len(n),
            Ts_s=Ts_s,
            dead_zone_pct=dead_zone_pct,
        )

    @property
    def den(self) -> np.ndarray:
        """Denominator of G(z) in descending powers of z (A(z) padded for long input delays)."""
        size = _history(self.na, self.nb, self.nk) + 1
        return np.concatenate([self.a, np.zeros(size - len(self.a))])

    @property
    def num(self) -> np.ndarray:
        """Numerator of G(z) in descending powers of z, leading zeros dropped (b1 z + b2)."""
        size = _history(self.na, self.nb, self.nk) + 1
        full = np.concatenate([np.zeros(self.nk), self.b, np.zeros(size - self.nk - self.nb)])
        return np.trim_zeros(full, "f")

    @property
    def poles(self) -> np.ndarray:
        """Poles of G(z)."""
        return np.roots(self.den)

    @property
    def zeros(self) -> np.ndarray:
        """Finite zeros of G(z)."""
        return np.roots(self.num)

    @property
    def dc_gain(self) -> float:
        """Steady-state gain G(1) = B(1)/A(1) (deg per % duty beyond the dead zone)."""
        return float(np.sum(self.b) / np.sum(self.a))

    def simulate(
        self, u: np.ndarray | Sequence[float], y_init: np.ndarray | Sequence[float] = ()
    ) -> np.ndarray:
        """Free-run output for raw duty ``u`` (dead zone removed), from rest or from ``y_init``.

        The first ``len(y_init)`` outputs are the given ones (measured initial conditions);
        every later output uses only past *simulated* outputs, never measured ones.
        """
        u_eff = remove_dead_zone(u, self.dead_zone_pct)
        y = np.zeros(len(u_eff))
        n0 = min(len(y_init), len(y))
        y[:n0] = np.asarray(y_init, dtype=float)[:n0]
        a, b, nk = self.a, self.b, self.nk
        for k in range(n0, len(y)):
            acc = 0.0
            for i in range(1, self.na + 1):
                acc -= a[i] * y[k - i] if k >= i else 0.0
            for j in range(self.nb):
                acc += b[j] * u_eff[k - nk - j] if k >= nk + j else 0.0
            y[k] = acc
        return y

    def tf(self, Ts: float | None = None) -> Any:
        """G(z) as a ``control.TransferFunction`` with sample time ``Ts`` (default: the model's)."""
        import control

        return control.TransferFunction(self.num, self.den, self.Ts_s if Ts is None else Ts)


def fit_arx(
    u: np.ndarray | Sequence[float],
    y: np.ndarray | Sequence[float],
    na: int = 2,
    nb: int = 2,
    nk: int = 1,
    dead_zone: float = 0.0,
    Ts_s: float = 0.1,
) -> ArxModel:
    """Least-squares ARX fit of ``A(q) y = B(q) u_eff + e``, ``u_eff = max(u - dead_zone, 0)``."""
    u_arr, y_arr = np.asarray(u, dtype=float), np.asarray(y, dtype=float)
    if u_arr.shape != y_arr.shape or u_arr.ndim != 1:
        raise ValueError(f"u and y must be 1-D of equal length, got {u_arr.shape}, {y_arr.shape}")
    phi, target = arx_regressors(remove_dead_zone(u_arr, dead_zone), y_arr, na, nb, nk)
    if len(target) < na + nb:
        raise ValueError(f"{len(y_arr)} samples are too few for an ARX({na},{nb},{nk}) fit")
    theta, _, rank, _ = np.linalg.lstsq(phi, target, rcond=None)
    if rank < na + nb:
        # Typically the duty never left the dead zone: u_eff == 0 says nothing about B.
        raise ValueError(
            f"the data do not excite an ARX({na},{nb},{nk}) model (regressor rank {rank} < "
            f"{na + nb}); is the duty above the {dead_zone:g} % dead zone and varying?"
        )
    return _model(theta, na, nb, nk, Ts_s, dead_zone)


def _model(theta: np.ndarray, na: int, nb: int, nk: int, Ts_s: float, dead_zone: float) -> ArxModel:
    """The ArxModel of a parameter vector ``[a1..a_na, b1..b_nb]``."""
    return ArxModel(
        a=(1.0, *map(float, theta[:na])),
        b=tuple(map(float, theta[na:])),
        nk=nk,
        na=na,
        nb=nb,
        Ts_s=Ts_s,
        dead_zone_pct=dead_zone,
    )


def fit_arx_iv(
    u: np.ndarray | Sequence[float],
    y: np.ndarray | Sequence[float],
    na: int = 2,
    nb: int = 2,
    nk: int = 1,
    dead_zone: float = 0.0,
    Ts_s: float = 0.1,
    iterations: int = 3,
) -> ArxModel:
    """ARX fit by instrumental variables: consistent when the noise is on the measured output.

    Least squares on an equation-error model is biased by camera noise on y (the small a2 most:
    ~12 % at 0.5 deg). The instruments are the past outputs of the previous estimate simulated
    from u alone, which correlate with the true outputs but not with the measurement noise.
    """
    model = fit_arx(u, y, na, nb, nk, dead_zone, Ts_s)
    y_arr, u_eff = (
        np.asarray(y, dtype=float),
        remove_dead_zone(np.asarray(u, dtype=float), dead_zone),
    )
    phi, target = arx_regressors(u_eff, y_arr, na, nb, nk)
    for _ in range(iterations):
        x = model.simulate(u, y_init=y_arr[:na])
        zeta, _ = arx_regressors(u_eff, x, na, nb, nk)
        theta = np.linalg.solve(zeta.T @ phi, zeta.T @ target)
        model = _model(theta, na, nb, nk, Ts_s, dead_zone)
    return model


def fit_percent(
    model: ArxModel, u: np.ndarray | Sequence[float], y: np.ndarray | Sequence[float]
) -> float:
    """NRMSE fit (%) of the free-run simulation, ``100 (1 - |y - y_sim| / |y - mean y|)``.

    Like MATLAB's ``compare``, the simulation starts from the data's initial state: the first
    samples the model needs as history are taken from ``y`` and left out of the score.
    """
    y_arr = np.asarray(y, dtype=float)
    n0 = _history(model.na, model.nb, model.nk)
    y_sim = model.simulate(u, y_init=y_arr[:n0])
    y_val, y_hat = y_arr[n0:], y_sim[n0:]
    spread = np.linalg.norm(y_val - y_val.mean())
    if spread == 0.0:
        raise ValueError("the validation output is constant: the fit percent is undefined")
    return float(100.0 * (1.0 - np.linalg.norm(y_val - y_hat) / spread))


def split(
    u: np.ndarray | Sequence[float], y: np.ndarray | Sequence[float], holdout: float = 0.3
) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """((u_est, y_est), (u_val, y_val)): the first part to fit, the last ``holdout`` to validate."""
    if not 0.0 < holdout < 1.0:
        raise ValueError(f"holdout must be in (0, 1), got {holdout}")
    u_arr, y_arr = np.asarray(u, dtype=float), np.asarray(y, dtype=float)
    cut = round(len(u_arr) * (1.0 - holdout))
    return (u_arr[:cut], y_arr[:cut]), (u_arr[cut:], y_arr[cut:])


def fit_with_holdout(
    u: np.ndarray,
    y: np.ndarray,
    dead_zone: float,
    Ts_s: float,
    holdout: float,
    na: int = 2,
    nb: int = 2,
    nk: int = 1,
) -> tuple[ArxModel, float]:
    """ARX by instrumental variables on the first part, its fit % on the held-out rest."""
    (u_est, y_est), (u_val, y_val) = split(u, y, holdout)
    model = fit_arx_iv(u_est, y_est, na=na, nb=nb, nk=nk, dead_zone=dead_zone, Ts_s=Ts_s)
    return model, fit_percent(model, u_val, y_val)
