#!/usr/bin/python3
"""rltsc_play on two tiny checkpoints (rltsc from pixels, sac_state): played on
the trainer's own evaluation seeds it scores what the trainer logged; its
trace adds up to the returns it prints and has one row per time step; its
frames are every Nth step's at the asked size; --levels plays the episodes
--randomize plays, level by level; bad input exits 1, named. And
rltsc_precision_check on the pixel checkpoint: like against like agrees."""

import csv
import glob
import os
import re
import shutil
import struct
import subprocess
import tempfile
import unittest

import rostest
import yaml

TINY = ["task=cartpole_swingup", "env_steps=1200", "eval_every=800", "eval_episodes=2", "init_random_steps=100",
        "batch_size=16", "hidden_dim=32", "feature_dim=8", "projection_dim=8", "projection_hidden=16",
        "residual_blocks=1", "replay_capacity=2000", "threads=1"]
EPISODE_STEPS = 125  # cartpole: 1000 control steps at action repeat 8


def run(*args, timeout=300):
    return subprocess.run(list(args), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=timeout)


def play(*args):
    return run("rosrun", "rltsc_agent", "rltsc_play", *args)


def final_evaluation_seed(run_dir):
    """The first seed of the trainer's last evaluation (Trainer::evaluate)."""
    with open(os.path.join(run_dir, "config.yaml")) as f:
        seed = int(yaml.safe_load(f)["seed"])
    with open(os.path.join(run_dir, "eval.csv")) as f:
        evaluations = len(f.readlines()) - 1
    return 1000003 * (seed + 1) + 1000 * (evaluations - 1)


def png_size(path):
    with open(path, "rb") as f:
        header = f.read(24)
    assert header[:8] == b"\x89PNG\r\n\x1a\n", path
    return struct.unpack(">II", header[16:24])


class PlayTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="rltsc_play_")
        cls.runs = {}
        for mode in ("rltsc", "sac_state"):
            out = os.path.join(cls.dir, mode)
            trained = run("rosrun", "rltsc_agent", "rltsc_train", "mode=" + mode, "output_dir=" + out, *TINY)
            assert trained.returncode == 0, trained.stdout
            cls.runs[mode] = out

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.dir, ignore_errors=True)

    def check_trace(self, path, episodes, action_dim, state_dim):
        with open(path) as f:
            rows = list(csv.DictReader(f))
            header = rows[0].keys() if rows else []
        self.assertEqual(list(header)[:4], ["episode", "step", "reward", "return"])
        self.assertEqual(len(header), 4 + action_dim + state_dim)
        self.assertEqual(len(rows), episodes * (EPISODE_STEPS + 1))
        returns = []
        for e in range(episodes):
            episode = [r for r in rows if int(r["episode"]) == e]
            self.assertEqual([int(r["step"]) for r in episode], list(range(EPISODE_STEPS + 1)))
            self.assertEqual(episode[0]["action_slide"], "")  # the reset: no action led to it
            total = 0.0
            for r in episode[1:]:
                self.assertTrue(-1.0 <= float(r["action_slide"]) <= 1.0, r)
                total += float(r["reward"])
                self.assertAlmostEqual(float(r["return"]), total, places=4)
            returns.append(total)
        return returns

    def test_scores_what_the_trainer_logged_on_its_seeds(self):
        for mode, state_dim in (("rltsc", 5), ("sac_state", 5)):
            run_dir = self.runs[mode]
            trace = os.path.join(self.dir, mode + "_trace.csv")
            result = play(run_dir + "/checkpoint", "--episodes", "2", "--seed", str(final_evaluation_seed(run_dir)),
                          "--trace", trace)
            self.assertEqual(result.returncode, 0, result.stdout)
            printed = [float(x) for x in re.findall(r"episode \d \(seed \d+\): return (-?[\d.]+)", result.stdout)]
            self.assertEqual(len(printed), 2, result.stdout)
            with open(os.path.join(run_dir, "eval.csv")) as f:
                logged = list(csv.DictReader(f))[-1]
            traced = self.check_trace(trace, 2, 1, state_dim)
            for p, t in zip(printed, traced):
                self.assertAlmostEqual(p, t, delta=0.05)
            # The trainer logs mean and spread; the played episodes give the same.
            mean = sum(traced) / 2
            self.assertAlmostEqual(mean, float(logged["eval_mean"]), delta=1e-3 * max(1.0, abs(mean)), msg=mode)
            self.assertAlmostEqual(abs(traced[0] - traced[1]) / 2, float(logged["eval_std"]), delta=1e-2, msg=mode)
            self.assertIn("mean return %.1f" % mean, result.stdout)
            # Other seeds, other episodes: the seed reaches the environment.
            other = play(run_dir + "/checkpoint", "--episodes", "2", "--seed", "7")
            self.assertEqual(other.returncode, 0, other.stdout)
            self.assertNotEqual(re.findall(r"return (-?[\d.]+)", other.stdout)[:2],
                                re.findall(r"return (-?[\d.]+)", result.stdout)[:2])

    def test_frames_of_every_nth_step_at_the_asked_size(self):
        for mode in ("rltsc", "sac_state"):  # a state policy is filmed too
            frames = os.path.join(self.dir, mode + "_frames")
            result = play(self.runs[mode] + "/checkpoint", "--frames", frames, "--frame-every", "25",
                          "--width", "64", "--height", "48", "--camera", "fixed")
            self.assertEqual(result.returncode, 0, result.stdout)
            names = sorted(os.path.basename(p) for p in glob.glob(frames + "/*.png"))
            self.assertEqual(names, ["ep000_step%04d.png" % s for s in range(0, EPISODE_STEPS + 1, 25)])
            for name in names:
                self.assertEqual(png_size(os.path.join(frames, name)), (64, 48))
            with open(os.path.join(frames, names[0]), "rb") as a, open(os.path.join(frames, names[-1]), "rb") as b:
                self.assertNotEqual(a.read(), b.read())  # the pole moved

    def test_precision_check_gives_both_learners_the_same_update(self):
        # rltsc_precision_check: with the second learner's settings made the first's, every
        # gradient agrees exactly (same batch, shifts, noise); fp32 in the other memory layout
        # agrees to the printed digits; a --low that is not KEY=VALUE or names no key is refused.
        checkpoint = self.runs["rltsc"] + "/checkpoint"
        fp32 = ["--low", "bf16=false", "--low", "bf16_mlp=false", "--low", "fused_conv=false",
                "--low", "conv_weight_grad=false"]
        for layout in ("false", "true"):
            result = run("rosrun", "rltsc_agent", "rltsc_precision_check", checkpoint, "--batch", "16",
                         "--batches", "2", *fp32, "--low", "channels_last=" + layout)
            self.assertEqual(result.returncode, 0, result.stdout)
            self.assertIn("low-precision learner: fp32", result.stdout)
            groups = re.findall(r"^(\S.*? / \S+)\s+(-?[\d.]+)\s+([\d.]+)\s+(\S+)$", result.stdout, re.M)
            names = {g[0] for g in groups}
            self.assertTrue({"J_Q / critic", "J_Q / student_encoder", "J_Q / teacher_encoder", "J_pi / actor",
                             "InfoNCE / student_encoder", "J_pi at fp32's heads / actor"} <= names, names)
            self.assertEqual(len(groups), 2 * len(names))
            for name, cosine, error, last_batch in groups:
                self.assertEqual((cosine, error), ("1.00000", "0.0000"), (layout, name))
            # The second batch is another batch: its gradients point elsewhere than the first's.
            across = [float(g[3]) for g in groups[len(names):]]
            self.assertTrue(all(a < 0.9999 for a in across), across)
            self.assertEqual(result.stdout.count("takes the other critic in 0 of 16 samples"), 2, result.stdout)
        refused = run("rosrun", "rltsc_agent", "rltsc_precision_check", checkpoint, "--low", "bf16")
        self.assertEqual(refused.returncode, 2)
        self.assertIn("--low takes KEY=VALUE, not 'bf16'", refused.stdout)
        unknown = run("rosrun", "rltsc_agent", "rltsc_precision_check", checkpoint, "--low", "bf17=false")
        self.assertEqual(unknown.returncode, 1)
        self.assertIn("bf17", unknown.stdout)

    def test_levels_play_what_randomize_plays_on_each_level(self):
        checkpoint = self.runs["rltsc"] + "/checkpoint"
        table = os.path.join(self.dir, "levels.csv")
        result = play(checkpoint, "--levels", "none,color_hard", "--episodes", "2", "--seed", "5", "--csv", table)
        self.assertEqual(result.returncode, 0, result.stdout)
        with open(table) as f:
            rows = list(csv.DictReader(f))
        self.assertEqual([r["level"] for r in rows], ["none", "color_hard"])
        self.assertEqual([r["episodes"] for r in rows], ["2", "2"])
        mean = lambda output: float(re.search(r"mean return (-?[\d.]+)", output).group(1))
        for row, extra in zip(rows, ([], ["--randomize", "color_hard"])):
            single = play(checkpoint, "--episodes", "2", "--seed", "5", *extra)
            self.assertEqual(single.returncode, 0, single.stdout)
            self.assertAlmostEqual(float(row["mean"]), mean(single.stdout), delta=0.051, msg=row["level"])
        self.assertAlmostEqual(float(rows[0]["ratio"]), 1.0)
        self.assertAlmostEqual(float(rows[1]["ratio"]), float(rows[1]["mean"]) / float(rows[0]["mean"]), places=6)
        self.assertRegex(result.stdout, r"color_hard +-?[\d.]+ \+- +[\d.]+ +[\d.]+")

    def test_bad_input(self):
        checkpoint = self.runs["sac_state"] + "/checkpoint"
        missing = os.path.join(self.dir, "missing")
        cases = [
            ((), "no checkpoint given"),
            ((missing,), "checkpoint '%s' does not exist" % missing),
            ((checkpoint, "--episodes", "0"), "--episodes takes a positive whole number, not '0'"),
            ((checkpoint, "--seed", "-3"), "--seed takes a non-negative whole number, not '-3'"),
            ((checkpoint, "--fast"), "unknown option --fast"),
            ((checkpoint, checkpoint), "one checkpoint only"),
            ((checkpoint, "--frames", os.path.join(self.dir, "f"), "--camera", "9"),
             "camera '9' out of range: model has 1 cameras"),
            ((checkpoint, "--frames", os.path.join(self.dir, "f"), "--camera", "99999999999"),
             "camera '99999999999' out of range: model has 1 cameras"),
            ((checkpoint, "--frames", os.path.join(self.dir, "f"), "--camera", "overhead"),
             "model has no camera named 'overhead'"),
            ((checkpoint, "no_such_key=1"), "no_such_key"),
            ((checkpoint, "--trace", os.path.join(missing, "t.csv")), "cannot write the trace"),
            ((checkpoint, "--levels", "none,bogus"), "eval_levels: unknown level 'bogus'"),
            ((checkpoint, "--levels", "none", "--randomize", "all"), "--levels plays every level itself"),
            ((checkpoint, "--csv", os.path.join(self.dir, "t.csv")), "--csv goes with --levels"),
        ]
        for args, message in cases:
            result = play(*args)
            self.assertEqual(result.returncode, 1, (args, result.stdout))
            self.assertIn(message, result.stdout, args)
            self.assertTrue(result.stdout.strip().splitlines()[-1].startswith("rltsc_play: "), result.stdout)


if __name__ == "__main__":
    rostest.rosrun("rltsc_agent", "play", PlayTest)
