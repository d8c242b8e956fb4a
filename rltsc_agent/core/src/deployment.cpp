#include "rltsc_agent/deployment.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace rltsc_agent {

StaleAction parse_stale_action(const std::string& name) {
  if (name == "zero") return StaleAction::kZero;
  if (name == "hold") return StaleAction::kHold;
  throw std::invalid_argument("stale action '" + name + "' is not zero or hold");
}

const char* to_string(PolicyStatus status) {
  switch (status) {
    case PolicyStatus::kActing:
      return "acting";
    case PolicyStatus::kWaiting:
      return "waiting for the first observation";
    case PolicyStatus::kStale:
      return "observation stale";
    case PolicyStatus::kAhead:
      return "observation stamped ahead of the clock";
    case PolicyStatus::kDisabled:
      return "disabled";
    case PolicyStatus::kEstopped:
      return "e-stop engaged";
  }
  return "?";
}

namespace {

// The task's spec without a GL context: sizes, bounds and timing only.
rltsc_sim::EnvironmentSpec task_spec_of(const ResolvedConfig& run) {
  rltsc_sim::EnvironmentConfig env;
  env.task = run.train.task;
  env.action_repeat = run.train.action_repeat;
  env.frame_stack = run.agent.frame_stack;
  env.render = false;
  return rltsc_sim::Environment(env).spec();
}

}  // namespace

DeployedPolicy::DeployedPolicy(const CheckpointRun& run, DeploymentConfig config)
    : run_config_(run.config),
      config_(config),
      task_spec_(task_spec_of(run.config)),
      frames_(run.config.agent.frame_stack) {
  if (!(config_.max_image_age > 0)) throw std::invalid_argument("max_image_age must be positive");
  if (!(config_.max_future >= 0)) throw std::invalid_argument("max_future must be zero or positive");
  if (!(config_.max_delta >= 0)) throw std::invalid_argument("max_delta must be zero (off) or positive");
  if (config_.input_width < 1 || config_.input_height < 1)
    throw std::invalid_argument("the policy's input size must be positive");
  rltsc_sim::EnvironmentSpec input = task_spec_;
  input.image_width = pixels() ? config_.input_width : 0;
  input.image_height = pixels() ? config_.input_height : 0;
  learner_ =
      std::make_unique<Learner>(run_config_.agent, observation_spec(input, run_config_.agent.frame_stack), 0);
  learner_->load(run.learner_path);
  resolve_command_map(run.config.train);
  last_command_ = zero_command_action_;
}

void DeployedPolicy::resolve_command_map(const TrainConfig& trained) {
  const std::size_t dim = task_spec_.action_dim;
  auto trained_values = [&](const std::string& text, const char* key, double identity) {
    std::vector<double> values = numbers_from_text(text, std::string("the checkpoint's ") + key);
    if (values.empty()) values.assign(dim, identity);
    if (values.size() != dim)
      throw std::invalid_argument(std::string("the checkpoint's ") + key + " has " +
                                  std::to_string(values.size()) + " values; the task has " +
                                  std::to_string(dim) + " action dimensions");
    return values;
  };
  command_scale_ = trained_values(trained.command_scale, "command_scale", 1.0);
  command_offset_ = trained_values(trained.command_offset, "command_offset", 0.0);
  auto check_given = [&](const std::vector<double>& given, const std::vector<double>& own, const char* key) {
    if (!given.empty() && given != own)
      throw std::invalid_argument(
          std::string("~") + key + " [" + numbers_to_text(given) +
          "] is not the mapping this checkpoint was trained with [" + numbers_to_text(own) +
          "]: set it in the task file (command:) or at training (" + key + "=...) and train again");
  };
  check_given(config_.command_scale, command_scale_, "command_scale");
  check_given(config_.command_offset, command_offset_, "command_offset");
  zero_command_action_.resize(dim);
  for (std::size_t k = 0; k < dim; ++k) {
    if (!(command_scale_[k] != 0) || !std::isfinite(command_scale_[k]))
      throw std::invalid_argument("command_scale[" + std::to_string(k) + "] must be finite and not 0");
    zero_command_action_[k] = -command_offset_[k] / command_scale_[k];
  }
}

std::vector<double> DeployedPolicy::to_command(const std::vector<double>& action) const {
  std::vector<double> command(action.size());
  for (std::size_t k = 0; k < action.size(); ++k)
    command[k] =
        action[k] == zero_command_action_[k] ? 0.0 : command_offset_[k] + command_scale_[k] * action[k];
  return command;
}

double DeployedPolicy::control_period() const {
  return task_spec_.control_timestep * task_spec_.action_repeat;
}

void DeployedPolicy::observe_frame(rltsc_sim::Image frame, double stamp) {
  if (frame.width != config_.input_width || frame.height != config_.input_height) {
    throw std::invalid_argument("frame of " + std::to_string(frame.width) + "x" +
                                std::to_string(frame.height) + "; the policy takes " +
                                std::to_string(config_.input_width) + "x" +
                                std::to_string(config_.input_height));
  }
  newest_frame_ = std::move(frame);
  newest_stamp_ = stamp;
}

void DeployedPolicy::observe_state(std::vector<double> state, double stamp) {
  if (static_cast<int>(state.size()) != task_spec_.state_dim) {
    throw std::invalid_argument("state of " + std::to_string(state.size()) + " values; task " +
                                task_spec_.task + " has " + std::to_string(task_spec_.state_dim));
  }
  for (double v : state)
    if (!std::isfinite(v)) throw std::invalid_argument("state holds a non-finite value");
  newest_state_ = std::move(state);
  newest_stamp_ = stamp;
}

void DeployedPolicy::restart(double from_stamp) { restart_from_ = from_stamp; }

void DeployedPolicy::set_enabled(bool enabled) {
  if (enabled && !enabled_) restart();
  enabled_ = enabled;
}

void DeployedPolicy::set_estop(bool engaged) {
  if (!engaged && estopped_) restart();
  estopped_ = engaged;
}

std::vector<double> DeployedPolicy::stop_command() {
  last_command_ = zero_command_action_;
  return std::vector<double>(task_spec_.action_dim, 0.0);
}

std::vector<double> DeployedPolicy::rate_limited(std::vector<double> action) {
  if (config_.max_delta > 0) {
    for (std::size_t i = 0; i < action.size(); ++i)
      action[i] =
          std::clamp(action[i], last_command_[i] - config_.max_delta, last_command_[i] + config_.max_delta);
  }
  last_command_ = action;
  return action;
}

std::vector<double> DeployedPolicy::stale_action() const {
  if (config_.stale_action == StaleAction::kHold) return last_command_;
  return zero_command_action_;
}

std::vector<double> DeployedPolicy::clamp(const std::vector<float>& action) const {
  std::vector<double> out(action.size());
  for (std::size_t i = 0; i < action.size(); ++i)
    out[i] = std::clamp<double>(action[i], task_spec_.action_low[i], task_spec_.action_high[i]);
  return out;
}

PolicyDecision DeployedPolicy::act(double now) {
  PolicyDecision decision;
  const bool have = pixels() ? newest_frame_.has_value() : newest_state_.has_value();
  if (have) decision.observation_age = now - newest_stamp_;
  if (!enabled_) {
    decision.status = PolicyStatus::kDisabled;
    return decision;
  }
  if (estopped_) {
    decision.status = PolicyStatus::kEstopped;
    decision.command = stop_command();
    decision.action = last_command_;
    restart();
    return decision;
  }
  // A stamp from the future is no fresher than an old one: its age is unknown.
  const bool ahead = have && decision.observation_age < -config_.max_future;
  if (!have || ahead || decision.observation_age > config_.max_image_age) {
    decision.status = !have ? PolicyStatus::kWaiting : ahead ? PolicyStatus::kAhead : PolicyStatus::kStale;
    decision.action = rate_limited(stale_action());
    decision.command = to_command(decision.action);
    restart();
    return decision;
  }
  torch::Tensor observation;
  if (pixels()) {
    if (!std::isnan(restart_from_) && newest_stamp_ >= restart_from_) {
      frames_.start(*newest_frame_);
      restart_from_ = std::nan("");
    } else {
      frames_.push(*newest_frame_);
    }
    observation = frames_.observation();
  } else {
    observation = torch::tensor(std::vector<float>(newest_state_->begin(), newest_state_->end()));
  }
  decision.status = PolicyStatus::kActing;
  decision.action = rate_limited(clamp(learner_->act(observation, true)));
  decision.command = to_command(decision.action);
  return decision;
}

}  // namespace rltsc_agent
