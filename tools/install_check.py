#!/usr/bin/python3
"""The install space, used the way a ROS user uses it: `make install` of the
catkin build into a temporary prefix, then, in an environment with nothing
but that prefix's setup.bash sourced and from a folder outside the source
tree: `roslaunch rltsc_agent sim.launch` plus one `rosservice call` of its
Step, and `roslaunch rltsc_agent train.launch` with a tiny step count (one episode, 75 updates), which
must end by itself with its logs and checkpoint written; then a downstream CMake package built against
the prefix links the learner core by target name and through ${catkin_LIBRARIES}.

    tools/install_check.py [--keep] [--junit FILE]

Checks on the way: every rltsc package resolves (rospack) inside the
prefix, none of the source tree's build folders is on any search path, the
models and configs the binaries read are the installed ones. Exit status 0
when all hold. Needs the workspace built (./rltsc.sh build)."""

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from xml.sax.saxutils import quoteattr

ROOT = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))
BUILD = os.path.join(ROOT, "build", "catkin")
PACKAGES = ("rltsc_msgs", "rltsc_sim", "rltsc_agent", "rltsc_tools")
MASTER_PORT = 11711  # a port of its own: another session's master may be on 11311


class CheckFailed(Exception):
    pass


def clean_env(prefix, home):
    """Nothing of the devel space: a login-like environment, then only the prefix's setup.bash."""
    return {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root"), "ROS_HOME": home,
            "ROS_MASTER_URI": "http://localhost:%d" % MASTER_PORT, "LANG": "C.UTF-8",
            "RLTSC_INSTALL_PREFIX": prefix}


def in_prefix(command, prefix, home, cwd, **kwargs):
    """`command` (a shell string) in bash with only PREFIX/setup.bash sourced."""
    script = "source %s/setup.bash && %s" % (prefix, command)
    return subprocess.run(["bash", "-c", script], env=clean_env(prefix, home), cwd=cwd,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kwargs)


def install(prefix):
    """make install of the existing catkin build into PREFIX (configured in a clean environment, so
    that the install space chains to no workspace of this tree), then the build's prefix back."""
    env = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root")}
    cache = os.path.join(BUILD, "CMakeCache.txt")
    original = next(line.split("=", 1)[1].strip() for line in open(cache)
                    if line.startswith("CMAKE_INSTALL_PREFIX:"))
    try:
        for step in (["cmake", "-DCMAKE_INSTALL_PREFIX=" + prefix, "."],
                     ["make", "-j%d" % os.cpu_count(), "install"]):
            result = subprocess.run(step, cwd=BUILD, env=env, stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, text=True)
            if result.returncode != 0:
                raise CheckFailed("%s failed:\n%s" % (" ".join(step), result.stdout[-3000:]))
    finally:
        subprocess.run(["cmake", "-DCMAKE_INSTALL_PREFIX=" + original, "."], cwd=BUILD, env=env,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def check_paths(prefix, home, cwd):
    for package in PACKAGES:
        found = in_prefix("rospack find %s" % package, prefix, home, cwd).stdout.strip()
        if found != os.path.join(prefix, "share", package):
            raise CheckFailed("rospack find %s gives %r, not the install space's" % (package, found))
    env = in_prefix("env", prefix, home, cwd).stdout
    for line in env.splitlines():
        name, _, value = line.partition("=")
        if name in ("CMAKE_PREFIX_PATH", "ROS_PACKAGE_PATH", "LD_LIBRARY_PATH", "PYTHONPATH", "PATH"):
            if os.path.join(ROOT, "build") in value:
                raise CheckFailed("%s holds the source tree's build folder: %s" % (name, value))
    for data in ("share/rltsc_sim/mjcf/cartpole.xml", "share/rltsc_agent/config/defaults.yaml",
                 "share/rltsc_agent/launch/train.launch", "share/rltsc_agent/config/rviz/sim.rviz",
                 "share/rltsc_tools/reference/dmc-published-scores.csv"):
        path = os.path.join(prefix, data)
        if not os.path.isfile(path) or os.path.islink(path):
            raise CheckFailed("%s is not installed as a file" % path)


def check_simulator(prefix, home, cwd):
    launch = subprocess.Popen(["bash", "-c", "source %s/setup.bash && exec roslaunch -p %d rltsc_agent sim.launch"
                               % (prefix, MASTER_PORT)], env=clean_env(prefix, home), cwd=cwd,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        waited = in_prefix("timeout 90 bash -c 'until rosservice list 2>/dev/null | grep -q /sim/step; do sleep 1; done'",
                           prefix, home, cwd)
        if waited.returncode != 0:
            raise CheckFailed("sim.launch from the install space never offered /sim/step")
        step = in_prefix("rosservice call /sim/step '{action: [0.3], steps: 1}'", prefix, home, cwd, timeout=60)
        if "success: True" not in step.stdout or "step_index: 1" not in step.stdout:
            raise CheckFailed("rosservice call /sim/step: %s" % step.stdout[-1500:])
    finally:
        launch.terminate()
        try:
            launch.wait(timeout=30)
        except subprocess.TimeoutExpired:
            launch.kill()


def check_training(prefix, home, cwd):
    out = os.path.join(cwd, "run")
    # one episode: 125 agent steps (action repeat 8), 50 random, then 75 updates
    settings = ("init_random_steps=50 batch_size=8 eval_every=1000 eval_episodes=1 hidden_dim=32 feature_dim=8 "
                "projection_dim=16 projection_hidden=32 replay_capacity=500 threads=1 log_every=400")
    result = in_prefix("roslaunch -p %d rltsc_agent train.launch mode:=rltsc env_steps:=1000 output_dir:=%s "
                       "settings:='%s'" % (MASTER_PORT, out, settings), prefix, home, cwd, timeout=600)
    for produced in ("eval.csv", "train.csv", "config.yaml", "checkpoint/learner.pt"):
        if not os.path.isfile(os.path.join(out, produced)):
            raise CheckFailed("train.launch from the install space wrote no %s (exit %d):\n%s"
                              % (produced, result.returncode, result.stdout[-3000:]))
    rows = open(os.path.join(out, "eval.csv")).read().splitlines()
    if len(rows) != 3 or not rows[-1].startswith("1000,"):
        raise CheckFailed("eval.csv holds %r, not the evaluations at 0 and 1000 steps" % rows)
    progress = open(os.path.join(out, "train.csv")).read().splitlines()
    if len(progress) < 2 or float(progress[-1].split(",")[-1]) <= 0:
        raise CheckFailed("train.csv shows no updates: %r" % progress)


DOWNSTREAM_CMAKE = """cmake_minimum_required(VERSION 3.16)
project(rltsc_downstream)
set(CMAKE_CXX_STANDARD 17)
find_package(catkin REQUIRED COMPONENTS rltsc_agent rltsc_tools)
# the exported CMake targets by name, as in a merged workspace
add_executable(by_target main.cpp)
target_link_libraries(by_target rltsc_agent_core)
# the plain catkin way: include dirs and libraries (with the DEPENDS) only
add_executable(by_catkin_variables main.cpp)
target_include_directories(by_catkin_variables PRIVATE ${catkin_INCLUDE_DIRS})
target_link_libraries(by_catkin_variables ${catkin_LIBRARIES})
"""

DOWNSTREAM_MAIN = """#include <iostream>
#include "rltsc_agent/config.h"
#include "rltsc_sim/environment.h"
int main() {
  auto config = rltsc_agent::resolve_config(rltsc_agent::default_config_dir(), {"task=reacher_easy"});
  rltsc_sim::EnvironmentConfig env_config;
  env_config.task = config.train.task;
  env_config.render = false;
  rltsc_sim::Environment env(env_config);
  env.reset(1);
  std::cout << "downstream " << env.spec().task << " action_dim " << env.spec().action_dim
            << " repeat " << config.train.action_repeat << std::endl;
}
"""


def check_downstream(prefix, home, cwd):
    """A package of a user's, outside the tree, built against the prefix alone (find_package(catkin
    COMPONENTS rltsc_agent rltsc_tools)): it links the learner core by target name and through
    ${catkin_LIBRARIES}, and both programs find the installed configs and models."""
    source = os.path.join(cwd, "downstream")
    build = os.path.join(source, "build")
    os.makedirs(build)
    for name, text in (("CMakeLists.txt", DOWNSTREAM_CMAKE), ("main.cpp", DOWNSTREAM_MAIN)):
        with open(os.path.join(source, name), "w") as f:
            f.write(text)
    built = in_prefix("cmake -DPYTHON_EXECUTABLE=/usr/bin/python3 .. && make -j%d" % os.cpu_count(),
                      prefix, home, build, timeout=900)
    if built.returncode != 0:
        raise CheckFailed("a downstream package did not build against the install space:\n%s"
                          % built.stdout[-3000:])
    for program in ("by_target", "by_catkin_variables"):
        ran = in_prefix("./" + program, prefix, home, build, timeout=60)
        if ran.returncode != 0 or "downstream reacher_easy action_dim 2 repeat 4" not in ran.stdout:
            raise CheckFailed("downstream %s (exit %d): %s" % (program, ran.returncode, ran.stdout[-1500:]))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--keep", action="store_true", help="leave the prefix and the run folder")
    parser.add_argument("--junit", help="write the result as one JUnit test case")
    args = parser.parse_args()
    work = tempfile.mkdtemp(prefix="rltsc_install_check_")
    prefix, home, cwd = (os.path.join(work, d) for d in ("prefix", "ros_home", "outside"))
    os.makedirs(home)
    os.makedirs(cwd)
    start, failure = time.time(), None
    try:
        install(prefix)
        check_paths(prefix, home, cwd)
        check_simulator(prefix, home, cwd)
        check_training(prefix, home, cwd)
        check_downstream(prefix, home, cwd)
    except (CheckFailed, subprocess.TimeoutExpired) as error:
        failure = str(error)
    elapsed = time.time() - start
    print("install check: %s after %.0f s (%s)" % ("FAILED: " + failure if failure else "passed", elapsed, work))
    if args.junit:
        os.makedirs(os.path.dirname(os.path.abspath(args.junit)), exist_ok=True)
        with open(args.junit, "w") as f:
            f.write('<?xml version="1.0" encoding="UTF-8"?>\n<testsuite name="install" tests="1" failures="%d">\n'
                    '  <testcase classname="install" name="install_space_sim_step_and_training" time="%.0f">%s'
                    '</testcase>\n</testsuite>\n' % (failure is not None, elapsed,
                                                     "<failure message=%s/>" % quoteattr(failure[:4000])
                                                     if failure else ""))
    if not args.keep and failure is None:
        shutil.rmtree(work, ignore_errors=True)
    return 1 if failure else 0


if __name__ == "__main__":
    sys.exit(main())
