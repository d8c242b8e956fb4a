"""Puts rltsc_tools' test helpers (rostest_helpers.py) on sys.path."""

import os
import sys

import rospkg

sys.path.insert(0, os.path.join(rospkg.RosPack().get_path("rltsc_tools"), "test"))
