"""What ``sglab twin fit`` writes: the rig file with the fitted ``sim:`` section (checked to load
with the rig loader) and, next to it, a table of the parameters and the residuals."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from softgrip_lab.core.userfile import read_user_text
from softgrip_lab.data.atomic import write_text_atomic
from softgrip_lab.fit.params import with_values
from softgrip_lab.fit.twin_fit import FitResult
from softgrip_lab.rig.rigfile import RigFile, load_rig_text


def table_path(out: Path) -> Path:
    """Where the table of a fitted rig file goes: beside it, ``<stem>.fit.md``."""
    return out.with_name(f"{out.stem}.fit.md")


def fitted_rig_text(base: RigFile, base_path: str | None, result: FitResult, runs: str) -> str:
    """The base rig file's content with the fitted ``sim:`` section (every twin parameter)."""
    data: dict[str, Any] = {}
    if base_path is not None:
        loaded = yaml.safe_load(read_user_text(Path(base_path), "rig file"))
        data = dict(loaded) if isinstance(loaded, dict) else {}
        calibration = data.get("calibration")
        if isinstance(calibration, str) and not Path(calibration).is_absolute():
            # the fitted file may live elsewhere: keep pointing at the same calibration
            data["calibration"] = str((Path(base_path).parent / calibration).resolve())
    data["sim"] = with_values(base.sim, result.params, result.after).model_dump(mode="json")
    fitted = ", ".join(f"{p.path} {b:.6g} -> {a:.6g}" for p, b, a in _rows(result))
    header = (
        f"# softgrip-lab rig, written by `sglab twin fit` from {base_path or '<built-in sim>'}\n"
        f"# with its sim: section fitted to the runs {runs}: {fitted}.\n"
        "# The table beside this file gives the uncertainties and residuals.\n"
    )
    return header + yaml.safe_dump(data, sort_keys=False, allow_unicode=True)


def _rows(result: FitResult) -> list[tuple[Any, float, float]]:
    return [(p, float(b), float(a)) for p, b, a in zip(result.params, result.before, result.after)]


def write_fitted_rig(out: Path, text: str) -> None:
    """Check that ``text`` loads as a rig file where it will live, then write it atomically."""
    load_rig_text(text, str(out))  # its problems raise, located in the file it would be
    write_text_atomic(out, text)


def table_text(result: FitResult, rig: Path) -> str:
    """The fit as markdown: each parameter before and after with its uncertainty, each run's
    measure with its spread and residuals in its own unit."""
    lines = [
        f"# Twin fit: {rig.name}",
        "",
        f"{result.trials_run} simulated trials in {result.evaluations} evaluations; "
        f"the optimiser: {result.message}",
        "",
        "| parameter | unit | bounds | before | after | uncertainty (1 sd) | change |",
        "|---|---|---|---|---|---|---|",
    ]
    for (p, b, a), sd in zip(_rows(result), result.sd):
        change = f"{(a - b) / b:+.1%}" if b else "-"
        bounds = f"{p.lower:.4g} .. {p.upper:.4g}"
        lines.append(
            f"| {p.path} | {p.unit} | {bounds} | {b:.6g} | {a:.6g} | {sd:.3g} | {change} |"
        )
    lines += [
        "",
        "Residual: simulated - recorded, in the measure's unit; spread: the residuals' weight "
        "(repeats: pooled over each sweep point's repeats; trials: over all trials; "
        "magnitude: the value's size).",
        "",
        "| run | measure | values | spread (source) | RMS before | RMS after | mean after |",
        "|---|---|---|---|---|---|---|",
    ]
    for m in result.measures:
        lines.append(
            f"| {m.run} | {m.measure} | {m.n} | {m.spread:.4g} ({m.spread_source}) | "
            f"{m.rms_before:.4g} | {m.rms_after:.4g} | {m.mean_after:+.4g} |"
        )
    return "\n".join(lines) + "\n"
