#!/usr/bin/python3
"""launch/train_remote.launch for real: the simulators on a second host made
here (tools/second_host.sh: a network namespace at 10.77.0.2 with sshd), the
agent and the master on this side (10.77.0.1), roslaunch's <machine> over ssh
with ROS_IP set on both sides.

    tools/remote_session.py [--out runs/train_remote] [--junit FILE]

Checks, while the session runs: the simulators run inside the namespace
(their network namespace is the second host's), their XML-RPC URIs are on
10.77.0.2 and the agent's and the master's on 10.77.0.1, and every TCP
connection the agent holds is between those two addresses (none over
loopback). After it: roslaunch ended by itself (the agent finished), the
run's eval.csv has every evaluation once, train.csv its rows in order, and
learner.pt exists. Exit status 0 when all hold; --junit writes the result as
one JUnit case (./rltsc.sh test does). Needs root with network and mount
namespaces, and the workspace built; without them it reports itself skipped
with the reason (and the JUnit case says so)."""

import argparse
import csv
import os
import subprocess
import sys
import time
import xmlrpc.client
from xml.sax.saxutils import quoteattr

ROOT = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))
HOST_IP, REMOTE_IP, NAMESPACE = "10.77.0.1", "10.77.0.2", "rltsc_remote"
MASTER = "http://%s:11611" % HOST_IP  # a port of its own: another session's master may be on 11311
ENV_STEPS, EVAL_EVERY = 4000, 2000


def env():
    e = dict(os.environ, ROS_IP=HOST_IP, ROS_MASTER_URI=MASTER, PATH="/usr/bin:" + os.environ.get("PATH", ""))
    e.setdefault("ROS_HOME", os.path.join(ROOT, "build", "ros_home"))
    return e


def master_call(method, *args):
    code, message, value = getattr(xmlrpc.client.ServerProxy(MASTER), method)("/remote_session", *args)
    if code != 1:
        raise RuntimeError(message)
    return value


def node_pid(uri):
    code, _, pid = xmlrpc.client.ServerProxy(uri).getPid("/remote_session")
    return pid if code == 1 else None


def tcp_peers(pid):
    """Remote addresses of the established TCP connections of a process (ss -tnp)."""
    out = subprocess.run(["ss", "-tnpH", "state", "established"], stdout=subprocess.PIPE, text=True).stdout
    peers = set()
    for line in out.splitlines():
        if "pid=%d," % pid in line:
            fields = line.split()
            peers.add(fields[3].rsplit(":", 1)[0])
    return peers


def run(out):
    checks = []
    host_dir = os.path.join(out, "second_host")
    started = subprocess.run([os.path.join(ROOT, "tools", "second_host.sh"), "start", host_dir],
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if started.returncode != 0:
        return ["the second host did not start: " + started.stdout.strip()]
    try:
        run_dir = os.path.join(out, "run")
        log = open(os.path.join(out, "launch.log"), "w")
        launch = subprocess.Popen(
            ["roslaunch", "-p", MASTER.rsplit(":", 1)[1], os.path.join(ROOT, "launch", "train_remote.launch"),
             "sim_host:=" + REMOTE_IP, "sim_user:=root", "env_loader:=" + os.path.join(host_dir, "env_loader.sh"),
             "mode:=sac_state", "num_sims:=2", "env_steps:=%d" % ENV_STEPS, "output_dir:=" + run_dir,
             "settings:=batch_size=32 hidden_dim=64 init_random_steps=200 eval_every=%d eval_episodes=1 "
             "log_every=500 threads=1" % EVAL_EVERY],
            stdout=log, stderr=subprocess.STDOUT, env=env())
        checks += check_while_running(launch)
        try:
            code = launch.wait(timeout=600)
        except subprocess.TimeoutExpired:
            launch.terminate()
            return checks + ["the session did not end within 600 s (%s/launch.log)" % out]
        if code != 0:
            checks.append("roslaunch exited with %d (%s/launch.log)" % (code, out))
        checks += check_logs(run_dir)
    finally:
        subprocess.run([os.path.join(ROOT, "tools", "second_host.sh"), "stop", host_dir])
    return checks


def check_while_running(launch):
    problems = []
    deadline = time.time() + 120
    nodes = {}
    while time.time() < deadline and launch.poll() is None:
        try:
            state = master_call("getSystemState")
            names = {n for group in state for _, members in group for n in members}
            wanted = ["/sim_0/sim", "/sim_1/sim", "/sim_eval/sim", "/agent"]
            if all(n in names for n in wanted):
                nodes = {n: master_call("lookupNode", n) for n in wanted}
                break
        except (OSError, RuntimeError):
            pass
        time.sleep(0.5)
    if not nodes:
        return ["the simulators and the agent did not all register within 120 s"]
    time.sleep(3)  # the agent connects to its simulators
    remote_ns = subprocess.run(["ip", "netns", "exec", NAMESPACE, "readlink", "/proc/self/ns/net"],
                               stdout=subprocess.PIPE, text=True).stdout.strip()
    for name, uri in nodes.items():
        expected = HOST_IP if name == "/agent" else REMOTE_IP
        if "//%s:" % expected not in uri:
            problems.append("%s's URI %s is not on %s" % (name, uri, expected))
        pid = node_pid(uri)
        in_remote = os.readlink("/proc/%d/ns/net" % pid) == remote_ns if pid else False
        if in_remote != (name != "/agent"):
            problems.append("%s runs %s the second host's namespace" % (name, "outside" if name != "/agent" else "in"))
        if name == "/agent" and pid:
            peers = tcp_peers(pid)
            if not peers or not peers <= {HOST_IP, REMOTE_IP}:
                problems.append("the agent's TCP peers are %s, not only %s and %s" % (sorted(peers), HOST_IP,
                                                                                     REMOTE_IP))
            elif REMOTE_IP not in peers:
                problems.append("the agent holds no connection to the second host (%s)" % sorted(peers))
    if "//%s:" % HOST_IP not in MASTER:
        problems.append("the master is not on %s" % HOST_IP)
    return problems


def check_logs(run_dir):
    problems = []
    try:
        with open(os.path.join(run_dir, "eval.csv")) as f:
            evals = [int(r["env_steps"]) for r in csv.DictReader(f)]
        with open(os.path.join(run_dir, "train.csv")) as f:
            train = [int(r["env_steps"]) for r in csv.DictReader(f)]
    except OSError as error:
        return ["the run's logs are missing: %s" % error]
    if evals != list(range(0, ENV_STEPS + 1, EVAL_EVERY)):
        problems.append("eval.csv has evaluations at %s" % evals)
    if not train or train != sorted(set(train)):
        problems.append("train.csv rows %s" % train)
    if not os.path.isfile(os.path.join(run_dir, "learner.pt")):
        problems.append("no learner.pt: the run did not finish")
    return problems


def missing_capability():
    """Why a second host cannot be made here, or None. Root is not enough: a
    container without CAP_SYS_ADMIN refuses `ip netns add`, and a chroot whose
    / is not a mount point refuses the mount namespace `ip netns exec` makes
    (`mount --make-rslave /`: Invalid argument)."""
    if os.geteuid() != 0:
        return "needs root (ip netns, sshd)"
    probe = "rltsc_probe_%d" % os.getpid()
    added = subprocess.run(["ip", "netns", "add", probe], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    if added.returncode != 0:
        return "cannot create a network namespace (ip netns add: %s); needs CAP_SYS_ADMIN" % added.stdout.strip()
    try:
        entered = subprocess.run(["ip", "netns", "exec", probe, "true"], stdout=subprocess.PIPE,
                                 stderr=subprocess.STDOUT, text=True)
        if entered.returncode != 0:
            return ("cannot enter a network namespace (ip netns exec: %s); / must be a mount point and "
                    "mount namespaces allowed" % entered.stdout.strip())
    finally:
        subprocess.run(["ip", "netns", "del", probe], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return None


def write_junit(path, problems, seconds, skipped=None):
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    with open(path, "w") as f:
        f.write('<?xml version="1.0" encoding="UTF-8"?>\n')
        f.write('<testsuite name="remote_session" tests="1" failures="%d" skipped="%d">\n'
                % (bool(problems), bool(skipped)))
        f.write('  <testcase classname="remote_session" name="train_remote_on_a_second_host" time="%.1f">\n'
                % seconds)
        if problems:
            f.write("    <failure message=%s/>\n" % quoteattr("; ".join(problems)))
        elif skipped:
            f.write("    <skipped message=%s/>\n" % quoteattr(skipped))
        f.write("  </testcase>\n</testsuite>\n")


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default=os.path.join(ROOT, "runs", "train_remote"))
    parser.add_argument("--junit")
    args = parser.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    start = time.time()
    reason = missing_capability()
    if reason:
        print("remote session: skipped: " + reason)
        if args.junit:
            write_junit(args.junit, [], 0.0, skipped=reason)
        return 0
    problems = run(os.path.abspath(args.out))
    for problem in problems:
        print("FAILED: " + problem)
    print("remote session: %s in %.0f s" % ("held" if not problems else "%d check(s) failed" % len(problems),
                                            time.time() - start))
    if args.junit:
        write_junit(args.junit, problems, time.time() - start)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
