#!/usr/bin/python3
"""rltsc_plot on fixture runs: the table's numbers, the PNG, bad input."""

import os
import shutil
import struct
import subprocess
import tempfile
import unittest

import rostest

HERE = os.path.dirname(os.path.realpath(__file__))
PLOT = os.path.join(HERE, "..", "scripts", "rltsc_plot")
FIXTURES = os.path.join(HERE, "fixtures")


def plot(*args):
    return subprocess.run([PLOT] + list(args), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          timeout=120)


class PlotTest(unittest.TestCase):
    def test_curves_and_table_from_two_seeds(self):
        out = os.path.join(tempfile.mkdtemp(), "curves")
        runs = [os.path.join(FIXTURES, d) for d in ("cartpole_rltsc_s1", "cartpole_rltsc_s2", "cartpole_sac_s1")]
        result = plot(*runs, "--out", out)
        self.assertEqual(result.returncode, 0, result.stdout)
        with open(out + ".png", "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
        with open(out + ".md") as f:
            table = f.read()
        # Seeds 800 and 900 at 100k: 850, sample std sqrt(2 * 50^2 / 1) = 70.7 (n - 1, not n: 50.0);
        # published (Table I) rltsc 856, curl 582, drq 759, state-SAC 835.
        self.assertIn("| cartpole_swingup | rltsc | 100k | 2 | 850.0 ± 70.7 | 856 | 582 | 759 | 835 |", table)
        self.assertIn("| cartpole_swingup | rltsc | 500k | - | not reached (ran to 100k) | 857 |", table)
        self.assertIn("| cartpole_swingup | sac_state | 100k | - | not reached (ran to 30k) |", table)

    def test_one_seed_has_no_spread(self):
        out = os.path.join(tempfile.mkdtemp(), "one")
        result = plot(os.path.join(FIXTURES, "cartpole_rltsc_s1"), "--out", out)
        self.assertEqual(result.returncode, 0, result.stdout)
        with open(out + ".md") as f:
            self.assertIn("| cartpole_swingup | rltsc | 100k | 1 | 800.0 | 856 |", f.read())

    def test_published_logs_read_like_run_folders(self):
        # tools/evidence.sh publishes a run as flat NAME_config.yaml / NAME_eval.csv files.
        evidence = tempfile.mkdtemp()
        prefixes = []
        for name in ("cartpole_rltsc_s1", "cartpole_rltsc_s2"):
            for file in ("config.yaml", "eval.csv"):
                shutil.copy(os.path.join(FIXTURES, name, file), os.path.join(evidence, "%s_%s" % (name, file)))
            prefixes.append(os.path.join(evidence, name))
        out = os.path.join(tempfile.mkdtemp(), "published")
        result = plot(prefixes[0], os.path.join(FIXTURES, "cartpole_rltsc_s2"), "--out", out)
        self.assertEqual(result.returncode, 0, result.stdout)
        with open(out + ".md") as f:
            self.assertIn("| cartpole_swingup | rltsc | 100k | 2 | 850.0 ± 70.7 |", f.read())
        missing = plot(os.path.join(evidence, "no_such_run"))
        self.assertEqual(missing.returncode, 1)
        self.assertIn("no_such_run_config.yaml", missing.stdout)

    def test_a_grid_of_panels_for_six_tasks(self):
        # Six tasks: a 3x2 grid (not a 6x1 strip), read off the PNG's size at dpi 100.
        runs = []
        root = tempfile.mkdtemp()
        for task in ("cartpole_swingup", "reacher_easy", "cheetah_run", "finger_spin", "walker_walk",
                     "ball_in_cup_catch"):
            run = os.path.join(root, task)
            os.makedirs(run)
            with open(os.path.join(run, "config.yaml"), "w") as f:
                f.write("mode: rltsc\ntask: %s\nseed: 1\n" % task)
            with open(os.path.join(run, "eval.csv"), "w") as f:
                f.write("env_steps,eval_mean,eval_std\n0,1.0,0\n100000,500.0,10\n")
            runs.append(run)
        out = os.path.join(tempfile.mkdtemp(), "grid")
        result = plot(*runs, "--out", out)
        self.assertEqual(result.returncode, 0, result.stdout)
        with open(out + ".png", "rb") as f:
            header = f.read(24)
        width, height = struct.unpack(">II", header[16:24])
        self.assertEqual((width, height), (1380, 680))

    def test_bad_runs_are_refused_naming_the_file(self):
        missing = plot("/nonexistent/run")
        self.assertEqual(missing.returncode, 1)
        self.assertIn("/nonexistent/run: no config.yaml", missing.stdout)
        broken = tempfile.mkdtemp()
        with open(os.path.join(broken, "config.yaml"), "w") as f:
            f.write("mode: rltsc\ntask: cartpole_swingup\nseed: 1\n")
        with open(os.path.join(broken, "eval.csv"), "w") as f:
            f.write("steps,score\n1,2\n")
        result = plot(broken)
        self.assertEqual(result.returncode, 1)
        self.assertIn("eval.csv: not an eval.csv", result.stdout)


if __name__ == "__main__":
    rostest.rosrun("rltsc_tools", "plot", PlotTest)
