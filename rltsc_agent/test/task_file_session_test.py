#!/usr/bin/python3
"""A training session on a task file (train_task_file.test): the agent loads the
file into simulators that started on another task, trains, and records it."""

import os
import time
import unittest

import rospy
import rostest
from rltsc_msgs.srv import GetSpec


class TaskFileSession(unittest.TestCase):
    def setUp(self):
        rospy.init_node("task_file_session_test", anonymous=True)
        self.out = rospy.get_param("~output_dir")
        self.task = os.path.realpath(rospy.get_param("~task"))

    def test_the_agent_trains_on_the_file_it_sent_to_the_simulators(self):
        learner = os.path.join(self.out, "learner.pt")
        deadline = time.time() + 500
        while not os.path.exists(learner) and time.time() < deadline:
            time.sleep(1)
        self.assertTrue(os.path.exists(learner), "the run did not finish: no %s" % learner)
        for ns in ("/sim_0", "/sim_eval"):
            spec = rospy.ServiceProxy(ns + "/get_spec", GetSpec)().spec
            self.assertEqual(spec.task, "arm_reach", ns)
            self.assertEqual(spec.action_dim, 3, ns)
        with open(os.path.join(self.out, "config.yaml")) as f:
            config = dict(line.split(": ", 1) for line in f.read().splitlines() if ": " in line)
        self.assertEqual(os.path.realpath(config["task"]), self.task)
        self.assertRegex(config["task_digest"], r"^[0-9a-f]{16}$")
        self.assertEqual(len(config["command_scale"].split()), 3)  # command: ctrl
        self.assertEqual(config["action_repeat"], "4")  # the file's
        with open(os.path.join(self.out, "task.yaml")) as f, open(self.task) as original:
            self.assertEqual(f.read(), original.read())
        with open(os.path.join(self.out, "eval.csv")) as f:
            rows = f.read().splitlines()[1:]
        self.assertGreaterEqual(len(rows), 2)  # at 0 and 400 environment steps


if __name__ == "__main__":
    rostest.rosrun("rltsc_agent", "task_file_session", TaskFileSession)
