#!/usr/bin/python3
"""curl and sac_state modes checked update by update against CURL's own code.

    tools/peer_check.py [--peer DIR] [--modes curl,sac_state] [--updates 20] [--batch 32]
                        [--seed 1] [--write-fixture] [--planted-fault]

Both learners start from the same weights: rltsc_peer_dump trains ours in fp32
for --updates updates on synthetic batches and writes its initial weights,
batches, augmented views, policy noise, losses, parameters and Adam moments;
CURL's CurlSacAgent (curl_sac.py, from --peer, default ../shared/peers/curl
beside the repository) is loaded with those weights and fed the same batches
through a stand-in for its replay buffer's sample_cpc / sample_proprio, the
same views and the same noise (torch.randn_like answers with ours). After
update 1 and the last, every parameter, the losses and the Adam moments are
compared: relative error = sum |ours - CURL's| / sum |CURL's|.

The bound: CURL run again on 1 thread, with oneDNN and OpenBLAS held to AVX2
kernels (ONEDNN_MAX_CPU_ISA, OPENBLAS_CORETYPE), on the batches' rows in
reverse order (the same update: every loss is a mean over rows), and in
float64 (near the exact result) differs from itself by some noise: fp32's
rounding, and what Adam's normalised steps and ReLU's kinks make of it. Ours
against itself (2 threads for torch and OpenBLAS; AVX2 kernels) counts too,
so that the bounds hold for our learner on another machine. Each
parameter's bound after a compared update is the larger of 1e-5 and ten
times its own noise; the moments and losses are held to the largest of those.
The check passes when everything is within its bound.

--write-fixture writes rltsc_agent/core/test/data/peer_check_MODE.yaml from
CURL's run: the inputs (seed, batch, updates, settings) and per-parameter
fingerprints after update 1 and the last (sum, sum of squares, sum of |x|,
three entries), which the core test PeerCheck.* compares our learner with on
machines without CURL's code. --planted-fault runs curl mode in the order
a planted fault (the key encoder's EMA at 0.96 instead of 0.95, as a
wrong constant would make it) and expects the check to fail. Needs Debian's python3-torch. CURL's code is only run, never copied."""

import argparse
import os
import subprocess
import sys
import tempfile
import types

import torch
import yaml

ROOT = os.path.realpath(os.path.join(os.path.dirname(os.path.realpath(__file__)), ".."))
DEFAULT_PEER = os.path.join(ROOT, "..", "shared", "peers", "curl")
FIXTURES = os.path.join(ROOT, "rltsc_agent", "core", "test", "data")
CURL_OPTIMISERS = {"critic": "critic_optimizer", "contrastive": "cpc_optimizer",
                   "curl_encoder": "encoder_optimizer", "actor": "actor_optimizer", "alpha": "log_alpha_optimizer"}
LOSSES = {"critic_loss": "train_critic/loss", "actor_loss": "train_actor/loss", "alpha_loss": "train_alpha/loss",
          "contrastive_loss": "train/curl_loss"}


def find_tool(name):
    for prefix in os.environ.get("CMAKE_PREFIX_PATH", "").split(":"):
        candidate = os.path.join(prefix, "lib", "rltsc_agent", name)
        if prefix and os.access(candidate, os.X_OK):
            return candidate
    return os.path.join(ROOT, "build", "devel", "lib", "rltsc_agent", name)


def import_curl(peer):
    """curl_sac with empty stand-ins for the modules utils.py imports for helpers update() never calls."""
    if not os.path.isfile(os.path.join(peer, "curl_sac.py")):
        sys.exit("peer_check: no curl_sac.py in %s (--peer DIR)" % peer)
    gym = sys.modules.setdefault("gym", types.ModuleType("gym"))
    gym.Wrapper = object  # utils.FrameStack's base, a class update() never builds
    skimage = sys.modules.setdefault("skimage", types.ModuleType("skimage"))
    util = sys.modules.setdefault("skimage.util", types.ModuleType("skimage.util"))
    shape = sys.modules.setdefault("skimage.util.shape", types.ModuleType("skimage.util.shape"))
    shape.view_as_windows = None
    skimage.util, util.shape = util, shape
    sys.path.insert(0, peer)
    import curl_sac
    return curl_sac


def our_settings(mode, extra):
    result = subprocess.run([find_tool("rltsc_train"), "--check", "mode=" + mode] + extra, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    if result.returncode != 0:
        sys.exit("peer_check: rltsc_train --check failed: " + result.stdout)
    return yaml.safe_load(result.stdout)


def dump_ours(mode, args, extra, path, record, env=None, keep=False):
    command = [find_tool("rltsc_peer_dump"), "--out", path, "--updates", str(args.updates), "--batch",
               str(args.batch), "--seed", str(args.seed), "--record", ",".join(map(str, sorted(record))),
               "mode=" + mode] + extra
    result = subprocess.run(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ, **(env or {})))
    if result.returncode != 0:
        sys.exit("peer_check: %s failed: %s" % (" ".join(command), result.stdout))
    loaded = torch.load(path)
    if not keep:
        os.remove(path)  # hundreds of MB each
    return loaded


def curl_names(ours):
    """Our parameter name -> CURL's module path, for the parameters CURL has."""
    out = {}
    for name in ours:
        parts = name.split(".")
        if parts[0] in ("student_encoder", "teacher_encoder"):
            net = "critic" if parts[0] == "student_encoder" else "critic_target"
            layer = {"stem": "convs.0", "fc": "fc", "norm": "ln"}.get(parts[1])
            if parts[1] == "convs":
                layer = "convs.%d" % (int(parts[2]) + 1)
            out[name] = "%s.encoder.%s.%s" % (net, layer, parts[-1])
        elif parts[0] in ("critic", "critic_target"):  # critic.q1.0.weight -> critic.Q1.trunk.0.weight
            out[name] = "%s.%s.trunk.%s.%s" % (parts[0], parts[1].upper(), parts[2], parts[3])
        elif parts[0] == "actor_head":
            out[name] = "actor.encoder.%s.%s" % ({"fc": "fc", "norm": "ln"}[parts[1]], parts[2])
        elif parts[0] == "actor":
            out[name] = name
        elif name == "bilinear_w":
            out[name] = "CURL.W"
        elif name == "log_alpha":
            out[name] = "log_alpha"
        else:
            raise KeyError("peer_check: no CURL counterpart for parameter %s" % name)
    return out


def curl_parameter(agent, path):
    if path == "log_alpha":
        return agent.log_alpha
    root, _, rest = path.partition(".")
    module = getattr(agent, root)
    return dict(module.named_parameters())[rest] if rest != "W" else module.W


class Mismatch(Exception):
    """The two learners do not even draw alike."""


class Logger:
    """CURL's logger, keeping the losses it is given."""
    def __init__(self):
        self.values = {}

    def log(self, key, value, step):
        self.values[key] = float(value)

    def log_histogram(self, *args):
        pass

    def log_param(self, *args):
        pass

    def log_image(self, *args):
        pass


class Replay:
    """sample_cpc / sample_proprio of CURL's replay buffer, answering with our batch and views (their
    rows in reverse order with reverse_rows: the same update, its sums added in another order)."""
    def __init__(self, dump, pixels, reverse_rows=False, dtype=torch.float32):
        self.dump, self.pixels, self.index, self.reverse_rows, self.dtype = dump, pixels, 0, reverse_rows, dtype

    def rows(self, value):
        value = value.flip(0) if self.reverse_rows else value
        return value.to(self.dtype) if value.is_floating_point() else value

    def _common(self):
        d, i = self.dump, self.index
        return tuple(self.rows(d["batch/%d/%s" % (i, f)]) for f in ("action", "reward", "discount"))

    def view(self, what):
        value = self.rows(self.dump["draw/%d/%s" % (self.index, what)])
        return value.to(self.dtype) if value.dtype == torch.uint8 else value * 255.0

    def sample_cpc(self):
        action, reward, not_done = self._common()
        obs = self.view("obs_student")  # CURL's obs and its CPC anchor are one crop
        cpc = dict(obs_anchor=obs, obs_pos=self.view("obs_teacher"), time_anchor=None, time_pos=None)
        return obs, action, reward, self.view("next_obs_student"), not_done, cpc

    def sample_proprio(self):
        action, reward, not_done = self._common()
        d, i = self.dump, self.index
        return self.rows(d["batch/%d/state" % i]), action, reward, self.rows(d["batch/%d/next_state" % i]), not_done


def build_curl_agent(curl_sac, mode, settings, dump):
    pixels = mode != "sac_state"
    a = dump["initial/actor.trunk.4.bias"].numel() // 2
    obs_shape = (9, 84, 84) if pixels else (dump["batch/0/state"].shape[1],)
    agent = curl_sac.CurlSacAgent(
        obs_shape=obs_shape, action_shape=(a,), device=torch.device("cpu"), hidden_dim=settings["hidden_dim"],
        discount=settings["gamma"], init_temperature=settings["init_temperature"], alpha_lr=settings["alpha_lr"],
        alpha_beta=settings["alpha_beta1"], actor_lr=settings["actor_lr"], actor_beta=0.9,
        actor_log_std_min=settings["log_std_min"], actor_log_std_max=settings["log_std_max"],
        actor_update_freq=settings["actor_update_every"], critic_lr=settings["critic_lr"], critic_beta=0.9,
        critic_tau=settings["critic_tau"], critic_target_update_freq=settings["target_update_every"],
        encoder_type="pixel" if pixels else "identity", encoder_feature_dim=settings["feature_dim"],
        encoder_lr=settings["contrastive_lr"], encoder_tau=1.0 - settings["encoder_momentum"], num_layers=4,
        num_filters=32, log_interval=1)
    names = curl_names([k[len("initial/"):] for k in dump if k.startswith("initial/")])
    with torch.no_grad():
        for ours, path in names.items():
            target = curl_parameter(agent, path)
            value = dump["initial/" + ours]
            target.copy_(value.reshape(target.shape))
    return agent, names


def run_curl(curl_sac, mode, settings, dump, threads, record, reverse_rows=False, dtype=torch.float32):
    """CURL's updates on our weights, batches, views and noise; its parameters, moments and losses.
    dtype=float64 runs all of it in double precision, near the exact result of the same update."""
    torch.set_num_threads(threads)
    agent, names = build_curl_agent(curl_sac, mode, settings, dump)
    if dtype == torch.float64:  # in place: the optimisers keep the same parameter objects
        for module in (agent.actor, agent.critic, agent.critic_target, getattr(agent, "CURL", None)):
            if module is not None:
                module.double()
    replay = Replay(dump, mode != "sac_state", reverse_rows, dtype)
    noise = []
    real_randn_like = torch.randn_like
    def our_noise(like, *unused, **unused_too):  # the policy's draws, ours in our order
        if not noise:
            raise Mismatch("CURL draws policy noise where ours drew none (another schedule)")
        return noise.pop(0)
    torch.randn_like = our_noise
    try:
        out = {"params": {}, "adam": {}, "losses": []}
        for i in range(int(dump["meta/updates"])):
            replay.index = i
            noise[:] = [replay.rows(dump["draw/%d/%s" % (i, what)]) for what in ("td_target_noise", "actor_noise")
                        if "draw/%d/%s" % (i, what) in dump]
            logger = Logger()
            # CURL's step, which sets its schedule: under update_order=curl its train.py's (the first
            # update at init_steps, one a step from there), else our update count (the same period, its
            # phase shifted by one)
            step = settings["init_random_steps"] + i if settings["update_order"] == "curl" else i + 1
            agent.update(replay, logger, step)
            if noise:
                raise AssertionError("CURL drew %d noise tensors fewer than ours at update %d" % (len(noise), i + 1))
            out["losses"].append(logger.values)
            if i + 1 in record:
                out["params"][i + 1] = {ours: curl_parameter(agent, path).detach().clone().reshape(-1)
                                        for ours, path in names.items()}
                out["adam"][i + 1] = curl_moments(agent, names)
    finally:
        torch.randn_like = real_randn_like
    return out


def curl_moments(agent, names):
    out = {}
    for ours_opt, attr in CURL_OPTIMISERS.items():
        optimiser = getattr(agent, attr, None)
        if optimiser is None:
            continue
        for ours, path in names.items():
            state = optimiser.state.get(curl_parameter(agent, path))
            if state:
                for key in ("exp_avg", "exp_avg_sq", "step"):
                    # a copy: CURL's float64 log_alpha would otherwise hand out its live state
                    out["%s/%s/%s" % (ours_opt, ours, key)] = torch.as_tensor(state[key]).double().reshape(-1).clone()
    return out


def relative(a, b):
    a, b = a.double().reshape(-1), b.double().reshape(-1)
    scale = b.abs().sum().item()
    diff = (a - b).abs().sum().item()
    return diff / scale if scale > 0 else diff


def compare(dump, curl, k, bounds, loss_bound):
    """Ours against CURL after update k: each parameter against its own bound, the Adam moments and
    the losses of the updates since the previous comparison against the largest. Returns, per kind,
    the worst (error / bound, error, where)."""
    worst = {"params": (0.0, 0.0, ""), "adam": (0.0, 0.0, ""), "losses": (0.0, 0.0, "")}
    for name, value in curl["params"][k].items():
        err = relative(dump["params/%d/%s" % (k, name)], value)
        worst["params"] = max(worst["params"], (err / bounds[name], err, name))
    for key, value in curl["adam"][k].items():
        ours = dump.get("adam/%d/%s" % (k, key))
        if ours is None:
            # CURL's actor optimiser also holds the tied convolutions, stepped with zero gradients:
            # their moments stay zero, which moves nothing.
            if key.startswith("actor/student_encoder.") and not key.endswith("/step"):
                size = value.abs().max().item()
                worst["adam"] = max(worst["adam"], (size / loss_bound, size, key + " (CURL's only: not zero)"))
            continue
        err = relative(ours, value)
        worst["adam"] = max(worst["adam"], (err / loss_bound, err, key))
    first = max([r for r in curl["params"] if r < k] + [0])
    for i in range(first, k):
        for ours_key, curl_key in LOSSES.items():
            if curl_key in curl["losses"][i]:
                theirs = curl["losses"][i][curl_key]
                err = abs(dump["metrics/%d/%s" % (i, ours_key)].item() - theirs) / max(abs(theirs), 1e-12)
                worst["losses"] = max(worst["losses"], (err / loss_bound, err, "%s at update %d" % (ours_key, i + 1)))
    return worst


def self_noise(reference, others, k):
    """CURL against itself after update k: per parameter, the largest relative difference of any variant."""
    return {name: max(relative(other["params"][k][name], value) for other in others)
            for name, value in reference["params"][k].items()}


def curl_elsewhere(mode, dump_path, record, env):
    """CURL's run in another process, e.g. with oneDNN held to another instruction set."""
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "curl.pt")
        command = [sys.executable, os.path.realpath(__file__), "--curl-only", out, "--dump", dump_path,
                   "--modes", mode, "--record", ",".join(map(str, sorted(record)))]
        result = subprocess.run(command, env=dict(os.environ, **env), stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
        if result.returncode != 0:
            sys.exit("peer_check: CURL under %s failed: %s" % (env, result.stdout))
        return torch.load(out)


def fixture(mode, args, extra, curl, record, bounds, loss_bounds):
    """What a clone without CURL's code checks our learner against (the core test PeerCheck.*)."""
    params = {}
    for name in sorted(curl["params"][min(record)]):
        params[name] = {int(k): [float(x) for x in fingerprint(curl["params"][k][name])] + [bounds[k][name]]
                        for k in sorted(record)}
    return {"peer": "CURL (MishaLaskin/curl 8416d6e), curl_sac.py's CurlSacAgent.update, python3-torch %s"
                    % torch.__version__,
            "mode": mode, "seed": args.seed, "batch": args.batch, "updates": args.updates,
            "settings": extra, "loss_bound": {int(k): v for k, v in loss_bounds.items()},
            "losses": [{k: v for k, v in losses.items()} for losses in curl["losses"]],
            "params": params}


def fingerprint(value):
    x = value.double().reshape(-1)
    n = x.numel()
    return [x.sum().item(), x.pow(2).sum().item(), x.abs().sum().item(), x[0].item(), x[n // 2].item(),
            x[n - 1].item()]


def check_mode(curl_sac, mode, args, extra, expect_failure=False):
    record = {1, args.updates}
    settings = our_settings(mode, [])  # CURL's side: the shipped settings, whatever ours is given
    with tempfile.TemporaryDirectory() as tmp:
        # Other kernels for the same sums: oneDNN's convolutions and OpenBLAS's products held to AVX2.
        avx2 = {"ONEDNN_MAX_CPU_ISA": "AVX2", "OPENBLAS_CORETYPE": "Haswell"}
        dump_path = os.path.join(tmp, "dump.pt")
        dump = dump_ours(mode, args, extra, dump_path, record, keep=True)  # CURL's other process reads it
        try:
            curl = run_curl(curl_sac, mode, settings, dump, 2, record)
        except Mismatch as error:
            print("peer_check: %s %s: %s" % (mode, " ".join(extra), error))
            return expect_failure
        # And ours against itself the same ways (two threads for torch and OpenBLAS, AVX2 kernels), so
        # that the bounds also hold for our learner on another machine.
        ours_variants = [dump_ours(mode, args, extra + ["threads=2", "blas_threads=2"], os.path.join(tmp, "t2.pt"),
                                   record),
                         dump_ours(mode, args, extra, os.path.join(tmp, "avx2.pt"), record, env=avx2)]
        variants = {"1 thread": run_curl(curl_sac, mode, settings, dump, 1, record),
                    "AVX2 kernels": curl_elsewhere(mode, dump_path, record, avx2),
                    "rows reversed": run_curl(curl_sac, mode, settings, dump, 2, record, reverse_rows=True),
                    "float64": run_curl(curl_sac, mode, settings, dump, 2, record, dtype=torch.float64)}
    label = "%s%s" % (mode, " " + " ".join(extra) if extra else "")
    print("peer_check: %s, %d updates at batch %d, seed %d" % (label, args.updates, args.batch, args.seed))
    noise, bounds, loss_bounds = {}, {}, {}
    for k in sorted(record):
        noise[k] = self_noise(curl, list(variants.values()), k)
        for name in noise[k]:
            noise[k][name] = max([noise[k][name]] + [relative(v["params/%d/%s" % (k, name)], dump["params/%d/%s" % (k, name)])
                                                    for v in ours_variants])
        bounds[k] = {name: max(1e-5, 10 * n) for name, n in noise[k].items()}
        loss_bounds[k] = max(bounds[k].values())
        tight = sum(1 for b in bounds[k].values() if b == 1e-5)
        print("  after %2d: CURL against itself (%s) and ours (2 threads, AVX2): %.2e to %.2e over the parameters; bounds 10x that, at least "
              "1e-5 (%d of %d at 1e-5)" % (k, ", ".join(variants), min(noise[k].values()), max(noise[k].values()),
                                           tight, len(bounds[k])))
        exact = variants["float64"]["params"][k]
        ours_off = max(relative(dump["params/%d/%s" % (k, n)], exact[n]) for n in exact)
        curl_off = max(relative(curl["params"][k][n], exact[n]) for n in exact)
        print("  after %2d: from float64 CURL, worst parameter: ours %.2e, CURL's fp32 %.2e" % (k, ours_off, curl_off))
    failed = False
    for k in sorted(record):
        for what, (ratio, err, where) in compare(dump, curl, k, bounds[k], loss_bounds[k]).items():
            ok = ratio <= 1.0
            failed |= not ok
            print("  after %2d: %-7s worst %.2e, %.2f of its bound (%s)  %s"
                  % (k, what, err, ratio, where, "ok" if ok else "OVER THE BOUND"))
    if expect_failure:
        print("  planted fault %s" % ("found" if failed else "NOT FOUND"))
        return failed
    if not failed and args.write_fixture:
        path = os.path.join(FIXTURES, "peer_check_%s.yaml" % mode)
        with open(path, "w") as f:
            f.write("# Written by tools/peer_check.py --write-fixture from CURL's own update; read by the core\n"
                    "# test PeerCheck.*. params: name -> update -> [sum, sum of squares, sum |x|, x[0], x[n/2], x[-1],\n"
                    "# bound]: CURL's parameter after that update, and the bound on ours (10x CURL against itself).\n")
            yaml.safe_dump(fixture(mode, args, extra, curl, record, bounds, loss_bounds), f, default_flow_style=None,
                           sort_keys=False, width=120)
        print("  wrote %s" % os.path.relpath(path, ROOT))
    return not failed


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--peer", default=DEFAULT_PEER)
    parser.add_argument("--modes", default="curl,sac_state")
    parser.add_argument("--updates", type=int, default=20)
    parser.add_argument("--batch", type=int, default=32)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--write-fixture", action="store_true")
    parser.add_argument("--planted-fault", action="store_true")
    parser.add_argument("--curl-only", help=argparse.SUPPRESS)  # CURL's run alone, into this file
    parser.add_argument("--dump", help=argparse.SUPPRESS)
    parser.add_argument("--record", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    curl_sac = import_curl(os.path.realpath(args.peer))
    if args.curl_only:
        dump = torch.load(args.dump)
        record = {int(k) for k in args.record.split(",")}
        torch.save(run_curl(curl_sac, args.modes, our_settings(args.modes, []), dump, 2, record), args.curl_only)
        return 0
    ok = all([check_mode(curl_sac, mode, args, []) for mode in args.modes.split(",")])
    if args.planted_fault:
        # A wrong constant in the teacher's EMA, as a slip in the code would make it.
        ok &= check_mode(curl_sac, "curl", args, ["encoder_momentum=0.96"], expect_failure=True)
    print("peer_check: %s" % ("passed" if ok else "FAILED"))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
