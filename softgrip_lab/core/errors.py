"""The one exception hierarchy of softgrip-lab.

Driver libraries' errors (pyserial, python-can, OpenCV, sockets) are converted once, at the
driver boundary, into :class:`DeviceError` with ``raise ... from exc``.
"""

from __future__ import annotations

from dataclasses import dataclass


class SglabError(Exception):
    """Base class of every error softgrip-lab raises on purpose."""

    exit_code: int = 2
    """The exit code of ``sglab`` when a command ends with this error (README, "Exit codes")."""


@dataclass(frozen=True)
class Problem:
    """One located problem in a YAML source: ``PATH:LINE:COL: message`` (1-based)."""

    path: str
    line: int
    col: int
    message: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}:{self.col}: {self.message}"


class ValidationFailed(SglabError):
    """A protocol or rig file is invalid; carries every problem found, not just the first."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(str(p) for p in self.problems))


class ConfigError(SglabError):
    """A setting given outside a YAML file (CLI option, API argument) is invalid."""


class NotIdentifiable(ConfigError):
    """A fit's data cannot determine the parameters asked for (``sglab twin fit``): the message
    names them; no numbers are returned."""


class DeviceError(SglabError):
    """A device failed: it did not answer, answered garbage, or its link broke."""

    exit_code = 1


class VentFailed(DeviceError):
    """Venting the valves failed: the rig may still be pressurised. Always stops the run."""

    exit_code = 3


class DiskFull(SglabError):
    """The disk (or quota) holding the run directory is full: the run stops, and can be resumed."""

    exit_code = 1


class TrialFailed(SglabError):
    """A trial could not complete; ``reason`` is recorded in the run data and the sweep goes on."""

    exit_code = 1

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


class ExpectationFailed(SglabError):
    """Every trial ran, but a measure of some completed trial is outside its ``expect:`` band;
    the run directory is complete and summary.csv's ``expect_failed`` names them."""

    exit_code = 1


class ChecksFailed(SglabError):
    """``sglab check``: a protocol was invalid, failed or failed an expectation on the twin."""

    exit_code = 1


class ContactTimeout(TrialFailed):
    """A ``wait_for_contact`` step timed out before the detector fired."""


class LimitExceeded(TrialFailed):
    """A rig or protocol limit (duty, bending, force, travel, duration) was exceeded."""


class RunInterrupted(BaseException):
    """The operator interrupted the run (Ctrl-C, SIGTERM or SIGHUP); ``run_dir`` holds what was
    written and ``signal`` names the signal.

    A :class:`BaseException`, as :class:`KeyboardInterrupt` is, and not an :class:`SglabError`:
    no ``except Exception`` (a report's figure, a library's optional import) may swallow it.
    """

    exit_code = 130

    def __init__(
        self, message: str, run_dir: object | None = None, signal: str | None = None
    ) -> None:
        self.run_dir = run_dir
        self.signal = signal
        super().__init__(message)

    def __reduce__(self) -> tuple[type[RunInterrupted], tuple[str, object | None, str | None]]:
        """Pickled whole (it may travel back from a worker process)."""
        return (type(self), (str(self), self.run_dir, self.signal))
