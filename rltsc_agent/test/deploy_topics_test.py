#!/usr/bin/python3
"""rltsc_policy_node fed by the test: same frames, same actions as lockstep
(b); staleness and ~enable (c); encodings and bad images (d)."""

import glob
import os
import subprocess
import threading
import time
import unittest

import numpy as np
import rosbag
import rospkg
import rospy
import rostest
from deploy_helpers import PolicyNode, make_checkpoint, wait_for
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Log
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool

import rostest_helpers_path  # noqa: F401  (rltsc_tools' helpers on sys.path)
from rostest_helpers import stop_recorder, wait_for_recorder


class Commands:
    """The commands a policy node publishes, with their arrival times."""

    def __init__(self, topic):
        self.lock = threading.Lock()
        self.items = []
        self.sub = rospy.Subscriber(topic, Float64MultiArray, self.on_command, queue_size=1000,
                                    tcp_nodelay=True)

    def on_command(self, msg):
        with self.lock:
            self.items.append((time.time(), tuple(msg.data)))

    def count(self):
        with self.lock:
            return len(self.items)

    def since(self, t):
        with self.lock:
            return [(s, a) for s, a in self.items if s >= t]


def image(width, height, encoding, channels, seed):
    rng = np.random.default_rng(seed)
    msg = Image(width=width, height=height, encoding=encoding, step=width * channels)
    msg.data = rng.integers(0, 256, size=width * height * channels, dtype=np.uint8).tobytes()
    msg.header.stamp = rospy.Time.now()
    return msg


class DeployTopicsTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("deploy_topics_test")
        cls.checkpoint = make_checkpoint()
        cls.out = rospy.get_param("~output_dir")

    def publish_and_wait(self, pub, commands, msg, timeout=10.0):
        before = commands.count()
        pub.publish(msg)
        wait_for(lambda: commands.count() > before, timeout, "a command for the frame")
        return commands.since(0)[before][1]

    def connect(self, ns, commands):
        pub = rospy.Publisher(ns + "/image", Image, queue_size=100)
        wait_for(lambda: pub.get_num_connections() > 0 and commands.sub.get_num_connections() > 0, 60,
                 "the policy node in " + ns)
        time.sleep(0.5)
        return pub

    def test_b_recorded_lockstep_frames_give_the_lockstep_actions(self):
        wait_for_recorder("/recorder")
        act = subprocess.run(["rosrun", "rltsc_agent", "rltsc_agent_node", "__name:=lockstep_agent", "_run_mode:=act",
                              "_checkpoint:=" + self.checkpoint, "_episodes:=1", "_simulators:=sim_0", "_threads:=1"],
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=300)
        self.assertEqual(act.returncode, 0, act.stdout)
        time.sleep(2.0)
        stop_recorder("/recorder", self.out)
        frames, records, starts = {}, [], []
        with rosbag.Bag(sorted(glob.glob(self.out + "/lockstep_*.bag"))[0]) as bag:
            for topic, msg, _ in bag.read_messages():
                if topic == "/sim_0/camera/image_raw":
                    frames[msg.header.stamp] = msg
                elif topic == "/sim_0/step_record":
                    records.append(msg)
                elif topic == "/sim_0/episode_start":
                    starts.append(msg)
        start = starts[-1]  # the act run's episode
        steps = [r for r in records if r.episode_id == start.episode_id]
        self.assertEqual(len(steps), 125)
        episode_frames = [frames[start.header.stamp]] + [frames[r.header.stamp] for r in steps[:-1]]
        commands = Commands("/deploy_b/command")
        policy = PolicyNode("/deploy_b", self.checkpoint, trigger="frame", threads=1)
        try:
            pub = self.connect("/deploy_b", commands)
            for k, (frame, record) in enumerate(zip(episode_frames, steps)):
                frame.header.stamp = rospy.Time.now()  # fresh: only the age check reads it
                action = self.publish_and_wait(pub, commands, frame)
                np.testing.assert_allclose(action, record.action, rtol=0, atol=1e-6, err_msg="step %d" % k)
        finally:
            policy.stop()

    def test_c_stale_images_give_the_safe_action_and_acting_resumes(self):
        commands = Commands("/deploy_c/command")
        # 20 Hz timer, stale after 0.3 s: the zero action within 0.35 s (+ delivery)
        stamped = []
        rospy.Subscriber("/deploy_c/command_stamped", JointState, lambda msg: stamped.append(msg), queue_size=1000)
        policy = PolicyNode("/deploy_c", self.checkpoint, rate=20, max_image_age=0.3, stale_action="zero", threads=1,
                            stamped_command="command_stamped")
        try:
            pub = self.connect("/deploy_c", commands)
            self.assertTrue(all(a == (0.0,) for _, a in commands.since(0)))  # waiting: zeros
            for k in range(30):
                pub.publish(image(84, 84, "rgb8", 3, k))
                time.sleep(0.05)
            stopped = time.time()
            acting = commands.since(stopped - 0.5)
            self.assertTrue(acting and all(a != (0.0,) for _, a in acting), acting)
            wait_for(lambda: any(a == (0.0,) for _, a in commands.since(stopped)), 2.0, "the zero action")
            first_zero = next(t for t, a in commands.since(stopped) if a == (0.0,))
            self.assertLess(first_zero - stopped, 0.3 + 0.05 + 0.15)
            time.sleep(0.5)
            self.assertTrue(all(a == (0.0,) for _, a in commands.since(first_zero)))
            for k in range(10):
                pub.publish(image(84, 84, "rgb8", 3, 100 + k))
                time.sleep(0.05)
            resumed = commands.since(time.time() - 0.2)
            self.assertTrue(resumed and all(a != (0.0,) for _, a in resumed), resumed)
            # ~enable false: one zero command ("stop"), then no commands at all; true: acting again
            enable = rospy.ServiceProxy("/deploy_c/policy/enable", SetBool)
            enable.wait_for_service(10)
            disabling = time.time()
            self.assertTrue(enable(False).success)
            time.sleep(0.2)
            last = commands.since(disabling)
            self.assertTrue(last and last[-1][1] == (0.0,), last)
            off = time.time()
            for k in range(6):
                pub.publish(image(84, 84, "rgb8", 3, 200 + k))
                time.sleep(0.05)
            self.assertEqual(commands.since(off), [])
            enable(True)
            wait_for(lambda: len(commands.since(off)) > 0, 2.0, "commands after re-enabling")
            # Stopped while acting (SIGTERM, as roslaunch's end or a kill sends): its last command is "stop".
            for k in range(6):
                pub.publish(image(84, 84, "rgb8", 3, 300 + k))
                time.sleep(0.05)
            self.assertNotEqual(commands.since(time.time() - 0.2)[-1][1], (0.0,))
            stopping = time.time()
            self.assertEqual(policy.stop(), 0, policy.output())
            time.sleep(0.3)
            last = commands.since(stopping)
            self.assertTrue(last and last[-1][1] == (0.0,), last)
            # The stamped copy: one per command, the actuator's name, the same values, stamps in order.
            values = [tuple(m.effort) for m in stamped]
            self.assertEqual(values[-len(last):], [a for _, a in last])
            self.assertGreater(len(stamped), 40)
            self.assertTrue(all(list(m.name) == ["slide"] for m in stamped), stamped[0].name)
            stamps = [m.header.stamp.to_sec() for m in stamped]
            self.assertEqual(stamps, sorted(stamps))
            self.assertLess(abs(stamps[-1] - stopping), 2.0)
        finally:
            policy.stop()

    def test_c2_rosnode_kill_sends_the_zero_command_too(self):
        commands = Commands("/deploy_k/command")
        policy = PolicyNode("/deploy_k", self.checkpoint, rate=20, threads=1)
        try:
            pub = self.connect("/deploy_k", commands)
            for k in range(20):
                pub.publish(image(84, 84, "rgb8", 3, 400 + k))
                time.sleep(0.05)
            self.assertNotEqual(commands.since(time.time() - 0.2)[-1][1], (0.0,))
            killing = time.time()
            killed = subprocess.run(["rosnode", "kill", "/deploy_k/policy"], stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, text=True, timeout=30)
            self.assertEqual(killed.returncode, 0, killed.stdout)
            self.assertEqual(policy.process.wait(timeout=20), 0, policy.output())
            time.sleep(0.3)
            last = commands.since(killing)
            self.assertTrue(last and last[-1][1] == (0.0,), last)
            self.assertIn("sent the zero command", policy.output())
        finally:
            policy.stop()

    def test_d_encodings_odd_sizes_and_bad_images(self):
        commands = Commands("/deploy_d/command")
        errors = []
        rospy.Subscriber("/rosout", Log, lambda m: errors.append(m.msg) if m.name == "/deploy_d/policy" and
                         m.level >= Log.ERROR else None, queue_size=100)
        diagnostics = []
        rospy.Subscriber("/diagnostics", DiagnosticArray, lambda m: diagnostics.extend(
            s for s in m.status if s.name.startswith("deploy_d/policy")), queue_size=100)
        # a long max age: the last good frame stays fresh across the throttle wait
        policy = PolicyNode("/deploy_d", self.checkpoint, trigger="frame", threads=1, diagnostic_period=0.2,
                            max_image_age=10.0)
        try:
            pub = self.connect("/deploy_d", commands)
            good = {}
            for encoding, channels, w, h in [("bgr8", 3, 84, 84), ("mono8", 1, 84, 84), ("rgba8", 4, 101, 77),
                                             ("bgra8", 4, 640, 480), ("rgb8", 3, 31, 45)]:
                good[encoding] = self.publish_and_wait(pub, commands, image(w, h, encoding, channels, w))
                self.assertTrue(all(np.isfinite(good[encoding])) and abs(good[encoding][0]) <= 1.0)
            # bad images: an error naming them, and an action on the last good stack
            empty = Image(encoding="rgb8")
            empty.header.stamp = rospy.Time.now()
            self.publish_and_wait(pub, commands, empty)
            wait_for(lambda: any("empty image" in e for e in errors), 5, "the error for the empty image")
            time.sleep(1.1)  # the error is throttled to one a second
            weird = image(84, 84, "weird_encoding", 3, 9)
            action = self.publish_and_wait(pub, commands, weird)
            self.assertNotEqual(action, (0.0,))
            wait_for(lambda: any("weird_encoding" in e for e in errors), 5, "the error naming the encoding")
            wait_for(lambda: any(dict((v.key, v.value) for v in s.values).get("observations rejected") == "2"
                                 for s in diagnostics), 5, "diagnostics counting the 2 rejections")
            self.assertIsNone(policy.process.poll(), policy.output())  # still running
        finally:
            policy.stop()

    def test_e_eval_launch_on_sim_time_ends_by_itself(self):
        # The simulator publishes /clock and the session runs on sim time;
        # the clock stops with the last episode and the agent still exits.
        launch = os.path.join(rospkg.RosPack().get_path("rltsc_agent"), "..", "launch", "eval.launch")
        run = subprocess.run(["roslaunch", launch, "checkpoint:=" + self.checkpoint, "episodes:=1", "sim_time:=true"],
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=300)
        self.assertEqual(run.returncode, 0, run.stdout[-3000:])
        self.assertIn("evaluation of", run.stdout)
        self.assertTrue(rospy.get_param("/use_sim_time"))


if __name__ == "__main__":
    rostest.rosrun("rltsc_agent", "deploy_topics", DeployTopicsTest)
