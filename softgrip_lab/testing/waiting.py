"""Polling for tests that wait on threads, emulators and child processes."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

E = TypeVar("E", bound=BaseException)

DEFAULT_TIMEOUT_S = 10.0
"""Generous: a condition that holds in milliseconds on an idle machine may take seconds under
load; only a condition that never comes true should use up this time."""


def wait_until(
    predicate: Callable[[], object],
    timeout_s: float = DEFAULT_TIMEOUT_S,
    interval_s: float = 0.005,
    what: str | Callable[[], str] = "the condition",
) -> None:
    """Poll ``predicate`` every ``interval_s`` until it is true; AssertionError naming ``what``
    (a text, or a function giving it at the timeout) after ``timeout_s`` of monotonic time.

    The predicate is tried once more at the deadline, so a loaded machine that slept past it
    does not fail a condition that holds."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() >= deadline:
            if predicate():
                return
            text = what() if callable(what) else what
            raise AssertionError(f"timed out after {timeout_s:g} s waiting for {text}")
        time.sleep(interval_s)


def raises_soon(
    call: Callable[[], object],
    match: str,
    error: type[E],
    timeout_s: float = DEFAULT_TIMEOUT_S,
) -> E:
    """The ``error`` that ``call()`` raises once its message contains ``match`` (polled: a fault
    an emulator injects shows once the driver's reader thread has seen it)."""
    caught: list[E] = []

    def failing() -> bool:
        try:
            call()
        except error as exc:
            caught.append(exc)
            return match in str(exc)
        return False

    def what() -> str:
        last = repr(str(caught[-1])) if caught else "none"
        return f"{error.__name__} with {match!r} (last: {last})"

    wait_until(failing, timeout_s, what=what)
    return caught[-1]


def succeeds(call: Callable[[], object], error: type[BaseException]) -> Callable[[], bool]:
    """A predicate for :func:`wait_until`: True once ``call()`` returns without ``error``."""

    def ok() -> bool:
        try:
            call()
        except error:
            return False
        return True

    return ok
