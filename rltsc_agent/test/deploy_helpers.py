"""Shared by the deployment rostests: a small trained checkpoint, policy
nodes started and stopped around a test, waiting."""

import os
import subprocess
import tempfile

import rostest_helpers_path  # noqa: F401  (puts rltsc_tools' rostest_helpers on sys.path)
import rostest_helpers  # noqa: E402

TINY = ("eval_episodes=1 eval_every=800 init_random_steps=100 batch_size=16 hidden_dim=32 feature_dim=8 "
        "projection_dim=8 projection_hidden=16 residual_blocks=1 replay_capacity=2000 threads=1 log_every=800")


def wait_for(predicate, timeout, what):
    """rltsc_tools' wait_for, polling fast: some waits are per frame."""
    rostest_helpers.wait_for(predicate, timeout, what, poll=0.02)


def make_checkpoint(mode="rltsc", task="cartpole_swingup"):
    """A short real training run (100 updates) of `task` (a name or a task file); its folder."""
    out = tempfile.mkdtemp(prefix="rltsc_deploy_ckpt_")
    run = subprocess.run(["rosrun", "rltsc_agent", "rltsc_train", "mode=" + mode, "task=" + task, "seed=2",
                          "env_steps=1600", "output_dir=" + out] + TINY.split(),
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=600)
    assert run.returncode == 0, run.stdout
    assert os.path.exists(out + "/learner.pt"), run.stdout
    return out


class PolicyNode:
    """rltsc_policy_node in namespace `ns`, with its private params."""

    def __init__(self, ns, checkpoint, remaps=(), **params):
        args = ["rosrun", "rltsc_agent", "rltsc_policy_node", "__name:=policy", "__ns:=" + ns,
                "_checkpoint:=" + checkpoint] + ["_%s:=%s" % (k, v) for k, v in params.items()] + list(remaps)
        self.log = tempfile.NamedTemporaryFile(prefix="rltsc_policy_", suffix=".log", delete=False)
        env = dict(os.environ, ROSCONSOLE_STDOUT_LINE_BUFFERED="1")  # the log survives a terminate
        self.process = subprocess.Popen(args, stdout=self.log, stderr=subprocess.STDOUT, env=env)

    def output(self):
        with open(self.log.name) as log:
            return log.read()

    def stop(self):
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.process.kill()
        return self.process.returncode
