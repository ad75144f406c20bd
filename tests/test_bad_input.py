"""The bad-input battery: every case ends in exit 2 and a located or one-line error, with no
traceback and nothing written. Add a row to ``CASES`` for each new bug (issue 13, sections 5-6).

Each case runs ``sglab`` in this process (click's CliRunner) in a fresh folder; ``{tmp}`` in an
argument is that folder. The files the cases use are made by ``_files``.
"""

from __future__ import annotations

import json
import os
import re
import stat
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from softgrip_lab.cli import cli
from softgrip_lab.testing.protocols import f1_grasp_sweep

PROTOCOL = f1_grasp_sweep("bad_input", mu=(0, 2), hold_s=0.5, measures=())
PAPER = "{a: [1, -0.7655, 0.03624], b: [0.04074, 0.3601], dead_zone_pct: 20, Ts_s: 0.1}"
RIGS = {
    "only_f1.yaml": f"name: r\nmodel:\n  F1: {PAPER}\n",
    "not_monic.yaml": (
        "name: r\nmodel:\n  F1: {a: [0, 0], b: [1], dead_zone_pct: 20, Ts_s: 0.1}\n"
        f"  F2: {PAPER}\n"
    ),
    "zero_b.yaml": (
        "name: r\nmodel:\n  F1: {a: [1, -0.5], b: [0, 0], dead_zone_pct: 20, Ts_s: 0.1}\n"
        f"  F2: {PAPER}\n"
    ),
    "improper.yaml": (
        "name: r\nmodel:\n  F1: {a: [1, -0.5], b: [1, 2, 3], dead_zone_pct: 20, Ts_s: 0.1}\n"
        f"  F2: {PAPER}\n"
    ),
    "kt_inf.yaml": "name: r\ncontroller: {K_t: .inf}\n",
    "etr_inf.yaml": "name: r\nfingers: {F1: {e_tr_deg: .inf}, F2: {e_tr_deg: 4}}\n",
    "one_finger.yaml": "name: r\nfingers: {F1: {e_tr_deg: 3}}\n",
    "bad_driver.yaml": "name: r\ndevices: {valves: {driver: bord}}\n",
    "with_bin_cal.yaml": "name: r\ncalibration: bin.cal.yaml\n",
    "with_fifo_cal.yaml": "name: r\ncalibration: fifo.cal.yaml\n",
}


def _files(tmp: Path) -> None:
    """The protocol, the bad rigs, and the files that are not text or not files at all."""
    (tmp / "p.yaml").write_text(PROTOCOL)
    for name, text in RIGS.items():
        (tmp / name).write_text(text)
    binary = bytes(range(256)) * 4
    for name in ("bin.yaml", "bin.cal.yaml"):
        (tmp / name).write_bytes(b"name: r\n" + binary)
    (tmp / "latin1.yaml").write_bytes("name: caf\xe9\n".encode("latin-1"))
    with open(tmp / "sparse.yaml", "wb") as fh:  # 3 GB, a few kB on disk: must never be read
        fh.truncate(3 << 30)
    (tmp / "big.yaml").write_text("name: r\ndescription: '" + "x" * 1_000_001 + "'\n")
    os.mkfifo(tmp / "fifo.yaml")
    os.mkfifo(tmp / "fifo.cal.yaml")
    (tmp / "folder.yaml").mkdir()


# ``sglab run`` in this process installs its Ctrl-C handlers: pytest's are put back after
pytestmark = pytest.mark.usefixtures("restore_signal_handlers")


FAULTS_200 = [a for _ in range(200) for a in ("--fault", "loadcell:timeout@1")]
LONG_SET = "mu=" + "9" * 5000

#: (id, argv, message regex) -- every case must exit 2.
CASES = [
    (
        "binary rig",
        ["run", "p.yaml", "--rig", "bin.yaml"],
        r"bin\.yaml:3:118: not UTF-8 text: byte 0x80",
    ),
    (
        "latin-1 rig",
        ["validate", "p.yaml", "--rig", "latin1.yaml"],
        r"latin1\.yaml:1:10: not UTF-8",
    ),
    (
        "binary calibration",
        ["run", "p.yaml", "--rig", "with_bin_cal.yaml"],
        r"bin\.cal\.yaml:3:118: not UTF-8",
    ),
    (
        "fifo calibration",
        ["run", "p.yaml", "--rig", "with_fifo_cal.yaml"],
        r"fifo\.cal\.yaml: not a regular file",
    ),
    ("binary protocol", ["run", "bin.yaml"], r"bin\.yaml:3:118: not UTF-8 text: byte 0x80"),
    (
        "3 GB sparse rig",
        ["run", "p.yaml", "--rig", "sparse.yaml"],
        r"sparse\.yaml:1:1: file is 3221225472 bytes; the limit is 1000000 bytes",
    ),
    ("1 MB rig", ["validate", "p.yaml", "--rig", "big.yaml"], r"big\.yaml:1:1: file is \d+ bytes"),
    ("3 GB sparse protocol", ["validate", "sparse.yaml"], r"sparse\.yaml:1:1: file is 3221225472"),
    ("/dev/zero rig", ["run", "p.yaml", "--rig", "/dev/zero"], r"/dev/zero: not a regular file"),
    ("/dev/urandom protocol", ["run", "/dev/urandom"], r"/dev/urandom: not a regular file"),
    ("/dev/zero protocol", ["validate", "/dev/zero"], r"/dev/zero: not a regular file"),
    ("fifo rig", ["run", "p.yaml", "--rig", "fifo.yaml"], r"fifo\.yaml: not a regular file"),
    ("fifo protocol", ["validate", "fifo.yaml"], r"fifo\.yaml: not a regular file"),
    ("folder rig", ["run", "p.yaml", "--rig", "folder.yaml"], r"folder\.yaml.*(folder|directory)"),
    (
        "model of F1 only",
        ["run", "p.yaml", "--rig", "only_f1.yaml"],
        r"only_f1\.yaml:3:3: model: no model for F2",
    ),
    (
        "A(z) not monic",
        ["validate", "p.yaml", "--rig", "not_monic.yaml"],
        r"not_monic\.yaml:3:7: model\.F1: a\[0\] = 0: A\(z\) must be monic",
    ),
    (
        "B(z) all zeros",
        ["run", "p.yaml", "--rig", "zero_b.yaml"],
        r"zero_b\.yaml:3:7: .*b is all zeros",
    ),
    ("B(z) improper", ["run", "p.yaml", "--rig", "improper.yaml"], r"must be proper"),
    (
        "K_t infinite",
        ["run", "p.yaml", "--rig", "kt_inf.yaml"],
        r"kt_inf\.yaml:2:\d+: controller: K_t = inf is not a finite number",
    ),
    (
        "e_tr infinite",
        ["validate", "p.yaml", "--rig", "etr_inf.yaml"],
        r"etr_inf\.yaml:2:\d+: fingers\.F1: e_tr_deg = inf is not a finite number",
    ),
    (
        "settings of one finger",
        ["run", "p.yaml", "--rig", "one_finger.yaml"],
        r"one_finger\.yaml:2:\d+: fingers: no settings \(e_tr_deg\) for F2",
    ),
    (
        "unknown driver, validate --rig",
        ["validate", "p.yaml", "--rig", "bad_driver.yaml"],
        r"bad_driver\.yaml:2:\d+: devices\.valves: unknown driver 'bord'; did you mean 'board'\?",
    ),
    ("unknown driver, design", ["design", "--rig", "bad_driver.yaml"], r"did you mean 'board'"),
    ("negative seed", ["run", "p.yaml", "--seed", "-1"], r"--seed.*-1 is not in the range"),
    ("huge seed", ["run", "p.yaml", "--seed", str(2**64)], r"--seed.*not in the range"),
    (
        "5000-digit --set",
        ["run", "p.yaml", "--set", LONG_SET],
        r"--set mu: the value is 5000 characters long; the limit",
    ),
    (
        "--fault trials 0-99999999",
        ["run", "p.yaml", "--fault", "loadcell:timeout@1,trials=0-99999999"],
        r"trial 99999999 is beyond the largest sweep \(100000 trials",
    ),
    (
        "--fault trials reversed",
        ["run", "p.yaml", "--fault", "loadcell:timeout@1,trials=5-2"],
        r"5-2 is empty",
    ),
    ("200 --fault options", ["run", "p.yaml", *FAULTS_200], r"a rig takes at most 100 faults"),
    (
        "design --out /dev/full",
        ["design", "--out", "/dev/full"],
        r"/dev/full: exists and is not a folder",
    ),
    (
        "run --out /dev/full",
        ["run", "p.yaml", "--out", "/dev/full"],
        r"/dev/full exists and is not a folder",
    ),
]


def _written(tmp: Path, before: set[str]) -> set[str]:
    """What appeared in the folder since ``before``."""
    return {p.relative_to(tmp).as_posix() for p in tmp.rglob("*")} - before


def _lines(text: str) -> list[str]:
    return [line for line in text.splitlines() if line.strip()]


@pytest.mark.parametrize(("argv", "message"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_refused_in_one_located_line_and_nothing_is_written(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, argv: list[str], message: str
) -> None:
    _files(tmp_path)
    monkeypatch.chdir(tmp_path)
    before = {p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")}
    result = CliRunner().invoke(
        cli, [*argv, "--out", "out"] if argv[0] == "run" and "--out" not in argv else argv
    )
    assert result.exit_code == 2, result.output
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.output
    # validate prints its problems on stdout, and a count; click a usage line before its error
    errors = [
        line
        for line in _lines(result.output)
        if not line.startswith(("Usage:", "Try ", "0 of ", "1 of "))
    ]
    assert any(re.search(message, line) for line in errors), result.output
    assert len(errors) == 1, errors  # one problem, said once
    assert _written(tmp_path, before) == set()


def test_the_3_gb_file_was_never_read(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The size is checked on stat: not one byte of the file is read."""
    _files(tmp_path)
    monkeypatch.chdir(tmp_path)
    reads: list[str] = []
    real_open = os.open

    def spy(path, flags, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003 - os.open's signature
        reads.append(str(path))
        return real_open(path, flags, *args, **kwargs)

    monkeypatch.setattr(os, "open", spy)
    result = CliRunner().invoke(cli, ["validate", "p.yaml", "--rig", "sparse.yaml"])
    assert result.exit_code == 2
    assert not [r for r in reads if r.endswith("sparse.yaml")]
    assert stat.S_ISREG(os.stat(tmp_path / "sparse.yaml").st_mode)


# -- corrupt run directories: sglab report and --resume say what is corrupt and where ---------


class _StopAt:
    """A run observer that interrupts (as Ctrl-C does) when trial ``index`` starts."""

    def __init__(self, index: int) -> None:
        self.index = index

    def trial_started(self, tp) -> None:  # noqa: ANN001 - the observer protocol
        if tp.index == self.index:
            raise KeyboardInterrupt

    def step_started(self, tp, label: str, t_s: float) -> None:  # noqa: ANN001
        """Nothing."""

    def trial_finished(self, tp, outcome, done: int) -> None:  # noqa: ANN001
        """Nothing."""


@pytest.fixture(scope="module")
def stopped_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run of 2 trials stopped after its first: reportable and resumable."""
    from softgrip_lab.core.errors import RunInterrupted
    from softgrip_lab.protocol.loader import load_protocol
    from softgrip_lab.rig.rigfile import RigFile
    from softgrip_lab.run.runner import RunOptions, run_loaded

    folder = tmp_path_factory.mktemp("stopped")
    (folder / "p.yaml").write_text(PROTOCOL)
    with pytest.raises(RunInterrupted):
        run_loaded(
            load_protocol(folder / "p.yaml"),
            RigFile(),
            "<built-in sim>",
            folder / "run",
            options=RunOptions(seed=5, observer=_StopAt(1)),
        )
    return folder / "run"


def _events_list(run: Path) -> None:
    with open(run / "trials" / "000" / "events.jsonl", "a") as fh:
        fh.write("[1,2,3]\n")


def _t_s_abc(run: Path) -> None:
    path = run / "trials" / "000" / "samples.csv"
    lines = path.read_text().split("\n")
    lines[3] = "abc" + lines[3][lines[3].index(",") :]
    path.write_text("\n".join(lines))


def _manifest_edit(**fields: object):
    def edit(run: Path) -> None:
        manifest = json.loads((run / "manifest.json").read_text())
        manifest.update(fields)
        (run / "manifest.json").write_text(json.dumps(manifest))

    return edit


def _extra_row(trial: str):
    def edit(run: Path) -> None:
        with open(run / "summary.csv", "a") as fh:
            fh.write(
                (run / "summary.csv").read_text().splitlines()[1].replace("0,", trial, 1) + "\n"
            )

    return edit


CORRUPT = [
    (
        "events line [1,2,3]",
        ["report"],
        _events_list,
        r"trials/000/events\.jsonl:\d+:1: events\.jsonl is corrupt: the line holds a list",
    ),
    (
        "manifest.json = []",
        ["report"],
        lambda run: (run / "manifest.json").write_text("[]"),
        r"manifest\.json is corrupt: it holds a list",
    ),
    (
        "manifest.json = [] on resume",
        ["run", "--resume"],
        lambda run: (run / "manifest.json").write_text("[]"),
        r"manifest\.json is corrupt",
    ),
    (
        "binary manifest on resume",
        ["run", "--resume"],
        lambda run: (run / "manifest.json").write_bytes(b"\xff\xfe{}"),
        r"manifest\.json:1:1: not UTF-8 text",
    ),
    (
        "n_trials not a number",
        ["report"],
        _manifest_edit(n_trials="many"),
        r"manifest\.json is corrupt: field 'n_trials' = 'many' is not an integer",
    ),
    (
        "binary protocol.yaml",
        ["report"],
        lambda run: (run / "protocol.yaml").write_bytes(b"name: x\n\xff\xfe"),
        r"protocol\.yaml:2:1: not UTF-8 text",
    ),
    (
        "t_s = abc",
        ["report"],
        _t_s_abc,
        r"trials/000/samples\.csv:4: samples\.csv is corrupt: t_s = 'abc' is not a number",
    ),
    (
        "tampered seed",
        ["run", "--resume"],
        _manifest_edit(seed=6),
        r"manifest\.json field 'seed' was changed after the run started",
    ),
    (
        "tampered overrides",
        ["run", "--resume"],
        _manifest_edit(overrides={"mu": 2}),
        r"manifest\.json field 'overrides' was changed",
    ),
    (
        "seed not a number",
        ["run", "--resume"],
        _manifest_edit(seed="five"),
        r"manifest\.json is corrupt: field 'seed' = 'five' is not an integer",
    ),
    (
        "a summary row beyond the sweep",
        ["run", "--resume"],
        _extra_row("7,"),
        r"summary\.csv:3: summary\.csv is corrupt: trial = '7' is not one of the run's trials",
    ),
    (
        "a summary row twice",
        ["run", "--resume"],
        _extra_row("0,"),
        r"summary\.csv:3: summary\.csv is corrupt: trial 0 has a second row",
    ),
]


@pytest.mark.parametrize(
    ("argv", "corrupt", "message"), [c[1:] for c in CORRUPT], ids=[c[0] for c in CORRUPT]
)
def test_a_corrupt_run_directory_is_named_and_left_as_it_is(
    stopped_run: Path, tmp_path: Path, argv: list[str], corrupt: Any, message: str
) -> None:
    import shutil

    run = tmp_path / "run"
    shutil.copytree(stopped_run, run)
    corrupt(run)
    before = {p.relative_to(run).as_posix(): p.read_bytes() for p in run.rglob("*") if p.is_file()}
    result = CliRunner().invoke(cli, [*argv, str(run)])
    assert result.exit_code == 2, result.output
    errors = _lines(result.stderr)
    assert len(errors) == 1 and re.search(message, errors[0]), result.stderr
    after = {p.relative_to(run).as_posix(): p.read_bytes() for p in run.rglob("*") if p.is_file()}
    assert after == before


def test_the_untouched_run_resumes(stopped_run: Path, tmp_path: Path) -> None:
    """The corrupt cases above fail because of the corruption, not because of the run."""
    import shutil

    run = tmp_path / "run"
    shutil.copytree(stopped_run, run)
    result = CliRunner().invoke(cli, ["run", "--resume", str(run), "-q", "--no-report"])
    assert result.exit_code == 0, result.output
    assert json.loads((run / "manifest.json").read_text())["trials_done"] == 2


def test_resume_refuses_seed_0_too(stopped_run: Path) -> None:
    """--seed 0 is given, not "not given": it is refused with --resume like any other seed."""
    result = CliRunner().invoke(cli, ["run", "--resume", str(stopped_run), "--seed", "0"])
    assert result.exit_code == 2 and "drop --seed" in result.stderr


# -- the last resort ---------------------------------------------------------------------------


def test_an_unexpected_exception_is_one_line_with_a_crash_log(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import softgrip_lab.cli.steps

    def broken() -> None:
        raise ZeroDivisionError("a bug\nwith a second line")

    monkeypatch.setattr(softgrip_lab.cli.steps, "print_steps", broken)
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)  # re-read TMPDIR
    result = CliRunner().invoke(cli, ["steps"])
    assert result.exit_code == 1
    (line,) = _lines(result.stderr)
    assert line.startswith("sglab: internal error: ZeroDivisionError: a bug (a bug in sglab")
    log = Path(re.search(r"traceback: (\S+)\)$", line)[1])
    assert log.parent == tmp_path and "Traceback" in log.read_text()
    assert "ZeroDivisionError" in log.read_text() and "Traceback" not in result.output
