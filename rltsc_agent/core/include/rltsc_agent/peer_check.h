#pragma once

// A learner's updates recorded for a check against a peer implementation of
// the same algorithm (tools/peer_check.py runs CURL's own code): synthetic
// batches made from a seed, every random draw the learner makes, its losses,
// and its parameters and Adam moments after chosen updates. The peer is fed
// the same weights, batches and draws and must end where this learner ends.

#include <torch/torch.h>

#include <cstdint>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "rltsc_agent/config.h"
#include "rltsc_agent/learner.h"

namespace rltsc_agent {

/// The shapes a peer check runs at: 9x84x84 pixels (three stacked RGB
/// frames) or a 17-dim state, and 6 action dimensions (cheetah_run's).
ObservationSpec peer_check_spec();

/// Batch `index` of a check: uint8 pixels or states, actions in [-1, 1],
/// rewards in [0, 1], a discount of 0 on every eighth row; the same for a
/// seed on every machine (torch's CPU generator).
Batch peer_check_batch(const ObservationSpec& spec, bool pixels, int batch_size, std::uint64_t seed,
                       int index);

struct PeerCheckRun {
  std::map<std::string, torch::Tensor> initial;  ///< every parameter before the first update
  std::vector<Batch> batches;
  std::vector<std::map<std::string, torch::Tensor>> draws;  ///< per update, Learner::on_draw's
  std::vector<UpdateMetrics> metrics;
  /// Update k (1-based, those asked for) -> parameter name -> value.
  std::map<int, std::map<std::string, torch::Tensor>> parameters;
  /// Update k -> "OPTIMISER/PARAMETER/exp_avg" (and exp_avg_sq, step) -> value.
  std::map<int, std::map<std::string, torch::Tensor>> adam_states;
};

/// Runs `updates` updates of a learner with `config` from `seed` (networks
/// and draws) on peer_check_batch(seed, 0..), recording after each update
/// in `record_after`.
PeerCheckRun run_peer_check(const AgentConfig& config, std::uint64_t seed, int batch_size, int updates,
                            const std::set<int>& record_after);

/// Sum, sum of squares, sum of absolute values and three entries (first,
/// middle, last of the flattened tensor), in float64: what the committed
/// fixture keeps of each parameter.
std::vector<double> fingerprint(const torch::Tensor& value);

}  // namespace rltsc_agent
