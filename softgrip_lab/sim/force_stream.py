"""The twin's load-cell samples between two control samples, made into numbers in batches.

At 1 kHz the per-tick numpy calls would cost more than the rest of the tick, so a control
sample's load-cell samples are kept as their noise draws and the noise-free force's endpoints
(:class:`TwinSamples`) and computed many control samples at once when forces.csv is written.
"""

from __future__ import annotations

import numpy as np


class SampleFrame:
    """What turns a control sample's noise draws and forces into load-cell samples: shared by
    every :class:`TwinSamples` of one world."""

    def __init__(
        self, n: int, Ts_s: float, sigma_N: float, to_sensor: np.ndarray, on_load_cell: bool
    ) -> None:
        self.n, self.sigma_N, self.to_sensor, self.on_load_cell = (
            n,
            sigma_N,
            to_sensor,
            on_load_cell,
        )
        self.w = np.arange(1, n + 1) / n
        self.t_after = self.w * Ts_s  # load-cell sample times after the previous control sample


class TwinSamples:
    """The load-cell samples of one control sample, made into numbers only when needed, and
    then many control samples at once (:meth:`concat`): the twin's 1 kHz stream would
    otherwise cost a dozen numpy calls per tick.

    ``zf``: the sample's force noise draws (X, Y, Z per load-cell sample) but the last;
    ``ends``: the previous control sample's time ``t0``, the noise-free force (rig frame) at
    its start ``f0`` and its change ``df`` over it (the force is ``f0 + w df`` at the fraction
    ``w`` of the way through, unless ``forces`` gives it at each load-cell sample), then the
    last sample's noise draws (the world's own generator draws them, with the bending noise):
    floats in one tuple, made into one array for many samples at once.
    """

    __slots__ = ("ends", "forces", "frame", "zf")

    def __init__(
        self,
        frame: SampleFrame,
        zf: np.ndarray,
        ends: tuple[float, float, float, float, float, float, float, float],
        forces: np.ndarray | None = None,
    ) -> None:
        self.frame, self.zf, self.ends, self.forces = frame, zf, ends, forces

    def __len__(self) -> int:
        return len(self.zf) // 3 + 1

    def __array__(self, dtype: object = None, copy: object = None) -> np.ndarray:
        return TwinSamples.concat([self])

    @staticmethod
    def concat(items: list[TwinSamples]) -> np.ndarray:
        """The samples of ``items`` (of one world) as one array ``(N, 4)``: t_s, Fx, Fy, Fz
        (with a fifth column, F_N, when made for forces.csv: :meth:`rows`)."""
        return TwinSamples.rows(items)[:, :4]

    @staticmethod
    def rows(items: list[TwinSamples]) -> np.ndarray:
        """The forces.csv rows of ``items``, ``(N, 5)``: t_s, Fx, Fy, Fz, F_N."""
        frame = items[0].frame
        if len(items[0]) != frame.n:  # the single sample at t = 0 starts a trial's stream
            head = TwinSamples._one(items[0])
            return np.concatenate([head, TwinSamples.rows(items[1:])]) if items[1:] else head
        T, n = len(items), frame.n
        out = np.empty((T, n, 5))
        ends = np.array([it.ends for it in items])
        if n > 1:
            np.multiply(
                np.concatenate([it.zf for it in items]).reshape(T, n - 1, 3),
                frame.sigma_N,
                out=out[:, :-1, 1:4],
            )
        np.multiply(ends[:, 5:8], frame.sigma_N, out=out[:, -1, 1:4])
        if frame.on_load_cell:
            f = ends[:, None, 1:3] + frame.w[None, :, None] * ends[:, None, 3:5]
            for i in [i for i, it in enumerate(items) if it.forces is not None]:
                f[i] = items[i].forces
            # one (T n, 2) product: numpy's stacked product of T small matrices is 3x slower
            out[..., 1:3] += (f.reshape(T * n, 2) @ frame.to_sensor).reshape(T, n, 2)
        out[..., 0] = ends[:, 0, None] + frame.t_after[None, :]
        out[..., 4] = np.hypot(out[..., 1], out[..., 2])
        return out.reshape(T * n, 5)

    @staticmethod
    def _one(it: TwinSamples) -> np.ndarray:
        """One control sample's samples, whatever its count."""
        frame, n, ends = it.frame, len(it), it.ends
        out = np.empty((n, 5))
        out[:, 1:4] = np.concatenate([it.zf, ends[5:8]]).reshape(n, 3) * frame.sigma_N
        if frame.on_load_cell:
            f = np.asarray(it.forces if it.forces is not None else [ends[1:3]])
            out[:, 1:3] += f @ frame.to_sensor
        out[:, 0] = ends[0] + frame.t_after[-1]  # the control sample's own time
        out[:, 4] = np.hypot(out[:, 1], out[:, 2])
        return out
