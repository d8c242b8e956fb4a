#!/usr/bin/python3
"""rltsc_sweep on this machine: plan, run --local (stopped and resumed), status, report, bad input."""

import os
import signal
import subprocess
import tempfile
import unittest

import rostest
import yaml

from sweep_helpers import (ROOT, SWEEP, TINY_SETTINGS, check_complete_logs, eval_at, last_step, mean_std_text,
                           sweep, wait_for, write_protocol)


class SweepTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="rltsc_sweep_test_")

    def out(self, name="out"):
        return os.path.join(self.tmp, name)

    def test_plan_composes_settings_shared_then_mode_then_task(self):
        protocol = write_protocol(self.tmp, "composed", """tasks: [cartpole_swingup, reacher_easy]
modes: [sac_state, rltsc]
seeds: 2
budget: {env_steps: 4000, eval_every: 2000}
mode_settings:
  sac_state: {batch_size: 64}
task_settings:
  reacher_easy: {batch_size: 16, action_repeat: 2, tsc: {teacher_grad: false}}
""")
        result = sweep("plan", protocol, "--out", self.out())
        self.assertEqual(result.returncode, 0, result.stdout)
        lines = {line.split(" | ")[0].strip("| "): line for line in result.stdout.splitlines() if " | " in line}
        self.assertIn("batch_size=64 ", lines["cartpole_swingup-sac_state-s2"])
        self.assertIn("batch_size=32 ", lines["cartpole_swingup-rltsc-s1"])
        self.assertIn("batch_size=16 ", lines["reacher_easy-sac_state-s1"])  # the task's setting wins
        self.assertIn("tsc.teacher_grad=false", lines["reacher_easy-rltsc-s2"])
        self.assertIn("seed=2 task=reacher_easy", lines["reacher_easy-rltsc-s2"])
        self.assertIn("8 runs: 8 pending", result.stdout)
        self.assertFalse(os.path.exists(self.out()), "plan must not write anything")

    def test_a_protocols_randomisation_reaches_every_run_and_a_bad_one_is_refused(self):
        body = """tasks: [cartpole_swingup]
modes: [rltsc]
seeds: 1
budget: {env_steps: 4000, eval_every: 2000}
"""
        randomised = TINY_SETTINGS + """  randomize: {visual: {level: color_hard, strength: 0.5}, physics: {mass: "0.8,1.2"}}
  eval_levels: none,color_hard
"""
        result = sweep("plan", write_protocol(self.tmp, "randomised", body, randomised), "--out", self.out())
        self.assertEqual(result.returncode, 0, result.stdout)
        for setting in ("randomize.visual.level=color_hard", "randomize.visual.strength=0.5",
                        "randomize.physics.mass=0.8,1.2", "eval_levels=none,color_hard"):
            self.assertIn(setting, result.stdout)
        bad = TINY_SETTINGS + "  randomize: {visual: {level: plaid}}\n"
        result = sweep("plan", write_protocol(self.tmp, "badly_randomised", body, bad), "--out", self.out("bad"))
        self.assertNotEqual(result.returncode, 0, result.stdout)
        self.assertIn("randomize.visual.level 'plaid'", result.stdout)

    def test_a_task_file_runs_under_its_own_name(self):
        # The path is relative to the protocol's folder; the run folder takes the file's name.
        with open(os.path.join(ROOT, "config", "task_files", "reacher_easy.yaml")) as f:
            text = f.read().replace("name: reacher_easy", "name: my_reacher")
        os.makedirs(os.path.join(self.tmp, "robots"))
        with open(os.path.join(self.tmp, "robots", "reacher_copy.yaml"), "w") as f:
            f.write(text)
        protocol = write_protocol(self.tmp, "files", """tasks: [robots/reacher_copy.yaml, cartpole_swingup]
modes: [sac_state]
seeds: 1
budget: {env_steps: 2000, eval_every: 1000}
""")
        result = sweep("plan", protocol, "--out", self.out())
        self.assertEqual(result.returncode, 0, result.stdout)
        lines = {line.split(" | ")[0].strip("| "): line for line in result.stdout.splitlines() if " | " in line}
        self.assertIn("my_reacher-sac_state-s1", lines)
        self.assertIn("task=" + os.path.join(self.tmp, "robots", "reacher_copy.yaml"), lines["my_reacher-sac_state-s1"])
        missing = write_protocol(self.tmp, "missing", """tasks: [robots/none.yaml]
modes: [sac_state]
seeds: 1
budget: {env_steps: 2000, eval_every: 1000}
""")
        result = sweep("plan", missing, "--out", self.out("missing"))
        self.assertNotEqual(result.returncode, 0)
        self.assertIn("none.yaml' does not exist", result.stdout)

    def test_local_run_stopped_resumes_and_reports(self):
        protocol = write_protocol(self.tmp, "local", """tasks: [cartpole_swingup, reacher_easy]
modes: [sac_state]
seeds: [1]
budget: {env_steps: 12000, eval_every: 4000}
task_settings:
  reacher_easy: {action_repeat: 2}
""")
        out = self.out()
        reacher = os.path.join(out, "runs", "reacher_easy-sac_state-s1")
        cartpole = os.path.join(out, "runs", "cartpole_swingup-sac_state-s1")
        first = subprocess.Popen(["/usr/bin/python3", SWEEP, "run", protocol, "--out", out, "--local", "-j", "2"],
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        wait_for(lambda: last_step(reacher) >= 2000, 120, "the reacher run to pass 2000 steps")
        first.send_signal(signal.SIGINT)  # Ctrl-C: the runs checkpoint, the sweep exits 130
        output, _ = first.communicate(timeout=120)
        self.assertEqual(first.returncode, 130, output)
        status = sweep("status", out)
        self.assertRegex(status.stdout, r"reacher_easy-sac_state-s1 \| partial", status.stdout)

        second = sweep("run", protocol, "--out", out, "--local", "-j", "2")
        self.assertEqual(second.returncode, 0, second.stdout)
        for run in (reacher, cartpole):
            check_complete_logs(self, run, 12000, 4000)
        with open(os.path.join(out, "logs", "reacher_easy-sac_state-s1.log")) as f:
            self.assertIn("resumed from %s/checkpoint" % reacher, f.read())
        self.assertIn("0 of 2 runs to do", sweep("run", protocol, "--out", out, "--local").stdout)
        self.assertIn("2 runs: 2 done", sweep("status", out).stdout)

        report = sweep("report", out)
        self.assertEqual(report.returncode, 0, report.stdout)
        with open(os.path.join(out, "report.md")) as f:
            text = f.read()
        self.assertIn("| reacher_easy | %.1f | - |" % eval_at(reacher, 12000), text)
        self.assertIn("| cartpole_swingup | %.1f | - |" % eval_at(cartpole, 12000), text)
        with open(os.path.join(out, "report.png"), "rb") as f:
            self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n")

    def write_fixture(self, body, evals):
        """A sweep folder with finished-looking runs: protocol.yaml and runs/NAME/{config.yaml,eval.csv}."""
        out = self.out("fixture")
        os.makedirs(os.path.join(out, "runs"))
        with open(os.path.join(out, "protocol.yaml"), "w") as f:
            f.write(body)
        for name, (task, mode, seed, points) in evals.items():
            run = os.path.join(out, "runs", name)
            os.makedirs(run)
            with open(os.path.join(run, "config.yaml"), "w") as f:
                f.write("task: %s\nmode: %s\nseed: %d\n" % (task, mode, seed))
            with open(os.path.join(run, "eval.csv"), "w") as f:
                f.write("env_steps,eval_mean,eval_std,episodes\n")
                f.writelines("%d,%s,0,10\n" % point for point in points)
        return out

    def test_table1_beside_the_paper(self):
        out = self.write_fixture("""name: t1
report: table1
tasks: [cartpole_swingup, finger_spin]
modes: [rltsc, curl]
seeds: 2
budget: {env_steps: 100000, eval_every: 50000}
""", {"cartpole_swingup-rltsc-s1": ("cartpole_swingup", "rltsc", 1, [(0, 10), (50000, 400), (100000, 800)]),
      "cartpole_swingup-rltsc-s2": ("cartpole_swingup", "rltsc", 2, [(0, 10), (50000, 300), (100000, 900)]),
      "cartpole_swingup-curl-s1": ("cartpole_swingup", "curl", 1, [(0, 10), (50000, 200), (100000, 500)]),
      "cartpole_swingup-curl-s2": ("cartpole_swingup", "curl", 2, [(0, 10), (50000, 250)])})
        result = sweep("report", out, "--prefix", os.path.join(self.tmp, "t1"))
        self.assertEqual(result.returncode, 0, result.stdout)
        # Published (Table I, 100k): cartpole rltsc 856, curl 582; finger rltsc 933, curl 767.
        self.assertIn("| task | rltsc (ours) | curl (ours) | rltsc (paper) | curl (paper) |", result.stdout)
        self.assertIn("| cartpole_swingup | %s | 500.0 (1/2 seeds) | 856 | 582 |" % mean_std_text([800, 900]),
                      result.stdout)
        self.assertIn("| finger_spin | - | - | 933 | 767 |", result.stdout)
        self.assertTrue(os.path.isfile(os.path.join(self.tmp, "t1.png")))

    def test_table3_beside_the_paper(self):
        out = self.write_fixture("""name: t3
report: table3
tasks: [cartpole_swingup]
modes: [curl, rltsc_no_tsc, rltsc]
seeds: 1
budget: {env_steps: 500000, eval_every: 250000}
""", {"cartpole_swingup-%s-s1" % mode: ("cartpole_swingup", mode, 1, [(0, 5), (250000, 300), (500000, score)])
      for mode, score in (("curl", 700), ("rltsc_no_tsc", 800), ("rltsc", 900))})
        result = sweep("report", out, "--prefix", os.path.join(self.tmp, "t3"))
        self.assertEqual(result.returncode, 0, result.stdout)
        # Table III (500k): cartpole curl 841, rltsc_no_tsc 876, rltsc 857; the paper's mean is over six tasks.
        self.assertIn("| curl | 700.0 (paper 841) | 700.0 (paper -) |", result.stdout)
        self.assertIn("| rltsc_no_tsc | 800.0 (paper 876) |", result.stdout)
        self.assertIn("| rltsc | 900.0 (paper 857) |", result.stdout)

    def refused(self, protocol_body, message, *extra, env=None, command="run"):
        protocol = write_protocol(self.tmp, "bad", protocol_body)
        out = self.out("refused")
        args = {"run": ["run", protocol, "--out", out, "--local"],
                "submit": ["submit", protocol, "--out", out, "--slurm"]}[command]
        result = sweep(*(args + list(extra)), env=env)
        self.assertEqual(result.returncode, 1, result.stdout)
        self.assertIn(message, result.stdout)
        self.assertFalse(os.path.exists(out), "%s: something was written before the refusal" % message)

    def test_bad_protocols_are_refused_before_anything_starts(self):
        good = "modes: [sac_state]\nseeds: 1\nbudget: {env_steps: 2000, eval_every: 1000}\n"
        self.refused("tasks: [cartpol]\n" + good, "task cartpol, mode sac_state: unknown task 'cartpol'")
        self.refused("tasks: [cartpole_swingup]\nmodes: [rltsc_tsc]\nseeds: 1\n"
                     "budget: {env_steps: 2000, eval_every: 1000}\n", "mode must be curl, rltsc_no_tsc, rltsc")
        self.refused("tasks: [cartpole_swingup]\nmodes: [sac_state]\nseeds: 1\n"
                     "budget: {env_steps: 1000, eval_every: 2000}\n",
                     "budget.env_steps 1000 is below the first evaluation (budget.eval_every 2000)")
        self.refused("tasks: [cartpole_swingup]\nmodes: [sac_state]\nseeds: 1\n"
                     "budget: {env_steps: 4000, eval_every: 2000, report_at: [3000]}\n",
                     "budget.report_at 3000 is not an evaluation point")
        self.refused("tasks: [cartpole_swingup]\n" + good + "task_settings:\n  cartpole_swingup: {batchsize: 3}\n",
                     "unknown config key 'batchsize'")
        self.refused("tasks: [cartpole_swingup]\n" + good + "mode_settings:\n  rltsc: {batch_size: 3}\n",
                     "mode_settings names rltsc, which the protocol does not run")
        self.refused("tasks: [cartpole_swingup]\n" + good + "taks_settings: {}\n", "unknown key(s) taks_settings")
        with_seed = write_protocol(self.tmp, "seeded", "tasks: [cartpole_swingup]\n" + good, "settings: {seed: 3}\n")
        result = sweep("plan", with_seed)
        self.assertIn("'seed' is set by the protocol", result.stdout)
        missing = sweep("plan", os.path.join(self.tmp, "nothing.yaml"))
        self.assertEqual(missing.returncode, 1)
        self.assertIn("nothing.yaml' does not exist", missing.stdout)

    def test_sbatch_missing_is_refused_before_anything_is_written(self):
        empty_path = tempfile.mkdtemp()
        env = dict(os.environ, PATH=empty_path)
        self.refused("tasks: [cartpole_swingup]\nmodes: [sac_state]\nseeds: 1\n"
                     "budget: {env_steps: 2000, eval_every: 1000}\n", "sbatch is not on PATH", env=env,
                     command="submit")

    def test_a_gpu_request_with_a_cpu_device_is_refused(self):
        body = ("tasks: [cartpole_swingup]\nmodes: [sac_state, rltsc]\nseeds: 1\n"
                "budget: {env_steps: 2000, eval_every: 1000}\nslurm: {gpus: 1}\n")
        # Both modes on the CPU of a GPU node: refused, naming the runs and the fix.
        self.refused(body, "slurm asks for gpus: 1 but device is cpu for cartpole_swingup/rltsc, "
                     "cartpole_swingup/sac_state", "--dry-run", command="submit")
        # One mode on cuda is not enough; the other still names itself.
        self.refused(body.replace("slurm:", "mode_settings: {rltsc: {device: cuda}}\nslurm:"),
                     "device is cpu for cartpole_swingup/sac_state (", "--dry-run", command="submit")
        # The command line's --gpus counts too.
        self.refused(body.replace("slurm: {gpus: 1}", "slurm: {}"), "slurm asks for gpus: 2", "--gpus", "2",
                     "--dry-run", command="submit")

    def test_the_shipped_gpu_protocols_train_on_the_gpu(self):
        protocols = os.path.join(ROOT, "config", "protocols")
        for name in sorted(os.listdir(protocols)):
            with open(os.path.join(protocols, name)) as f:
                protocol = yaml.safe_load(f)
            if (protocol.get("slurm") or {}).get("gpus"):
                self.assertEqual((protocol.get("settings") or {}).get("device"), "cuda", name)

    def test_a_folder_of_another_protocol_is_refused(self):
        body = "tasks: [cartpole_swingup]\nmodes: [sac_state]\nseeds: 1\nbudget: {env_steps: 1000, eval_every: 1000}\n"
        first = write_protocol(self.tmp, "first", body)
        out = self.out()
        self.assertEqual(sweep("run", first, "--out", out, "--local").returncode, 0)
        other = write_protocol(self.tmp, "second", body)
        result = sweep("run", other, "--out", out, "--local")
        self.assertEqual(result.returncode, 1)
        self.assertIn("holds the runs of protocol 'first', not 'second'", result.stdout)
        changed = write_protocol(self.tmp, "first", body, settings="settings: {batch_size: 16, hidden_dim: 64}\n")
        result = sweep("run", changed, "--out", out, "--local")
        self.assertEqual(result.returncode, 1)
        self.assertIn("run cartpole_swingup-sac_state-s1 in '%s' was started with other settings (batch_size, "
                      "checkpoint_every, eval_episodes" % out, result.stdout)
        fewer_seeds_elsewhere = os.path.join(out, "runs", "walker_walk-rltsc-s9")
        os.makedirs(fewer_seeds_elsewhere)
        self.assertIn("holds runs this protocol does not plan (walker_walk-rltsc-s9)", sweep("plan", first, "--out",
                                                                                              out).stdout)
        os.rmdir(fewer_seeds_elsewhere)
        stranger = self.out("stranger")
        os.makedirs(stranger)
        open(os.path.join(stranger, "notes.txt"), "w").close()
        result = sweep("run", first, "--out", stranger, "--local")
        self.assertIn("is not empty and is not a sweep folder", result.stdout)


if __name__ == "__main__":
    rostest.rosrun("rltsc_tools", "sweep", SweepTest)
