#!/usr/bin/python3
"""(a) closed loop through topics: free-running simulator + rltsc_policy_node."""

import glob
import os
import signal
import subprocess
import tempfile
import threading
import time
import unittest

import rosbag
import rospy
import rostest
from deploy_helpers import PolicyNode, make_checkpoint, wait_for
from rltsc_msgs.msg import EpisodeSummary, StepRecord
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import CompressedImage
from std_msgs.msg import Bool, Float64MultiArray
from std_srvs.srv import SetBool

COMMAND_TIMEOUT = 0.5  # the simulator's ~command_timeout in deploy_free_run.test


class DeployFreeRunTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.checkpoint = make_checkpoint()
        rospy.init_node("deploy_free_run_test")

    def test_a_policy_finishes_episodes_and_the_scores_add_up(self):
        checkpoint = self.checkpoint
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

    def test_b_estopped_disabled_or_killed_the_applied_action_goes_to_zero(self):
        lock = threading.Lock()
        records, summaries = [], []

        def keep(into):
            def callback(msg):
                with lock:
                    into.append((time.time(), msg))
            return callback

        rospy.Subscriber("/sim/step_record", StepRecord, keep(records), queue_size=1000)
        rospy.Subscriber("/sim/episode_summary", EpisodeSummary, keep(summaries), queue_size=100)
        estop = rospy.Publisher("/sim/policy/estop", Bool, queue_size=1, latch=True)

        def actions(start, end=None):
            with lock:
                return [r.action for t, r in records if t > start and (end is None or t < end)]

        def wait_for_acting(what):
            since = time.time()
            wait_for(lambda: any(a != (0.0,) for a in actions(since)), 60, what)

        def assert_zero_after(event, what):
            time.sleep(0.6)
            applied = actions(event + 0.3)
            self.assertTrue(applied and all(a == (0.0,) for a in applied), "%s: %s" % (what, applied[:10]))

        policy = PolicyNode("/sim", self.checkpoint, remaps=["image:=camera/image_raw"], max_image_age=0.5)
        try:
            wait_for_acting("the policy acting")
            estop.publish(Bool(data=True))
            assert_zero_after(time.time(), "e-stopped")
            estop.publish(Bool(data=False))
            wait_for_acting("acting after the e-stop's release")
            enable = rospy.ServiceProxy("/sim/policy/enable", SetBool)
            self.assertTrue(enable(False).success)
            assert_zero_after(time.time(), "disabled")
            self.assertTrue(enable(True).success)
            wait_for_acting("acting after re-enabling")
            # Killed outright: no zero from the policy; the simulator's own timeout stops it.
            killed = time.time()
            policy.process.send_signal(signal.SIGKILL)
            policy.process.wait(timeout=10)
            time.sleep(COMMAND_TIMEOUT + 0.6)
            held = actions(killed + 0.05, killed + COMMAND_TIMEOUT - 0.15)
            after = actions(killed + COMMAND_TIMEOUT + 0.2)
            self.assertTrue(held and all(a != (0.0,) for a in held), "held until the timeout: %s" % held)
            self.assertTrue(after and all(a == (0.0,) for a in after), "zero after the timeout: %s" % after[:10])
            wait_for(lambda: any(t > killed and s.forced_steps > 0 for t, s in summaries), 60,
                     "a summary counting the forced steps")
            output = policy.output()
            self.assertIn("e-stop engaged", output)
            self.assertIn("e-stop released", output)
        finally:
            policy.stop()

    def test_c_compressed_camera_stream_and_a_corrupt_frame(self):
        lock = threading.Lock()
        commands, statuses = [], []

        def on_command(msg):
            with lock:
                commands.append(time.time())

        def on_diagnostics(msg):
            with lock:
                for status in msg.status:
                    if status.name.endswith("policy"):
                        statuses.append({v.key: v.value for v in status.values})

        rospy.Subscriber("/sim/command", Float64MultiArray, on_command, queue_size=1000)
        rospy.Subscriber("/diagnostics", DiagnosticArray, on_diagnostics, queue_size=100)
        corrupt = rospy.Publisher("/sim/camera/image_raw/compressed", CompressedImage, queue_size=1)
        policy = PolicyNode("/sim", self.checkpoint, remaps=["image:=camera/image_raw"], transport="compressed",
                            diagnostic_period=0.2)
        try:
            wait_for(lambda: any(s.get("transport") == "compressed" and s.get("observation age (s)") not in
                                 (None, "-1") for s in statuses), 120, "the policy acting on compressed frames")
            with lock:
                # (the updater's first "starting up" status has no values: only full statuses count)
                full = [s for s in statuses if "observations rejected" in s]
                self.assertTrue(full and all(s["observations rejected"] == "0" for s in full), full[-3:])
            bad = CompressedImage(format="rgb8; png compressed rgb8", data=b"\x89PNG\r\n\x1a\n" + b"\x00" * 64)
            bad.header.stamp = rospy.Time.now()
            wait_for(lambda: corrupt.get_num_connections() > 0, 10, "the policy subscribed to the compressed topic")
            corrupt.publish(bad)
            wait_for(lambda: any(s.get("observations rejected") == "1" for s in statuses), 30, "the corrupt frame counted")
            with lock:
                named = [s.get("last rejection", "") for s in statuses if s.get("observations rejected") == "1"]
            self.assertIn("corrupt compressed image", named[-1])
            since = time.time()
            wait_for(lambda: sum(1 for t in commands if t > since) > 10, 30, "acting on the next good frames")
            self.assertIsNone(policy.process.poll(), policy.output())
        finally:
            policy.stop()

    def test_d_a_deploy_session_is_recorded(self):
        out = tempfile.mkdtemp(prefix="rltsc_deploy_bags_")
        recorder = subprocess.Popen(["rosrun", "rltsc_tools", "rltsc_recorder", "__name:=deploy_recorder",
                                     "_mode:=deploy", "_camera:=/sim/camera/image_raw", "_command:=/sim/command",
                                     "_output_dir:=" + out, "_prefix:=deploy"],
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        policy = PolicyNode("/sim", self.checkpoint, remaps=["image:=camera/image_raw"], transport="compressed")
        try:
            wait_for(lambda: rospy.get_param("/deploy_recorder/connected", False), 60, "the recorder connected")
            time.sleep(3.0)
        finally:
            policy.stop()
            subprocess.run(["rosnode", "kill", "/deploy_recorder"], stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL, timeout=30)
            recorder.wait(timeout=30)
        bags = glob.glob(out + "/deploy_*.bag")
        self.assertEqual(len(bags), 1, os.listdir(out))
        counts = {}
        with rosbag.Bag(bags[0]) as bag:
            for topic, _, _ in bag.read_messages():
                counts[topic] = counts.get(topic, 0) + 1
        # the compressed camera the policy used (the raw one has no subscriber but the recorder, so both)
        self.assertGreater(counts.get("/sim/camera/image_raw/compressed", 0), 20, counts)
        self.assertGreater(counts.get("/sim/command", 0), 20, counts)
        self.assertGreater(counts.get("/diagnostics", 0), 0, counts)
        self.assertGreater(counts.get("/tf_static", 0), 0, counts)


if __name__ == "__main__":
    rostest.rosrun("rltsc_agent", "deploy_free_run", DeployFreeRunTest)
