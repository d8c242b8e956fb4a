#!/usr/bin/python3
"""Records two episodes from a running simulator, reads the bag back
(message counts, episode markers, metadata) and re-simulates it; bad bags
are refused with a non-zero exit and a message naming the problem."""

import glob
import os
import re
import shutil
import subprocess
import time
import unittest

import rosbag
import rospy
import rostest
from rostest_helpers import resim, stop_recorder, wait_for_recorder
from rltsc_msgs.msg import StepRecord
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String


class RecordTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = rospy.get_param("~output_dir")
        wait_for_recorder("/recorder")
        policy = subprocess.run(["rosrun", "rltsc_sim", "rltsc_scripted_policy", "__name:=policy",
                                 "_sim:=/sim_0", "_episodes:=2", "_seed:=5"],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=300)
        assert policy.returncode == 0, policy.stdout
        time.sleep(2.0)  # the last messages reach the recorder
        stop_recorder("/recorder", cls.out)  # a clean stop closes the bag with its index
        cls.bag_path = sorted(glob.glob(cls.out + "/test_*.bag"))[0]

    def test_bag_holds_both_episodes_with_markers_and_metadata(self):
        counts = {}
        starts, records, image_stamps, tf_stamps = [], [], set(), set()
        with rosbag.Bag(self.bag_path) as bag:
            self.assertEqual(bag.get_compression_info().compression, "lz4")
            for topic, msg, _ in bag.read_messages():
                counts[topic] = counts.get(topic, 0) + 1
                if topic == "/sim_0/episode_start":
                    starts.append(msg)
                elif topic == "/sim_0/step_record":
                    records.append(msg)
                elif topic == "/sim_0/camera/image_raw":
                    image_stamps.add(msg.header.stamp)
                elif topic == "/tf":
                    tf_stamps.add(msg.transforms[0].header.stamp)
        self.assertEqual(len(starts), 2)
        self.assertEqual([s.seed for s in starts], [5, -1])
        for start in starts:
            self.assertEqual(start.task, "cartpole_swingup")
            self.assertEqual(start.action_repeat, 8)
            self.assertEqual((start.image_width, start.image_height), (84, 84))
            self.assertGreater(len(start.initial_state), 1000)
        # cartpole: 1000 control steps / action repeat 8 = 125 agent steps per episode.
        self.assertEqual(len(records), 250)
        self.assertEqual([r.step_type for r in records].count(2), 2)  # the end markers
        for episode in (starts[0].episode_id, starts[1].episode_id):
            steps = [r.step_index for r in records if r.episode_id == episode]
            self.assertEqual(steps, list(range(1, 126)))
        # A frame, camera_info, joint state and tf for every reset and step (the simulator's
        # own start-up reset may add one more before the first episode).
        stamps = {m.header.stamp for m in starts + records}
        self.assertEqual(len(stamps), 252)
        self.assertTrue(stamps <= image_stamps)
        self.assertTrue(stamps <= tf_stamps)
        for topic in ("/sim_0/camera/image_raw", "/sim_0/camera/camera_info", "/sim_0/joint_states", "/tf"):
            self.assertIn(counts[topic], (252, 253), topic)

    def test_fixed_frames_and_the_simulators_run_id_are_recorded(self):
        with rosbag.Bag(self.bag_path) as bag:
            static = [msg for _, msg, _ in bag.read_messages(topics=["/tf_static"])]
            runs = {msg.run_id for _, msg, _ in bag.read_messages(topics=["/sim_0/episode_start",
                                                                          "/sim_0/step_record"])}
        self.assertTrue(static, "no /tf_static in the bag")
        self.assertIn("base_link", {t.child_frame_id for msg in static for t in msg.transforms})
        self.assertEqual(len(runs), 1, runs)  # one simulator incarnation
        self.assertTrue(next(iter(runs)), "an empty run id")
        result = resim(self.bag_path)
        self.assertIn("(run %s)]" % next(iter(runs)), result.stdout)

    def test_a_bag_written_before_run_ids_still_reads(self):
        old = os.path.join(os.path.dirname(os.path.realpath(__file__)), "fixtures", "bags", "before_run_ids.bag")
        result = resim(old)
        self.assertEqual(result.returncode, 0, result.stdout)
        self.assertIn(" 0 differ", result.stdout)
        self.assertNotIn("(run ", result.stdout)  # no run id in it: keyed by simulator and episode id alone

    def test_rosbag_info_reads_it(self):
        info = subprocess.run(["rosbag", "info", self.bag_path], stdout=subprocess.PIPE,
                              stderr=subprocess.STDOUT, text=True)
        self.assertEqual(info.returncode, 0, info.stdout)
        self.assertIn("rltsc_msgs/StepRecord", info.stdout)
        self.assertIn("lz4", info.stdout)

    def test_bag_time_is_sim_time_and_play_clock_follows_the_stamps(self):
        with rosbag.Bag(self.bag_path) as bag:
            for topic, msg, t in bag.read_messages():
                stamp = msg.transforms[0].header.stamp if topic in ("/tf", "/tf_static") else msg.header.stamp
                self.assertEqual(t, max(stamp, rospy.Time(0, 1)), topic)
        clock, seen = [], []
        rospy.Subscriber("/clock", Clock, lambda m: clock.append(m.clock), queue_size=1000)
        rospy.Subscriber("/replayed/sim_0/step_record", StepRecord,
                         lambda m: seen.append((m.header.stamp, clock[-1] if clock else None)), queue_size=1000)
        time.sleep(1.0)
        play = subprocess.run(["rosbag", "play", "--clock", "-r", "2", "--prefix", "/replayed", "-d", "1",
                               self.bag_path], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                              timeout=300)
        self.assertEqual(play.returncode, 0, play.stdout)
        time.sleep(1.0)
        self.assertGreater(len(seen), 200)
        # /clock had reached each record's stamp, give or take a clock tick and
        # the two topics' delivery (separate threads, a loaded machine): the
        # median within 50 ms, none off by a second (wall-time bag times would
        # be ~1.8e9 s off).
        offsets = sorted(abs((now - stamp).to_sec()) for stamp, now in seen if now is not None)
        self.assertEqual(len(offsets), len(seen))
        self.assertLess(offsets[len(offsets) // 2], 0.05)
        self.assertLess(offsets[-1], 1.0)

    def test_resimulation_matches_exactly(self):
        result = resim(self.bag_path)
        self.assertEqual(result.returncode, 0, result.stdout)
        self.assertIn("2 episodes, 250 steps re-simulated, 0 differ", result.stdout)
        self.assertNotIn("DIFFERS", result.stdout)
        # Every frame compared: the start's and each of the 125 steps', per episode.
        self.assertEqual(len(re.findall(r"cartpole_swingup +125 +126 ", result.stdout)), 2, result.stdout)

    def copy_without_frames(self, name, drop):
        """The bag again, without the camera frames drop(stamp) picks."""
        path = self.out + "/" + name
        step_30 = None
        with rosbag.Bag(self.bag_path) as bag:
            for topic, msg, _ in bag.read_messages(topics=["/sim_0/step_record"]):
                if msg.episode_id == 1 and msg.step_index == 30:
                    step_30 = msg.header.stamp
        with rosbag.Bag(self.bag_path) as bag, rosbag.Bag(path, "w") as out:
            for topic, msg, t in bag.read_messages():
                if topic != "/sim_0/camera/image_raw" or not drop(msg.header.stamp, step_30):
                    out.write(topic, msg, t)
        return path

    def test_a_missing_frame_is_reported_at_its_step(self):
        result = resim(self.copy_without_frames("no_frame_30.bag", lambda stamp, step_30: stamp == step_30))
        self.assertEqual(result.returncode, 2, result.stdout)
        self.assertIn("DIFFERS at step 30: camera frame missing from the recording", result.stdout)

    def test_a_recording_without_images_stays_valid(self):
        result = resim(self.copy_without_frames("no_images.bag", lambda stamp, step_30: True))
        self.assertEqual(result.returncode, 0, result.stdout)
        self.assertEqual(len(re.findall(r"cartpole_swingup +125 +0 ", result.stdout)), 2, result.stdout)

    def test_a_changed_reward_is_reported_at_its_step(self):
        changed = self.out + "/changed.bag"
        with rosbag.Bag(self.bag_path) as bag, rosbag.Bag(changed, "w") as out:
            for topic, msg, t in bag.read_messages():
                if topic == "/sim_0/step_record" and msg.step_index == 40 and msg.episode_id == 1:
                    msg.reward += 0.01
                out.write(topic, msg, t)
        result = resim(changed)
        self.assertEqual(result.returncode, 2, result.stdout)
        self.assertIn("DIFFERS at step 40: reward", result.stdout)

    def test_a_state_of_another_format_version_is_refused_by_name(self):
        other = self.out + "/other_version.bag"
        with rosbag.Bag(self.bag_path) as bag, rosbag.Bag(other, "w") as out:
            for topic, msg, t in bag.read_messages():
                if topic == "/sim_0/episode_start":
                    self.assertEqual(bytes(msg.initial_state[:8]), b"RLTSCENV")
                    blob = bytearray(msg.initial_state)
                    blob[8] = 9  # format version 9
                    msg.initial_state = bytes(blob)
                out.write(topic, msg, t)
        result = resim(other)
        self.assertNotEqual(result.returncode, 0, result.stdout)
        self.assertIn("format version 9", result.stdout)

    def test_bag_of_a_killed_recorder_is_reindexed_and_resimulated(self):
        out = self.out + "/crash"
        recorder = subprocess.Popen(["rosrun", "rltsc_tools", "rltsc_recorder", "__name:=crashing",
                                     "_sim:=sim_0", "_output_dir:=" + out])
        wait_for_recorder("/crashing")
        policy = subprocess.run(["rosrun", "rltsc_sim", "rltsc_scripted_policy", "__name:=policy2",
                                 "_sim:=/sim_0", "_episodes:=1", "_seed:=9"],
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=300)
        self.assertEqual(policy.returncode, 0, policy.stdout)
        time.sleep(2.0)
        subprocess.run(["pkill", "-KILL", "-f", "__name:=crashing"])  # no chance to write the index
        recorder.wait(timeout=30)
        active = glob.glob(out + "/*.bag.active")
        self.assertEqual(len(active), 1, os.listdir(out))
        self.assertEqual(resim(active[0]).returncode, 1)  # unindexed: refused, with the advice
        self.assertIn("rosbag reindex", resim(active[0]).stdout)
        reindex = subprocess.run(["rosbag", "reindex", active[0]], stdout=subprocess.PIPE,
                                 stderr=subprocess.STDOUT, text=True, timeout=120)
        self.assertEqual(reindex.returncode, 0, reindex.stdout)
        # Readable up to the last chunk written before the kill (chunks of 256 kB: a few
        # dozen steps at most are lost), and what is there re-simulates exactly.
        result = resim(active[0])
        self.assertEqual(result.returncode, 0, result.stdout)
        steps = int(re.search(r"1 episodes, (\d+) steps re-simulated, 0 differ", result.stdout).group(1))
        self.assertGreaterEqual(steps, 80, result.stdout)

    def test_bad_bags_are_refused(self):
        missing = resim(self.out + "/no_such.bag")
        self.assertEqual(missing.returncode, 1)
        self.assertIn("cannot read bag '%s/no_such.bag'" % self.out, missing.stdout)
        truncated = self.out + "/truncated.bag"
        with open(self.bag_path, "rb") as f, open(truncated, "wb") as g:
            g.write(f.read(3000))
        cut = resim(truncated)
        self.assertEqual(cut.returncode, 1, cut.stdout)
        self.assertIn(truncated, cut.stdout)
        other = self.out + "/other.bag"
        with rosbag.Bag(other, "w") as bag:
            bag.write("/chatter", String(data="hello"), rospy.Time(1))
        schema = resim(other)
        self.assertEqual(schema.returncode, 1)
        self.assertIn("holds no episodes", schema.stdout)
        # fuzz_bag's finding: a connection record whose header field runs past its header made
        # rosbag_storage read beyond its buffer; refused by name before rosbag opens it.
        overrun = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "fuzz", "regressions",
                               "fuzz_bag", "connection_header_field_overrun")
        damaged = resim(overrun)
        self.assertEqual(damaged.returncode, 1, damaged.stdout)
        # (It is damaged twice: now the connection header at byte 14426 is named first.)
        self.assertRegex(damaged.stdout, r"is damaged at byte \d+: a (connection )?header (field )?of \d+ bytes "
                                         r"runs past")
        # Its second finding: a field of a connection record's data (a connection header of
        # its own, which rosbag parses the same way) running past that data.
        overrun = os.path.join(os.path.dirname(overrun), "connection_data_field_overrun")
        damaged = resim(overrun)
        self.assertEqual(damaged.returncode, 1, damaged.stdout)
        self.assertIn("is damaged at byte 11482: a connection header field of 65536 bytes runs past its "
                      "1348-byte connection header", damaged.stdout)


if __name__ == "__main__":
    rospy.init_node("record_test")
    rostest.rosrun("rltsc_tools", "record_and_resimulate", RecordTest)
