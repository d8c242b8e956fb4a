// curl and sac_state modes against CURL's own update: the fixtures are what
// CURL's code (curl_sac.py) made of the same weights, batches and draws
// (tools/peer_check.py --write-fixture); our learner must end within the
// bound the harness set from CURL against itself.

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <string>
#include <vector>

#include "rltsc_agent/peer_check.h"

namespace rltsc_agent {
namespace {

YAML::Node load_fixture(const std::string& mode) {
  return YAML::LoadFile(std::string(RLTSC_AGENT_TEST_DATA_DIR) + "/peer_check_" + mode + ".yaml");
}

PeerCheckRun run_ours(const YAML::Node& fixture, const std::vector<std::string>& extra) {
  const int batch = fixture["batch"].as<int>(), updates = fixture["updates"].as<int>();
  // What rltsc_peer_dump runs: fp32 throughout, the mode's shipped settings.
  std::vector<std::string> settings = {"mode=" + fixture["mode"].as<std::string>(),
                                       "batch_size=" + std::to_string(batch),
                                       "bf16=false",
                                       "bf16_mlp=false",
                                       "fused_conv=false",
                                       "channels_last=false",
                                       "conv_weight_grad=false",
                                       "threads=1"};
  for (const auto& setting : fixture["settings"]) settings.push_back(setting.as<std::string>());
  settings.insert(settings.end(), extra.begin(), extra.end());
  const ResolvedConfig config = resolve_config(default_config_dir(), settings);
  torch::set_num_threads(config.agent.threads);  // as rltsc_peer_dump runs
  set_blas_threads(config.agent.blas_threads);
  return run_peer_check(config.agent, fixture["seed"].as<std::uint64_t>(), batch, updates, {1, updates});
}

// Every parameter whose fingerprint is further from CURL's than the bound
// allows: sum |ours - CURL's| <= bound * sum |CURL's| implies each of these.
std::vector<std::string> drifted(const PeerCheckRun& run, const YAML::Node& fixture) {
  std::vector<std::string> out;
  for (const auto& item : fixture["params"]) {
    const std::string name = item.first.as<std::string>();
    for (const auto& at : item.second) {
      const int k = at.first.as<int>();
      const std::vector<double> theirs = at.second.as<std::vector<double>>();
      const double bound = theirs[6];  // 10x CURL against itself for this parameter, at least 1e-5
      const auto found = run.parameters.at(k).find(name);
      if (found == run.parameters.at(k).end()) {
        out.push_back(name + ": not a parameter of ours");
        continue;
      }
      const std::vector<double> ours = fingerprint(found->second);
      const double scale = theirs[2];  // sum |x|
      bool ok = std::abs(ours[0] - theirs[0]) <= bound * scale + 1e-12 &&
                std::abs(ours[2] - theirs[2]) <= bound * scale + 1e-12 &&
                std::abs(ours[1] - theirs[1]) <= (2 * bound + bound * bound) * theirs[1] + 1e-12;
      for (int entry = 3; entry < 6; ++entry)
        ok = ok && std::abs(ours[entry] - theirs[entry]) <= bound * scale + 1e-12;
      if (!ok) {
        out.push_back(name + " after " + std::to_string(k) + ": sum " + std::to_string(ours[0]) +
                      " vs CURL's " + std::to_string(theirs[0]) + ", sum|x| " + std::to_string(ours[2]) +
                      " vs " + std::to_string(theirs[2]) + " (bound " + std::to_string(bound) + ")");
      }
    }
  }
  return out;
}

TEST(PeerCheck, CurlModeEndsWhereCurlsOwnUpdateEnds) {
  const YAML::Node fixture = load_fixture("curl");
  const PeerCheckRun run = run_ours(fixture, {});
  EXPECT_EQ(drifted(run, fixture), std::vector<std::string>{});
  // The first update runs every part (critic, actor and temperature, EMAs, InfoNCE): its losses
  // are CURL's to a few float roundings.
  const YAML::Node first = fixture["losses"][0];
  EXPECT_TRUE(run.metrics[0].actor_updated);
  EXPECT_NEAR(run.metrics[0].critic_loss, first["train_critic/loss"].as<double>(), 1e-5);
  EXPECT_NEAR(run.metrics[0].actor_loss, first["train_actor/loss"].as<double>(), 1e-5);
  EXPECT_NEAR(run.metrics[0].alpha_loss, first["train_alpha/loss"].as<double>(), 1e-5);
  EXPECT_NEAR(run.metrics[0].contrastive_loss, first["train/curl_loss"].as<double>(), 1e-5);
}

TEST(PeerCheck, SacStateEndsWhereCurlsSacEnds) {
  const YAML::Node fixture = load_fixture("sac_state");
  const PeerCheckRun run = run_ours(fixture, {});
  EXPECT_EQ(drifted(run, fixture), std::vector<std::string>{});
  EXPECT_NEAR(run.metrics[0].critic_loss, fixture["losses"][0]["train_critic/loss"].as<double>(), 1e-5);
}

// The check can fail: one wrong constant (the key encoder's EMA), or
// this project's own update order in curl mode, drifts past the bound.
TEST(PeerCheck, APlantedFaultDrifts) {
  const YAML::Node fixture = load_fixture("curl");
  EXPECT_FALSE(drifted(run_ours(fixture, {"encoder_momentum=0.96"}), fixture).empty());
  EXPECT_FALSE(
      drifted(run_ours(fixture, {"log_prob_squash=exact", "update_order=one_pass"}), fixture).empty());
}

}  // namespace
}  // namespace rltsc_agent
