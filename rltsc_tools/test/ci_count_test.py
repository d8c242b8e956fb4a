#!/usr/bin/python3
""".ci/count_results.py: passed, failed and skipped cases of gtest and
rostest files counted as CI reads them; a skip named with its reason and, under
CI=true, counted as a failure; tools/remote_session.py's skipped case."""

import os
import subprocess
import sys
import tempfile
import unittest

import rostest

ROOT = os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "..")
COUNT = os.path.join(ROOT, ".ci", "count_results.py")
sys.path.insert(0, os.path.join(ROOT, "tools"))
import remote_session  # noqa: E402

GTEST = """<?xml version="1.0" encoding="UTF-8"?>
<testsuites tests="4" failures="1">
  <testsuite name="Suite" tests="4" failures="1" skipped="1">
    <testcase name="Passes" status="run" result="completed" classname="Suite"/>
    <testcase name="AlsoPasses" status="run" result="completed" classname="Suite"/>
    <testcase name="Fails" status="run" result="completed" classname="Suite">
      <failure message="expected 1, got 2"/>
    </testcase>
    <testcase name="NeedsRoot" status="run" result="skipped" classname="Suite">
      <skipped message="cannot mount a tmpfs here"/>
    </testcase>
  </testsuite>
</testsuites>
"""
# The rostest wrapper repeats its rosunit file's cases: counted only when it fails.
WRAPPER = """<?xml version="1.0" encoding="utf-8"?>
<testsuite errors="0" failures="0" name="unittest.suite.TestSuite" tests="1">
  <testcase classname="pkg.Wrapper" name="testnode" time="1.0"/>
</testsuite>
"""


def count(directory, ci=None):
    env = dict(os.environ)
    env.pop("CI", None)
    if ci is not None:
        env["CI"] = ci
    result = subprocess.run([sys.executable, COUNT, directory], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, env=env)
    return result.returncode, result.stdout.splitlines()


class CountResultsTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="rltsc_ci_count_")
        with open(os.path.join(self.dir, "gtest-suite.xml"), "w") as f:
            f.write(GTEST)
        with open(os.path.join(self.dir, "rostest-node.xml"), "w") as f:
            f.write(WRAPPER)
        remote_session.write_junit(os.path.join(self.dir, "remote", "remote.xml"), [], 0.0,
                                   skipped="cannot create a network namespace (ip netns add: Operation not permitted)")

    def test_skips_are_named_and_counted_on_the_line_before_the_summary(self):
        code, lines = count(self.dir)
        self.assertEqual(code, 1)  # one real failure
        self.assertEqual(lines[-1], "2 passed, 1 failed")
        self.assertEqual(lines[-2], "2 skipped")
        self.assertIn("SKIPPED: gtest-suite.xml: Suite.NeedsRoot: cannot mount a tmpfs here", lines)
        self.assertTrue(any(l.startswith("SKIPPED: remote.xml: remote_session.train_remote_on_a_second_host: "
                                         "cannot create a network namespace") for l in lines), lines)

    def test_under_ci_a_skip_is_a_failure(self):
        code, lines = count(self.dir, ci="true")
        self.assertEqual(code, 1)
        self.assertEqual(lines[-1], "2 passed, 3 failed")
        self.assertEqual(lines[-2], "2 skipped (counted as failed: CI=true)")

    def test_nothing_skipped_nothing_failed(self):
        os.remove(os.path.join(self.dir, "gtest-suite.xml"))
        os.remove(os.path.join(self.dir, "remote", "remote.xml"))
        with open(os.path.join(self.dir, "rosunit-node.xml"), "w") as f:
            f.write(WRAPPER.replace("pkg.Wrapper", "pkg.Case"))
        code, lines = count(self.dir, ci="true")
        self.assertEqual((code, lines[-2:]), (0, ["0 skipped", "1 passed, 0 failed"]))


if __name__ == "__main__":
    rostest.rosrun("rltsc_tools", "ci_count", CountResultsTest)
