"""Helpers shared by rltsc_tools' rostest scripts (imported from their folder)."""

import glob
import subprocess
import time

import rosnode
import rospy


def wait_for(predicate, timeout, what, poll=0.2):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if predicate():
            return
        time.sleep(poll)
    raise AssertionError("timed out after %.1f s waiting for %s" % (timeout, what))


def wait_for_recorder(recorder):
    """Until the recorder is linked to every publisher it records (its ~connected)."""
    wait_for(lambda: rospy.get_param(recorder + "/connected", False), 60, "%s to connect" % recorder)


def stop_recorder(recorder, bag_dir):
    """Stops the recorder cleanly and waits until it has closed its bags: the
    node leaves the master before it has renamed its .bag.active files."""
    rosnode.kill_nodes([recorder])
    wait_for(lambda: recorder not in rosnode.get_node_names(), 30, "%s to exit" % recorder)
    wait_for(lambda: glob.glob(bag_dir + "/*.bag") and not glob.glob(bag_dir + "/*.active"), 30,
             "the bags in %s to be closed" % bag_dir)


def record_scripted_episodes(out, prefix, episodes, seed=3, sim="/sim_0", recorder="/recorder"):
    """Drives `episodes` episodes of rltsc_scripted_policy on `sim` while the
    recorder records them into `out`, stops the recorder, and returns the
    first bag named PREFIX_*.bag."""
    wait_for_recorder(recorder)
    policy = subprocess.run(["rosrun", "rltsc_sim", "rltsc_scripted_policy", "__name:=policy",
                             "_sim:=" + sim, "_episodes:=%d" % episodes, "_seed:=%d" % seed],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=300)
    assert policy.returncode == 0, policy.stdout
    time.sleep(2.0)  # the last messages reach the recorder
    stop_recorder(recorder, out)
    return sorted(glob.glob(out + "/" + prefix + "_*.bag"))[0]


def resim(*args):
    """rltsc_resim ARGS, its output (stdout and stderr) and exit status."""
    return subprocess.run(["rosrun", "rltsc_tools", "rltsc_resim"] + list(args), stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, timeout=300)
