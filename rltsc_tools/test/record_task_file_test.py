#!/usr/bin/python3
"""record_task_file.test: an episode of a task file recorded, then re-simulated
bit for bit once rltsc_resim is given the file (the bag records its name)."""

import glob
import subprocess
import time
import unittest

import rospy
import rostest
from rostest_helpers import resim, stop_recorder, wait_for_recorder


class RecordTaskFile(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("record_task_file_test", anonymous=True)
        cls.out = rospy.get_param("~output_dir")
        cls.task = rospy.get_param("~task")
        wait_for_recorder("/recorder")
        policy = subprocess.run(["rosrun", "rltsc_sim", "rltsc_scripted_policy", "__name:=policy",
                                 "_sim:=/sim_0", "_episodes:=1", "_seed:=3"],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=300)
        assert policy.returncode == 0, policy.stdout
        time.sleep(2.0)  # the last messages reach the recorder
        stop_recorder("/recorder", cls.out)
        cls.bag = sorted(glob.glob(cls.out + "/arm_*.bag"))[0]

    def test_without_the_file_the_episode_cannot_be_resimulated(self):
        result = resim(self.bag)
        self.assertEqual(result.returncode, 2, result.stdout)
        self.assertIn("unknown task 'arm_reach'", result.stdout)

    def test_given_the_file_it_resimulates_exactly(self):
        result = resim("--task", self.task, self.bag)
        self.assertEqual(result.returncode, 0, result.stdout)
        self.assertRegex(result.stdout, r"arm_reach +63 +64 .*matches")

    def test_a_file_that_does_not_load_is_refused(self):
        result = resim("--task", "/nonexistent/arm.yaml", self.bag)
        self.assertEqual(result.returncode, 1, result.stdout)
        self.assertIn("does not exist", result.stdout)


if __name__ == "__main__":
    rostest.rosrun("rltsc_tools", "record_task_file", RecordTaskFile)
