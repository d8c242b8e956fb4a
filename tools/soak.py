#!/usr/bin/python3
"""A soak: a ROS training session run for an hour (or --minutes), every node's
resident memory and open file descriptors sampled every --interval seconds.

    tools/soak.py [--minutes 60] [--interval 60] [--out runs/soak] [-- roslaunch args]

Launches launch/train.launch (rltsc from pixels on cartpole with a recorder,
a step budget it will not reach, a replay buffer of --replay transitions so
that it is full early: its pages are touched as it fills) and samples
/proc/<pid>/status (VmRSS) and /proc/<pid>/fd of every node (pids from each
node's own XML-RPC getPid), the agent's TrainingProgress (update rate,
replay fill) and /clock (published by sim_0). After the replay buffer is
full and --warmup minutes of updates done, each node's RSS slope (least
squares, MB per 10 minutes) must stay under --max-slope and its descriptor
count must not trend up (0.5 per 10 minutes); /clock must never
go back; the update rate's spread is reported. Writes OUT/soak.csv (the
samples), OUT/soak.json (the figures), OUT/soak.png (RSS and descriptors
over time); exit status 0 when every check holds. Needs the workspace built
and sourced (./rltsc.sh shell)."""

import argparse
import csv
import json
import os
import signal
import subprocess
import sys
import threading
import time
import xmlrpc.client

import rosgraph
import rosnode
import rospy
from rltsc_msgs.msg import TrainingProgress
from rosgraph_msgs.msg import Clock

ROOT = os.path.dirname(os.path.dirname(os.path.realpath(__file__)))


def node_pid(master, name):
    try:
        code, _, pid = xmlrpc.client.ServerProxy(master.lookupNode(name)).getPid("/soak")
        return pid if code == 1 else None
    except Exception:
        return None


def sample_process(pid):
    """(RSS in MB, open descriptors) of a local process, None if it is gone."""
    try:
        with open("/proc/%d/status" % pid) as f:
            rss_kb = next(int(line.split()[1]) for line in f if line.startswith("VmRSS:"))
        return rss_kb / 1024.0, len(os.listdir("/proc/%d/fd" % pid))
    except (OSError, StopIteration):
        return None


def slope_per_10min(points):
    """Least-squares slope of (minutes, MB) points, in MB per 10 minutes."""
    n = len(points)
    if n < 2:
        return 0.0
    mt = sum(t for t, _ in points) / n
    mv = sum(v for _, v in points) / n
    var = sum((t - mt) ** 2 for t, _ in points)
    return 10.0 * sum((t - mt) * (v - mv) for t, v in points) / var if var else 0.0


class Soak:
    def __init__(self, args):
        self.args = args
        self.lock = threading.Lock()
        self.progress = None
        self.clock_last = None
        self.clock_regressions = 0
        self.clock_messages = 0

    def on_progress(self, msg):
        with self.lock:
            self.progress = msg

    def on_clock(self, msg):
        with self.lock:
            self.clock_messages += 1
            if self.clock_last is not None and msg.clock < self.clock_last:
                self.clock_regressions += 1
            self.clock_last = msg.clock

    def run(self):
        a = self.args
        os.makedirs(a.out, exist_ok=True)
        launch = subprocess.Popen(
            ["roslaunch", os.path.join(ROOT, "launch", "train.launch"), "mode:=rltsc", "env_steps:=100000000",
             "record:=true", "publish_clock:=true", "output_dir:=" + os.path.join(a.out, "run"),
             "settings:=batch_size=%d replay_capacity=%d eval_every=100000000 checkpoint_every=%d threads=1"
             % (a.batch, a.replay, a.checkpoint_every)]
            + a.launch_args, stdout=open(os.path.join(a.out, "launch.log"), "w"), stderr=subprocess.STDOUT,
            start_new_session=True)
        try:
            time.sleep(5)
            rospy.init_node("soak", disable_signals=True)
            rospy.Subscriber("/agent/progress", TrainingProgress, self.on_progress, queue_size=10)
            rospy.Subscriber("/clock", Clock, self.on_clock, queue_size=1000)
            return self.sample(launch)
        finally:
            os.killpg(launch.pid, signal.SIGINT)  # the agent checkpoints, roslaunch stops everything
            try:
                launch.wait(timeout=120)
            except subprocess.TimeoutExpired:
                os.killpg(launch.pid, signal.SIGKILL)

    def sample(self, launch):
        a = self.args
        master = rosgraph.Master("/soak")
        rows = []
        start = time.time()
        full_at = None
        with open(os.path.join(a.out, "soak.csv"), "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(["minute", "node", "pid", "rss_mb", "fds", "replay_size", "updates_per_s", "env_steps"])
            while time.time() - start < a.minutes * 60:
                if launch.poll() is not None:
                    print("soak: roslaunch ended early (see %s/launch.log)" % a.out)
                    return 1
                minute = (time.time() - start) / 60.0
                with self.lock:
                    progress = self.progress
                # one transition stored per agent step until the buffer is full
                replay = min(progress.agent_steps, a.replay) if progress else 0
                if full_at is None and replay >= a.replay:
                    full_at = minute
                for name in sorted(rosnode.get_node_names()):
                    if name == "/soak":
                        continue
                    pid = node_pid(master, name)
                    sample = sample_process(pid) if pid else None
                    if sample is None:
                        continue
                    row = [round(minute, 2), name, pid, round(sample[0], 2), sample[1], replay,
                           round(progress.updates_per_second, 3) if progress else 0,
                           progress.env_steps if progress else 0]
                    writer.writerow(row)
                    rows.append(row)
                f.flush()
                print("soak: minute %.1f, %d nodes, replay %d/%d, %.2f updates/s" % (
                    minute, len({r[1] for r in rows if r[0] == round(minute, 2)}), replay, a.replay,
                    progress.updates_per_second if progress else 0), flush=True)
                time.sleep(a.interval)
        return self.verdict(rows, full_at)

    def verdict(self, rows, full_at):
        a = self.args
        failures, nodes = [], {}
        if full_at is None:
            failures.append("the replay buffer never filled (%d transitions): no steady window" % a.replay)
            full_at = 0.0
        # Steady state: the replay buffer full and --warmup minutes of updates behind (oneDNN's
        # caches and the update's buffers are allocated by the first updates).
        started = min((r[0] for r in rows if r[1] == "/agent" and r[6] > 0), default=full_at)
        steady_from = max(full_at, started + a.warmup)
        window = [r for r in rows if r[0] >= steady_from]
        for name in sorted({r[1] for r in rows}):
            mine = [r for r in window if r[1] == name]
            if len({r[2] for r in mine}) > 1:
                failures.append("%s restarted during the soak (pids %s)" % (name, sorted({r[2] for r in mine})))
            if len(mine) < 3:
                continue
            slope = slope_per_10min([(r[0], r[3]) for r in mine])
            fds = [r[4] for r in mine]
            nodes[name] = {"rss_mb_first": mine[0][3], "rss_mb_last": mine[-1][3],
                           "rss_slope_mb_per_10min": round(slope, 3), "fds_min": min(fds), "fds_max": max(fds),
                           "samples": len(mine)}
            if slope >= a.max_slope:
                failures.append("%s: RSS grows %.2f MB per 10 minutes (limit %.1f)" % (name, slope, a.max_slope))
            # Each sample's own getPid call may hold one socket open: a leak is a trend, not +1.
            fd_slope = slope_per_10min([(r[0], r[4]) for r in mine])
            nodes[name]["fds_slope_per_10min"] = round(fd_slope, 3)
            if fd_slope >= 0.5:
                failures.append("%s: open descriptors grow %.2f per 10 minutes (%d -> %d)" % (
                    name, fd_slope, fds[0], fds[-1]))
        rates = [r[6] for r in window if r[1] == "/agent" and r[6] > 0]
        mean_rate = sum(rates) / len(rates) if rates else 0.0
        with self.lock:
            clock = {"messages": self.clock_messages, "regressions": self.clock_regressions}
        if clock["regressions"]:
            failures.append("/clock went back %d times" % clock["regressions"])
        if clock["messages"] == 0:
            failures.append("no /clock received")
        figures = {"minutes": a.minutes, "replay_full_at_minute": round(full_at, 1),
                   "steady_from_minute": round(steady_from, 1), "nodes": nodes,
                   "clock": clock, "updates_per_s_mean": round(mean_rate, 3),
                   "updates_per_s_min": min(rates, default=0), "updates_per_s_max": max(rates, default=0),
                   "failures": failures}
        with open(os.path.join(a.out, "soak.json"), "w") as f:
            json.dump(figures, f, indent=1)
        self.plot(rows, steady_from)
        print("%-28s %10s %10s %16s %8s" % ("node", "RSS first", "RSS last", "MB per 10 min", "fds"))
        for name, n in nodes.items():
            print("%-28s %10.1f %10.1f %16.3f %4d-%d" % (name, n["rss_mb_first"], n["rss_mb_last"],
                                                        n["rss_slope_mb_per_10min"], n["fds_min"], n["fds_max"]))
        print("clock: %d messages, %d regressions; updates/s mean %.2f (%s-%s)" % (
            clock["messages"], clock["regressions"], mean_rate, figures["updates_per_s_min"],
            figures["updates_per_s_max"]))
        for line in failures:
            print("FAILED: " + line)
        print("soak: %s" % ("held" if not failures else "%d check(s) failed" % len(failures)))
        return 0 if not failures else 1

    def plot(self, rows, steady_from):
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, (rss, fds) = plt.subplots(1, 2, figsize=(12, 4))
        for name in sorted({r[1] for r in rows}):
            mine = [r for r in rows if r[1] == name]
            rss.plot([r[0] for r in mine], [r[3] for r in mine], label=name)
            fds.plot([r[0] for r in mine], [r[4] for r in mine], label=name)
        for ax, label in ((rss, "resident memory (MB)"), (fds, "open file descriptors")):
            ax.axvline(steady_from, color="grey", linestyle="--", linewidth=1)
            ax.set_xlabel("minutes")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        rss.set_yscale("log")
        fds.legend(fontsize=7, loc="upper left")
        fig.suptitle("soak: every node of a training session (dashed: the steady window starts)")
        fig.tight_layout()
        fig.savefig(os.path.join(self.args.out, "soak.png"), dpi=100)


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--minutes", type=float, default=60)
    parser.add_argument("--interval", type=float, default=60)
    parser.add_argument("--out", default=os.path.join(ROOT, "runs", "soak"))
    parser.add_argument("--replay", type=int, default=3000, help="replay capacity (full early)")
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--checkpoint-every", type=int, default=5000,
                        help="env steps: several checkpoints fall in the window (each one serialises the learner)")
    parser.add_argument("--max-slope", type=float, default=1.0, help="MB per 10 minutes")
    parser.add_argument("--warmup", type=float, default=10, help="minutes of updates before the steady window")
    parser.add_argument("launch_args", nargs="*", help="more roslaunch args for train.launch")
    return Soak(parser.parse_args(argv)).run()


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
