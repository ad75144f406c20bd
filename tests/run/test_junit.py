"""The JUnit XML of ``sglab check``: counts, verdicts and escaping, read back with ElementTree."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from datetime import UTC, datetime
from pathlib import Path

import pytest

from softgrip_lab.core.errors import ConfigError
from softgrip_lab.run.check import CheckResult
from softgrip_lab.run.junit import junit_xml, write_junit
from softgrip_lab.testing.junit_schema import junit_10_problems

RESULTS = [
    CheckResult(Path("protocols/a.yaml"), "ok", 1.25, run_dir=Path("/r/a"), trials=3),
    CheckResult(Path("protocols/b.yaml"), "invalid", 0.0625, 'b.yaml:3:1: bad <"&"> value'),
    CheckResult(Path("protocols/c.yaml"), "failed", 2.5, "reason one\ntrial 0: failed: x < 1"),
    CheckResult(
        Path("protocols/d.yaml"), "expectation failed", 0.5, "trial 1: r = 3, expected max 2"
    ),
]


def test_junit_xml_counts_and_verdicts_read_back() -> None:
    text = junit_xml(RESULTS, now=datetime(2026, 1, 2, 3, 4, 5, tzinfo=UTC))
    assert text.startswith('<?xml version="1.0" encoding="UTF-8"?>\n')
    root = ET.fromstring(text)
    assert junit_10_problems(root) == []
    suite = root.find("testsuite")
    assert suite is not None
    expected = {"tests": "4", "failures": "2", "errors": "1", "time": "4.312"}
    for element in (root, suite):
        assert {k: element.get(k) for k in expected} == expected
    assert suite.get("skipped") == "0"
    assert suite.get("timestamp") == "2026-01-02T03:04:05"
    cases = suite.findall("testcase")
    assert [(c.get("name"), c.get("classname"), c.get("time")) for c in cases] == [
        ("protocols/a.yaml", "sglab.check", "1.250"),
        ("protocols/b.yaml", "sglab.check", "0.062"),
        ("protocols/c.yaml", "sglab.check", "2.500"),
        ("protocols/d.yaml", "sglab.check", "0.500"),
    ]
    assert list(cases[0]) == []
    verdicts = [(c[0].tag, c[0].get("type"), c[0].get("message"), c[0].text) for c in cases[1:]]
    assert verdicts == [
        ("error", "invalid", 'b.yaml:3:1: bad <"&"> value', 'b.yaml:3:1: bad <"&"> value'),
        ("failure", "failed", "reason one", "reason one\ntrial 0: failed: x < 1"),
        (
            "failure",
            "expectation failed",
            "trial 1: r = 3, expected max 2",
            "trial 1: r = 3, expected max 2",
        ),
    ]


def test_the_schema_check_refuses_what_junit_10_refuses() -> None:
    bad = ET.fromstring(
        '<testsuites skipped="0"><testsuite name="s" tests="1" failures="0" time="1 s">'
        '<testcase file="a.yaml"><oops/></testcase></testsuite></testsuites>'
    )
    assert junit_10_problems(bad) == [
        "<testsuites name=None>: attribute 'skipped' not allowed",
        "<testsuite name='s'>: attribute 'errors' missing",
        "<testsuite name='s'>: time '1 s' is not a SUREFIRE_TIME",
        "<testcase name=None>: attribute 'file' not allowed",
        "<testcase name=None>: attribute 'name' missing",
        "<testcase name=None>: child <oops> not allowed",
        "<oops> is no element of the schema",
    ]


def test_an_empty_check_is_an_empty_suite() -> None:
    suite = ET.fromstring(junit_xml([])).find("testsuite")
    assert suite is not None and suite.get("tests") == "0" and suite.findall("testcase") == []


def test_an_unwritable_junit_file_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"--junit .*missing.*cannot write the file"):
        write_junit(tmp_path / "missing" / "report.xml", RESULTS)
    write_junit(tmp_path / "report.xml", RESULTS)
    assert ET.parse(tmp_path / "report.xml").getroot().get("tests") == "4"
