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

    def test_runs_of_another_batch_or_precision_are_not_averaged_in(self):
        # Seeds 1 and 2 at batch 128 (800, 900), one seed at batch 512 (600), one in fp32 (700):
        # three rows, each named with what sets it apart, none mixing the others.
        root = tempfile.mkdtemp()
        runs = []
        for name, batch, bf16, final in (("s1", 128, "auto", 800), ("s2", 128, "auto", 900),
                                         ("b512", 512, "auto", 600), ("fp32", 128, "false", 700)):
            run = os.path.join(root, name)
            os.makedirs(run)
            with open(os.path.join(run, "config.yaml"), "w") as f:
                f.write("mode: rltsc\ntask: reacher_easy\nseed: 1\nbatch_size: %d\nbf16: %s\n" % (batch, bf16))
            with open(os.path.join(run, "eval.csv"), "w") as f:
                f.write("env_steps,eval_mean,eval_std\n0,1.0,0\n100000,%d.0,10\n" % final)
            runs.append(run)
        out = os.path.join(tempfile.mkdtemp(), "variants")
        result = plot(*runs, "--out", out, "--budgets", "100000")
        self.assertEqual(result.returncode, 0, result.stdout)
        with open(out + ".md") as f:
            table = f.read()
        self.assertIn("| reacher_easy | rltsc (batch 128, bf16) | 100k | 2 | 850.0 ± 70.7 | 924 |", table)
        self.assertIn("| reacher_easy | rltsc (batch 512, bf16) | 100k | 1 | 600.0 | 924 |", table)
        self.assertIn("| reacher_easy | rltsc (batch 128, fp32) | 100k | 1 | 700.0 | 924 |", table)
        # Runs that differ only by seed keep the plain mode.
        same = plot(runs[0], runs[1], "--out", out, "--budgets", "100000")
        self.assertIn("| reacher_easy | rltsc | 100k | 2 | 850.0 ± 70.7 |", same.stdout)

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

    def test_levels_table_rows_by_training_distribution_with_ratios(self):
        root = tempfile.mkdtemp()

        def run(name, seed, level, rows, more=""):
            folder = os.path.join(root, name)
            os.makedirs(folder)
            with open(os.path.join(folder, "config.yaml"), "w") as f:
                f.write("mode: rltsc\ntask: cartpole_swingup\nseed: %d\n%s" % (seed, more))
                if level:
                    f.write('randomize.visual.level: "%s"\n' % level)
            with open(os.path.join(folder, "eval_levels.csv"), "w") as f:
                f.write("env_steps,level,strength,eval_mean,eval_std,episodes\n")
                for row in rows:
                    f.write("%d,%s,1,%g,%g,10\n" % row)
            return folder

        fixed = run("fixed", 1, None, [(0, "none", 10, 1), (0, "color_hard", 12, 2),
                                       (10000, "none", 400, 20), (10000, "color_hard", 100, 50)])
        hard = [run("hard_s1", 1, "color_hard", [(0, "none", 9, 1), (0, "color_hard", 9, 1),
                                                 (10000, "none", 300, 30), (10000, "color_hard", 260, 40)]),
                run("hard_s2", 2, "color_hard", [(0, "none", 9, 1), (0, "color_hard", 9, 1),
                                                 (10000, "none", 500, 30), (10000, "color_hard", 420, 40),
                                                 (20000, "none", 600, 30), (20000, "color_hard", 500, 40)])]
        mixed = run("all_half", 1, "all", [(0, "none", 9, 1), (10000, "none", 200, 10), (10000, "all", 150, 10)],
                    'randomize.visual.strength: "0.5"\nrandomize.physics.mass: "0.8,1.2"\n')
        out = os.path.join(tempfile.mkdtemp(), "keeps")
        result = plot(fixed, *hard, mixed, "--levels", "--out", out)
        self.assertEqual(result.returncode, 0, result.stdout)
        with open(out + "_levels.md") as f:
            table = f.read()
        self.assertIn("at 10000 environment steps", table)  # the last step all three have
        # One seed: its own evaluation's std; ratio 100 / 400.
        self.assertIn("| cartpole_swingup | rltsc | fixed look | 1 | return | 400.0 ± 20.0 | 100.0 ± 50.0 |", table)
        self.assertIn("| cartpole_swingup | rltsc | fixed look | 1 | return | 400.0 ± 20.0 | 100.0 ± 50.0 | - |\n"
                      "| | | | | ratio to none | 1.00 | 0.25 | - |", table)
        # Two seeds: means 400 and 340, sample stds sqrt(2 * 100^2) = 141.4 and sqrt(2 * 80^2) = 113.1.
        self.assertIn("| cartpole_swingup | rltsc | color_hard | 2 | return | 400.0 ± 141.4 | 340.0 ± 113.1 | - |\n"
                      "| | | | | ratio to none | 1.00 | 0.85 | - |", table)
        # Its training distribution named with its strength and physics; a level it lacks is "-".
        self.assertIn("| all@0.5+physics | 1 | return | 200.0 ± 10.0 | - | 150.0 ± 10.0 |\n"
                      "| | | | | ratio to none | 1.00 | - | 0.75 |", table)
        self.assertIn("| none | color_hard | all |", table)  # levels in the order the runs list them
        with open(out + "_levels.png", "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")
        early = plot(fixed, *hard, "--levels", "--at", "0", "--out", out)
        self.assertEqual(early.returncode, 0, early.stdout)
        self.assertIn("| fixed look | 1 | return | 10.0 ± 1.0 | 12.0 ± 2.0 |", early.stdout)
        unshared = plot(fixed, *hard, "--levels", "--at", "20000", "--out", out)
        self.assertEqual(unshared.returncode, 1)
        self.assertIn("--at 20000: not an evaluation step of every run (shared: 0, 10000)", unshared.stdout)
        without = plot(fixed, os.path.join(FIXTURES, "cartpole_rltsc_s1"), "--levels", "--out", out)
        self.assertEqual(without.returncode, 1)
        self.assertIn("cartpole_rltsc_s1/eval_levels.csv: missing", without.stdout)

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
