#!/usr/bin/python3
"""Counts every GoogleTest case and rostest test in catkin's JUnit XML
results and prints the plain summary CI reads: "N passed, N failed".
Exits non-zero if anything failed or no result was found.

A skipped case (a test whose hardware or privilege is missing here) is
named with its reason and counted on the line before the summary ("N
skipped"); under CI=true it counts as a failure too, so that CI cannot lose
a test silently.

catkin writes gtest-*.xml (unit tests) and, per rostest, rosunit-*.xml (the
cases of each <test> node) plus a rostest-*.xml wrapper with one case per
<test> node. The wrapper repeats what rosunit-* holds, so its cases count
only when they fail (a test node that crashed or timed out leaves its
failure there alone)."""

import os
import pathlib
import re
import sys
import xml.etree.ElementTree as ET

EXCEPTION_LINE = re.compile(r"^[A-Za-z_][\w.]*(Error|Exception|Failure|Expired)\b")


def print_reason(problem, path, max_lines=30):
    """Why a case failed, indented under its FAILED line, so that a CI log of which only the
    tail is kept still says it: a Python traceback from the line that raised (an assertion's
    message and what follows it), anything else from its start."""
    message, text = problem.get("message") or "", problem.text or ""
    if message.strip() not in text:
        text = message + "\n" + text
    lines = [line for line in text.splitlines() if line.strip()]
    raised = [i for i, line in enumerate(lines) if EXCEPTION_LINE.match(line)]
    if raised:
        lines = lines[max(0, raised[-1] - 2):]
    if len(lines) > max_lines:
        lines = lines[:max_lines] + ["... (%d more lines in %s)" % (len(lines) - max_lines, path)]
    for line in lines:
        print("    " + line)


def skip_reason(case):
    """The reason a case was skipped, or None if it was not."""
    skipped = case.find("skipped")
    if skipped is not None:
        return skipped.get("message") or (skipped.text or "").strip() or "no reason given"
    if case.get("status") == "notrun" or case.get("result") == "skipped":
        return "not run"
    return None


def main(results_dir, strict=None):
    strict = os.environ.get("CI") == "true" if strict is None else strict
    passed = failed = skipped = 0
    files = sorted(pathlib.Path(results_dir).rglob("*.xml"))
    for path in files:
        try:
            root = ET.parse(path).getroot()
        except ET.ParseError as error:
            print(f"unreadable result file {path}: {error}")
            failed += 1
            continue
        wrapper = path.name.startswith("rostest-")
        found = False
        for case in root.iter("testcase"):
            found = True
            problem = case.find("failure")
            if problem is None:
                problem = case.find("error")
            if problem is not None:
                failed += 1
                print(f"FAILED: {path.name}: {case.get('classname')}.{case.get('name')}")
                print_reason(problem, path)
            elif wrapper:
                continue
            elif skip_reason(case) is not None:
                skipped += 1
                print(f"SKIPPED: {path.name}: {case.get('classname')}.{case.get('name')}: {skip_reason(case)}")
                if strict:
                    failed += 1
                    print("    (CI=true: a skipped test counts as failed)")
            else:
                passed += 1
        if not found:  # a test binary that crashed before writing cases
            print(f"FAILED: {path.name} holds no test cases")
            failed += 1
    if not files:
        print(f"no test results under {results_dir}")
        failed += 1
    print(f"{skipped} skipped" + (" (counted as failed: CI=true)" if strict and skipped else ""))
    print(f"{passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
