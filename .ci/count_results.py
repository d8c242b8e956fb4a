#!/usr/bin/python3
"""Counts every GoogleTest case and rostest test in catkin's JUnit XML
results and prints the plain summary CI reads: "N passed, N failed".
Exits non-zero if anything failed or no result was found.

catkin writes gtest-*.xml (unit tests) and, per rostest, rosunit-*.xml (the
cases of each <test> node) plus a rostest-*.xml wrapper with one case per
<test> node. The wrapper repeats what rosunit-* holds, so its cases count
only when they fail (a test node that crashed or timed out leaves its
failure there alone)."""

import pathlib
import sys
import xml.etree.ElementTree as ET


def main(results_dir):
    passed = failed = 0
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
            if case.find("failure") is not None or case.find("error") is not None:
                failed += 1
                print(f"FAILED: {path.name}: {case.get('classname')}.{case.get('name')}")
            elif wrapper or case.get("status") == "notrun" or case.find("skipped") is not None:
                continue
            else:
                passed += 1
        if not found:  # a test binary that crashed before writing cases
            print(f"FAILED: {path.name} holds no test cases")
            failed += 1
    if not files:
        print(f"no test results under {results_dir}")
        failed += 1
    print(f"{passed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
