"""A check of a JUnit XML document against the Jenkins xUnit plug-in's ``junit-10.xsd``.

No XML Schema validator is a dependency, so the schema's rules are transcribed here, element by
element (jenkinsci/xunit-plugin, ``src/main/resources/org/jenkinsci/plugins/xunit/types/model/
xsd/junit-10.xsd``): the attributes each element may have, those it must have, the children it
may hold, and the pattern of ``time`` on the suites. It is the strictest of the readers ``sglab
check`` writes for (GitLab and the GitHub test-report actions accept what it accepts).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

Rules = tuple[set[str], frozenset[str], frozenset[str]]
_VERDICT: Rules = ({"type", "message"}, frozenset(), frozenset())
_RERUN: Rules = (
    {"type", "message"},
    frozenset({"type"}),
    frozenset({"stackTrace", "system-out", "system-err"}),
)

#: element -> (allowed attributes, required attributes, allowed child elements)
JUNIT_10: dict[str, Rules] = {
    "testsuites": (
        {"name", "time", "tests", "failures", "errors"},
        frozenset(),
        frozenset({"testsuite"}),
    ),
    "testsuite": (
        {
            "name",
            "tests",
            "failures",
            "errors",
            "group",
            "time",
            "skipped",
            "timestamp",
            "hostname",
            "id",
            "package",
            "file",
            "log",
            "url",
        },
        frozenset({"name", "tests", "failures", "errors"}),
        frozenset({"testsuite", "properties", "testcase", "system-out", "system-err"}),
    ),
    "testcase": (
        {"name", "time", "classname", "group"},
        frozenset({"name"}),
        frozenset(
            {
                "skipped",
                "error",
                "failure",
                "rerunFailure",
                "rerunError",
                "flakyFailure",
                "flakyError",
                "system-out",
                "system-err",
            }
        ),
    ),
    "failure": _VERDICT,
    "error": _VERDICT,
    "skipped": _VERDICT,
    "rerunFailure": _RERUN,
    "rerunError": _RERUN,
    "flakyFailure": _RERUN,
    "flakyError": _RERUN,
    "properties": (set(), frozenset(), frozenset({"property"})),
    "property": ({"name", "value"}, frozenset({"name", "value"}), frozenset()),
    "system-out": (set(), frozenset(), frozenset()),
    "system-err": (set(), frozenset(), frozenset()),
    "stackTrace": (set(), frozenset(), frozenset()),
}

#: junit-10.xsd's SUREFIRE_TIME: the type of ``time`` on testsuites and testsuite.
SUREFIRE_TIME = re.compile(r"(([0-9]{0,3},)*[0-9]{3}|[0-9]{0,3})*(\.[0-9]*)?")


def junit_10_problems(root: ET.Element) -> list[str]:
    """What in the document rooted at ``root`` the schema refuses (nothing: it is valid)."""
    if root.tag not in ("testsuites", "testsuite"):
        return [f"the root element is <{root.tag}>, not <testsuites> or <testsuite>"]
    problems: list[str] = []
    for element in root.iter():
        rules = JUNIT_10.get(element.tag)
        if rules is None:
            problems.append(f"<{element.tag}> is no element of the schema")
            continue
        allowed, required, children = rules
        where = f"<{element.tag} name={element.get('name')!r}>"
        problems += [f"{where}: attribute {a!r} not allowed" for a in set(element.attrib) - allowed]
        problems += [f"{where}: attribute {a!r} missing" for a in required - set(element.attrib)]
        problems += [
            f"{where}: child <{c.tag}> not allowed" for c in element if c.tag not in children
        ]
        time = element.get("time")
        if element.tag in ("testsuites", "testsuite") and time is not None:
            if not SUREFIRE_TIME.fullmatch(time):
                problems.append(f"{where}: time {time!r} is not a SUREFIRE_TIME")
    return problems
