#!/usr/bin/python3
"""rltsc_chaos, short: a training session with its simulators, recorder and agent SIGKILLed."""

import json
import os
import subprocess
import unittest

import rospy
import rostest


class ChaosTest(unittest.TestCase):
    def test_session_survives_kills_and_stores_every_transition(self):
        out = rospy.get_param("~output_dir")
        report = os.path.join(out, "chaos.json")
        os.makedirs(out, exist_ok=True)
        result = subprocess.run(
            ["rosrun", "rltsc_agent", "rltsc_chaos", "--output-dir", out, "--env-steps", "40000",
             "--checkpoint-every", "8000", "--kills", "6", "--interval", "2", "4", "--timeout", "480",
             "--settings", "batch_size=32 hidden_dim=64 init_random_steps=200 eval_every=20000 eval_episodes=1 "
             "log_every=500 threads=1", "--report", report],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=540)
        self.assertEqual(result.returncode, 0, result.stdout[-4000:])
        with open(report) as f:
            figures = json.load(f)
        self.assertEqual(figures["failures"], [])
        self.assertGreaterEqual(figures["simulator_kills"], 6)
        self.assertGreaterEqual(figures["kills_after_resume"], 3)  # the resumed session is fired at too
        self.assertEqual(figures["recorder_kills"], 1)
        self.assertEqual(figures["agent_kills"], 1)
        self.assertGreaterEqual(figures["env_steps"], 40000)
        self.assertGreaterEqual(figures["transitions_lost"], 1)
        # the bags: every episode re-simulated exactly, and the respawns' episodes apart (runs of their own)
        self.assertGreater(figures["bag_episodes"], 0)
        # at most one run per incarnation of the recorded simulator (a SIGKILLed recorder's bag is
        # left out, so an incarnation may be missing); rltsc_chaos fails if any episode differs
        self.assertGreaterEqual(figures["bag_runs"], 1)
        self.assertLessEqual(figures["bag_runs"], 1 + figures["recorded_simulator_kills"])


if __name__ == "__main__":
    rospy.init_node("chaos_test")
    rostest.rosrun("rltsc_agent", "chaos", ChaosTest)
