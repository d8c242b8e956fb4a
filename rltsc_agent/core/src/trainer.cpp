#include "rltsc_agent/trainer.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

namespace rltsc_agent {
namespace {

using Clock = std::chrono::steady_clock;

rltsc_sim::EnvironmentConfig env_config(const ResolvedConfig& c) {
  rltsc_sim::EnvironmentConfig e;
  e.task = c.train.task;
  e.action_repeat = c.train.action_repeat;
  e.frame_stack = c.agent.frame_stack;
  e.render = c.agent.pixels();
  return e;
}

EvalResult summarize(std::vector<double> returns) {
  EvalResult r;
  for (double x : returns) r.mean += x / returns.size();
  for (double x : returns) r.std += (x - r.mean) * (x - r.mean) / returns.size();
  r.std = std::sqrt(r.std);
  r.returns = std::move(returns);
  return r;
}

std::string format_duration(double seconds) {
  char text[32];
  const long s = static_cast<long>(seconds);
  std::snprintf(text, sizeof(text), "%ld:%02ld:%02ld", s / 3600, (s / 60) % 60, s % 60);
  return text;
}

}  // namespace

Trainer::Trainer(const ResolvedConfig& config) : config_(config), rng_(config.train.seed) {
  torch::set_num_threads(config_.agent.threads);
  env_ = std::make_unique<rltsc_sim::Environment>(env_config(config_));
  eval_env_ = std::make_unique<rltsc_sim::Environment>(env_config(config_));
  const auto& spec = env_->spec();
  ObservationSpec obs;
  obs.action_dim = spec.action_dim;
  obs.state_dim = spec.state_dim;
  obs.channels = 3 * spec.frame_stack;
  obs.height = spec.image_height;
  obs.width = spec.image_width;
  learner_ = std::make_unique<Learner>(config_.agent, obs, config_.train.seed);
  std::vector<int64_t> frame_shape;
  if (config_.agent.pixels()) frame_shape = {3, spec.image_height, spec.image_width};
  buffer_ = std::make_unique<ReplayBuffer>(config_.agent.replay_capacity, frame_shape,
                                           spec.state_dim, spec.action_dim, spec.frame_stack);
  std::filesystem::create_directories(config_.train.output_dir);
  std::ofstream(config_.train.output_dir + "/config.yaml") << to_yaml(config_);
  train_csv_.open(config_.train.output_dir + "/train.csv");
  eval_csv_.open(config_.train.output_dir + "/eval.csv");
  if (!train_csv_ || !eval_csv_) {
    throw std::runtime_error("cannot write logs in '" + config_.train.output_dir + "'");
  }
  train_csv_ << "env_steps,episode,episode_return,critic_loss,contrastive_loss,actor_loss,alpha,"
                "updates_per_s\n";
  eval_csv_ << "env_steps,eval_mean,eval_std,episodes\n";
}

torch::Tensor Trainer::observation(const rltsc_sim::Environment& env,
                                   const rltsc_sim::TimeStep& step) const {
  if (!config_.agent.pixels()) {
    return torch::tensor(std::vector<float>(step.state.begin(), step.state.end()));
  }
  // H x W x (3 * stack), oldest frame first -> (3 * stack) x H x W.
  std::vector<std::uint8_t> pixels = env.stacked_pixels();
  const auto& spec = env.spec();
  return torch::from_blob(pixels.data(), {spec.image_height, spec.image_width, 3 * spec.frame_stack},
                          torch::kUInt8)
      .permute({2, 0, 1})
      .clone();
}

std::vector<double> Trainer::choose_action(const rltsc_sim::TimeStep& step) {
  const int dim = env_->spec().action_dim;
  std::vector<double> action(dim);
  if (agent_steps_ < config_.agent.init_random_steps) {
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    for (double& a : action) a = uniform(rng_);
    return action;
  }
  const std::vector<float> chosen = learner_->act(observation(*env_, step), false);
  std::copy(chosen.begin(), chosen.end(), action.begin());
  return action;
}

void Trainer::record_first(const rltsc_sim::TimeStep& step) {
  buffer_->add_first(step.frame.empty() ? nullptr : step.frame.rgb.data(), step.state);
}

EvalResult Trainer::evaluate() {
  std::vector<double> returns;
  for (int e = 0; e < config_.train.eval_episodes; ++e) {
    // Evaluation episodes have their own seeds, apart from training's.
    rltsc_sim::TimeStep step = eval_env_->reset(1000003ULL * (config_.train.seed + 1) + 1000 * eval_index_ + e);
    double total = 0;
    while (!step.last()) {
      const std::vector<float> a = learner_->act(observation(*eval_env_, step), true);
      step = eval_env_->step(std::vector<double>(a.begin(), a.end()));
      total += step.reward;
    }
    returns.push_back(total);
  }
  ++eval_index_;
  return summarize(returns);
}

void Trainer::log_progress(double updates_per_second, double seconds) {
  const double done = static_cast<double>(env_steps_) / config_.train.env_steps;
  const double eta = done > 0 ? seconds * (1 - done) / done : 0;
  std::printf("[%s %s] env %ld/%ld (%.0f%%) | episode %d return %.1f | eval %.1f +- %.1f | "
              "critic %.4f | alpha %.4f | %.2f updates/s | elapsed %s ETA %s\n",
              config_.agent.mode.c_str(), config_.train.task.c_str(), env_steps_,
              config_.train.env_steps, 100 * done, episode_, last_return_, last_eval_.mean,
              last_eval_.std, last_metrics_.critic_loss, last_metrics_.alpha, updates_per_second,
              format_duration(seconds).c_str(), format_duration(eta).c_str());
  std::fflush(stdout);
}

EvalResult Trainer::run() {
  std::printf("resolved config:\n%s", to_yaml(config_).c_str());
  const int repeat = env_->spec().action_repeat;
  const auto start = Clock::now();
  long updates = 0, next_eval = 0, next_log = config_.train.log_every;
  double episode_return = 0, update_seconds = 0;
  // Throughput of the updates themselves, not diluted by acting and evaluation.
  auto updates_per_second = [&] { return update_seconds > 0 ? updates / update_seconds : 0.0; };
  rltsc_sim::TimeStep step = env_->reset(config_.train.seed);
  record_first(step);
  while (env_steps_ < config_.train.env_steps) {
    if (env_steps_ >= next_eval) {
      last_eval_ = evaluate();
      eval_csv_ << env_steps_ << ',' << last_eval_.mean << ',' << last_eval_.std << ','
                << last_eval_.returns.size() << '\n' << std::flush;
      next_eval += config_.train.eval_every;
    }
    const std::vector<double> action = choose_action(step);
    if (agent_steps_ >= config_.agent.init_random_steps) {
      const auto update_start = Clock::now();
      for (int u = 0; u < config_.agent.updates_per_step; ++u) {
        last_metrics_ = learner_->update(buffer_->sample(config_.agent.batch_size, rng_));
        ++updates;
      }
      update_seconds += std::chrono::duration<double>(Clock::now() - update_start).count();
    }
    step = env_->step(action);
    buffer_->add_step(action, step.reward, step.discount,
                      step.frame.empty() ? nullptr : step.frame.rgb.data(), step.state);
    episode_return += step.reward;
    ++agent_steps_;
    env_steps_ += repeat;
    if (step.last()) {
      last_return_ = episode_return;
      train_csv_ << env_steps_ << ',' << episode_ << ',' << episode_return << ','
                 << last_metrics_.critic_loss << ',' << last_metrics_.contrastive_loss << ','
                 << last_metrics_.actor_loss << ',' << last_metrics_.alpha << ','
                 << updates_per_second() << '\n' << std::flush;
      ++episode_;
      episode_return = 0;
      step = env_->reset();
      record_first(step);
    }
    if (env_steps_ >= next_log) {
      log_progress(updates_per_second(),
                   std::chrono::duration<double>(Clock::now() - start).count());
      next_log += config_.train.log_every;
    }
  }
  last_eval_ = evaluate();
  eval_csv_ << env_steps_ << ',' << last_eval_.mean << ',' << last_eval_.std << ','
            << last_eval_.returns.size() << '\n' << std::flush;
  learner_->save(config_.train.output_dir + "/learner.pt");
  log_progress(updates_per_second(), std::chrono::duration<double>(Clock::now() - start).count());
  return last_eval_;
}

}  // namespace rltsc_agent
