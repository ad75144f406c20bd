"""JUnit XML of ``sglab check``: one ``testcase`` per protocol, for GitLab, GitHub and Jenkins.

The shape keeps to the strictest of those readers' schemas, the Jenkins xUnit plug-in's
``junit-10.xsd`` (GitLab's unit test reports and the GitHub Actions test-report actions read
it too): ``testsuites`` (``name``, ``tests``, ``failures``, ``errors``, ``time``) holding one
``testsuite`` (those and ``skipped``, ``timestamp``), whose ``testcase`` elements carry
``name`` (the protocol's path), ``classname`` and ``time``. An expectation that failed, or a
trial, is a ``failure``; an invalid protocol is an ``error``; each has a one-line ``message``,
a ``type`` (the outcome) and the whole text.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.data.atomic import write_text_atomic
from softgrip_lab.run.check import CheckResult

SUITE = "sglab check"
CLASSNAME = "sglab.check"
MAX_MESSAGE_CHARS = 500


def _seconds(value: float) -> str:
    return f"{value:.3f}"


def _testcase(suite: ET.Element, result: CheckResult) -> None:
    case = ET.SubElement(
        suite, "testcase", name=str(result.path), classname=CLASSNAME, time=_seconds(result.seconds)
    )
    if result.passed:
        return
    tag = "error" if result.outcome == "invalid" else "failure"
    first = (result.message.splitlines() or [result.outcome])[0][:MAX_MESSAGE_CHARS]
    element = ET.SubElement(case, tag, message=first, type=result.outcome)
    element.text = result.message


def junit_xml(results: Sequence[CheckResult], now: datetime | None = None) -> str:
    """The JUnit XML document of a check's results."""
    errors = sum(r.outcome == "invalid" for r in results)
    failures = sum(not r.passed for r in results) - errors
    counts = {
        "tests": str(len(results)),
        "failures": str(failures),
        "errors": str(errors),
        "time": _seconds(sum(r.seconds for r in results)),
    }
    root = ET.Element("testsuites", {"name": SUITE, **counts})
    stamp = (now or datetime.now(UTC)).strftime("%Y-%m-%dT%H:%M:%S")
    extra = {"skipped": "0", "timestamp": stamp}  # testsuites has no such attributes
    suite = ET.SubElement(root, "testsuite", {"name": SUITE, **counts, **extra})
    for result in results:
        _testcase(suite, result)
    ET.indent(root)
    body = ET.tostring(root, encoding="unicode")
    return f'<?xml version="1.0" encoding="UTF-8"?>\n{body}\n'


def write_junit(path: Path, results: Sequence[CheckResult]) -> None:
    """Write the JUnit XML of ``results`` to ``path`` (atomically); ConfigError if it cannot."""
    try:
        write_text_atomic(path, junit_xml(results))
    except OSError as exc:
        raise ConfigError(f"--junit {path}: cannot write the file: {exc.strerror}") from exc
