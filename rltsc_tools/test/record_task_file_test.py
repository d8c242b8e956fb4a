#!/usr/bin/python3
"""record_task_file.test: an episode of a task file recorded, then re-simulated
bit for bit once rltsc_resim is given the file (the bag records its name)."""

import unittest

import rospy
import rostest
from rostest_helpers import record_scripted_episodes, resim


class RecordTaskFile(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("record_task_file_test", anonymous=True)
        cls.out = rospy.get_param("~output_dir")
        cls.task = rospy.get_param("~task")
        cls.bag = record_scripted_episodes(cls.out, "arm", episodes=1)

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
