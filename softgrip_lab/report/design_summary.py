"""What ``sglab identify`` and ``design`` print and draw: models, poles, gain ranges, figures."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from softgrip_lab.control.gain_design import DesignCheck, LoopCheck
from softgrip_lab.core.names import FINGERS
from softgrip_lab.preflight.design_gate import finger_model
from softgrip_lab.rig.rigfile import RigFile

if TYPE_CHECKING:
    from softgrip_lab.report.identification import Identification


def _poly(coeffs: tuple[float, ...] | list[float], var: str = "z") -> str:
    n = len(coeffs) - 1
    terms = []
    for i, c in enumerate(coeffs):
        power = n - i
        base = f"{var}^{power}" if power > 1 else (var if power == 1 else "")
        terms.append(f"{c:+.5g}{(' ' + base) if base else ''}")
    return " ".join(terms).lstrip("+")


def _roots(values: np.ndarray) -> str:
    return ", ".join(
        f"{v.real:.4f}" if abs(v.imag) < 1e-9 else f"{v.real:.4f}{v.imag:+.4f}j" for v in values
    )


def identification_lines(result: Identification) -> list[str]:
    """What `sglab identify` prints: per finger the model (or threshold) it found."""
    lines = []
    for f, r in result.fingers.items():
        if r.model is not None:
            m = r.model
            lines += [
                f"{f}: ARX(2,2,1) from {r.n_samples} open-loop ticks",
                f"  A(z) = {_poly(m.a)}",
                f"  B(z) = {_poly(m.b)}",
                (
                    f"  poles {_roots(m.poles)}; zeros {_roots(m.zeros)}; "
                    f"DC gain {m.dc_gain:.4f} deg/%; fit {r.fit_pct:.1f} % on held-out data"
                ),
            ]
        if r.e_tr_deg is not None:
            lines.append(f"{f}: e_tr = {r.e_tr_deg:.3f} deg (from {r.n_errors} tracking errors)")
    return lines


def _range(symbol: str, rng: tuple[float, float] | None) -> str:
    if rng is None:
        return f"no {symbol} > 0"
    lo = "0" if rng[0] == 0.0 else f"{rng[0]:.4g}"
    return f"{symbol} > {lo}" if math.isinf(rng[1]) else f"{lo} < {symbol} < {rng[1]:.4g}"


def _loop_lines(finger: str, loop: LoopCheck) -> list[str]:
    return [f"{finger} {loop.message}", f"   closed-loop poles: {_roots(loop.poles)}"]


def design_lines(rig: RigFile, checks: dict[str, DesignCheck]) -> list[str]:
    """What `sglab design` prints per finger: its model, open-loop poles and zeros, both loops'
    closed-loop poles and the stable gain ranges."""
    lines = []
    for f, check in checks.items():
        stated, model = rig.plant_model(f), finger_model(rig, f)  # type: ignore[arg-type]
        lines += [
            f"{f} plant: {stated.source or 'model.' + f} at Ts_s = {model.Ts_s:g} s, "
            f"dead zone {model.dead_zone_pct:g} %",
            f"   A(z) = {_poly(model.a)}; B(z) = {_poly(model.b)}",
            f"   open-loop poles: {_roots(model.poles)}; zeros: {_roots(model.zeros)}; "
            f"DC gain {model.dc_gain:.4f} deg/%",
        ]
        lines += _loop_lines(f, check.tracking) + _loop_lines(f, check.force)
        lines.append(
            f"   {f} stable for {_range('K_t', check.tracking.stable_range)} and "
            f"{_range('K_f', check.force.stable_range)}"
        )
    return lines


def design_folder(rig_path: Path | None) -> Path:
    """reports/design/<rig file stem>-<8 hex of its absolute path>/: one folder per rig file,
    so two rigs with the same ``name:`` never overwrite each other's figures."""
    if rig_path is None:
        return Path("reports") / "design" / "built-in-sim"
    digest = hashlib.sha256(str(Path(rig_path).resolve()).encode()).hexdigest()[:8]
    return Path("reports") / "design" / f"{Path(rig_path).stem}-{digest}"


def design_figures(rig: RigFile, out: Path, rig_label: str | None = None) -> list[Path]:
    """Root locus of the force loop and the closed-loop responses per finger (PNG and PDF),
    each titled with the finger and the rig (``rig_label``, default its name)."""
    import matplotlib.pyplot as plt

    from softgrip_lab.control.gain_design import (
        loop_transfer_functions,
        open_loops,
        ramp_response,
        root_locus_data,
        step_response,
    )
    from softgrip_lab.report.design_plots import plot_responses, plot_root_locus

    out.mkdir(parents=True, exist_ok=True)
    written = []
    g = rig.controller
    for f in FINGERS:
        model = finger_model(rig, f)
        label = f"{f}, rig {rig_label or rig.name}"
        locus = root_locus_data(open_loops(model.den, model.num, g)["force"])
        fig = plot_root_locus(
            locus,
            g.K_f,
            locus.zeros,
            locus.poles,
            highlight_zero=g.z_f,
            gain_name="K_f",
            label=label,
        )
        loops = loop_transfer_functions(model.den, model.num, g, rig.Ts_s)
        resp = plot_responses(
            step_response(loops["T_f"], 60, 10.0),
            ramp_response(loops["T_t"], 200, 4.0),
            label=label,
        )
        for name, figure in (("root_locus_force", fig), ("responses", resp)):
            for ext in ("png", "pdf"):
                path = out / f"{f}_{name}.{ext}"
                figure.savefig(path, dpi=120)
                written.append(path)
            plt.close(figure)
    return written
