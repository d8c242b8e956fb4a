#!/usr/bin/python3
"""(a) closed loop through topics: free-running simulator + rltsc_policy_node."""

import threading
import time
import unittest

import rospy
import rostest
from deploy_helpers import PolicyNode, make_checkpoint, wait_for
from rltsc_msgs.msg import EpisodeSummary, StepRecord
from std_msgs.msg import Float64MultiArray


class DeployFreeRunTest(unittest.TestCase):
    def test_a_policy_finishes_episodes_and_the_scores_add_up(self):
        checkpoint = make_checkpoint()
        rospy.init_node("deploy_free_run_test")
        lock = threading.Lock()
        records, summaries, commands = [], [], set()

        def on_record(msg):
            with lock:
                records.append(msg)

        def on_summary(msg):
            with lock:
                summaries.append(msg)

        def on_command(msg):
            with lock:
                commands.add(tuple(msg.data))

        rospy.Subscriber("/sim/step_record", StepRecord, on_record, queue_size=1000)
        rospy.Subscriber("/sim/episode_summary", EpisodeSummary, on_summary, queue_size=100)
        rospy.Subscriber("/sim/command", Float64MultiArray, on_command, queue_size=1000)
        policy = PolicyNode("/sim", checkpoint, remaps=["image:=camera/image_raw"], max_image_age=0.5)
        try:
            wait_for(lambda: len(commands) > 0, 120, "the policy's first command")
            with lock:
                connected = max([r.episode_id for r in records] or [0])
            # the first episode that starts with the policy acting, and ends
            wait_for(lambda: any(s.episode_id > connected for s in summaries), 120, "a full deployed episode")
            self.assertIsNone(policy.process.poll(), policy.output())
        finally:
            policy.stop()
        with lock:
            summary = next(s for s in summaries if s.episode_id > connected)
            own = [r for r in records if r.episode_id == summary.episode_id]
            published = set(commands)
        self.assertEqual(summary.steps, 125)
        self.assertEqual(len(own), 125)
        self.assertEqual(own[-1].step_type, StepRecord.LAST)
        self.assertAlmostEqual(summary.episode_return, sum(r.reward for r in own), places=9)
        # every applied action is one the policy published (no zeros from
        # before it came, no made-up values), and it renewed nearly every step
        applied = [r.action for r in own]
        self.assertTrue(all(a in published for a in applied), [a for a in applied if a not in published][:5])
        self.assertGreater(len(set(applied)), 20)  # it reacts to the frames
        self.assertGreaterEqual(summary.commands_received, 110)
        self.assertLessEqual(summary.held_steps, 15)
        self.assertIn("acting at 12.5", policy.output())


if __name__ == "__main__":
    rostest.rosrun("rltsc_agent", "deploy_free_run", DeployFreeRunTest)
