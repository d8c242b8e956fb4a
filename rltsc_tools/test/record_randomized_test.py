#!/usr/bin/python3
"""record_randomized.test: two episodes of a randomised simulator recorded,
each in a world of its own, then re-simulated frame for frame."""

import re
import unittest

import rosbag
import rospy
import rostest
from rostest_helpers import record_scripted_episodes, resim


class RecordRandomized(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("record_randomized_test", anonymous=True)
        cls.out = rospy.get_param("~output_dir")
        cls.bag = record_scripted_episodes(cls.out, "randomized", episodes=2)

    def test_each_episode_start_records_its_world(self):
        blobs = []
        with rosbag.Bag(self.bag) as bag:
            for _, msg, _ in bag.read_messages(topics=["/sim_0/episode_start"]):
                blobs.append(bytes(msg.initial_state))
        self.assertGreaterEqual(len(blobs), 2)
        for blob in blobs:
            self.assertEqual(blob[8], 2)  # state format version 2: with the randomisation record
            self.assertIn(b"visual.level=all", blob)
        self.assertNotEqual(blobs[0], blobs[1])

    def test_resimulation_rerenders_every_frame_exactly(self):
        result = resim(self.bag)
        self.assertEqual(result.returncode, 0, result.stdout)
        self.assertNotIn("DIFFERS", result.stdout)
        self.assertEqual(len(re.findall(r"cartpole_swingup +125 +126 ", result.stdout)), 2, result.stdout)


if __name__ == "__main__":
    rostest.rosrun("rltsc_tools", "record_randomized", RecordRandomized)
