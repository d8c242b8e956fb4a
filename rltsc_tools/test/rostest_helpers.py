"""Helpers shared by rltsc_tools' rostest scripts (imported from their folder)."""

import time

import rospy


def wait_for(predicate, timeout, what):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if predicate():
            return
        time.sleep(0.2)
    raise AssertionError("timed out after %d s waiting for %s" % (timeout, what))


def wait_for_recorder(recorder):
    """Until the recorder is linked to every publisher it records (its ~connected)."""
    wait_for(lambda: rospy.get_param(recorder + "/connected", False), 60, "%s to connect" % recorder)
