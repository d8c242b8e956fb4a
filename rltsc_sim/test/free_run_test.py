#!/usr/bin/python3
"""rltsc_sim_node ~mode:=free_run: wall-clock stepping at the real-time
factor, zero-order hold of the newest command, the safe action once commands
stop for ~command_timeout, episode summaries that add up the step records,
consecutive seeds, pause, and no lockstep stepping."""

import threading
import time
import unittest

import rospy
import rostest
import std_srvs.srv
from rltsc_msgs.msg import EpisodeStart, EpisodeSummary, StepRecord
from rltsc_msgs.srv import Step
from std_msgs.msg import Float64MultiArray


class FreeRunTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("free_run_test")
        cls.lock = threading.Lock()
        cls.records, cls.summaries, cls.starts = [], [], []
        rospy.Subscriber("/sim/step_record", StepRecord, cls.keep(cls.records), queue_size=1000)
        rospy.Subscriber("/sim/episode_summary", EpisodeSummary, cls.keep(cls.summaries), queue_size=100)
        rospy.Subscriber("/sim/episode_start", EpisodeStart, cls.keep(cls.starts), queue_size=100)
        cls.command = rospy.Publisher("/sim/command", Float64MultiArray, queue_size=1)
        deadline = time.time() + 30
        while not cls.records and time.time() < deadline:
            time.sleep(0.1)

    @classmethod
    def keep(cls, into):
        def callback(msg):
            with cls.lock:
                into.append((time.time(), msg))
        return callback

    def wait_for(self, predicate, timeout, what):
        deadline = time.time() + timeout
        while time.time() < deadline:
            with self.lock:
                if predicate():
                    return
            time.sleep(0.05)
        self.fail("timed out waiting for " + what)

    def test_1_steps_at_the_realtime_factor(self):
        with self.lock:
            start = len(self.records)
        time.sleep(2.0)
        with self.lock:
            window = self.records[start:]
        # cartpole: 80 ms of sim time per step; at 4x real time, 50 steps/s.
        rate = (len(window) - 1) / (window[-1][0] - window[0][0])
        self.assertGreater(rate, 35.0)
        self.assertLess(rate, 60.0)
        sim_rate = (window[-1][1].header.stamp - window[0][1].header.stamp).to_sec() / (window[-1][0] - window[0][0])
        self.assertGreater(sim_rate, 2.8)  # sim seconds per wall second, ~4
        self.assertLess(sim_rate, 5.2)

    def test_2_the_newest_command_is_held(self):
        for value in (0.25, -0.75):
            self.command.publish(Float64MultiArray(data=[value]))
            sent = time.time()
            self.wait_for(lambda: any(t > sent and r.action == (value,) for t, r in self.records), 5,
                          "a step with action %g" % value)
            time.sleep(0.3)
            with self.lock:
                later = [r.action for t, r in self.records if t > time.time() - 0.2]
            self.assertTrue(later and all(a == (value,) for a in later), later)  # held, not zeroed

    def complete_episode(self):
        """The summary and records of an episode heard from its first step to its last, or None."""
        for _, summary in self.summaries:
            own = [r for _, r in self.records if r.episode_id == summary.episode_id]
            if own and own[0].step_index == 1 and own[-1].step_type == StepRecord.LAST:
                return summary, own
        return None

    def test_3_summaries_add_up_the_records_and_seeds_follow(self):
        # The first episode may have begun before the test listened: wait for one heard whole.
        try:
            self.wait_for(lambda: self.complete_episode() is not None, 30, "an episode heard whole")
        except AssertionError:
            with self.lock:
                heard = [(s.episode_id, s.steps, len([r for _, r in self.records if r.episode_id == s.episode_id]))
                         for _, s in self.summaries]
            self.fail("no episode heard whole; (episode, steps summarised, records heard): %s" % heard)
        with self.lock:
            summary, own = self.complete_episode()
            starts = [s for _, s in self.starts]
        self.assertEqual([r.step_index for r in own], list(range(1, 126)))  # no record lost
        self.assertEqual(summary.steps, 125)
        self.assertAlmostEqual(summary.episode_return, sum(r.reward for r in own), places=9)
        self.assertEqual(own[-1].step_type, StepRecord.LAST)
        self.assertEqual(summary.task, "cartpole_swingup")
        self.assertEqual(summary.seed, 20 + summary.episode_id)
        # every step is fresh (at most one per command), held or forced
        self.assertGreaterEqual(summary.held_steps + summary.forced_steps, 125 - summary.commands_received)
        for start in starts:
            self.assertEqual(start.seed, 20 + start.episode_id)

    def test_4_pause_stops_the_clock(self):
        pause = rospy.ServiceProxy("/sim/pause", std_srvs.srv.SetBool)
        self.assertTrue(pause(True).success)
        time.sleep(0.3)
        with self.lock:
            count = len(self.records)
        time.sleep(1.0)
        with self.lock:
            self.assertEqual(len(self.records), count)
        pause(False)
        self.wait_for(lambda: len(self.records) > count + 10, 5, "steps after resuming")

    def test_6_no_command_for_the_timeout_applies_the_safe_action(self):
        self.command.publish(Float64MultiArray(data=[-0.5]))
        sent = time.time()
        self.wait_for(lambda: any(t > sent and r.action == (-0.5,) for t, r in self.records), 5, "the command applied")
        time.sleep(1.6)  # ~command_timeout is 1.0 s
        with self.lock:
            recent = [r.action for t, r in self.records if t > time.time() - 0.3]
            held = [r.action for t, r in self.records if sent + 0.1 < t < sent + 0.8]
        self.assertTrue(held and all(a == (-0.5,) for a in held), held)  # held within the timeout
        self.assertTrue(recent and all(a == (0.125,) for a in recent), recent)  # ~safe_action after it
        self.wait_for(lambda: any(t > sent + 1.0 and s.forced_steps > 0 for t, s in self.summaries), 10,
                      "a summary counting forced steps")

    def test_5_lockstep_step_is_refused(self):
        step = rospy.ServiceProxy("/sim/step", Step)
        response = step(action=[0.0], steps=1)
        self.assertFalse(response.success)
        self.assertIn("free-running", response.message)


if __name__ == "__main__":
    rostest.rosrun("rltsc_sim", "free_run", FreeRunTest)
