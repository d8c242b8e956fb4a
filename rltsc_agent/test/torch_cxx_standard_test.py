#!/usr/bin/python3
"""rltsc_torch_cxx_standard (rltsc_agent/core/cmake/torch_cxx_standard.cmake)
under `cmake -P`: the standard that ATen/ATen.h's own #error line asks for,
17 at the least; the highest over several include folders; and this
machine's libtorch, whose headers ask for C++14, building at 17."""

import os
import shutil
import subprocess
import tempfile
import unittest

import rostest

HERE = os.path.dirname(os.path.abspath(__file__))
MODULE = os.path.join(HERE, "..", "core", "cmake", "torch_cxx_standard.cmake")


class TorchCxxStandardTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="rltsc_torch_cxx_")

    def tearDown(self):
        shutil.rmtree(self.dir, ignore_errors=True)

    def headers(self, name, aten_lines):
        """An include folder whose ATen/ATen.h holds these lines (None: no ATen.h)."""
        include = os.path.join(self.dir, name)
        os.makedirs(os.path.join(include, "ATen"))
        if aten_lines is not None:
            with open(os.path.join(include, "ATen", "ATen.h"), "w") as f:
                f.write("\n".join(aten_lines) + "\n")
        return include

    def standard(self, *include_dirs):
        script = os.path.join(self.dir, "probe.cmake")
        with open(script, "w") as f:
            f.write('include("%s")\nrltsc_torch_cxx_standard(found %s)\nmessage(STATUS "standard=${found}")\n'
                    % (MODULE, " ".join('"%s"' % d for d in include_dirs)))
        result = subprocess.run(["cmake", "-P", script], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, timeout=60)
        self.assertEqual(result.returncode, 0, result.stdout)
        lines = [line for line in result.stdout.splitlines() if "standard=" in line]
        self.assertEqual(len(lines), 1, result.stdout)
        return int(lines[0].split("standard=")[1])

    def test_the_headers_own_error_line_sets_the_standard(self):
        # PyTorch 2.12 on (its ATen.h, abridged)
        torch_2_14 = self.headers("torch_2_14", [
            "#if !defined(TORCH_STABLE_ONLY) && !defined(TORCH_TARGET_VERSION)", "#pragma once",
            "#if !defined(_MSC_VER) && __cplusplus < 202002L",
            "#error C++20 or later compatible compiler is required to use ATen.", "#endif"])
        self.assertEqual(self.standard(torch_2_14), 20)
        future = self.headers("future", ["#error C++23 or later compatible compiler is required to use ATen."])
        self.assertEqual(self.standard(future), 23)

    def test_never_below_17(self):
        torch_1_13 = self.headers("torch_1_13", ["#if !defined(_MSC_VER) && __cplusplus < 201402L",
                                                 "#error C++14 or later compatible compiler is required to use ATen.",
                                                 "#endif"])
        self.assertEqual(self.standard(torch_1_13), 17)
        self.assertEqual(self.standard(self.headers("no_aten", None)), 17)
        self.assertEqual(self.standard(os.path.join(self.dir, "missing")), 17)
        self.assertEqual(self.standard(self.headers("no_error_line", ["#pragma once", "// C++20 someday"])), 17)

    def test_the_highest_over_the_include_folders(self):
        old = self.headers("old", ["#error C++14 or later compatible compiler is required to use ATen."])
        new = self.headers("new", ["#error C++20 or later compatible compiler is required to use ATen."])
        self.assertEqual(self.standard(old, new), 20)
        self.assertEqual(self.standard(new, old), 20)

    def test_this_machines_libtorch(self):
        aten = "/usr/include/ATen/ATen.h"
        if not os.path.isfile(aten):
            self.skipTest("no libtorch headers in /usr/include")
        with open(aten) as f:
            asked = [line for line in f if line.startswith("#error C++")]
        expected = max([17] + [int(line.split("C++")[1].split()[0]) for line in asked])
        self.assertEqual(self.standard("/usr/include", "/usr/include/torch/csrc/api/include"), expected)


if __name__ == "__main__":
    rostest.rosrun("rltsc_agent", "torch_cxx_standard", TorchCxxStandardTest)
