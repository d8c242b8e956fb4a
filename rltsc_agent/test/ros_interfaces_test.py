#!/usr/bin/python3
"""The suite through rosservice, rostopic, rosmsg and rosparam (the real
programs), diagnostics and /tf_static, during a tiny training session."""

import os
import subprocess
import threading
import time
import unittest

import rospy
import rostest
from diagnostic_msgs.msg import DiagnosticArray
from tf2_msgs.msg import TFMessage

MESSAGES = ["EnvironmentSpec", "EpisodeStart", "EpisodeStartV1", "EpisodeSummary", "EvaluationResult", "StepRecord",
            "StepRecordV1",
            "TrainingProgress"]
SERVICES = ["GetSpec", "GetState", "LoadTask", "Reset", "SetState", "Step"]


def tool(*args, timeout=60):
    run = subprocess.run(list(args), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=timeout)
    return run.returncode, run.stdout


class RosInterfacesTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        rospy.init_node("ros_interfaces_test")
        cls.lock = threading.Lock()
        cls.statuses = {}
        rospy.Subscriber("/diagnostics", DiagnosticArray, cls.on_diagnostics, queue_size=100)

    @classmethod
    def on_diagnostics(cls, msg):
        with cls.lock:
            for status in msg.status:
                cls.statuses[status.name] = dict((v.key, v.value) for v in status.values)

    def ok(self, *args, timeout=60):
        code, out = tool(*args, timeout=timeout)
        self.assertEqual(code, 0, "%s:\n%s" % (" ".join(args), out))
        return out

    def test_1_agent_topics(self):
        # while the session trains
        out = self.ok("rostopic", "echo", "-n", "1", "/agent/progress", timeout=180)
        self.assertIn("mode: \"rltsc\"", out)
        self.assertIn("env_steps_total: 16000", out)
        out = self.ok("rostopic", "echo", "-n", "1", "/agent/evaluation", timeout=180)
        self.assertIn("task: \"cartpole_swingup\"", out)

    def test_2_simulator_topics(self):
        for topic, expect in [("/sim_0/camera/image_raw", "encoding: \"rgb8\""),
                              ("/sim_0/camera/camera_info", "distortion_model: \"plumb_bob\""),
                              ("/tf", "cart\""),
                              ("/tf_static", "base_link\""),
                              ("/sim_0/joint_states", "slider"),
                              ("/clock", "clock:"),
                              ("/sim_0/step_record", "step_index:")]:
            # --noarr keeps the image's pixels out of the output (and any array)
            noarr = ["--noarr"] if topic.endswith("image_raw") else []
            out = self.ok("rostopic", "echo", *noarr, "-n", "1", topic, timeout=120)
            self.assertIn(expect, out, topic)
        # fixed transforms only on /tf_static, moving ones only on /tf
        static = self.ok("rostopic", "echo", "-n", "1", "/tf_static")
        self.assertIn("fixed_camera_optical_frame", static)
        moving = self.ok("rostopic", "echo", "-n", "1", "/tf")
        self.assertNotIn("optical_frame", moving)
        hz = subprocess.Popen(["rostopic", "hz", "-w", "20", "/sim_0/camera/image_raw"], stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True)
        time.sleep(6.0)
        hz.terminate()
        out = hz.communicate(timeout=20)[0]
        self.assertIn("average rate:", out)

    def test_3_services(self):
        out = self.ok("rosservice", "call", "/sim_cli/reset", "seed: 3")
        self.assertIn("success: True", out)
        out = self.ok("rosservice", "call", "/sim_cli/step", "{action: [0.5], steps: 2}")
        self.assertIn("steps_taken: 2", out)
        self.assertIn("step_index: 2", out)
        out = self.ok("rosservice", "call", "/sim_cli/get_spec")
        self.assertRegex(out, r"actuator_names: \s*- slide")
        self.assertIn("action_low: [-1.0]", out)
        out = self.ok("rosservice", "call", "/sim_cli/get_state")
        self.assertIn("step_index: 2", out)
        out = self.ok("rosservice", "call", "/sim_cli/set_state", "state: [1, 2, 3]")
        self.assertIn("success: False", out)
        self.assertIn("RLTSCENV", out)
        out = self.ok("rosservice", "call", "/sim_cli/pause", "data: true")
        self.assertIn("lockstep mode", out)
        out = self.ok("rosservice", "call", "/sim_cli/load_task", "{task: finger_spin, mjcf_path: '', action_repeat: 0}")
        self.assertIn("task: \"finger_spin\"", out)
        # A new listener gets only finger's fixed frames from sim_cli, none of cartpole's left behind.
        latched = []
        sub = rospy.Subscriber("/tf_static", TFMessage, latched.append)
        deadline = time.time() + 10
        while time.time() < deadline and len(latched) < 3:  # one latched message per simulator
            time.sleep(0.1)
        sub.unregister()
        frames = [t.child_frame_id for msg in latched for t in msg.transforms]
        cartpole = {f for f in frames if "/" not in f}  # sim_0's, unprefixed
        finger = {f[len("sim_cli/"):] for f in frames if f.startswith("sim_cli/")}
        self.assertTrue(cartpole and finger, frames)
        self.assertFalse(cartpole <= finger, "cartpole's fixed frames still latched by sim_cli: %s" % sorted(finger))

    def test_4_every_message_and_service_type_loads(self):
        for name in MESSAGES:
            out = self.ok("rosmsg", "show", "rltsc_msgs/" + name)
            self.assertTrue(out.strip(), name)
        self.assertIn("uint8 LAST=2", self.ok("rosmsg", "show", "rltsc_msgs/StepRecord"))
        for name in SERVICES:
            self.assertIn("---", self.ok("rossrv", "show", "rltsc_msgs/" + name))

    def test_5_settings_from_rosparam_yaml_and_the_resolved_config(self):
        deadline = time.time() + 60
        while not rospy.has_param("/agent/resolved_config/batch_size") and time.time() < deadline:
            time.sleep(0.2)
        self.assertEqual(rospy.get_param("/agent/resolved_config/batch_size"), 16)
        self.assertIs(rospy.get_param("/agent/resolved_config/tsc/teacher_grad"), False)
        self.assertEqual(rospy.get_param("/agent/resolved_config/aug/pad"), 6)
        self.assertEqual(rospy.get_param("/agent/resolved_config/task"), "cartpole_swingup")
        self.assertEqual(rospy.get_param("/agent/resolved_config/action_repeat"), 8)  # resolved from the task
        self.assertEqual(rospy.get_param("/agent/resolved_config/critic_lr"), 0.001)
        out = self.ok("rosparam", "get", "/agent/resolved_config/tsc/teacher_grad")
        self.assertIn("false", out)
        deadline = time.time() + 120
        config = rospy.get_param("~output_dir") + "/config.yaml"
        while not os.path.exists(config) and time.time() < deadline:
            time.sleep(0.5)
        with open(config) as f:
            text = f.read()
        self.assertIn("tsc.teacher_grad: false", text)
        self.assertIn("aug.pad: 6", text)

    def test_6_diagnostics(self):
        def status(name, key):
            with self.lock:
                return self.statuses.get(name, {}).get(key)
        deadline = time.time() + 120
        while time.time() < deadline and not (status("agent: training", "replay transitions") not in (None, "0")
                                              and status("sim_0/sim: simulator", "render backend")):
            time.sleep(0.2)
        self.assertEqual(status("sim_0/sim: simulator", "render backend"), "osmesa")
        self.assertEqual(status("sim_0/sim: simulator", "task"), "cartpole_swingup")
        self.assertEqual(status("agent: training", "simulator sim_0"), "reachable")
        self.assertEqual(status("agent: training", "simulator sim_eval"), "reachable")
        self.assertGreater(float(status("agent: training", "replay fill")), 0.0)
        self.assertLessEqual(float(status("agent: training", "replay fill")), 1.0)


if __name__ == "__main__":
    rostest.rosrun("rltsc_agent", "ros_interfaces", RosInterfacesTest)
