// rltsc_peer_dump: a learner's first updates written for a peer check
// (tools/peer_check.py feeds CURL's own code the same weights, batches and
// draws). In fp32 (bf16, bf16_mlp, fused_conv, conv_weight_grad and
// channels_last off), from the shipped config of the mode.
//   rltsc_peer_dump --out FILE [--updates 20] [--batch 32] [--seed 1] [--record 1,20] mode=curl [key=value
//   ...]
// FILE is a pickled dict of tensors (torch.load reads it): initial/NAME,
// batch/I/FIELD, draw/I/WHAT (pixel views as uint8 where they are whole
// multiples of 1/255, as integer shifts make them), metrics/I/WHAT,
// params/K/NAME, adam/K/OPTIMISER/NAME/{exp_avg,exp_avg_sq,step}.

#include <torch/csrc/jit/serialization/pickle.h>

#include <cstdio>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "rltsc_agent/peer_check.h"

namespace {

using rltsc_agent::PeerCheckRun;

// Views of integer shifts hold k/255 exactly: sent as the bytes k, so that
// the peer's own x / 255 gives the very same floats.
torch::Tensor as_sent(const torch::Tensor& draw) {
  if (draw.scalar_type() != torch::kFloat || draw.dim() != 4) return draw;
  const torch::Tensor scaled = draw * 255.0;
  const torch::Tensor whole = scaled.round();
  if ((scaled - whole).abs().max().item<double>() > 1e-3) return draw;
  return whole.to(torch::kUInt8);
}

c10::Dict<std::string, at::Tensor> to_dict(const PeerCheckRun& run, int batch_size) {
  c10::Dict<std::string, at::Tensor> out;
  out.insert("meta/batch_size", torch::tensor(static_cast<int64_t>(batch_size)));
  out.insert("meta/updates", torch::tensor(static_cast<int64_t>(run.metrics.size())));
  for (const auto& [name, value] : run.initial) out.insert("initial/" + name, value);
  for (size_t i = 0; i < run.batches.size(); ++i) {
    const std::string at = "batch/" + std::to_string(i) + "/";
    const rltsc_agent::Batch& b = run.batches[i];
    for (const auto& [field, value] :
         std::vector<std::pair<std::string, torch::Tensor>>{{"obs", b.obs},
                                                            {"next_obs", b.next_obs},
                                                            {"state", b.state},
                                                            {"next_state", b.next_state},
                                                            {"action", b.action},
                                                            {"reward", b.reward},
                                                            {"discount", b.discount}}) {
      if (value.defined()) out.insert(at + field, value);
    }
    for (const auto& [what, draw] : run.draws[i])
      out.insert("draw/" + std::to_string(i) + "/" + what, as_sent(draw));
    const rltsc_agent::UpdateMetrics& m = run.metrics[i];
    const std::string metrics = "metrics/" + std::to_string(i) + "/";
    out.insert(metrics + "critic_loss", torch::tensor(m.critic_loss, torch::kFloat64));
    out.insert(metrics + "contrastive_loss", torch::tensor(m.contrastive_loss, torch::kFloat64));
    out.insert(metrics + "actor_loss", torch::tensor(m.actor_loss, torch::kFloat64));
    out.insert(metrics + "alpha_loss", torch::tensor(m.alpha_loss, torch::kFloat64));
    out.insert(metrics + "actor_updated", torch::tensor(static_cast<int64_t>(m.actor_updated)));
  }
  for (const auto& [k, named] : run.parameters) {
    for (const auto& [name, value] : named) out.insert("params/" + std::to_string(k) + "/" + name, value);
  }
  for (const auto& [k, named] : run.adam_states) {
    for (const auto& [name, value] : named) out.insert("adam/" + std::to_string(k) + "/" + name, value);
  }
  return out;
}

std::set<int> parse_list(const std::string& text) {
  std::set<int> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) out.insert(std::stoi(item));
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string out_path;
  int updates = 20, batch_size = 32;
  std::uint64_t seed = 1;
  std::set<int> record{1, 20};
  bool record_given = false;
  std::vector<std::string> settings = {"bf16=false",          "bf16_mlp=false",         "fused_conv=false",
                                       "channels_last=false", "conv_weight_grad=false", "threads=1"};
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string arg = argv[i];
      const bool has_value = i + 1 < argc;
      if (arg == "--help" || arg == "-h") {
        std::printf(
            "usage: rltsc_peer_dump --out FILE [--updates N] [--batch B] [--seed S] [--record K,K] "
            "mode=curl|sac_state [key=value ...]\n");
        return 0;
      } else if (arg == "--out" && has_value) {
        out_path = argv[++i];
      } else if (arg == "--updates" && has_value) {
        updates = std::stoi(argv[++i]);
      } else if (arg == "--batch" && has_value) {
        batch_size = std::stoi(argv[++i]);
      } else if (arg == "--seed" && has_value) {
        seed = std::stoull(argv[++i]);
      } else if (arg == "--record" && has_value) {
        record = parse_list(argv[++i]);
        record_given = true;
      } else if (arg.find('=') != std::string::npos) {
        settings.push_back(arg);
      } else {
        throw std::invalid_argument("unknown argument '" + arg + "' (see --help)");
      }
    }
    if (out_path.empty()) throw std::invalid_argument("--out FILE is required");
    if (updates < 1 || batch_size < 2) throw std::invalid_argument("--updates must be >= 1 and --batch >= 2");
    if (!record_given) record = {1, updates};
    settings.push_back("batch_size=" + std::to_string(batch_size));
    const auto config = rltsc_agent::resolve_config(rltsc_agent::default_config_dir(), settings);
    torch::set_num_threads(config.agent.threads);
    rltsc_agent::set_blas_threads(config.agent.blas_threads);
    const PeerCheckRun run = rltsc_agent::run_peer_check(config.agent, seed, batch_size, updates, record);
    const std::vector<char> bytes = torch::jit::pickle_save(to_dict(run, batch_size));
    std::ofstream out(out_path, std::ios::binary);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    if (!out) throw std::runtime_error("writing '" + out_path + "' failed");
    std::printf("rltsc_peer_dump: %s, %d updates at batch %d, seed %llu: %s\n", config.agent.mode.c_str(),
                updates, batch_size, static_cast<unsigned long long>(seed), out_path.c_str());
  } catch (const std::exception& error) {
    std::fprintf(stderr, "rltsc_peer_dump: %s\n", error.what());
    return 1;
  }
  return 0;
}
