#!/usr/bin/python3
"""rltsc_sweep against a real one-node Slurm (tools/slurm_cluster.sh): a 2 task x 2 seed job array,
one task requeued while it runs (scontrol requeue: SIGTERM, as a preemption), one sent the
time-limit warning (SIGUSR1 to the batch shell, as --signal=B:USR1@lead does): every run finishes
with complete logs, the table is the runs' numbers, a refused sbatch leaves nothing behind."""

import json
import os
import shutil
import subprocess
import tempfile
import unittest

import rostest

from sweep_helpers import ROOT, check_complete_logs, eval_at, last_step, mean_std_text, sweep, wait_for, write_protocol

CLUSTER = os.path.join(ROOT, "tools", "slurm_cluster.sh")


def slurm(*args):
    return subprocess.run(list(args), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=60)


class SweepSlurmTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="rltsc_sweep_slurm_")
        cls.cluster = os.path.join(cls.tmp, "cluster")
        started = subprocess.run([CLUSTER, "start", cls.cluster], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                 text=True, timeout=300)
        cls.skip_reason = None if started.returncode == 0 else \
            "the Slurm daemons could not start here:\n" + started.stdout
        os.environ["SLURM_CONF"] = os.path.join(cls.cluster, "slurm.conf")

    @classmethod
    def tearDownClass(cls):
        subprocess.run([CLUSTER, "stop", cls.cluster], timeout=60)
        shutil.rmtree(cls.tmp, ignore_errors=True)  # a failure has printed what it needs from here

    def setUp(self):
        if self.skip_reason:
            print(self.skip_reason)
            self.skipTest(self.skip_reason)

    def release_requeued(self, job):
        """Slurm holds a requeued task back (BeginTime) for a while; start it now."""
        pending = slurm("squeue", "--noheader", "--array", "-j", job, "-o", "%i %r").stdout
        for line in pending.splitlines():
            task, _, reason = line.partition(" ")
            if reason.strip() == "BeginTime":
                slurm("scontrol", "update", "jobid=" + task, "StartTime=now")

    def diagnostics(self, out):
        """What the sweep, the queue and the logs' last lines said when the test failed: a CI
        log keeps little more than the assertion, and a flaky failure may not come back."""
        parts = [sweep("status", out).stdout.strip(),
                 "squeue: " + slurm("squeue", "--noheader", "--array", "-o", "%i %T %r %M").stdout.strip()]
        logs = os.path.join(out, "logs")
        for name in sorted(os.listdir(logs)) if os.path.isdir(logs) else []:
            with open(os.path.join(logs, name), errors="replace") as f:
                parts.append("--- %s: %s" % (name, " | ".join(f.read().strip().splitlines()[-4:])))
        for daemon in ("slurmctld", "slurmd"):
            with open(os.path.join(self.cluster, daemon + ".log"), errors="replace") as f:
                errors = [line for line in f.read().splitlines() if "error" in line.lower()]
            parts.append("--- %s.log errors: %s" % (daemon, " | ".join(errors[-3:]) or "none"))
        return "\n".join(parts)

    def test_job_array_survives_requeue_and_time_limit(self):
        out = os.path.join(self.tmp, "out")
        try:
            self.check_job_array(out)
        except Exception as failure:
            try:
                seen = self.diagnostics(out)
            except Exception as error:  # a hung slurmctld, say: the failure itself still counts
                seen = "(no diagnostics: %r)" % error
            raise AssertionError("%r\n%s" % (failure, seen)) from failure

    def check_job_array(self, out):
        protocol = write_protocol(self.tmp, "slurm_tiny", """tasks: [cartpole_swingup, reacher_easy]
modes: [sac_state]
seeds: [1, 2]
budget: {env_steps: 20000, eval_every: 5000}
task_settings:
  reacher_easy: {action_repeat: 2, updates_per_step: 3}
slurm: {cpus_per_task: 1, signal_lead_s: 60}
""")
        refused = sweep("submit", protocol, "--out", out, "--slurm", "--partition", "no_such_partition")
        self.assertEqual(refused.returncode, 1, refused.stdout)
        self.assertIn("sbatch refused the job array", refused.stdout)
        self.assertIn("invalid partition", refused.stdout.lower())
        self.assertEqual(os.listdir(os.path.join(out, "slurm")), [], "a refused submission left files")

        submitted = sweep("submit", protocol, "--out", out, "--slurm")
        self.assertEqual(submitted.returncode, 0, submitted.stdout)
        with open(os.path.join(out, "slurm", "submissions.json")) as f:
            submission = json.load(f)[-1]
        job = submission["job"]
        self.assertEqual(len(submission["runs"]), 4)
        self.assertIn("queued", sweep("status", out).stdout + sweep("plan", protocol, "--out", out).stdout)

        runs = {name: os.path.join(out, "runs", name) for name in submission["runs"]}
        index = {name: i for i, name in enumerate(submission["runs"])}
        # The reacher runs are the ones interrupted: ~30 s each here (the cartpoles take ~3), so that
        # a busy machine's slow scontrol still lands between 2000 and 20000 steps.
        preempted, warned = "reacher_easy-sac_state-s1", "reacher_easy-sac_state-s2"
        for name, action in ((preempted, ["scontrol", "requeue"]), (warned, ["scancel", "--signal=USR1", "--batch"])):
            wait_for(lambda: last_step(runs[name]) >= 2000, 240, "%s to pass 2000 steps" % name)
            self.assertLess(last_step(runs[name]), 20000, "%s ended before it could be interrupted" % name)
            result = slurm(*(action + ["%s_%d" % (job, index[name])]))
            self.assertEqual(result.returncode, 0, result.stdout)

        def all_done():
            self.release_requeued(job)
            return "4 runs: 4 done" in sweep("status", out).stdout
        wait_for(all_done, 300, "every run of the array to finish", poll=2)
        wait_for(lambda: not slurm("squeue", "--noheader", "-j", job).stdout.strip(), 60, "the array to leave the queue")

        for name, run in runs.items():
            check_complete_logs(self, run, 20000, 5000)
        for name, signal_name in ((preempted, "SIGTERM"), (warned, "SIGUSR1")):
            with open(os.path.join(out, "logs", "slurm-%s_%d.out" % (job, index[name]))) as f:
                batch_log = f.read()
            self.assertIn("exit 130 after %s" % signal_name, batch_log)
            self.assertIn("(restart 1)", batch_log)
            with open(os.path.join(out, "logs", name + ".log")) as f:
                self.assertIn("resumed from %s/checkpoint" % runs[name], f.read())
        with open(os.path.join(out, "logs", "slurm-%s_%d.out" % (job, index[warned]))) as f:
            self.assertIn("near the time limit: requeued %s_%d" % (job, index[warned]), f.read())

        report = sweep("report", out)
        self.assertEqual(report.returncode, 0, report.stdout)
        for task in ("cartpole_swingup", "reacher_easy"):
            scores = [eval_at(runs["%s-sac_state-s%d" % (task, seed)], 20000) for seed in (1, 2)]
            self.assertIn("| %s | %s | - |" % (task, mean_std_text(scores)), report.stdout)
        again = sweep("submit", protocol, "--out", out, "--slurm")
        self.assertIn("nothing to submit", again.stdout)


if __name__ == "__main__":
    rostest.rosrun("rltsc_tools", "sweep_slurm", SweepSlurmTest)
