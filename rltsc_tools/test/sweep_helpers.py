"""Helpers shared by the rltsc_sweep tests (imported from their folder)."""

import csv
import os
import subprocess

from rostest_helpers import wait_for  # noqa: F401 (the sweep tests import it from here)

HERE = os.path.dirname(os.path.realpath(__file__))
SWEEP = os.path.join(HERE, "..", "scripts", "rltsc_sweep")
ROOT = os.path.realpath(os.path.join(HERE, "..", ".."))

# Runs of a few seconds each: small networks, few updates, one evaluation episode.
TINY_SETTINGS = """settings:
  batch_size: 32
  hidden_dim: 64
  init_random_steps: 100
  eval_episodes: 1
  log_every: 500
  replay_capacity: 20000
  checkpoint_every: 1000
"""


def write_protocol(folder, name, body, settings=TINY_SETTINGS):
    path = os.path.join(folder, name + ".yaml")
    with open(path, "w") as f:
        f.write("name: %s\n%s%s" % (name, body, settings))
    return path


def sweep(*args, env=None, timeout=600):
    return subprocess.run(["/usr/bin/python3", SWEEP] + list(args), stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, timeout=timeout, env=env)


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def last_step(run_dir):
    """The newest env_steps of a run's train.csv (0 without one)."""
    try:
        found = rows(os.path.join(run_dir, "train.csv"))
    except OSError:
        return 0
    return int(found[-1]["env_steps"]) if found else 0


def check_complete_logs(test, run_dir, env_steps, eval_every):
    """Every evaluation point once, in order; no train.csv row twice; the final policy saved."""
    evals = [int(r["env_steps"]) for r in rows(os.path.join(run_dir, "eval.csv"))]
    test.assertEqual(evals, list(range(0, env_steps + 1, eval_every)), run_dir)
    train = [int(r["env_steps"]) for r in rows(os.path.join(run_dir, "train.csv"))]
    test.assertEqual(len(train), len(set(train)), "%s: a train.csv row twice: %s" % (run_dir, train))
    test.assertEqual(train, sorted(train), run_dir)
    test.assertEqual(train[-1], env_steps, run_dir)
    test.assertTrue(os.path.isfile(os.path.join(run_dir, "learner.pt")), run_dir)


def eval_at(run_dir, step):
    for row in rows(os.path.join(run_dir, "eval.csv")):
        if int(row["env_steps"]) == step:
            return float(row["eval_mean"])
    raise AssertionError("%s has no evaluation at %d" % (run_dir, step))


def mean_std_text(values):
    """Mean and sample standard deviation (n - 1), as rltsc_plot and rltsc_sweep report seeds."""
    mean = sum(values) / len(values)
    std = (sum((v - mean) ** 2 for v in values) / (len(values) - 1)) ** 0.5
    return "%.1f ± %.1f" % (mean, std)
