#!/usr/bin/python3
"""tools/evidence.sh on tiny real runs: runs a list, publishes the logs, skips
what finished, picks lines by name, stops on SIGINT with a checkpoint and
resumes from it; its status lines; bad input. And the records: every table
row of docs/evidence.md and the README against the published logs of the run
it names, and docs/randomization.md's cartpole table against rltsc_plot's."""

import os
import re
import shutil
import signal
import subprocess
import tempfile
import unittest

import rostest
import yaml

from sweep_helpers import ROOT, rows, wait_for

EVIDENCE = os.path.join(ROOT, "tools", "evidence.sh")
# A few seconds a run: small networks, few updates, one evaluation episode.
TINY = ("task=cartpole_swingup mode=sac_state batch_size=32 hidden_dim=64 init_random_steps=100 "
        "eval_episodes=1 log_every=500 replay_capacity=20000 threads=1")


class EvidenceTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="rltsc_evidence_")
        self.runs = os.path.join(self.dir, "runs")
        self.publish = os.path.join(self.dir, "published")
        self.env = dict(os.environ, RLTSC_EVIDENCE_RUNS=self.runs, RLTSC_EVIDENCE_PUBLISH=self.publish)

    def write_list(self, lines):
        path = os.path.join(self.dir, "test.runs")
        with open(path, "w") as f:
            f.write("# a comment, then runs\n\n" + "\n".join(lines) + "\n")
        return path

    def evidence(self, *args, timeout=300):
        return subprocess.run([EVIDENCE] + list(args), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True, timeout=timeout, env=self.env)

    def status(self, run_list):
        result = self.evidence("status", run_list)
        self.assertEqual(result.returncode, 0, result.stdout)
        return {line.split()[0]: line.split(None, 1)[1] for line in result.stdout.splitlines()}

    def test_runs_publishes_skips_and_picks_by_name(self):
        run_list = self.write_list([
            "first %s seed=1 env_steps=2000 eval_every=1000 checkpoint_every=1000" % TINY,
            "second %s seed=2 env_steps=2000 eval_every=1000" % TINY,
        ])
        self.assertEqual(self.status(run_list), {"first": "not started", "second": "not started"})
        result = self.evidence(run_list, "first")  # only that line
        self.assertEqual(result.returncode, 0, result.stdout)
        run = os.path.join(self.runs, "first")
        self.assertTrue(os.path.isfile(os.path.join(run, "learner.pt")))
        self.assertFalse(os.path.exists(os.path.join(self.runs, "second")))
        for name in ("config.yaml", "eval.csv", "train.csv"):
            with open(os.path.join(run, name)) as a, open(os.path.join(self.publish, "first_" + name)) as b:
                self.assertEqual(a.read(), b.read(), name)
        last = rows(os.path.join(run, "eval.csv"))[-1]
        self.assertEqual(int(last["env_steps"]), 2000)
        status = self.status(run_list)
        self.assertEqual(status["first"], "finished: %.1f +- %.1f at 2000" % (float(last["eval_mean"]),
                                                                          float(last["eval_std"])))
        self.assertEqual(status["second"], "not started")

        mtime = os.path.getmtime(os.path.join(run, "learner.pt"))
        result = self.evidence(run_list, "first")
        self.assertEqual(result.returncode, 0, result.stdout)
        self.assertIn("evidence: first finished, skipped", result.stdout)
        self.assertEqual(os.path.getmtime(os.path.join(run, "learner.pt")), mtime)

    def test_sigint_stops_with_a_checkpoint_and_the_next_start_resumes(self):
        run_list = self.write_list(["long %s seed=3 env_steps=16000 eval_every=8000 checkpoint_every=8000" % TINY])
        run = os.path.join(self.runs, "long")
        process = subprocess.Popen([EVIDENCE, run_list], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                   text=True, env=self.env)
        try:
            wait_for(lambda: os.path.isfile(os.path.join(run, "train.csv")) and
                     len(rows(os.path.join(run, "train.csv"))) >= 1, 120, "the first train.csv row")
            self.assertTrue(self.status(run_list)["long"].startswith("running (pid "))
            # The same list started again beside it leaves the running run alone.
            second = self.evidence(run_list, timeout=60)
            self.assertEqual(second.returncode, 0, second.stdout)
            self.assertRegex(second.stdout, r"evidence: long is running in another process \(pid \d+\), skipped")
            self.assertIsNone(process.poll(), "the first list ended when a second one started")
            # Its curve so far, published while it runs: whole rows, a prefix of the run's own.
            published = self.evidence("publish", run_list, timeout=60)
            self.assertEqual(published.returncode, 0, published.stdout)
            self.assertRegex(published.stdout, r"^evidence: long published \(logged to \d+ env steps\)\n$")
            with open(os.path.join(self.publish, "long_train.csv")) as f:
                copied = f.read()
            with open(os.path.join(run, "train.csv")) as f:
                self.assertTrue(f.read().startswith(copied))
            self.assertTrue(copied.endswith("\n") and copied.count("\n") >= 2, copied)
            self.assertIsNone(process.poll(), "publishing stopped the run")
            process.send_signal(signal.SIGINT)  # Ctrl-C to the script alone
            output, _ = process.communicate(timeout=120)
        finally:
            if process.poll() is None:
                process.kill()
        self.assertEqual(process.returncode, 130, output)
        self.assertIn("evidence: stopped during long", output)
        self.assertTrue(os.path.isfile(os.path.join(run, "checkpoint", "trainer.state")))
        self.assertFalse(os.path.exists(os.path.join(run, "learner.pt")))
        self.assertTrue(os.path.isfile(os.path.join(self.publish, "long_train.csv")))
        stopped = self.status(run_list)["long"]
        self.assertTrue(stopped.startswith("stopped: checkpoint of "), stopped)
        self.assertIn("/ 16000 env steps", stopped)

        # Resumed on a "machine" with a core to spare: a setting from the command line wins.
        result = self.evidence(run_list, "threads=2")
        self.assertEqual(result.returncode, 0, result.stdout)
        self.assertIn("evidence: long resume=%s/checkpoint threads=2" % run, result.stdout)
        with open(os.path.join(self.publish, "long_config.yaml")) as f:
            published_config = f.read()
        self.assertIn("\nthreads: 2\n", published_config)
        with open(run + ".log") as f:
            log = f.read()
        self.assertIn("resumed from %s/checkpoint at " % run, log)
        self.assertTrue(os.path.isfile(os.path.join(run, "learner.pt")))
        steps = [int(r["env_steps"]) for r in rows(os.path.join(run, "train.csv"))]
        self.assertEqual(steps, sorted(set(steps)), "train.csv rows repeat or go back after the resume")
        self.assertEqual(steps[-1], 16000)
        self.assertEqual(int(rows(os.path.join(run, "eval.csv"))[-1]["env_steps"]), 16000)
        self.assertTrue(self.status(run_list)["long"].startswith("finished: "))

    def publish_eval(self, name, rows_text):
        os.makedirs(self.publish, exist_ok=True)
        path = os.path.join(self.publish, name + "_eval.csv")
        with open(path, "w") as f:
            f.write("env_steps,eval_mean,eval_std,episodes\n" + rows_text)
        return path

    def test_a_fresh_machine_skips_what_was_published_complete_and_restarts_the_rest(self):
        # runs/ is not in git: on a new machine only the published logs say what finished.
        done = self.publish_eval("done", "0,1.5,0.5,1\n2000,812.25,8.75,1\n")
        with open(done) as f:
            done_text = f.read()
        earlier = self.publish_eval("partial", "0,1.5,0.5,1\n1000,40.0,2.0,1\n")
        with open(earlier) as f:
            earlier_text = f.read()
        # attempt 1 was published already (an earlier machine's restart): this one is attempt 2
        self.publish_eval("partial_attempt1", "0,2.5,0.5,1\n")
        run_list = self.write_list(["done %s seed=1 env_steps=2000 eval_every=1000" % TINY,
                                    "partial %s seed=2 env_steps=2000 eval_every=1000" % TINY])
        status = self.status(run_list)
        self.assertEqual(status["done"], "finished on another machine (published logs): 812.2 +- 8.8 at 2000")
        self.assertEqual(status["partial"], "not started here: published logs reach 1000 / 2000 env steps, "
                                            "their checkpoint is not on this machine (starts afresh, keeping "
                                            "them as partial_attempt2_*); earlier attempts (published as "
                                            "partial_attemptN_*): attempt1 2.5 +- 0.5 at 0")
        nothing = self.evidence("publish", run_list)
        self.assertEqual(nothing.stdout, "evidence: done has no logs here, nothing published\n"
                                         "evidence: partial has no logs here, nothing published\n")
        result = self.evidence(run_list)
        self.assertEqual(result.returncode, 0, result.stdout)
        self.assertIn("evidence: done finished on another machine (published logs reach 2000 env steps), skipped",
                      result.stdout)
        self.assertFalse(os.path.exists(os.path.join(self.runs, "done")))
        with open(done) as f:
            self.assertEqual(f.read(), done_text, "a skipped run's published logs changed")
        self.assertIn("evidence: partial's earlier published logs (to 1000 env steps) kept as partial_attempt2_*",
                      result.stdout)
        with open(os.path.join(self.publish, "partial_attempt2_eval.csv")) as f:
            self.assertEqual(f.read(), earlier_text, "the earlier attempt's curve was not kept as it was")
        self.assertEqual(rows(os.path.join(self.publish, "partial_attempt1_eval.csv"))[-1]["eval_mean"], "2.5")
        self.assertIn("evidence: partial (fresh)", result.stdout)
        self.assertTrue(os.path.isfile(os.path.join(self.runs, "partial", "learner.pt")))
        published = rows(os.path.join(self.publish, "partial_eval.csv"))
        self.assertEqual(int(published[-1]["env_steps"]), 2000)
        # a row the trainer is still writing is left out
        with open(os.path.join(self.runs, "partial", "train.csv"), "a") as f:
            f.write("2500,9,1.")
        self.assertEqual(self.evidence("publish", run_list, "partial").stdout,
                         "evidence: partial published (logged to 2000 env steps)\n")
        published_train = rows(os.path.join(self.publish, "partial_train.csv"))
        self.assertEqual(published_train[-1]["env_steps"], "2000")
        # publish never puts a shorter curve over one that reaches further
        longer = os.path.join(self.publish, "partial_train.csv")
        with open(longer, "a") as f:
            f.write("5000,9,1.0,0,0,0,0,0\n")
        with open(longer) as f:
            longer_text = f.read()
        refused = self.evidence("publish", run_list, "partial")
        self.assertEqual(refused.stdout, "evidence: partial not published: docs' partial_train.csv reaches 5000 "
                                         "env steps, the logs here 2000\n")
        with open(longer) as f:
            self.assertEqual(f.read(), longer_text)
        after = self.status(run_list)["partial"]
        self.assertTrue(after.startswith("finished: "), after)
        self.assertTrue(after.endswith("; earlier attempts (published as partial_attemptN_*): "
                                       "attempt1 2.5 +- 0.5 at 0, attempt2 40.0 +- 2.0 at 1000"), after)

    def test_the_published_tables_match_their_logs(self):
        # Every table row of docs/evidence.md that names a run: its bold final figure, its
        # curve and its mode, batch, seed and repeat against the run's published logs.
        published = os.path.join(ROOT, "docs", "evidence")
        checked = 0
        with open(os.path.join(ROOT, "docs", "evidence.md")) as f:
            lines = [line for line in f if line.startswith("| ")]
        for line in lines:
            cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
            names = [name for name in re.findall(r"`([^`]+)`", " ".join(cells))
                     if os.path.isfile(os.path.join(published, name + "_eval.csv"))]
            if not names:
                continue
            name = names[0]
            evaluations = rows(os.path.join(published, name + "_eval.csv"))
            final = re.search(r"\*\*([\d.]+) ± ([\d.]+)\*\*", line)
            self.assertIsNotNone(final, line)
            self.assertAlmostEqual(float(final.group(1)), float(evaluations[-1]["eval_mean"]), delta=0.051, msg=name)
            self.assertAlmostEqual(float(final.group(2)), float(evaluations[-1]["eval_std"]), delta=0.051, msg=name)
            if len(cells) == 10:  # task | mode | batch | seed | repeat | ours | published | curve | run | wall
                curve = [str(int(float(r["eval_mean"]) + 0.5)) for r in evaluations]
                self.assertEqual([x.strip() for x in cells[7].split("/")], curve, name)
                with open(os.path.join(published, name + "_config.yaml")) as f:
                    config = yaml.safe_load(f)
                self.assertEqual(cells[1], config["mode"], name)
                self.assertEqual(cells[2], str(config["batch_size"]), name)
                self.assertEqual(cells[3], str(config["seed"]), name)
                self.assertEqual(cells[4], str(config["action_repeat"]), name)
            checked += 1
        self.assertGreaterEqual(checked, 15)

    def test_the_readme_results_match_the_logs(self):
        # The README's results table: each bold final figure is the 100k evaluation of a published
        # run of that row's task and the column's mode, and each "N at Kk" a run's evaluation at K.
        published = os.path.join(ROOT, "docs", "evidence")
        runs = {}  # (task, mode) -> [{env_steps: (mean, std)}, ...]
        for name in os.listdir(published):
            if name.endswith("_config.yaml"):
                with open(os.path.join(published, name)) as f:
                    config = yaml.safe_load(f)
                evaluations = rows(os.path.join(published, name[:-len("_config.yaml")] + "_eval.csv"))
                runs.setdefault((config["task"], config["mode"]), []).append(
                    {int(r["env_steps"]): (float(r["eval_mean"]), float(r["eval_std"])) for r in evaluations})
        with open(os.path.join(ROOT, "README.md")) as f:
            text = f.read()
        results = text[text.index("## Results"):]
        table = results[results.index("| task |"):].split("\n\n")[0]
        header = [cell.strip() for cell in table.splitlines()[0].strip("|").split("|")]
        columns = {header.index("State-SAC here (batch 512)"): "sac_state", header.index("rltsc here (batch 128)"): "rltsc"}
        checked = 0
        for line in table.splitlines()[2:]:
            cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
            task = cells[0].strip("`")
            for column, mode in columns.items():
                for mean, std in re.findall(r"\*\*([\d.]+) ± ([\d.]+)\*\*", cells[column]):
                    finals = [curve[100000] for curve in runs.get((task, mode), []) if 100000 in curve]
                    self.assertTrue(any(abs(m - float(mean)) < 0.051 and abs(d - float(std)) < 0.051
                                        for m, d in finals), "%s %s: %s ± %s is no run's 100k figure %s"
                                    % (task, mode, mean, std, finals))
                    checked += 1
                for mean, steps in re.findall(r"([\d.]+) at (\d+)k", cells[column]):
                    at = [curve[int(steps) * 1000][0] for curve in runs.get((task, mode), [])
                          if int(steps) * 1000 in curve]
                    self.assertTrue(any(abs(m - float(mean)) < 0.051 for m in at),
                                    "%s %s: %s at %sk is no run's evaluation %s" % (task, mode, mean, steps, at))
                    checked += 1
        self.assertGreaterEqual(checked, 11)

    def test_the_randomization_table_matches_its_logs(self):
        # docs/randomization.md's cartpole table ("The table at Nk") is what rltsc_plot --levels
        # makes from the two published runs at N: every row, every digit.
        with open(os.path.join(ROOT, "docs", "randomization.md")) as f:
            text = f.read()
        section = text[text.index("## What a policy keeps"):text.index("## Cost")]
        steps = int(re.search(r"The table at (\d+)k", section).group(1)) * 1000
        published = os.path.join(ROOT, "docs", "evidence")
        runs = [os.path.join(published, "rltsc_cartpole_swingup_%s_b128_s1" % name) for name in ("fixed", "colorhard")]
        out = os.path.join(self.dir, "keeps")
        result = subprocess.run([os.path.join(ROOT, "rltsc_tools", "scripts", "rltsc_plot")] + runs
                                + ["--levels", "--at", str(steps), "--out", out],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=120)
        self.assertEqual(result.returncode, 0, result.stdout)
        with open(out + "_levels.md") as f:
            table = [line for line in f.read().splitlines() if line.startswith("| ")]
        self.assertEqual(len(table), 6)  # header, rule, two rows of return and ratio
        documented = [line for line in section.splitlines() if line.startswith("| | | | | ratio to none")
                      or line.startswith("| cartpole_swingup") or line.startswith("| task | mode")
                      or line.startswith("| --- |")]
        self.assertEqual(documented, table)
        # The 100-episode table against the CSVs rltsc_play wrote.
        played_table = section[section.index("| trained on (100 episodes a level)"):]
        checked = 0
        for name, label in (("fixed", "fixed look"), ("colorhard", "color_hard")):
            played = rows(os.path.join(published, "keeps_play100_%s.csv" % name))
            self.assertEqual([r["episodes"] for r in played], ["100"] * 7)
            returns = re.search(r"^\| %s: return \| (.*) \|$" % label, played_table, re.M).group(1).split(" | ")
            ratios = re.search(r"^\| %s: ratio to none \| (.*) \|$" % label, played_table, re.M).group(1).split(" | ")
            self.assertEqual(returns, ["%.1f ± %.1f" % (float(r["mean"]), float(r["std"])) for r in played], label)
            self.assertEqual(ratios, ["%.2f" % float(r["ratio"]) for r in played], label)
            checked += 1
        self.assertEqual(checked, 2)

    def test_bad_input(self):
        result = self.evidence()
        self.assertEqual(result.returncode, 2)
        self.assertIn("usage: tools/evidence.sh [status|publish] RUNLIST", result.stdout)
        result = self.evidence("status", self.write_list(["one %s env_steps=1000" % TINY]), "threads=2")
        self.assertEqual(result.returncode, 2)
        self.assertIn("evidence: status takes no settings (threads=2)", result.stdout)
        result = self.evidence("publish", self.write_list(["one %s env_steps=1000" % TINY]), "threads=2")
        self.assertEqual(result.returncode, 2)
        self.assertIn("evidence: publish takes no settings (threads=2)", result.stdout)
        # A NAME the list lacks (a typo, or a second list where one is taken) is refused, named.
        one = self.write_list(["one %s env_steps=1000" % TINY])
        for args in ((one, "onne"), ("status", one, "onne"), ("status", one, one)):
            result = self.evidence(*args)
            self.assertEqual(result.returncode, 2, args)
            self.assertIn("evidence: no run named '%s' in %s" % (args[-1], one), result.stdout)
        self.assertIn("is a file: give one run list per call", result.stdout)
        self.assertFalse(os.path.exists(os.path.join(self.runs, "one")))
        missing = os.path.join(self.dir, "missing.runs")
        for args in ((missing,), ("status", missing)):
            result = self.evidence(*args)
            self.assertEqual(result.returncode, 1, args)
            self.assertIn("run list '%s' does not exist" % missing, result.stdout)
        # A setting rltsc_train refuses: the run fails, named; the list goes on; it ends with 1.
        run_list = self.write_list(["broken %s env_steps=2000 eval_every=1000 no_such_key=1" % TINY,
                                    "fine %s env_steps=1000 eval_every=1000" % TINY])
        result = self.evidence(run_list)
        self.assertEqual(result.returncode, 1, result.stdout)
        self.assertIn("evidence: broken failed (exit 1), see %s/broken.log" % self.runs, result.stdout)
        self.assertTrue(os.path.isfile(os.path.join(self.runs, "fine", "learner.pt")), result.stdout)
        self.assertEqual(result.stdout.splitlines()[-1], "evidence: 1 run(s) failed: broken")
        with open(os.path.join(self.runs, "broken.log")) as f:
            self.assertIn("no_such_key", f.read())
        self.assertFalse(os.path.exists(os.path.join(self.runs, "broken", "learner.pt")))
        self.assertEqual(self.status(run_list)["broken"], "stopped without a checkpoint (starts afresh)")

    def test_a_trainer_copied_out_of_its_workspace(self):
        # RLTSC_TRAIN naming a copy (to pin a binary for a long run): without a
        # workspace around it, it must say what it lacks and exit 1, not abort.
        train = os.path.join(self.dir, "bin", "rltsc_train")
        os.makedirs(os.path.dirname(train))
        shutil.copy(os.path.join(ROOT, "build", "devel", "lib", "rltsc_agent", "rltsc_train"), train)
        bare = {k: v for k, v in self.env.items()
                if k not in ("CMAKE_PREFIX_PATH", "ROS_PACKAGE_PATH", "RLTSC_CONFIG_DIR", "RLTSC_MJCF_DIR")}
        bare["RLTSC_TRAIN"] = train
        run_list = self.write_list(["pinned %s env_steps=1000 eval_every=1000" % TINY])
        result = subprocess.run([EVIDENCE, run_list], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, timeout=120, env=bare)
        self.assertEqual(result.returncode, 1, result.stdout)
        self.assertIn("evidence: pinned failed (exit 1)", result.stdout)
        with open(os.path.join(self.runs, "pinned.log")) as f:
            self.assertIn("rltsc_train: cannot find share/rltsc_agent/config (set $RLTSC_CONFIG_DIR", f.read())
        # With the models and configs named, the same copy trains.
        bare.update(RLTSC_CONFIG_DIR=os.path.join(ROOT, "config"),
                    RLTSC_MJCF_DIR=os.path.join(ROOT, "rltsc_sim", "mjcf"))
        result = subprocess.run([EVIDENCE, run_list], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, timeout=300, env=bare)
        self.assertEqual(result.returncode, 0, result.stdout)
        self.assertTrue(os.path.isfile(os.path.join(self.runs, "pinned", "learner.pt")))


if __name__ == "__main__":
    rostest.rosrun("rltsc_tools", "evidence", EvidenceTest)
