#!/usr/bin/python3
"""deploy_task_file.test: a policy trained on the arm's task file, on a free-running
simulator of the same file. Commands are in the robot's units (radians); the
simulator applies their inverse; whole episodes of the file's length are scored."""

import threading
import unittest

import rospy
import rostest
from rltsc_msgs.msg import EpisodeSummary, StepRecord
from std_msgs.msg import Float64MultiArray

from deploy_helpers import PolicyNode, make_checkpoint, wait_for

# The arm's servo ranges (rltsc_sim/mjcf/arm.xml): command = offset + scale * action.
LOW = [-2.9, -0.17, -2.6]
HIGH = [2.9, 1.9, 0.0]


class DeployTaskFile(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("deploy_task_file_test")
        cls.checkpoint = make_checkpoint(task=rospy.get_param("~task"))

    def test_commands_are_radians_and_the_simulator_maps_them_back(self):
        lock = threading.Lock()
        records, summaries, commands = [], [], []
        rospy.Subscriber("/sim/step_record", StepRecord, lambda m: records.append(m), queue_size=1000)
        rospy.Subscriber("/sim/episode_summary", EpisodeSummary, lambda m: summaries.append(m), queue_size=100)
        rospy.Subscriber("/sim/command", Float64MultiArray, lambda m: commands.append(tuple(m.data)), queue_size=1000)
        policy = PolicyNode("/sim", self.checkpoint, remaps=["image:=camera/image_raw"], max_image_age=0.5)
        try:
            wait_for(lambda: len(commands) > 0, 120, "the policy's first command")
            with lock:
                connected = max([r.episode_id for r in records] or [0])
            wait_for(lambda: any(s.episode_id > connected for s in summaries), 180, "a full deployed episode")
            self.assertIsNone(policy.process.poll(), policy.output())
        finally:
            policy.stop()
        summary = next(s for s in summaries if s.episode_id > connected)
        self.assertEqual(summary.task, "arm_reach")
        self.assertEqual(summary.steps, 63)  # 250 control steps at repeat 4
        for command in commands:
            self.assertEqual(len(command), 3)
            for value, low, high in zip(command, LOW, HIGH):
                self.assertTrue(low - 1e-9 <= value <= high + 1e-9, command)
        # Each applied action is a published command mapped back: c = offset + scale * a.
        scale = [(h - l) / 2 for l, h in zip(LOW, HIGH)]
        offset = [(h + l) / 2 for l, h in zip(LOW, HIGH)]
        own = [r for r in records if r.episode_id == summary.episode_id]
        for record in own[:40]:
            mapped = tuple(o + s * a for o, s, a in zip(offset, scale, record.action))
            self.assertTrue(any(max(abs(m - c) for m, c in zip(mapped, command)) < 1e-9 for command in commands),
                            (record.action, mapped))
        # The elbow's commands sit in [-2.6, 0]: radians, not the action's [-1, 1].
        self.assertLess(min(c[2] for c in commands), -1.0)


if __name__ == "__main__":
    rostest.rosrun("rltsc_agent", "deploy_task_file", DeployTaskFile)
